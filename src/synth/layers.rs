//! Channel layers evaluated over the synthesised frame (the clip's `layers`): each layer in
//! order, additive (the value below plus weight x curve) or override (the value below eased
//! toward the curve from a channel's first key to its last, times the weight), then every FAP a
//! layer touched clamped to its plausible range. Mute and solo decide which layers show; an
//! export may pick its own ([`LayerPick`]). Curves are compiled once: times and values as f32,
//! auto tangents worked out (monotone, so no overshoot), Bezier handles kept inside their span.

use crate::clip::layers::{Articulation, Channel, Interp, Key, Layer, LayerMode};
use crate::emotion::CurveShape;
use crate::mpeg4::fap::{FAP_COUNT, FapId, MOUTH_FAPS, plausible_range};
use crate::mpeg4::frame::FapFrame;

/// Which layers a frame carries.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum LayerPick {
    /// As the editor shows them: every unmuted layer, or only the soloed ones when any is.
    #[default]
    Shown,
    /// None: the synthesis alone.
    None,
    /// These layers by name, muted or not.
    Named(Vec<String>),
}

impl LayerPick {
    /// `none`, `all` or a comma-separated list of layer names (as `--layers` takes them).
    pub fn parse(text: &str) -> LayerPick {
        match text.trim() {
            "none" => LayerPick::None,
            "all" | "" => LayerPick::Shown,
            names => LayerPick::Named(names.split(',').map(|n| n.trim().to_string()).collect()),
        }
    }

    /// The layers of `layers` it picks, by index.
    pub fn pick(&self, layers: &[Layer]) -> Vec<usize> {
        let solo = layers.iter().any(|l| l.solo && !l.mute);
        (0..layers.len())
            .filter(|&i| match self {
                LayerPick::Shown => !layers[i].mute && (!solo || layers[i].solo),
                LayerPick::None => false,
                LayerPick::Named(names) => names.iter().any(|n| *n == layers[i].name),
            })
            .collect()
    }

    /// The names it asks for that `layers` lacks.
    pub fn missing(&self, layers: &[Layer]) -> Vec<String> {
        match self {
            LayerPick::Named(names) => {
                names.iter().filter(|n| !layers.iter().any(|l| l.name == **n)).cloned().collect()
            }
            _ => Vec::new(),
        }
    }
}

/// One segment's shape after compiling.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Segment {
    Constant,
    Linear,
    /// Hermite with the two end slopes (value per second).
    Hermite {
        m0: f32,
        m1: f32,
    },
    /// Cubic Bezier from the segment's start, as polynomials in its parameter s:
    /// time x(s) = ((ax s + bx) s + cx) s and value y(s) = ((ay s + by) s + cy) s.
    Bezier {
        x: [f32; 3],
        y: [f32; 3],
    },
}

/// A curve ready to sample.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledCurve {
    times: Vec<f32>,
    values: Vec<f32>,
    /// `segments[i]` runs from key i to key i + 1.
    segments: Vec<Segment>,
}

impl CompiledCurve {
    /// Compiles keys in time order (validated: finite, strictly increasing).
    pub fn new(keys: &[Key]) -> CompiledCurve {
        let times: Vec<f32> = keys.iter().map(|k| k.time_secs as f32).collect();
        let values: Vec<f32> = keys.iter().map(|k| k.value as f32).collect();
        let n = keys.len();
        let span = |i: usize| (times[i + 1] - times[i]).max(1e-6);
        let secant = |i: usize| (values[i + 1] - values[i]) / span(i);
        // Auto slopes: Fritsch-Butland (a weighted harmonic mean of the neighbouring secants,
        // zero where they change sign), flat at the ends, so a curve never overshoots its keys.
        let slope: Vec<f32> = (0..n)
            .map(|i| {
                if i == 0 || i + 1 == n {
                    return 0.0;
                }
                let (d0, d1) = (secant(i - 1), secant(i));
                if d0 * d1 <= 0.0 {
                    return 0.0;
                }
                let (h0, h1) = (span(i - 1), span(i));
                3.0 * (h0 + h1) / ((2.0 * h1 + h0) / d0 + (h1 + 2.0 * h0) / d1)
            })
            .collect();
        let segments = (0..n.saturating_sub(1))
            .map(|i| match keys[i].interp {
                Interp::Constant => Segment::Constant,
                Interp::Linear => Segment::Linear,
                Interp::Auto => Segment::Hermite { m0: slope[i], m1: slope[i + 1] },
                Interp::Bezier => {
                    let h = span(i);
                    let dv = values[i + 1] - values[i];
                    let [rt, rv] = keys[i].right.map_or([h / 3.0, 0.0], |[t, v]| [t as f32, v as f32]);
                    let [lt, lv] = keys[i + 1].left.map_or([-h / 3.0, 0.0], |[t, v]| [t as f32, v as f32]);
                    // Handles inside the span keep time running forward along the curve.
                    bezier_segment([rt.clamp(0.0, h), rv], [h + lt.clamp(-h, 0.0), dv + lv], [h, dv])
                }
            })
            .collect();
        CompiledCurve { times, values, segments }
    }

    /// The first and last key's times (none for an empty curve).
    pub fn span_secs(&self) -> Option<(f32, f32)> {
        Some((*self.times.first()?, *self.times.last()?))
    }

    /// The value at `t`: the first key's before it, the last key's after it.
    pub fn value_at(&self, t: f32) -> f32 {
        self.value_from(t, &mut 0)
    }

    /// The value at `t`, starting the search for its segment at `hint` and leaving the segment
    /// found there: sampling frames in order finds each in a step or two.
    pub fn value_from(&self, t: f32, hint: &mut u32) -> f32 {
        let n = self.times.len();
        match n {
            0 => return 0.0,
            _ if t <= self.times[0] => return self.values[0],
            _ if t >= self.times[n - 1] => return self.values[n - 1],
            _ => {}
        }
        let mut i = (*hint as usize).min(n - 2);
        if self.times[i] > t || self.times[i + 1] <= t {
            i += 1;
            if i + 1 >= n || self.times[i] > t || self.times[i + 1] <= t {
                i = self.times.partition_point(|&k| k <= t) - 1;
            }
        }
        *hint = i as u32;
        let (t0, v0) = (self.times[i], self.values[i]);
        let (h, dv) = (self.times[i + 1] - t0, self.values[i + 1] - v0);
        let u = (t - t0) / h;
        match self.segments[i] {
            Segment::Constant => v0,
            Segment::Linear => v0 + u * dv,
            Segment::Hermite { m0, m1 } => {
                let (u2, u3) = (u * u, u * u * u);
                v0 + (u3 - 2.0 * u2 + u) * h * m0 + (3.0 * u2 - 2.0 * u3) * dv + (u3 - u2) * h * m1
            }
            Segment::Bezier { x, y } => v0 + bezier_value_at(t - t0, u, x, y),
        }
    }
}

/// A cubic Bezier from (0, 0) through `p1` and `p2` to `p3`, as its polynomial coefficients.
fn bezier_segment(p1: [f32; 2], p2: [f32; 2], p3: [f32; 2]) -> Segment {
    let coefficients = |k: usize| {
        let c = 3.0 * p1[k];
        let b = 3.0 * (p2[k] - p1[k]) - c;
        [p3[k] - c - b, b, c]
    };
    Segment::Bezier { x: coefficients(0), y: coefficients(1) }
}

/// The value (from the segment's start) of a Bezier segment where its time is `x`: the curve's
/// parameter found by Newton's method from the straight-line guess `u`, kept inside a bracket
/// that bisection narrows when a step would leave it (the time along the curve never runs
/// backwards).
fn bezier_value_at(x: f32, u: f32, [ax, bx, cx]: [f32; 3], [ay, by, cy]: [f32; 3]) -> f32 {
    let time = |s: f32| ((ax * s + bx) * s + cx) * s;
    let mut s = u.clamp(0.0, 1.0);
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..12 {
        let err = time(s) - x;
        if err.abs() < 1e-6 {
            break;
        }
        if err > 0.0 {
            hi = s;
        } else {
            lo = s;
        }
        let slope = (3.0 * ax * s + 2.0 * bx) * s + cx;
        let next = s - err / slope;
        s = if slope.abs() > 1e-9 && next > lo && next < hi { next } else { 0.5 * (lo + hi) };
    }
    ((ay * s + by) * s + cy) * s
}

/// The articulation with the jaw's and the lips' shares set to `jaw` and `lips` over
/// `[a, b]` seconds (a whispered line, a shouted word), easing from and back to what was there
/// over `ramp_secs` on each side (kept inside the clip's `[0, end_secs]`): the shares become
/// keyed where they were not, and keys that fell inside the span and its ramps give way.
pub fn articulation_over_range(
    articulation: &Articulation,
    (a, b): (f64, f64),
    (jaw, lips): (f64, f64),
    ramp_secs: f64,
    end_secs: f64,
) -> Articulation {
    let ranged = |keys: &[Key], constant: f64, value: f64| -> Vec<Key> {
        let old = (!keys.is_empty()).then(|| CompiledCurve::new(keys));
        let at = |t: f64| old.as_ref().map_or(constant, |c| f64::from(c.value_at(t as f32)));
        let (before, after) = ((a - ramp_secs).max(0.0), (b + ramp_secs).min(end_secs));
        let mut out: Vec<Key> = keys.iter().filter(|k| k.time_secs < before - 1e-6).cloned().collect();
        if before < a - 1e-6 {
            out.push(Key::new(before, at(before)));
        }
        out.push(Key::new(a, value));
        if b > a + 1e-6 {
            out.push(Key::new(b, value));
        }
        if after > b + 1e-6 {
            out.push(Key::new(after, at(after)));
        }
        out.extend(keys.iter().filter(|k| k.time_secs > after + 1e-6).cloned());
        out
    };
    Articulation {
        jaw_keys: ranged(&articulation.jaw_keys, articulation.jaw, jaw),
        lips_keys: ranged(&articulation.lips_keys, articulation.lips, lips),
        ..articulation.clone()
    }
}

/// One channel of a layer, compiled.
#[derive(Clone, Debug, PartialEq)]
struct CompiledChannel {
    faps: Vec<usize>,
    curve: CompiledCurve,
}

/// One layer, compiled.
#[derive(Clone, Debug, PartialEq)]
struct CompiledLayer {
    mode: LayerMode,
    weight: f32,
    weight_curve: Option<CompiledCurve>,
    blend_secs: f32,
    channels: Vec<CompiledChannel>,
}

impl CompiledLayer {
    /// An override's ease at `t` for a channel keyed over `[a, b]`: 1 inside, a smoothstep
    /// over the blend time before and after, 0 beyond.
    fn ease(&self, t: f32, (a, b): (f32, f32)) -> f32 {
        if t >= a && t <= b {
            return 1.0;
        }
        let away = if t < a { a - t } else { t - b };
        if self.blend_secs <= 0.0 { 0.0 } else { CurveShape::Smoothstep.ramp(1.0 - away / self.blend_secs) }
    }
}

/// The mouth FAPs that move the jaw (open_jaw, thrust_jaw, shift_jaw): the articulation's jaw
/// share scales them, its lips share the other mouth FAPs.
const JAW_FAPS: [u8; 3] = [3, 14, 15];

/// The articulation compiled: the jaw's and the lips' share of the visemes at a time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CompiledArticulation {
    /// `None` when speech is left as synthesised.
    shares: Option<[(f32, Option<CompiledCurve>); 2]>,
}

impl CompiledArticulation {
    /// Compiles a (validated) articulation.
    pub fn new(a: &Articulation) -> CompiledArticulation {
        let share = |value: f64, keys: &[Key]| (value as f32, (!keys.is_empty()).then(|| CompiledCurve::new(keys)));
        CompiledArticulation {
            shares: (!a.is_default()).then(|| [share(a.jaw, &a.jaw_keys), share(a.lips, &a.lips_keys)]),
        }
    }

    /// Whether it changes speech at all.
    #[inline]
    pub fn is_active(&self) -> bool {
        self.shares.is_some()
    }

    /// Scales a coarticulated viseme sum (in `MOUTH_FAPS` order) by the jaw's share on the jaw
    /// FAPs and the lips' on the others; the emotion's mouth is left alone.
    #[cold]
    #[inline(never)]
    pub fn scale_viseme(&self, t: f32, sum: &mut [f32; 32]) {
        if let Some((jaw, lips)) = self.at(t) {
            for (k, &fap) in MOUTH_FAPS.iter().enumerate() {
                sum[k] *= if JAW_FAPS.contains(&fap) { jaw } else { lips };
            }
        }
    }

    /// Clamps the mouth FAPs to their ranges (a hyper-articulated viseme may pass them).
    #[cold]
    #[inline(never)]
    pub fn clamp_mouth(frame: &mut FapFrame) {
        for fap in MOUTH_FAPS.iter().filter_map(|&n| FapId::new(n)) {
            let (lo, hi) = plausible_range(fap);
            frame.values[fap.index()] = frame.values[fap.index()].clamp(lo, hi);
        }
    }

    /// (jaw, lips) at `t`; `None` when speech is left as synthesised.
    pub fn at(&self, t: f32) -> Option<(f32, f32)> {
        let [jaw, lips] = self.shares.as_ref()?;
        let value = |(v, curve): &(f32, Option<CompiledCurve>)| curve.as_ref().map_or(*v, |c| c.value_at(t)).max(0.0);
        Some((value(jaw), value(lips)))
    }
}

/// Where each curve of a [`LayerStack`] was last sampled.
#[derive(Clone, Debug, Default)]
pub struct LayerCursor {
    hints: Vec<u32>,
}

/// The layers a frame carries, compiled.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayerStack {
    layers: Vec<CompiledLayer>,
}

impl LayerStack {
    /// Compiles the layers `pick` chooses from `layers` (validated: known channels, sorted
    /// keys); a curve on a channel no FAP answers to is left out.
    pub fn new(layers: &[Layer], pick: &LayerPick) -> LayerStack {
        let layers = pick
            .pick(layers)
            .into_iter()
            .map(|i| &layers[i])
            .map(|l| CompiledLayer {
                mode: l.mode,
                weight: l.weight as f32,
                weight_curve: (!l.weight_keys.is_empty()).then(|| CompiledCurve::new(&l.weight_keys)),
                blend_secs: l.blend_secs.max(0.0) as f32,
                channels: l
                    .curves
                    .iter()
                    .filter(|c| !c.keys.is_empty())
                    .filter_map(|c| {
                        let faps = Channel::parse(&c.channel)?.faps().iter().map(|f| f.index()).collect();
                        Some(CompiledChannel { faps, curve: CompiledCurve::new(&c.keys) })
                    })
                    .collect(),
            })
            .filter(|l| !l.channels.is_empty())
            .collect();
        LayerStack { layers }
    }

    /// Whether no layer changes anything.
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }

    /// Applies the layers at `t` to a synthesised frame, then clamps every FAP they touched to
    /// its plausible range. A touched FAP takes part in the frame (its mask bit is set).
    pub fn apply(&self, t: f32, frame: &mut FapFrame) {
        self.apply_from(t, frame, &mut LayerCursor::default());
    }

    /// [`apply`](Self::apply), with a cursor that remembers each curve's segment between calls
    /// (the same frames, found faster in time order).
    pub fn apply_from(&self, t: f32, frame: &mut FapFrame, cursor: &mut LayerCursor) {
        if self.layers.is_empty() {
            return;
        }
        let curves: usize = self.layers.iter().map(|l| l.channels.len() + 1).sum();
        if cursor.hints.len() != curves {
            cursor.hints = vec![0; curves];
        }
        let mut hints = cursor.hints.iter_mut();
        let mut touched = [false; FAP_COUNT];
        for layer in &self.layers {
            let weight_hint = hints.next();
            let w = match (&layer.weight_curve, weight_hint) {
                (Some(c), Some(hint)) => c.value_from(t, hint).clamp(0.0, 1.0),
                _ => layer.weight,
            };
            for (ch, hint) in layer.channels.iter().zip(&mut hints) {
                let v = ch.curve.value_from(t, hint);
                let share = match (layer.mode, ch.curve.span_secs()) {
                    (LayerMode::Additive, _) => w,
                    (LayerMode::Override, Some(span)) => w * layer.ease(t, span),
                    (LayerMode::Override, None) => 0.0,
                };
                for &f in &ch.faps {
                    let below = frame.values[f];
                    frame.values[f] = match layer.mode {
                        LayerMode::Additive => below + share * v,
                        LayerMode::Override => below + share * (v - below),
                    };
                    touched[f] = true;
                }
            }
        }
        for (f, _) in touched.iter().enumerate().filter(|(_, t)| **t) {
            if let Some(fap) = FapId::from_index(f) {
                let (lo, hi) = plausible_range(fap);
                frame.values[f] = frame.values[f].clamp(lo, hi);
                frame.mask.set(fap, true);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::layers::Curve;
    use proptest::prelude::*;

    fn key(t: f64, v: f64, interp: Interp) -> Key {
        Key { interp, ..Key::new(t, v) }
    }

    fn layer(name: &str, mode: LayerMode, channel: &str, keys: Vec<Key>) -> Layer {
        Layer { mode, curves: vec![Curve { channel: channel.into(), keys }], ..Layer::new(name) }
    }

    fn jaw(frame: &FapFrame) -> f32 {
        frame.values[2]
    }

    fn base(jaw_value: f32) -> FapFrame {
        let mut f = FapFrame::NEUTRAL;
        f.values[2] = jaw_value;
        f
    }

    #[test]
    fn a_range_s_articulation_holds_over_it_and_eases_back_to_what_was_there() {
        let whole = Articulation { jaw: 0.8, ..Articulation::default() };
        let soft = articulation_over_range(&whole, (2.0, 3.0), (0.3, 1.0), 0.1, 9.0);
        let jaw = CompiledCurve::new(&soft.jaw_keys);
        for (t, want) in [(1.0, 0.8), (1.9, 0.8), (2.0, 0.3), (2.5, 0.3), (3.0, 0.3), (3.1, 0.8), (8.0, 0.8)] {
            assert!((f64::from(jaw.value_at(t as f32)) - want).abs() < 1e-5, "jaw at {t}: {}", jaw.value_at(t as f32));
        }
        assert!(soft.lips_keys.iter().all(|k| k.value == 1.0), "the lips as they were");
        // A second range over part of the first keeps the first's keys outside it.
        let both = articulation_over_range(&soft, (2.6, 2.8), (1.5, 1.0), 0.1, 9.0);
        let jaw = CompiledCurve::new(&both.jaw_keys);
        assert!((jaw.value_at(2.2) - 0.3).abs() < 1e-5 && (jaw.value_at(2.7) - 1.5).abs() < 1e-5);
        assert!((jaw.value_at(3.2) - 0.8).abs() < 1e-5);
        // A range at the clip's start has no ramp before it.
        let start = articulation_over_range(&whole, (0.0, 1.0), (0.5, 0.5), 0.1, 9.0);
        assert_eq!(start.jaw_keys.first().map(|k| (k.time_secs, k.value)), Some((0.0, 0.5)));
    }

    #[test]
    fn each_interpolation_runs_between_its_keys_as_named() {
        let curve = |interp| CompiledCurve::new(&[key(0.0, 0.0, interp), key(1.0, 100.0, interp)]);
        assert_eq!(curve(Interp::Constant).value_at(0.7), 0.0);
        assert!((curve(Interp::Linear).value_at(0.25) - 25.0).abs() < 1e-4);
        let smooth = curve(Interp::Auto);
        assert!(smooth.value_at(0.25) < 25.0 && smooth.value_at(0.75) > 75.0, "eased at the flat ends");
        let b = curve(Interp::Bezier);
        assert!((b.value_at(0.5) - 50.0).abs() < 0.5, "flat default handles: symmetric S");
        assert!(b.value_at(0.1) < 10.0);
        // Handles pulled up make it rise early.
        let mut up = key(0.0, 0.0, Interp::Bezier);
        up.right = Some([0.3, 90.0]);
        let early = CompiledCurve::new(&[up, key(1.0, 100.0, Interp::Bezier)]);
        assert!(early.value_at(0.2) > 40.0, "{}", early.value_at(0.2));
        assert_eq!(smooth.value_at(-1.0), 0.0, "before the first key: its value");
        assert_eq!(smooth.value_at(5.0), 100.0, "after the last key: its value");
    }

    #[test]
    fn additive_adds_weighted_override_replaces_and_eases_and_mute_and_solo_choose() {
        let add = layer("add", LayerMode::Additive, "open_jaw", vec![key(0.0, 100.0, Interp::Linear)]);
        let mut f = base(200.0);
        LayerStack::new(std::slice::from_ref(&add), &LayerPick::Shown).apply(0.5, &mut f);
        assert_eq!(jaw(&f), 300.0);
        let half = Layer { weight: 0.5, ..add.clone() };
        let mut f = base(200.0);
        LayerStack::new(&[half], &LayerPick::Shown).apply(0.5, &mut f);
        assert_eq!(jaw(&f), 250.0);

        let over = Layer {
            blend_secs: 0.2,
            ..layer(
                "over",
                LayerMode::Override,
                "open_jaw",
                vec![key(1.0, 50.0, Interp::Linear), key(2.0, 50.0, Interp::Linear)],
            )
        };
        let stack = LayerStack::new(std::slice::from_ref(&over), &LayerPick::Shown);
        let at = |t: f32| {
            let mut f = base(400.0);
            stack.apply(t, &mut f);
            jaw(&f)
        };
        assert_eq!(at(1.5), 50.0, "replaced between its keys");
        assert_eq!(at(0.5), 400.0, "the synthesis shows outside the keys and the blend");
        assert_eq!(at(2.5), 400.0);
        let (easing_in, easing_out) = (at(0.9), at(2.1));
        assert!(easing_in > 50.0 && easing_in < 400.0, "eased in, no pop: {easing_in}");
        assert!(easing_out > 50.0 && easing_out < 400.0, "eased out: {easing_out}");

        let muted = Layer { mute: true, name: "mute-me".into(), ..add.clone() };
        let mut f = base(200.0);
        LayerStack::new(std::slice::from_ref(&muted), &LayerPick::Shown).apply(0.5, &mut f);
        assert_eq!(jaw(&f), 200.0, "a muted layer shows nothing");
        let soloed = Layer { solo: true, name: "solo".into(), ..add.clone() };
        let mut f = base(200.0);
        LayerStack::new(&[add.clone(), soloed.clone()], &LayerPick::Shown).apply(0.5, &mut f);
        assert_eq!(jaw(&f), 300.0, "only the soloed layer shows");
        let mut f = base(200.0);
        LayerStack::new(&[add.clone(), muted], &LayerPick::parse("add,mute-me")).apply(0.5, &mut f);
        assert_eq!(jaw(&f), 400.0, "layers named by --layers show, muted or not");
        assert_eq!(LayerPick::parse("add,nope").missing(std::slice::from_ref(&add)), vec!["nope".to_string()]);
        let mut f = base(200.0);
        LayerStack::new(&[add], &LayerPick::None).apply(0.5, &mut f);
        assert_eq!(jaw(&f), 200.0, "--layers none: the synthesis alone");
    }

    #[test]
    fn layers_stack_in_order_then_each_fap_is_clamped_to_its_limits() {
        let (lo, hi) = plausible_range(FapId::new(3).unwrap());
        let over = layer("a", LayerMode::Override, "open_jaw", vec![key(0.0, 100.0, Interp::Linear)]);
        let add = layer("b", LayerMode::Additive, "open_jaw", vec![key(0.0, 2.0 * hi as f64, Interp::Linear)]);
        let mut f = base(500.0);
        LayerStack::new(&[over.clone(), add.clone()], &LayerPick::Shown).apply(0.0, &mut f);
        assert_eq!(jaw(&f), hi, "override, then add, then the limit");
        let mut f = base(500.0);
        LayerStack::new(&[add, over], &LayerPick::Shown).apply(0.0, &mut f);
        assert_eq!(jaw(&f), 100.0, "the order matters: the later override wins");
        assert!(lo <= 100.0);
        // The gaze channel drives both eyes.
        let gaze = layer("g", LayerMode::Additive, "gaze_yaw", vec![key(0.0, 1000.0, Interp::Linear)]);
        let mut f = FapFrame::NEUTRAL;
        LayerStack::new(&[gaze], &LayerPick::Shown).apply(0.0, &mut f);
        assert_eq!((f.values[22], f.values[23]), (1000.0, 1000.0));
        assert!(f.mask.contains(FapId::new(23).unwrap()));
    }

    proptest! {
        #[test]
        fn auto_curves_never_overshoot_their_keys(values in proptest::collection::vec(-500.0f64..500.0, 2..8), t in 0.0f32..7.0) {
            let keys: Vec<Key> = values.iter().enumerate().map(|(i, v)| key(i as f64, *v, Interp::Auto)).collect();
            let curve = CompiledCurve::new(&keys);
            let i = (t.floor() as usize).min(values.len() - 2);
            let (a, b) = (values[i] as f32, values[i + 1] as f32);
            let v = curve.value_at(t.min((values.len() - 1) as f32));
            prop_assert!(v >= a.min(b) - 1e-2 && v <= a.max(b) + 1e-2, "{v} outside [{a}, {b}]");
        }

        #[test]
        fn additive_layers_with_zero_weight_or_none_picked_leave_the_frame_alone(
            value in -1000.0f64..1000.0, weight in 0.0f64..1.0, t in 0.0f32..3.0, synth in -300.0f32..300.0,
        ) {
            let l = Layer { weight, ..layer("l", LayerMode::Additive, "raise_l_i_eyebrow", vec![key(1.0, value, Interp::Auto)]) };
            let mut f = FapFrame::NEUTRAL;
            f.values[30] = synth;
            let mut none = f;
            LayerStack::new(std::slice::from_ref(&l), &LayerPick::None).apply(t, &mut none);
            prop_assert_eq!(none, f);
            LayerStack::new(std::slice::from_ref(&l), &LayerPick::Shown).apply(t, &mut f);
            let (lo, hi) = plausible_range(FapId::new(31).unwrap());
            let expected = (synth + weight as f32 * value as f32).clamp(lo, hi);
            prop_assert!((f.values[30] - expected).abs() < 1e-3);
        }
    }
}
