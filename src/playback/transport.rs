//! The transport: play, pause, stop, seek, speed and loop over one clip, and the clock that says
//! where playback is. With an audio device and audio, the clock is the audio itself (the
//! position of the samples the device has pulled); otherwise it is the wall clock, and
//! [`Transport::clock_kind`] says why, so the UI can show it.

use std::sync::Arc;
use std::time::Instant;

use super::source::{ClipSource, SharedClock};
use crate::audio::Audio;

/// How far the audio clock may run on between two bursts of the device (rodio's buffer is about
/// 50 ms): past that the device has stalled, and the picture waits for the sound.
const MAX_EXTRAPOLATION_SECS: f64 = 0.06;

/// What drives playback time.
#[derive(Clone, Debug, PartialEq)]
pub enum ClockKind {
    /// The audio device's playing position.
    Audio,
    /// The wall clock, with the reason (no device, no audio).
    WallClock(String),
}

/// The audio output when there is one: the device stream and the clock the source publishes.
struct AudioOut {
    // Dropping the device sink stops the sound, so it lives as long as the transport.
    _device: rodio::MixerDeviceSink,
    clock: Arc<SharedClock>,
    sample_rate: f64,
}

/// The wall-clock fallback: position = base + elapsed x speed while playing.
#[derive(Clone, Copy, Debug)]
struct WallClock {
    base_secs: f64,
    since: Option<Instant>,
}

/// Play state and clock of one clip.
pub struct Transport {
    audio: Option<AudioOut>,
    wall: WallClock,
    kind: ClockKind,
    duration_secs: f64,
    speed: f64,
    loop_secs: Option<(f64, f64)>,
}

impl Transport {
    /// A transport over `duration_secs` of animation, playing `audio` on the default device
    /// when there is one. Never fails: without a device it runs on the wall clock.
    pub fn new(audio: Option<&Audio>, duration_secs: f64) -> Transport {
        let Some(audio) = audio else {
            return Transport::wall_clock(duration_secs, "the clip has no audio".into());
        };
        if std::env::var_os("DYNAFEX_NO_AUDIO").is_some() {
            return Transport::wall_clock(duration_secs, "audio is off (DYNAFEX_NO_AUDIO)".into());
        }
        match rodio::DeviceSinkBuilder::open_default_sink() {
            Ok(mut device) => {
                device.log_on_drop(false);
                let (source, clock) = ClipSource::new(audio);
                device.mixer().add(source.padded_to_secs(duration_secs));
                let mut t = Transport::wall_clock(duration_secs, String::new());
                t.kind = ClockKind::Audio;
                t.audio = Some(AudioOut { _device: device, clock, sample_rate: f64::from(audio.sample_rate.max(1)) });
                t
            }
            Err(e) => Transport::wall_clock(duration_secs, format!("no audio device ({e})")),
        }
    }

    /// A transport on the wall clock only.
    pub fn wall_clock(duration_secs: f64, reason: String) -> Transport {
        Transport {
            audio: None,
            wall: WallClock { base_secs: 0.0, since: None },
            kind: ClockKind::WallClock(reason),
            duration_secs: duration_secs.max(0.0),
            speed: 1.0,
            loop_secs: None,
        }
    }

    /// What drives the clock.
    pub fn clock_kind(&self) -> &ClockKind {
        &self.kind
    }

    /// Length of what plays.
    pub fn duration_secs(&self) -> f64 {
        self.duration_secs
    }

    /// Sets the length (after an edit changed the clip's duration).
    pub fn set_duration_secs(&mut self, duration_secs: f64) {
        self.duration_secs = duration_secs.max(0.0);
    }

    /// Whether it is playing.
    pub fn is_playing(&mut self) -> bool {
        self.is_playing_at(Instant::now())
    }

    /// Whether it is playing, on the wall clock as of `now`.
    pub fn is_playing_at(&mut self, now: Instant) -> bool {
        match &self.audio {
            Some(a) => a.clock.is_playing(),
            None => {
                // Reaching the end stops playback.
                if self.wall.since.is_some()
                    && self.loop_secs.is_none()
                    && self.wall_position(now) >= self.duration_secs
                {
                    self.wall = WallClock { base_secs: self.duration_secs, since: None };
                }
                self.wall.since.is_some()
            }
        }
    }

    /// The playing position in seconds.
    pub fn position_secs(&self) -> f64 {
        self.position_secs_at(Instant::now())
    }

    /// The position, on the wall clock as of `now` (the audio clock ignores `now`).
    pub fn position_secs_at(&self, now: Instant) -> f64 {
        match &self.audio {
            Some(a) => {
                // The device takes samples in bursts (tens of milliseconds); between bursts the
                // position moves on with the wall clock, never more than one burst ahead.
                let mut secs = a.clock.position_frames() / a.sample_rate;
                if a.clock.is_playing() {
                    secs += a.clock.since_published().as_secs_f64().min(MAX_EXTRAPOLATION_SECS) * self.speed;
                }
                secs.min(self.duration_secs)
            }
            None => self.wall_position(now).min(self.duration_secs),
        }
    }

    fn wall_position(&self, now: Instant) -> f64 {
        let Some(since) = self.wall.since else { return self.wall.base_secs };
        let raw = self.wall.base_secs + now.saturating_duration_since(since).as_secs_f64() * self.speed;
        match self.loop_secs {
            Some((a, b)) if b > a && self.wall.base_secs < b && raw >= b => a + (raw - b) % (b - a),
            _ => raw,
        }
    }

    /// Starts playing (from the start when at the end).
    pub fn play(&mut self) {
        self.play_at(Instant::now());
    }

    /// Starts playing as of `now`.
    pub fn play_at(&mut self, now: Instant) {
        if self.position_secs_at(now) >= self.duration_secs - 1e-6 {
            self.seek_at(0.0, now);
        }
        match &self.audio {
            Some(a) => a.clock.set_playing(true),
            None => {
                if self.wall.since.is_none() {
                    self.wall.since = Some(now);
                }
            }
        }
    }

    /// Pauses where it is.
    pub fn pause(&mut self) {
        self.pause_at(Instant::now());
    }

    /// Pauses as of `now`.
    pub fn pause_at(&mut self, now: Instant) {
        match &self.audio {
            Some(a) => a.clock.set_playing(false),
            None => self.wall = WallClock { base_secs: self.wall_position(now).min(self.duration_secs), since: None },
        }
    }

    /// Play if paused, pause if playing.
    pub fn toggle(&mut self) {
        let now = Instant::now();
        if self.is_playing_at(now) { self.pause_at(now) } else { self.play_at(now) }
    }

    /// Pauses and goes back to the start (or the loop's start).
    pub fn stop(&mut self) {
        let now = Instant::now();
        self.pause_at(now);
        self.seek_at(self.loop_secs.map_or(0.0, |(a, _)| a), now);
    }

    /// Jumps to `time_secs` (clamped to the clip), keeping the play state.
    pub fn seek(&mut self, time_secs: f64) {
        self.seek_at(time_secs, Instant::now());
    }

    /// Jumps as of `now`.
    pub fn seek_at(&mut self, time_secs: f64, now: Instant) {
        let t = time_secs.clamp(0.0, self.duration_secs);
        match &self.audio {
            Some(a) => a.clock.seek(t * a.sample_rate),
            None => self.wall = WallClock { base_secs: t, since: self.wall.since.map(|_| now) },
        }
    }

    /// Playback speed, 0.1..=4 (audio pitch follows).
    pub fn set_speed(&mut self, speed: f64) {
        let now = Instant::now();
        let speed = speed.clamp(0.1, 4.0);
        match &self.audio {
            Some(a) => a.clock.set_speed(speed),
            None => {
                self.wall = WallClock { base_secs: self.wall_position(now), since: self.wall.since.map(|_| now) };
            }
        }
        self.speed = speed;
    }

    /// The speed.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Loops `[start, end)` seconds, or stops looping.
    pub fn set_loop(&mut self, range_secs: Option<(f64, f64)>) {
        let now = Instant::now();
        let range = range_secs.filter(|(a, b)| b > a);
        if let Some(a) = &self.audio {
            let (s, e) = range.unwrap_or((0.0, 0.0));
            a.clock.set_loop(s * a.sample_rate, e * a.sample_rate);
        } else {
            self.wall = WallClock { base_secs: self.wall_position(now), since: self.wall.since.map(|_| now) };
        }
        self.loop_secs = range;
    }

    /// The loop range.
    pub fn loop_secs(&self) -> Option<(f64, f64)> {
        self.loop_secs
    }
}

impl Drop for Transport {
    fn drop(&mut self) {
        if let Some(a) = &self.audio {
            a.clock.detach();
        }
    }
}

/// The frame shown at `time_secs`: the one whose interval contains it, within the clip.
pub fn frame_index_at(time_secs: f64, fps: f64, frame_count: u64) -> u64 {
    let i = (time_secs.max(0.0) * fps + 1e-9).floor();
    (i as u64).min(frame_count.saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn the_wall_clock_plays_pauses_seeks_and_stops_at_the_end() {
        let mut t = Transport::wall_clock(2.0, "test".into());
        let t0 = Instant::now();
        assert!(!t.is_playing_at(t0));
        t.play_at(t0);
        assert!((t.position_secs_at(t0 + Duration::from_millis(500)) - 0.5).abs() < 1e-9);
        t.pause_at(t0 + Duration::from_millis(500));
        assert!((t.position_secs_at(t0 + Duration::from_secs(5)) - 0.5).abs() < 1e-9);
        t.seek_at(1.5, t0);
        t.play_at(t0);
        assert_eq!(t.position_secs_at(t0 + Duration::from_secs(3)), 2.0);
        assert!(!t.is_playing_at(t0 + Duration::from_secs(3)));
        // Play at the end starts again from the top.
        t.play_at(t0 + Duration::from_secs(4));
        assert!(t.position_secs_at(t0 + Duration::from_secs(4)) < 1e-9);
    }

    #[test]
    fn the_wall_clock_loops_its_range() {
        let mut t = Transport::wall_clock(10.0, "test".into());
        t.set_loop(Some((1.0, 2.0)));
        t.seek(1.0);
        let t0 = Instant::now();
        t.play_at(t0);
        let p = t.position_secs_at(t0 + Duration::from_millis(2250));
        assert!((p - 1.25).abs() < 1e-6, "{p}");
        assert!(t.is_playing_at(t0 + Duration::from_secs(30)));
    }
}
