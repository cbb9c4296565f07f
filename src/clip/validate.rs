//! Checks on a parsed `Clip` that serde cannot make: ranges, timing forms, monotonic patterns,
//! vectors inside H, phoneme order and symbols (errors), and lints such as emotional instability
//! (warnings). Every finding names the place in the script by a path like
//! `episodes[2].onset_secs`, which `script` turns into line:column.

use super::model::{Clip, Episode};
use crate::emotion::dynamics::find_instability;
use crate::emotion::{EmotionVector, Hypercube, names::name_of};
use crate::mpeg4::viseme::viseme_for;

/// The most frames a clip may have.
pub const MAX_FRAMES: u64 = 5_000_000;

/// A path into the script: keys and array indices.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PathPart {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// One finding: where, and what.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// Where in the script.
    pub path: Vec<PathPart>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl Finding {
    fn new(path: Vec<PathPart>, message: impl Into<String>) -> Self {
        Finding { path, message: message.into() }
    }

    /// The path as text: `episodes[2].onset_secs`.
    pub fn path_text(&self) -> String {
        let mut s = String::new();
        for p in &self.path {
            match p {
                PathPart::Key(k) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(k);
                }
                PathPart::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }

    /// The path as the editor says it, counting items from 1 as the inspector and the
    /// timeline do: `episode 3, onset_secs`.
    pub fn label(&self) -> String {
        path_label(&self.path)
    }
}

/// A path counted from 1 with singular item names: `episodes[2].onset_secs` is
/// `episode 3, onset_secs`.
pub fn path_label(path: &[PathPart]) -> String {
    let mut out: Vec<String> = Vec::new();
    for p in path {
        match p {
            PathPart::Key(k) => out.push(k.clone()),
            PathPart::Index(i) => {
                let item = match out.pop() {
                    Some(k) if k.ends_with("secs") => k,
                    Some(k) => k.strip_suffix('s').map_or_else(|| k.clone(), str::to_string),
                    None => "item".into(),
                };
                out.push(format!("{item} {}", i + 1));
            }
        }
    }
    out.join(", ")
}

fn key(k: &str) -> PathPart {
    PathPart::Key(k.to_string())
}

fn at(parts: &[PathPart], k: &str) -> Vec<PathPart> {
    let mut v = parts.to_vec();
    v.push(key(k));
    v
}

/// Errors and warnings of a clip.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Problems that stop synthesis.
    pub errors: Vec<Finding>,
    /// Lints: the clip works but may not be what was meant.
    pub warnings: Vec<Finding>,
}

struct Checker<'a> {
    report: &'a mut Report,
}

impl Checker<'_> {
    fn finite_at_least(&mut self, path: Vec<PathPart>, value: f64, min: f64, what: &str) {
        if !value.is_finite() {
            self.report.errors.push(Finding::new(path, format!("{what} must be a finite number, got {value}")));
        } else if value < min {
            self.report.errors.push(Finding::new(path, format!("{what} must be at least {min}, got {value}")));
        }
    }

    fn within(&mut self, path: Vec<PathPart>, value: f64, lo: f64, hi: f64, what: &str) {
        if !value.is_finite() || value < lo || value > hi {
            self.report.errors.push(Finding::new(path, format!("{what} must lie in [{lo}, {hi}], got {value}")));
        }
    }
}

/// Checks a curve's keys at `path` (`keys` under it): finite times from 0 (within the clip's
/// stated length), strictly increasing (two keys at one time are an error), finite values within
/// `values`, Bezier handles pointing the right way in time.
fn check_keys(
    c: &mut Checker<'_>,
    path: &[PathPart],
    keys: &[super::layers::Key],
    length_secs: Option<f64>,
    values: Option<(f64, f64)>,
) {
    let mut last = f64::NEG_INFINITY;
    for (i, k) in keys.iter().enumerate() {
        let mut kp = path.to_vec();
        kp.push(PathPart::Index(i));
        c.finite_at_least(at(&kp, "time_secs"), k.time_secs, 0.0, "a key's time_secs");
        if let Some(len) = length_secs.filter(|l| l.is_finite())
            && k.time_secs > len + 1e-9
        {
            c.report.errors.push(Finding::new(
                at(&kp, "time_secs"),
                format!("a key at {} s lies outside the clip, which ends at {len} s", k.time_secs),
            ));
        }
        if super::layers::same_time(k.time_secs, last) {
            c.report.errors.push(Finding::new(
                at(&kp, "time_secs"),
                format!("two keys at {} s on one curve: a curve has one value at a time", k.time_secs),
            ));
        } else if k.time_secs < last {
            c.report.errors.push(Finding::new(at(&kp, "time_secs"), "keys must be in increasing time order"));
        }
        last = k.time_secs;
        match values {
            Some((lo, hi)) => c.within(at(&kp, "value"), k.value, lo, hi, "a share or weight key's value"),
            None if !k.value.is_finite() => c.report.errors.push(Finding::new(
                at(&kp, "value"),
                format!("a key's value must be a finite number, got {}", k.value),
            )),
            None => {}
        }
        for (name, handle, sign) in [("left", k.left, -1.0), ("right", k.right, 1.0)] {
            if let Some([dt, dv]) = handle
                && (!dt.is_finite() || !dv.is_finite() || dt * sign < 0.0)
            {
                let side = if sign < 0.0 { "before" } else { "after" };
                c.report.errors.push(Finding::new(
                    at(&kp, name),
                    format!("a {name} handle is [seconds, value] {side} its key, finite; got [{dt}, {dv}]"),
                ));
            }
        }
    }
}

/// Checks the articulation's shares (0..=3) and their keys.
fn check_articulation(c: &mut Checker<'_>, clip: &Clip) {
    let a = &clip.articulation;
    let ap = vec![key("articulation")];
    let max = super::layers::Articulation::MAX;
    c.within(at(&ap, "jaw"), a.jaw, 0.0, max, "the jaw's share");
    c.within(at(&ap, "lips"), a.lips, 0.0, max, "the lips' share");
    check_keys(c, &at(&ap, "jaw_keys"), &a.jaw_keys, clip.duration_secs, Some((0.0, max)));
    check_keys(c, &at(&ap, "lips_keys"), &a.lips_keys, clip.duration_secs, Some((0.0, max)));
    for (i, s) in clip.phonemes.strengths.iter().enumerate() {
        let sp = vec![key("phonemes"), key("strengths"), PathPart::Index(i)];
        c.finite_at_least(at(&sp, "time_secs"), s.time_secs, 0.0, "a phoneme strength's time_secs");
        c.within(at(&sp, "strength"), s.strength, 0.0, max, "a phoneme's strength");
    }
}

/// Checks the channel layers: unique names, weights in 0..=1, known channels once per layer,
/// and their keys.
fn check_layers(c: &mut Checker<'_>, clip: &Clip) {
    let mut names: Vec<&str> = Vec::new();
    for (i, layer) in clip.layers.iter().enumerate() {
        let lp = vec![key("layers"), PathPart::Index(i)];
        if layer.name.trim().is_empty() {
            c.report.errors.push(Finding::new(at(&lp, "name"), "a layer needs a name"));
        } else if names.contains(&layer.name.as_str()) {
            c.report.errors.push(Finding::new(
                at(&lp, "name"),
                format!("two layers are named '{}': a layer's name is unique in the clip", layer.name),
            ));
        }
        names.push(&layer.name);
        c.within(at(&lp, "weight"), layer.weight, 0.0, 1.0, "a layer's weight");
        c.finite_at_least(at(&lp, "blend_secs"), layer.blend_secs, 0.0, "blend_secs");
        check_keys(c, &at(&lp, "weight_keys"), &layer.weight_keys, clip.duration_secs, Some((0.0, 1.0)));
        let mut channels: Vec<&str> = Vec::new();
        for (j, curve) in layer.curves.iter().enumerate() {
            let cp = [lp.clone(), vec![key("curves"), PathPart::Index(j)]].concat();
            if super::layers::Channel::parse(&curve.channel).is_none() {
                c.report.errors.push(Finding::new(
                    at(&cp, "channel"),
                    format!(
                        "unknown channel '{}': a FAP's standard name (open_jaw, raise_l_i_eyebrow, head_yaw ...), fapN, gaze_yaw or gaze_pitch",
                        curve.channel
                    ),
                ));
            } else if channels.contains(&curve.channel.as_str()) {
                c.report.errors.push(Finding::new(
                    at(&cp, "channel"),
                    format!("layer '{}' has two curves on {}: keep one", layer.name, curve.channel),
                ));
            }
            channels.push(&curve.channel);
            check_keys(c, &at(&cp, "keys"), &curve.keys, clip.duration_secs, None);
        }
    }
}

/// Validates a clip. Segments loaded from `phonemes.file` are checked where they are read.
pub fn validate(clip: &Clip) -> Report {
    let mut report = Report::default();
    let mut c = Checker { report: &mut report };
    if clip.format_version != super::model::FORMAT_VERSION {
        c.report.errors.push(Finding::new(
            vec![key("format_version")],
            format!(
                "unsupported format_version {} (this build reads version {})",
                clip.format_version,
                super::model::FORMAT_VERSION
            ),
        ));
    }
    c.within(vec![key("fps")], clip.fps, 1.0, 1000.0, "fps");
    if let Some(d) = clip.duration_secs {
        c.finite_at_least(vec![key("duration_secs")], d, 0.0, "duration_secs");
    }
    c.within(vec![key("beta")], clip.beta, 0.0, 1.0, "beta (the viseme weight)");
    let cube = match Hypercube::new(clip.gamma) {
        Ok(h) => Some(h),
        Err(e) => {
            c.report.errors.push(Finding::new(vec![key("gamma")], e.to_string()));
            None
        }
    };
    let gamma = clip.gamma.max(1.0);
    let syn = vec![key("synthesis")];
    c.finite_at_least(at(&syn, "transition_secs"), clip.synthesis.transition_secs, 0.0, "transition_secs");
    c.finite_at_least(at(&syn, "instability_secs"), clip.synthesis.instability_secs, 0.0, "instability_secs");

    // Character.
    let ch = vec![key("character")];
    for (name, layer) in [
        ("personality", &clip.character.personality),
        ("mood", &clip.character.mood),
        ("environment", &clip.character.environment),
    ] {
        if let Err(e) = layer.pattern(gamma) {
            c.report.errors.push(Finding::new(at(&ch, name), e.to_string()));
        }
    }
    let mut last_key = f64::NEG_INFINITY;
    for (i, k) in clip.character.keys.iter().enumerate() {
        let kp = vec![key("character"), key("keys"), PathPart::Index(i)];
        c.finite_at_least(at(&kp, "time_secs"), k.time_secs, 0.0, "time_secs");
        if k.time_secs <= last_key {
            c.report.errors.push(Finding::new(at(&kp, "time_secs"), "affect keys must be in increasing time order"));
        }
        last_key = k.time_secs;
        for (name, layer) in [("personality", &k.personality), ("mood", &k.mood), ("environment", &k.environment)] {
            if let Some(layer) = layer
                && let Err(e) = layer.pattern(gamma)
            {
                c.report.errors.push(Finding::new(at(&kp, name), e.to_string()));
            }
        }
    }

    // Episodes.
    let mut timed: Vec<(f32, EmotionVector)> = Vec::new();
    for (i, e) in clip.episodes.iter().enumerate() {
        let ep = vec![key("episodes"), PathPart::Index(i)];
        check_episode(&mut c, clip, cube, &ep, e);
        if let (Some((start, _)), Ok(v)) = (e.start_and_sustain(clip.fps), e.emotion.vector()) {
            timed.push((start as f32, v.scaled(e.intensity as f32)));
        }
    }
    if timed.len() == clip.episodes.len() {
        for inst in find_instability(&timed, clip.synthesis.instability_secs as f32) {
            let (a, b) = (timed[inst.first].1, timed[inst.second].1);
            c.report.warnings.push(Finding::new(
                vec![key("episodes"), PathPart::Index(inst.second)],
                format!(
                    "emotional instability: {} (episode {}) swaps to the opposite family {} (episode {}) on axis {} after only {:.2} s (threshold {} s)",
                    name_of(a),
                    inst.first + 1,
                    name_of(b),
                    inst.second + 1,
                    inst.axis.letter(),
                    inst.gap_secs,
                    clip.synthesis.instability_secs
                ),
            ));
        }
    }

    // Phonemes.
    let ph = vec![key("phonemes")];
    if clip.phonemes.file.is_some() && !clip.phonemes.segments.is_empty() {
        c.report
            .errors
            .push(Finding::new(at(&ph, "file"), "give either phonemes.file or inline phonemes.segments, not both"));
    }
    let mut prev_end = f64::NEG_INFINITY;
    for (i, s) in clip.phonemes.segments.iter().enumerate() {
        let sp = vec![key("phonemes"), key("segments"), PathPart::Index(i)];
        if let Some(msg) = segment_problem(clip.phonemes.alphabet, s.0, s.1, &s.2, prev_end) {
            c.report.errors.push(Finding::new(sp, msg));
        }
        prev_end = s.1;
    }

    // Non-verbal.
    let nv = vec![key("nonverbal")];
    c.within(at(&nv, "blink_rate_per_min"), clip.nonverbal.blink_rate_per_min, 0.0, 120.0, "blink_rate_per_min");
    c.within(at(&nv, "head_motion"), clip.nonverbal.head_motion, 0.0, 5.0, "head_motion");
    for (name, list) in [
        ("extra_blinks_secs", &clip.nonverbal.extra_blinks_secs),
        ("removed_blinks_secs", &clip.nonverbal.removed_blinks_secs),
    ] {
        for (i, t) in list.iter().enumerate() {
            let mut p = at(&nv, name);
            p.push(PathPart::Index(i));
            c.finite_at_least(p, *t, 0.0, "a blink time");
        }
    }

    check_articulation(&mut c, clip);
    check_layers(&mut c, clip);

    // Length: a clip longer than this is not a clip (and would not fit in memory as frames).
    if clip.fps.is_finite() && clip.fps > 0.0 {
        let content_end = clip
            .episodes
            .iter()
            .filter_map(|e| e.end_secs(clip.fps))
            .chain(clip.phonemes.segments.last().map(|s| s.1))
            .fold(0.0f64, f64::max);
        let length = clip.duration_secs.unwrap_or(content_end);
        if length.is_finite() && length * clip.fps > MAX_FRAMES as f64 {
            let path = if clip.duration_secs.is_some() { vec![key("duration_secs")] } else { vec![key("episodes")] };
            report.errors.push(Finding::new(
                path,
                format!(
                    "the clip would have {:.0} frames; the limit is {MAX_FRAMES} (about 55 hours at 25 fps)",
                    length * clip.fps
                ),
            ));
        }
    }

    // Lints against the stated duration.
    if let Some(d) = clip.duration_secs.filter(|d| d.is_finite()) {
        for (i, e) in clip.episodes.iter().enumerate() {
            if let Some(end) = e.end_secs(clip.fps)
                && end > d + 1e-9
            {
                report.warnings.push(Finding::new(
                    vec![key("episodes"), PathPart::Index(i)],
                    format!("episode ends at {end:.3} s, after the clip's duration_secs {d}"),
                ));
            }
        }
    }
    report
}

/// What is wrong with one phoneme segment, if anything.
pub fn segment_problem(
    alphabet: crate::mpeg4::PhoneAlphabet,
    start: f64,
    end: f64,
    phone: &str,
    prev_end: f64,
) -> Option<String> {
    if !(start.is_finite() && end.is_finite()) || start < 0.0 {
        return Some(format!("phoneme times must be finite and >= 0, got [{start}, {end}]"));
    }
    if end < start {
        return Some(format!("phoneme '{phone}' ends ({end}) before it starts ({start})"));
    }
    let limit = crate::phonemes::files::MAX_TRACK_SECS;
    if end > limit {
        return Some(format!("phoneme '{phone}' ends at {end} s: a track runs at most {} hours", limit / 3600.0));
    }
    if start + 1e-6 < prev_end {
        return Some(format!(
            "phoneme '{phone}' starts at {start}, before the previous one ends at {prev_end}: segments must be in order and not overlap"
        ));
    }
    if viseme_for(alphabet, phone).is_none() {
        return Some(format!("unknown {alphabet:?} phoneme '{phone}'"));
    }
    None
}

fn check_episode(c: &mut Checker<'_>, clip: &Clip, cube: Option<Hypercube>, ep: &[PathPart], e: &Episode) {
    c.finite_at_least(at(ep, "intensity"), e.intensity, 0.0, "intensity");
    c.finite_at_least(at(ep, "onset_secs"), e.onset_secs, 0.0, "onset_secs");
    c.finite_at_least(at(ep, "decay_secs"), e.decay_secs, 0.0, "decay_secs");
    match (e.start_secs, e.frames, e.sustain_secs) {
        (Some(start), None, Some(sustain)) => {
            c.finite_at_least(at(ep, "start_secs"), start, 0.0, "start_secs");
            c.finite_at_least(at(ep, "sustain_secs"), sustain, 0.0, "sustain_secs");
        }
        (None, Some([a, b]), None) => {
            if b <= a {
                c.report.errors.push(Finding::new(
                    at(ep, "frames"),
                    format!("frame range [{a}, {b}) is empty: the end must be after the first frame"),
                ));
            } else if clip.fps.is_finite() && clip.fps > 0.0 {
                let span = (b - a) as f64 / clip.fps;
                if e.onset_secs + e.decay_secs > span + 1e-9 {
                    c.report.errors.push(Finding::new(
                        at(ep, "frames"),
                        format!(
                            "frames [{a}, {b}) last {span:.3} s, shorter than onset + decay = {:.3} s",
                            e.onset_secs + e.decay_secs
                        ),
                    ));
                }
            }
        }
        (Some(_), None, None) => {
            c.report.errors.push(Finding::new(ep.to_vec(), "an episode with start_secs needs sustain_secs"))
        }
        (None, None, _) => c
            .report
            .errors
            .push(Finding::new(ep.to_vec(), "an episode needs start_secs and sustain_secs, or frames = [first, end]")),
        _ => {
            c.report.errors.push(Finding::new(ep.to_vec(), "give either start_secs + sustain_secs or frames, not both"))
        }
    }
    match e.emotion.axes() {
        Ok(axes) => {
            if let Some(cube) = cube {
                let scaled = axes.map(|a| a * e.intensity);
                if let Err(err) = cube.vector(scaled) {
                    let what = if e.intensity == 1.0 {
                        String::new()
                    } else {
                        format!(" (emotion x intensity {})", e.intensity)
                    };
                    c.report.errors.push(Finding::new(at(ep, "emotion"), format!("{err}{what}")));
                }
            }
        }
        Err(err) => c.report.errors.push(Finding::new(at(ep, "emotion"), err.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::model::{EmotionSpec, Episode};

    fn clip_with(episodes: Vec<Episode>) -> Clip {
        let mut c = Clip::new(25.0);
        c.episodes = episodes;
        c
    }

    #[test]
    fn a_default_clip_is_valid() {
        assert_eq!(validate(&Clip::new(25.0)), Report::default());
    }

    #[test]
    fn vectors_outside_h_are_errors_at_the_emotion() {
        let mut c = clip_with(vec![Episode::at(EmotionSpec::Vector([2.5, 0.0, 0.0, 0.0]), 0.0, 0.1, 1.0, 0.1)]);
        let r = validate(&c);
        assert_eq!(r.errors.len(), 1);
        assert_eq!(r.errors[0].path_text(), "episodes[0].emotion");
        assert_eq!(r.errors[0].label(), "episode 1, emotion");
        let blink = [PathPart::Key("nonverbal".into()), PathPart::Key("extra_blinks_secs".into()), PathPart::Index(2)];
        assert_eq!(path_label(&blink), "nonverbal, extra_blinks_secs 3");
        c.gamma = 3.0;
        assert!(validate(&c).errors.is_empty());
        c.gamma = 1.0;
        c.episodes[0].emotion = EmotionSpec::Named("ecstasy".into());
        assert!(validate(&c).errors[0].message.contains("outside the hypercube"));
    }

    #[test]
    fn fast_swaps_between_opposite_families_warn() {
        let c = clip_with(vec![
            Episode::at(EmotionSpec::Named("joy".into()), 0.0, 0.1, 0.2, 0.1),
            Episode::at(EmotionSpec::Named("sadness".into()), 0.4, 0.1, 0.2, 0.1),
        ]);
        let r = validate(&c);
        assert!(r.errors.is_empty());
        assert_eq!(r.warnings.len(), 1);
        assert!(r.warnings[0].message.contains("instability"), "{}", r.warnings[0].message);
    }

    #[test]
    fn absurdly_long_clips_are_refused() {
        let mut c = Clip::new(25.0);
        c.duration_secs = Some(1e12);
        assert_eq!(validate(&c).errors[0].path_text(), "duration_secs");
        let c = clip_with(vec![Episode::at(EmotionSpec::Named("joy".into()), 1e15, 0.1, 1.0, 0.1)]);
        assert!(validate(&c).errors[0].message.contains("limit"));
    }

    #[test]
    fn incomplete_timing_and_bad_ranges_are_errors() {
        let mut e = Episode::at(EmotionSpec::Named("joy".into()), 0.0, 0.1, 1.0, 0.1);
        e.sustain_secs = None;
        let mut c = clip_with(vec![e]);
        c.beta = 1.5;
        let r = validate(&c);
        let paths: Vec<String> = r.errors.iter().map(Finding::path_text).collect();
        assert_eq!(paths, vec!["beta", "episodes[0]"]);
    }
}
