//! Audio files in: WAV through hound (8-32 bit integer, 32-bit float, any rate and channel
//! count), MP3, Ogg Vorbis and FLAC through symphonia, Ogg Opus through symphonia's Ogg reader
//! and libopus (the `opus` feature, on by default); the format is recognised from the content
//! and a file whose extension lies about it is refused with a message saying what it really is.
//! For analysis the sound becomes 16 kHz mono (rubato); the original stays for playback. Waveform
//! peaks for the timeline are computed once.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The rate speech analysis works at.
pub const ANALYSIS_RATE: u32 = 16_000;

/// The longest audio accepted (4 hours): beyond it, a file is not a line of dialogue.
pub const MAX_SECS: f64 = 4.0 * 3600.0;

/// The sample rates accepted: from telephone speech to the highest rate recorders write. A rate
/// outside is a broken header, and would size the resampler from it.
pub const SAMPLE_RATES_HZ: std::ops::RangeInclusive<u32> = 4_000..=768_000;

/// Errors of reading audio.
#[derive(Debug, Error)]
pub enum AudioError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is empty or too short to hold any sound.
    #[error("{}: the file is empty", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The content is another format than the extension says.
    #[error("{}: this is {actual} data, not {claimed}; rename the file to .{ext} (or convert it)", path.display())]
    WrongExtension {
        /// The file.
        path: PathBuf,
        /// What the extension says.
        claimed: &'static str,
        /// What the content is.
        actual: &'static str,
        /// The right extension.
        ext: &'static str,
    },
    /// A format this build cannot decode.
    #[error("{}: {what} (supported: WAV, MP3, Ogg Vorbis, FLAC)", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What was found.
        what: String,
    },
    /// The data ends early or is corrupt.
    #[error("{}: {what}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        what: String,
    },
    /// Longer than [`MAX_SECS`].
    #[error("{}: {secs:.0} s of audio is more than the {MAX_SECS:.0} s limit", path.display())]
    TooLong {
        /// The file.
        path: PathBuf,
        /// Its length.
        secs: f64,
    },
}

/// Decoded sound: interleaved samples in [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    /// Interleaved samples.
    pub samples: Vec<f32>,
    /// Channels (>= 1).
    pub channels: u16,
    /// Frames per second.
    pub sample_rate: u32,
}

impl Audio {
    /// Length in seconds.
    pub fn duration_secs(&self) -> f64 {
        self.frames() as f64 / self.sample_rate as f64
    }

    /// Number of frames (samples per channel).
    pub fn frames(&self) -> usize {
        self.samples.len() / self.channels.max(1) as usize
    }

    /// The channels averaged.
    pub fn to_mono(&self) -> Vec<f32> {
        let c = self.channels.max(1) as usize;
        if c == 1 {
            return self.samples.clone();
        }
        self.samples.chunks_exact(c).map(|f| f.iter().sum::<f32>() / c as f32).collect()
    }

    /// [`Audio::to_mono`] without a copy: mono sound is returned as it is, and the channels of
    /// other sound are averaged in place (a long file is held once, not twice).
    pub fn into_mono(self) -> Vec<f32> {
        let c = self.channels.max(1) as usize;
        let mut samples = self.samples;
        if c > 1 {
            let frames = samples.len() / c;
            for i in 0..frames {
                samples[i] = samples[i * c..(i + 1) * c].iter().sum::<f32>() / c as f32;
            }
            samples.truncate(frames);
            samples.shrink_to_fit();
        }
        samples
    }
}

/// What the first bytes of a file say it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// RIFF/WAVE.
    Wav,
    /// MPEG audio (ID3 tag or frame sync).
    Mp3,
    /// Ogg (Vorbis, or Opus with the `opus` feature).
    Ogg,
    /// FLAC.
    Flac,
}

impl Container {
    fn name(self) -> &'static str {
        match self {
            Container::Wav => "WAV",
            Container::Mp3 => "MP3",
            Container::Ogg => "Ogg",
            Container::Flac => "FLAC",
        }
    }

    fn ext(self) -> &'static str {
        match self {
            Container::Wav => "wav",
            Container::Mp3 => "mp3",
            Container::Ogg => "ogg",
            Container::Flac => "flac",
        }
    }

    /// Recognises the content.
    pub fn sniff(head: &[u8]) -> Option<Container> {
        if head.len() >= 12 && &head[..4] == b"RIFF" && &head[8..12] == b"WAVE" {
            Some(Container::Wav)
        } else if head.starts_with(b"fLaC") {
            Some(Container::Flac)
        } else if head.starts_with(b"OggS") {
            Some(Container::Ogg)
        } else if head.starts_with(b"ID3") || (head.len() >= 2 && head[0] == 0xFF && head[1] & 0xE0 == 0xE0) {
            Some(Container::Mp3)
        } else {
            None
        }
    }

    fn from_extension(path: &Path) -> Option<Container> {
        match path.extension()?.to_string_lossy().to_ascii_lowercase().as_str() {
            "wav" | "wave" => Some(Container::Wav),
            "mp3" => Some(Container::Mp3),
            "ogg" | "oga" | "opus" => Some(Container::Ogg),
            "flac" => Some(Container::Flac),
            _ => None,
        }
    }
}

/// Reads and decodes an audio file.
pub fn read_audio(path: &Path) -> Result<Audio, AudioError> {
    let io = |source| AudioError::Io { path: path.to_path_buf(), source };
    let mut head = [0u8; 16];
    let n = std::fs::File::open(path).and_then(|mut f| f.read(&mut head)).map_err(io)?;
    if n == 0 {
        return Err(AudioError::Empty { path: path.to_path_buf() });
    }
    let Some(actual) = Container::sniff(&head[..n]) else {
        return Err(AudioError::Unsupported { path: path.to_path_buf(), what: "not a recognised audio file".into() });
    };
    if let Some(claimed) = Container::from_extension(path)
        && claimed != actual
    {
        return Err(AudioError::WrongExtension {
            path: path.to_path_buf(),
            claimed: claimed.name(),
            actual: actual.name(),
            ext: actual.ext(),
        });
    }
    let audio = match actual {
        Container::Wav => read_wav(path)?,
        _ => read_symphonia(path, actual)?,
    };
    if audio.frames() == 0 {
        return Err(AudioError::Empty { path: path.to_path_buf() });
    }
    Ok(audio)
}

fn read_wav(path: &Path) -> Result<Audio, AudioError> {
    let corrupt = |what: String| AudioError::Corrupt { path: path.to_path_buf(), what };
    let reader = hound::WavReader::open(path).map_err(|e| corrupt(format!("not a readable WAV file: {e}")))?;
    let spec = reader.spec();
    if spec.channels == 0 || !SAMPLE_RATES_HZ.contains(&spec.sample_rate) {
        return Err(corrupt(format!(
            "WAV header says {} channels at {} Hz (rates from {} to {} Hz are read)",
            spec.channels,
            spec.sample_rate,
            SAMPLE_RATES_HZ.start(),
            SAMPLE_RATES_HZ.end()
        )));
    }
    let frames = reader.duration() as f64;
    let secs = frames / spec.sample_rate as f64;
    if secs > MAX_SECS {
        return Err(AudioError::TooLong { path: path.to_path_buf(), secs });
    }
    let declared = reader.len() as usize;
    let truncated =
        |got: usize| corrupt(format!("truncated WAV: the header declares {declared} samples, the data holds {got}"));
    // Nothing is reserved from the header's count; a lying header only costs what the data holds.
    let mut samples = Vec::new();
    match spec.sample_format {
        hound::SampleFormat::Float => {
            for s in reader.into_samples::<f32>() {
                samples.push(s.map_err(|_| truncated(samples.len()))?);
            }
        }
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
            for s in reader.into_samples::<i32>() {
                samples.push(s.map_err(|_| truncated(samples.len()))? as f32 * scale);
            }
        }
    }
    Ok(Audio { samples, channels: spec.channels, sample_rate: spec.sample_rate })
}

fn read_symphonia(path: &Path, container: Container) -> Result<Audio, AudioError> {
    use symphonia::core::audio::SampleBuffer;
    use symphonia::core::codecs::{CODEC_TYPE_NULL, DecoderOptions};
    use symphonia::core::errors::Error as SymError;
    use symphonia::core::formats::FormatOptions;
    use symphonia::core::io::MediaSourceStream;
    use symphonia::core::meta::MetadataOptions;
    use symphonia::core::probe::Hint;

    let corrupt = |what: String| AudioError::Corrupt { path: path.to_path_buf(), what };
    let file = std::fs::File::open(path).map_err(|source| AudioError::Io { path: path.to_path_buf(), source })?;
    let mss = MediaSourceStream::new(Box::new(file), Default::default());
    let mut hint = Hint::new();
    hint.with_extension(container.ext());
    let probed = symphonia::default::get_probe()
        .format(&hint, mss, &FormatOptions { enable_gapless: true, ..Default::default() }, &MetadataOptions::default())
        .map_err(|e| corrupt(format!("cannot read the {} stream: {e}", container.name())))?;
    let mut format = probed.format;
    let Some(track) = format.tracks().iter().find(|t| t.codec_params.codec != CODEC_TYPE_NULL) else {
        return Err(corrupt("no audio track".into()));
    };
    let track_id = track.id;
    if track.codec_params.codec == symphonia::core::codecs::CODEC_TYPE_OPUS {
        return read_opus(path, format, track_id);
    }
    let mut decoder =
        symphonia::default::get_codecs().make(&track.codec_params, &DecoderOptions::default()).map_err(|e| {
            AudioError::Unsupported {
                path: path.to_path_buf(),
                what: format!("cannot decode this {} stream ({e})", container.name()),
            }
        })?;
    let mut samples: Vec<f32> = Vec::new();
    let mut channels = 0u16;
    let mut rate = 0u32;
    loop {
        let packet = match format.next_packet() {
            Ok(p) => p,
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            Err(SymError::ResetRequired) => break,
            Err(e) => return Err(corrupt(format!("corrupt {} data: {e}", container.name()))),
        };
        if packet.track_id() != track_id {
            continue;
        }
        let decoded = match decoder.decode(&packet) {
            Ok(d) => d,
            // A damaged frame is skipped, as players do.
            Err(SymError::DecodeError(_)) => continue,
            Err(e) => return Err(corrupt(format!("corrupt {} data: {e}", container.name()))),
        };
        let spec = *decoded.spec();
        channels = spec.channels.count() as u16;
        rate = spec.rate;
        let mut buf = SampleBuffer::<f32>::new(decoded.capacity() as u64, spec);
        buf.copy_interleaved_ref(decoded);
        samples.extend_from_slice(buf.samples());
        if rate > 0 && samples.len() as f64 / (rate as f64 * channels.max(1) as f64) > MAX_SECS {
            return Err(AudioError::TooLong { path: path.to_path_buf(), secs: MAX_SECS });
        }
    }
    if channels == 0 || rate == 0 {
        return Err(AudioError::Empty { path: path.to_path_buf() });
    }
    if !SAMPLE_RATES_HZ.contains(&rate) {
        return Err(corrupt(format!("{} Hz is not a sample rate of speech", rate)));
    }
    Ok(Audio { samples, channels, sample_rate: rate })
}

/// Ogg Opus: symphonia reads the pages, libopus decodes each packet at 48 kHz (Opus's own
/// rate), and the encoder's pre-skip and end padding are cut as RFC 7845 says.
#[cfg(feature = "opus")]
fn read_opus(
    path: &Path,
    mut format: Box<dyn symphonia::core::formats::FormatReader>,
    track_id: u32,
) -> Result<Audio, AudioError> {
    use symphonia::core::errors::Error as SymError;
    const RATE: u32 = 48_000;
    /// The longest Opus packet: 120 ms at 48 kHz.
    const MAX_PACKET_FRAMES: usize = 5_760;
    let corrupt = |what: String| AudioError::Corrupt { path: path.to_path_buf(), what };
    let track_channels =
        format.tracks().iter().find(|t| t.id == track_id).and_then(|t| t.codec_params.channels).map(|c| c.count());
    let (layout, channels) = match track_channels {
        Some(1) => (opus::Channels::Mono, 1usize),
        Some(2) => (opus::Channels::Stereo, 2),
        other => {
            return Err(AudioError::Unsupported {
                path: path.to_path_buf(),
                what: format!(
                    "Opus with {} channels (mono and stereo are supported)",
                    other.map_or("an unknown number of".to_string(), |n| n.to_string())
                ),
            });
        }
    };
    let mut decoder =
        opus::Decoder::new(RATE, layout).map_err(|e| corrupt(format!("cannot start the Opus decoder: {e}")))?;
    let mut pcm = vec![0f32; MAX_PACKET_FRAMES * channels];
    // The stream's own first frames are the encoder's pre-skip (RFC 7845 section 4.2), and the
    // last page's granule position says where the sound ends (in decoded frames).
    let params = format.tracks().iter().find(|t| t.id == track_id).map(|t| t.codec_params.clone());
    let pre_skip = params
        .as_ref()
        .and_then(|p| p.extra_data.as_deref())
        .filter(|head| head.len() >= 12 && head.starts_with(b"OpusHead"))
        .map_or(0, |head| usize::from(u16::from_le_bytes([head[10], head[11]])));
    let end_frame = params.and_then(|p| p.n_frames).map(|n| n as usize);
    let mut samples: Vec<f32> = Vec::new();
    loop {
        let packet = match format.next_packet() {
            Ok(p) => p,
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            Err(SymError::ResetRequired) => break,
            Err(e) => return Err(corrupt(format!("corrupt Ogg data: {e}"))),
        };
        if packet.track_id() != track_id {
            continue;
        }
        let frames = match decoder.decode_float(packet.buf(), &mut pcm, false) {
            Ok(n) => n,
            // A damaged packet is skipped, as players do.
            Err(_) => continue,
        };
        samples.extend_from_slice(&pcm[..frames * channels]);
        if samples.len() as f64 / (f64::from(RATE) * channels as f64) > MAX_SECS {
            return Err(AudioError::TooLong { path: path.to_path_buf(), secs: MAX_SECS });
        }
    }
    let end = end_frame.unwrap_or(usize::MAX).min(samples.len() / channels);
    let start = pre_skip.min(end);
    Ok(Audio {
        samples: samples[start * channels..end * channels].to_vec(),
        channels: channels as u16,
        sample_rate: RATE,
    })
}

/// Without the `opus` feature an Opus stream is refused with a message saying so.
#[cfg(not(feature = "opus"))]
fn read_opus(
    path: &Path,
    _format: Box<dyn symphonia::core::formats::FormatReader>,
    _track_id: u32,
) -> Result<Audio, AudioError> {
    Err(AudioError::Unsupported {
        path: path.to_path_buf(),
        what: "an Ogg Opus stream, and this build has no Opus decoder (build with the `opus` feature)".into(),
    })
}

/// Resamples mono samples from `from` Hz to `to` Hz (band-limited, rubato's FFT resampler); the
/// result has round(n to / from) samples, aligned with the input (the filter delay removed).
pub fn resample(mono: &[f32], from: u32, to: u32) -> Vec<f32> {
    use rubato::{FftFixedIn, Resampler};
    if from == to || mono.is_empty() || from == 0 || to == 0 {
        return mono.to_vec();
    }
    let expected = ((mono.len() as u64 * to as u64 + from as u64 / 2) / from as u64) as usize;
    let Ok(mut r) = FftFixedIn::<f32>::new(from as usize, to as usize, 1024, 2, 1) else {
        return mono.to_vec();
    };
    let delay = r.output_delay();
    let mut out: Vec<f32> = Vec::with_capacity(expected + delay + 2048);
    let mut pos = 0;
    while pos + r.input_frames_next() <= mono.len() {
        let n = r.input_frames_next();
        match r.process(&[&mono[pos..pos + n]], None) {
            Ok(chunk) => out.extend_from_slice(&chunk[0]),
            Err(_) => break,
        }
        pos += n;
    }
    if pos < mono.len()
        && let Ok(chunk) = r.process_partial(Some(&[&mono[pos..]]), None)
    {
        out.extend_from_slice(&chunk[0]);
    }
    while out.len() < expected + delay {
        match r.process_partial::<&[f32]>(None, None) {
            Ok(chunk) if !chunk[0].is_empty() => out.extend_from_slice(&chunk[0]),
            _ => break,
        }
    }
    let mut aligned: Vec<f32> = out.into_iter().skip(delay).take(expected).collect();
    aligned.resize(expected, 0.0);
    aligned
}

/// A file as speech analysis wants it: 16 kHz mono. At most the decoded file and its 16 kHz
/// copy are held at once (30 minutes of 16 kHz mono: one copy, 115 MB).
pub fn read_for_analysis(path: &Path) -> Result<Vec<f32>, AudioError> {
    let audio = read_audio(path)?;
    let rate = audio.sample_rate;
    let mono = audio.into_mono();
    if rate == ANALYSIS_RATE {
        return Ok(mono);
    }
    Ok(resample(&mono, rate, ANALYSIS_RATE))
}

/// Waveform peaks for the timeline: min and max of each bucket.
#[derive(Clone, Debug, PartialEq)]
pub struct Peaks {
    /// Seconds per bucket.
    pub bucket_secs: f64,
    /// (min, max) per bucket.
    pub buckets: Vec<(f32, f32)>,
}

/// Peaks of mono samples at `buckets_per_sec`.
pub fn peaks(mono: &[f32], sample_rate: u32, buckets_per_sec: u32) -> Peaks {
    let per = (sample_rate / buckets_per_sec.max(1)).max(1) as usize;
    let buckets = mono
        .chunks(per)
        .map(|c| c.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), x| (lo.min(*x), hi.max(*x))))
        .collect();
    Peaks { bucket_secs: per as f64 / sample_rate as f64, buckets }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("dynafex-audio-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn sine(rate: u32, secs: f64, hz: f64) -> Vec<f32> {
        (0..(rate as f64 * secs) as usize)
            .map(|i| (std::f64::consts::TAU * hz * i as f64 / rate as f64).sin() as f32 * 0.5)
            .collect()
    }

    fn write_wav(path: &Path, spec: hound::WavSpec, mono: &[f32]) {
        let mut w = hound::WavWriter::create(path, spec).unwrap();
        for x in mono {
            for _ in 0..spec.channels {
                match (spec.sample_format, spec.bits_per_sample) {
                    (hound::SampleFormat::Float, _) => w.write_sample(*x).unwrap(),
                    (_, 8) => w.write_sample((*x * 127.0) as i8).unwrap(),
                    (_, 16) => w.write_sample((*x * 32767.0) as i16).unwrap(),
                    (_, b) => w.write_sample((*x as f64 * ((1i64 << (b - 1)) - 1) as f64) as i32).unwrap(),
                }
            }
        }
        w.finalize().unwrap();
    }

    #[test]
    fn wav_of_every_depth_and_layout_decodes_to_the_same_sound() {
        let dir = scratch("depths");
        let tone = sine(22_050, 0.5, 440.0);
        for (bits, format, channels) in [
            (8, hound::SampleFormat::Int, 1),
            (16, hound::SampleFormat::Int, 2),
            (24, hound::SampleFormat::Int, 1),
            (32, hound::SampleFormat::Int, 1),
            (32, hound::SampleFormat::Float, 2),
        ] {
            let p = dir.join(format!("t{bits}{channels}.wav"));
            write_wav(
                &p,
                hound::WavSpec { channels, sample_rate: 22_050, bits_per_sample: bits, sample_format: format },
                &tone,
            );
            let a = read_audio(&p).unwrap();
            assert_eq!((a.channels, a.sample_rate, a.frames()), (channels, 22_050, tone.len()));
            let mono = a.to_mono();
            assert_eq!(a.clone().into_mono(), mono, "in place and copied down-mixes agree");
            let err = mono.iter().zip(&tone).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
            assert!(err < if bits == 8 { 0.02 } else { 0.001 }, "{bits} bits: {err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn flac_ogg_opus_and_mp3_decode_to_the_same_tone() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/audio");
        let mut names = vec!["tone.flac", "tone.ogg", "tone.mp3"];
        if cfg!(feature = "opus") {
            names.push("tone.opus");
        }
        for name in names {
            let a = read_audio(&dir.join(name)).unwrap();
            // Opus always decodes at 48 kHz.
            let rate = if name.ends_with(".opus") { 48_000 } else { 22_050 };
            assert_eq!((a.channels, a.sample_rate), (2, rate), "{name}");
            // MP3 adds encoder padding; the others are exact in length (Opus's pre-skip cut).
            assert!((0.49..0.56).contains(&a.duration_secs()), "{name}: {} s", a.duration_secs());
            if name.ends_with(".opus") {
                assert_eq!(a.frames(), 24_000, "0.5 s at 48 kHz, pre-skip and end padding cut");
                // In time with the lossless file: a pre-skip left in would shift it by 6.5 ms.
                let flac = read_audio(&dir.join("tone.flac")).unwrap().to_mono();
                let opus = resample(&a.to_mono(), 48_000, 22_050);
                let n = flac.len().min(opus.len());
                let rms = |d: &[f32]| (d.iter().map(|x| x * x).sum::<f32>() / d.len() as f32).sqrt();
                let diff: Vec<f32> = (1000..n - 1000).map(|i| opus[i] - flac[i]).collect();
                assert!(rms(&diff) < 0.1 * rms(&flac[1000..n - 1000]), "Opus differs from FLAC by {}", rms(&diff));
            }
            let mono = a.to_mono();
            // Rising crossings with hysteresis, so codec noise near zero does not count twice.
            let (mut crossings, mut low) = (0, false);
            for x in &mono {
                if *x < -0.1 {
                    low = true;
                } else if *x > 0.1 && low {
                    crossings += 1;
                    low = false;
                }
            }
            assert!((215..=225).contains(&crossings), "{name}: {crossings} cycles of 440 Hz over 0.5 s");
            let peak = mono.iter().fold(0.0f32, |m, x| m.max(x.abs()));
            assert!((0.4..0.6).contains(&peak), "{name}: peak {peak}");
        }
    }

    #[test]
    fn resampling_to_16k_keeps_length_timing_and_pitch() {
        let tone = sine(44_100, 1.0, 300.0);
        let out = resample(&tone, 44_100, 16_000);
        assert_eq!(out.len(), 16_000);
        // Zero crossings of a 300 Hz tone: 600 per second, wherever the filter delay went.
        let crossings = out.windows(2).filter(|w| w[0] <= 0.0 && w[1] > 0.0).count();
        assert!((295..=305).contains(&crossings), "{crossings}");
        let lead = out[..16].iter().map(|x| x.abs()).fold(0.0, f32::max);
        let expected_lead = sine(16_000, 0.001, 300.0).iter().map(|x| x.abs()).fold(0.0, f32::max);
        assert!((lead - expected_lead).abs() < 0.1, "aligned start: {lead} vs {expected_lead}");
    }

    #[test]
    fn lying_empty_and_truncated_files_get_clear_errors() {
        let dir = scratch("bad");
        let mp3_as_wav = dir.join("speech.wav");
        std::fs::write(
            &mp3_as_wav,
            [b"ID3\x03\x00\x00\x00\x00\x00\x00".as_slice(), &[0xFF, 0xFB, 0x90, 0x00]].concat(),
        )
        .unwrap();
        let e = read_audio(&mp3_as_wav).unwrap_err();
        assert!(matches!(e, AudioError::WrongExtension { actual: "MP3", .. }), "{e}");
        assert!(e.to_string().contains("rename the file to .mp3"));
        let empty = dir.join("empty.wav");
        std::fs::write(&empty, b"").unwrap();
        assert!(matches!(read_audio(&empty), Err(AudioError::Empty { .. })));
        let p = dir.join("cut.wav");
        write_wav(
            &p,
            hound::WavSpec {
                channels: 1,
                sample_rate: 16_000,
                bits_per_sample: 16,
                sample_format: hound::SampleFormat::Int,
            },
            &sine(16_000, 0.5, 200.0),
        );
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_audio(&p).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let text = dir.join("notes.wav");
        std::fs::write(&text, b"hello, this is text").unwrap();
        assert!(matches!(read_audio(&text), Err(AudioError::Unsupported { .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_evaluation_wavs_read_for_analysis() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/espeak/s01.wav");
        let a = read_audio(&p).unwrap();
        assert_eq!((a.sample_rate, a.channels), (16_000, 1));
        let mono = read_for_analysis(&p).unwrap();
        assert_eq!(mono.len(), a.frames());
        let pk = peaks(&mono, 16_000, 100);
        assert_eq!(pk.buckets.len(), mono.len().div_ceil(160));
        assert!(pk.buckets.iter().any(|(lo, hi)| hi - lo > 0.2));
    }

    #[test]
    fn a_wav_with_an_absurd_sample_rate_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        for rate in [1_000_000u32, 100] {
            let path = dir.path().join(format!("odd{rate}.wav"));
            let spec = hound::WavSpec {
                channels: 1,
                sample_rate: rate,
                bits_per_sample: 16,
                sample_format: hound::SampleFormat::Int,
            };
            let mut w = hound::WavWriter::create(&path, spec).unwrap();
            for _ in 0..100 {
                w.write_sample(0i16).unwrap();
            }
            w.finalize().unwrap();
            let e = read_audio(&path).unwrap_err().to_string();
            assert!(e.contains(&format!("{rate} Hz")) && e.contains("768000"), "{e}");
        }
    }
}
