//! The clip's audio as a rodio `Source` that is also the clock: it plays from a shared position,
//! honours pause, seek, speed and a loop range requested by the UI thread through atomics, and
//! publishes the position of every sample frame it hands out. Paused, it plays silence rather
//! than ending, so the device stream is never torn down. No locks and no allocation per sample.

use std::num::NonZero;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::audio::Audio;

const NO_SEEK: u64 = u64::MAX;

/// State shared by the UI thread (which requests) and the audio thread (which plays).
/// Times are in audio sample frames, stored as `f64` bits.
#[derive(Debug)]
pub struct SharedClock {
    position_frames: AtomicU64,
    seek_frames: AtomicU64,
    playing: AtomicBool,
    finished: AtomicBool,
    speed: AtomicU64,
    loop_start_frames: AtomicU64,
    loop_end_frames: AtomicU64,
    detached: AtomicBool,
    /// When `position_frames` was last published, in nanoseconds since `epoch`.
    published_nanos: AtomicU64,
    epoch: Instant,
}

fn load(a: &AtomicU64) -> f64 {
    f64::from_bits(a.load(Ordering::Acquire))
}

fn store(a: &AtomicU64, v: f64) {
    a.store(v.to_bits(), Ordering::Release);
}

impl SharedClock {
    fn new() -> SharedClock {
        SharedClock {
            position_frames: AtomicU64::new(0f64.to_bits()),
            seek_frames: AtomicU64::new(NO_SEEK),
            playing: AtomicBool::new(false),
            finished: AtomicBool::new(false),
            speed: AtomicU64::new(1f64.to_bits()),
            loop_start_frames: AtomicU64::new(0f64.to_bits()),
            loop_end_frames: AtomicU64::new(0f64.to_bits()),
            detached: AtomicBool::new(false),
            published_nanos: AtomicU64::new(0),
            epoch: Instant::now(),
        }
    }

    /// How long ago the device last took samples (the position is that old).
    pub fn since_published(&self) -> Duration {
        let at = Duration::from_nanos(self.published_nanos.load(Ordering::Acquire));
        self.epoch.elapsed().saturating_sub(at)
    }

    fn mark_published(&self) {
        self.published_nanos.store(self.epoch.elapsed().as_nanos() as u64, Ordering::Release);
    }

    /// Position of the last sample frame handed out.
    pub fn position_frames(&self) -> f64 {
        load(&self.position_frames)
    }

    /// Whether the source is playing (not paused and not past the end).
    pub fn is_playing(&self) -> bool {
        self.playing.load(Ordering::Acquire)
    }

    /// Whether playback stopped by reaching the end.
    pub fn take_finished(&self) -> bool {
        self.finished.swap(false, Ordering::AcqRel)
    }

    /// Starts or pauses.
    pub fn set_playing(&self, playing: bool) {
        self.playing.store(playing, Ordering::Release);
    }

    /// Asks the source to jump; the position reads the new value at once.
    pub fn seek(&self, frames: f64) {
        let frames = frames.max(0.0);
        store(&self.position_frames, frames);
        self.seek_frames.store(frames.to_bits(), Ordering::Release);
    }

    /// Playback speed (1 = normal; the pitch follows, as on tape).
    pub fn set_speed(&self, speed: f64) {
        store(&self.speed, speed.clamp(0.1, 4.0));
    }

    /// Loop range in frames; `end <= start` turns looping off.
    pub fn set_loop(&self, start_frames: f64, end_frames: f64) {
        store(&self.loop_start_frames, start_frames);
        store(&self.loop_end_frames, end_frames);
    }

    /// Tells the source to end, so the mixer drops it.
    pub fn detach(&self) {
        self.detached.store(true, Ordering::Release);
    }
}

/// The playing clip audio.
pub struct ClipSource {
    samples: Arc<[f32]>,
    channels: NonZero<u16>,
    sample_rate: NonZero<u32>,
    frames: f64,
    clock: Arc<SharedClock>,
    position: f64,
    channel: u16,
    current: usize,
    silent: bool,
    since_mark: u32,
}

impl ClipSource {
    /// A source over decoded audio and the clock it drives. Audio with no samples plays
    /// silence at 48 kHz.
    pub fn new(audio: &Audio) -> (ClipSource, Arc<SharedClock>) {
        let clock = Arc::new(SharedClock::new());
        let channels = NonZero::new(audio.channels).unwrap_or(NonZero::<u16>::MIN);
        let sample_rate =
            NonZero::new(audio.sample_rate).unwrap_or(NonZero::new(48_000).unwrap_or(NonZero::<u32>::MIN));
        let source = ClipSource {
            samples: audio.samples.clone().into(),
            channels,
            sample_rate,
            frames: audio.frames() as f64,
            clock: clock.clone(),
            position: 0.0,
            channel: 0,
            current: 0,
            silent: true,
            since_mark: 0,
        };
        (source, clock)
    }

    /// Plays silence after the audio up to `secs` (a clip that runs longer than its sound).
    pub fn padded_to_secs(mut self, secs: f64) -> ClipSource {
        self.frames = self.frames.max(secs * f64::from(self.sample_rate.get()));
        self
    }

    /// Moves to the next sample frame: applies requests, advances, publishes.
    fn next_frame(&mut self) {
        let c = &self.clock;
        let seek = c.seek_frames.swap(NO_SEEK, Ordering::AcqRel);
        if seek != NO_SEEK {
            self.position = f64::from_bits(seek);
        }
        if !c.playing.load(Ordering::Acquire) {
            self.silent = true;
            return;
        }
        let speed = load(&c.speed);
        let (loop_start, loop_end) = (load(&c.loop_start_frames), load(&c.loop_end_frames));
        let mut next = self.position + speed;
        if loop_end > loop_start && self.position < loop_end && next >= loop_end {
            next = loop_start + (next - loop_end);
        }
        if next >= self.frames {
            next = self.frames;
            c.playing.store(false, Ordering::Release);
            c.finished.store(true, Ordering::Release);
        }
        self.position = next;
        store(&c.position_frames, self.position);
        // A timestamp now and then (not per sample): devices pull in bursts anyway.
        self.since_mark += 1;
        if self.since_mark >= 64 {
            self.since_mark = 0;
            c.mark_published();
        }
        self.silent = self.position >= self.frames;
        self.current = self.position as usize;
    }
}

impl Iterator for ClipSource {
    type Item = f32;

    fn next(&mut self) -> Option<f32> {
        if self.clock.detached.load(Ordering::Acquire) {
            return None;
        }
        if self.channel == 0 {
            self.next_frame();
        }
        let ch = usize::from(self.channels.get());
        let sample = if self.silent {
            0.0
        } else {
            // Linear interpolation between this frame and the next (speeds other than 1).
            let frac = (self.position - self.current as f64) as f32;
            let i = self.current * ch + usize::from(self.channel);
            let a = self.samples.get(i).copied().unwrap_or(0.0);
            let b = self.samples.get(i + ch).copied().unwrap_or(a);
            a + (b - a) * frac
        };
        self.channel = (self.channel + 1) % self.channels.get();
        Some(sample)
    }
}

impl rodio::Source for ClipSource {
    fn current_span_len(&self) -> Option<usize> {
        None
    }

    fn channels(&self) -> rodio::ChannelCount {
        self.channels
    }

    fn sample_rate(&self) -> rodio::SampleRate {
        self.sample_rate
    }

    fn total_duration(&self) -> Option<Duration> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(frames: usize) -> Audio {
        Audio { samples: (0..frames).map(|i| i as f32 / frames as f32).collect(), channels: 1, sample_rate: 100 }
    }

    #[test]
    fn a_paused_source_plays_silence_and_does_not_move() {
        let (mut source, clock) = ClipSource::new(&ramp(100));
        assert!((0..10).all(|_| source.next() == Some(0.0)));
        assert_eq!(clock.position_frames(), 0.0);
    }

    #[test]
    fn playing_advances_one_frame_per_sample_frame_and_stops_at_the_end() {
        let (mut source, clock) = ClipSource::new(&ramp(100));
        clock.set_playing(true);
        for _ in 0..40 {
            source.next();
        }
        assert_eq!(clock.position_frames(), 40.0);
        for _ in 0..100 {
            source.next();
        }
        assert_eq!(clock.position_frames(), 100.0);
        assert!(!clock.is_playing());
        assert!(clock.take_finished());
    }

    #[test]
    fn the_clock_knows_how_old_its_position_is() {
        let (mut source, clock) = ClipSource::new(&ramp(1000));
        clock.set_playing(true);
        for _ in 0..128 {
            source.next();
        }
        std::thread::sleep(Duration::from_millis(20));
        assert!(clock.since_published() >= Duration::from_millis(20));
        for _ in 0..128 {
            source.next();
        }
        assert!(clock.since_published() < Duration::from_millis(20));
    }

    #[test]
    fn a_padded_source_plays_silence_to_the_clip_end() {
        let (source, clock) = ClipSource::new(&ramp(100));
        let mut source = source.padded_to_secs(2.0);
        clock.set_playing(true);
        let tail: Vec<f32> = (0..200).map(|_| source.next().unwrap_or(1.0)).collect();
        assert_eq!(clock.position_frames(), 200.0);
        assert!(tail[150..].iter().all(|s| *s == 0.0));
    }

    #[test]
    fn seek_speed_and_loop_are_honoured() {
        let (mut source, clock) = ClipSource::new(&ramp(100));
        clock.seek(50.0);
        clock.set_speed(2.0);
        clock.set_playing(true);
        source.next();
        assert_eq!(clock.position_frames(), 52.0);
        clock.set_speed(1.0);
        clock.set_loop(50.0, 60.0);
        for _ in 0..20 {
            source.next();
        }
        let p = clock.position_frames();
        assert!((50.0..60.0).contains(&p), "{p}");
        clock.detach();
        assert_eq!(source.next(), None);
    }
}
