//! A/V synchronisation through the real audio path: the demo clip's audio goes through our
//! `ClipSource` into rodio's mixer at a device-like rate (48 kHz stereo, so rodio resamples
//! and converts channels), and this test pulls the samples as a sound card would. After every
//! 10 ms block it asks the clock which frame to draw; that frame must be within one frame of
//! the audio actually pulled. The worst drift is printed (BENCHMARKS.md records it).

use std::num::NonZero;
use std::path::Path;

use dynafex::audio::read_audio;
use dynafex::playback::{ClipSource, frame_index_at};

#[test]
fn the_frame_follows_the_audio_pulled_through_the_mixer_within_one_frame() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.wav");
    let audio = read_audio(&path).expect("demo audio");
    let fps = 25.0;
    let frame_count = (audio.duration_secs() * fps).ceil() as u64;
    let (source, clock) = ClipSource::new(&audio);
    let device_rate = 48_000u32;
    let (mixer, mut output) = rodio::mixer::mixer(NonZero::new(2).unwrap(), NonZero::new(device_rate).unwrap());
    mixer.add(source);
    clock.set_playing(true);
    let block_frames = device_rate as usize / 100;
    let mut pulled_frames = 0usize;
    let mut worst_secs = 0f64;
    let mut checks = 0;
    while clock.is_playing() {
        for _ in 0..block_frames * 2 {
            output.next();
        }
        pulled_frames += block_frames;
        let audio_secs = pulled_frames as f64 / f64::from(device_rate);
        if audio_secs > audio.duration_secs() {
            break;
        }
        let clock_secs = clock.position_frames() / f64::from(audio.sample_rate);
        let shown = frame_index_at(clock_secs, fps, frame_count);
        let due = frame_index_at(audio_secs, fps, frame_count);
        assert!(shown.abs_diff(due) <= 1, "at {audio_secs:.3}s the frame is {shown}, the audio is at frame {due}");
        worst_secs = worst_secs.max((clock_secs - audio_secs).abs());
        checks += 1;
    }
    assert!(checks > 800, "the demo is 9 s long: {checks} checks");
    assert!(worst_secs < 1.0 / fps, "worst drift {worst_secs}");
    println!("A/V drift over {checks} checks: worst {:.3} ms", worst_secs * 1e3);
}

#[test]
fn pause_and_seek_through_the_mixer_move_the_clock_and_silence_the_output() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.wav");
    let audio = read_audio(&path).expect("demo audio");
    let (source, clock) = ClipSource::new(&audio);
    let (mixer, mut output) = rodio::mixer::mixer(NonZero::new(1).unwrap(), NonZero::new(audio.sample_rate).unwrap());
    mixer.add(source);
    clock.seek(f64::from(audio.sample_rate) * 2.0);
    let silent: f32 = (0..4800).map(|_| output.next().unwrap_or(0.0).abs()).sum();
    assert_eq!(silent, 0.0, "paused plays silence");
    clock.set_playing(true);
    let loud: f32 = (0..4800).map(|_| output.next().unwrap_or(0.0).abs()).sum();
    assert!(loud > 0.0, "playing at 2 s plays the demo's speech");
    let secs = clock.position_frames() / f64::from(audio.sample_rate);
    assert!((secs - 2.0 - 4800.0 / f64::from(audio.sample_rate)).abs() < 0.01, "{secs}");
}
