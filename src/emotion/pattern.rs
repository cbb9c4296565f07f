//! Affective patterns (paper section 4): per-axis monotonic warps f_i: [-g, g] -> [-g, g] of the
//! hypercube, their families (identity, gain, side gains, power, bias, user-drawn piecewise-linear
//! curves), composition (personality, then mood, then environment) and interpolation between
//! keyframes, which keeps monotonicity. Patterns are validated on construction.

use super::vector::{Axis, EmotionVector};
use serde::{Deserialize, Serialize};
use thiserror::Error;
use wide::f32x4;

/// Why a warp was rejected.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PatternError {
    /// A parameter is NaN or infinite.
    #[error("{what} must be a finite number, got {value}")]
    NotFinite {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter would make the warp decreasing or leave [-g, g].
    #[error("{what} = {value} is out of range: {expected}")]
    OutOfRange {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The range that keeps the warp monotonic and inside H.
        expected: &'static str,
    },
    /// A drawn curve goes down somewhere.
    #[error(
        "curve point {index} ({x}, {y}) makes the curve decrease: affective warps must be monotonic (non-decreasing)"
    )]
    NotMonotonic {
        /// The offending point.
        index: usize,
        /// Its input.
        x: f64,
        /// Its output.
        y: f64,
    },
    /// A drawn curve has too few points or points outside [-g, g].
    #[error("curve point {index} ({x}, {y}) lies outside [-g, g] = [-{gamma}, {gamma}]")]
    CurveOutsideH {
        /// The point.
        index: usize,
        /// Its input.
        x: f64,
        /// Its output.
        y: f64,
        /// The bound.
        gamma: f64,
    },
    /// Fewer than two points.
    #[error("a drawn curve needs at least 2 points, got {0}")]
    TooFewPoints(usize),
}

/// One monotonic function of an axis. Outputs are always kept inside [-g, g].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum AxisWarp {
    /// f(a) = a.
    Identity,
    /// f(a) = clamp(k a): k < 1 attenuates, k > 1 amplifies (saturating at the bound). k >= 0.
    Gain {
        /// The factor k.
        k: f64,
    },
    /// Different gains for the positive and negative family of the axis (both >= 0):
    /// f(a) = clamp(positive a) for a >= 0, clamp(negative a) for a < 0.
    SideGain {
        /// Gain of the positive family (joy, anger, trust, surprise).
        positive: f64,
        /// Gain of the negative family (sadness, fear, disgust, anticipation).
        negative: f64,
    },
    /// f(a) = sign(a) g (|a|/g)^p, p > 0: p < 1 makes weak stimuli felt strongly, p > 1 the reverse.
    Power {
        /// The exponent p.
        p: f64,
    },
    /// f(a) = a + b |a| (g - |a|) / g, |b| <= 1: leans the axis toward one family (b > 0 feels
    /// the positive family more and the negative one less) while keeping f(0) = 0, f(+-g) = +-g
    /// and f' between 1 - |b| and 1 + |b|. A lean never makes an emotion the author did not set:
    /// f(0) = 0, so a mood cannot rename an authored joy by adding disgust to it.
    Bias {
        /// The lean b.
        b: f64,
    },
    /// A monotone piecewise-linear curve through user points (x, y), x increasing, y
    /// non-decreasing, all inside [-g, g]; flat beyond the first and last point.
    Curve {
        /// The points, sorted by x.
        points: Vec<[f64; 2]>,
    },
}

fn finite(what: &'static str, value: f64) -> Result<(), PatternError> {
    if value.is_finite() { Ok(()) } else { Err(PatternError::NotFinite { what, value }) }
}

impl AxisWarp {
    /// Checks the warp is monotonic and maps [-g, g] into itself.
    pub fn validate(&self, gamma: f64) -> Result<(), PatternError> {
        match self {
            AxisWarp::Identity => Ok(()),
            AxisWarp::Gain { k } => {
                finite("gain k", *k)?;
                if *k < 0.0 {
                    return Err(PatternError::OutOfRange { what: "gain k", value: *k, expected: "k >= 0" });
                }
                Ok(())
            }
            AxisWarp::SideGain { positive, negative } => {
                for (what, v) in [("positive gain", *positive), ("negative gain", *negative)] {
                    finite(what, v)?;
                    if v < 0.0 {
                        return Err(PatternError::OutOfRange { what, value: v, expected: ">= 0" });
                    }
                }
                Ok(())
            }
            AxisWarp::Power { p } => {
                finite("power p", *p)?;
                if *p <= 0.0 {
                    return Err(PatternError::OutOfRange { what: "power p", value: *p, expected: "p > 0" });
                }
                Ok(())
            }
            AxisWarp::Bias { b } => {
                finite("bias b", *b)?;
                if b.abs() > 1.0 {
                    return Err(PatternError::OutOfRange { what: "bias b", value: *b, expected: "-1 <= b <= 1" });
                }
                Ok(())
            }
            AxisWarp::Curve { points } => {
                if points.len() < 2 {
                    return Err(PatternError::TooFewPoints(points.len()));
                }
                for (i, [x, y]) in points.iter().enumerate() {
                    finite("curve x", *x)?;
                    finite("curve y", *y)?;
                    if x.abs() > gamma + 1e-9 || y.abs() > gamma + 1e-9 {
                        return Err(PatternError::CurveOutsideH { index: i, x: *x, y: *y, gamma });
                    }
                    if i > 0 {
                        let [px, py] = points[i - 1];
                        if *x <= px || *y < py {
                            return Err(PatternError::NotMonotonic { index: i, x: *x, y: *y });
                        }
                    }
                }
                Ok(())
            }
        }
    }

    /// Evaluates f(a) for a in [-g, g].
    pub fn apply(&self, a: f32, gamma: f32) -> f32 {
        let out = match self {
            AxisWarp::Identity => a,
            AxisWarp::Gain { k } => a * *k as f32,
            AxisWarp::SideGain { positive, negative } => {
                if a >= 0.0 {
                    a * *positive as f32
                } else {
                    a * *negative as f32
                }
            }
            AxisWarp::Power { p } => a.signum() * gamma * (a.abs() / gamma).powf(*p as f32),
            AxisWarp::Bias { b } => lean(a, *b as f32, gamma),
            AxisWarp::Curve { points } => piecewise(points, a),
        };
        out.clamp(-gamma, gamma)
    }

    /// The identity warp.
    pub fn is_identity(&self) -> bool {
        matches!(self, AxisWarp::Identity)
    }
}

/// The bias family's lean (see [`AxisWarp::Bias`]).
#[inline(always)]
fn lean(a: f32, b: f32, gamma: f32) -> f32 {
    a + b * a.abs() * (gamma - a.abs()) / gamma
}

fn piecewise(points: &[[f64; 2]], a: f32) -> f32 {
    let a = a as f64;
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return a as f32;
    };
    if a <= first[0] {
        return first[1] as f32;
    }
    if a >= last[0] {
        return last[1] as f32;
    }
    for w in points.windows(2) {
        let ([x0, y0], [x1, y1]) = (w[0], w[1]);
        if a <= x1 {
            let s = (a - x0) / (x1 - x0);
            return (y0 + s * (y1 - y0)) as f32;
        }
    }
    last[1] as f32
}

/// An affective pattern chi = {f_x, f_y, f_z, f_w}.
#[derive(Clone, Debug, PartialEq)]
pub struct AffectivePattern {
    /// One warp per axis, in axis order.
    pub axes: [AxisWarp; 4],
}

impl Default for AffectivePattern {
    fn default() -> Self {
        AffectivePattern::identity()
    }
}

impl AffectivePattern {
    /// The neutral character: every axis unchanged.
    pub fn identity() -> Self {
        AffectivePattern { axes: std::array::from_fn(|_| AxisWarp::Identity) }
    }

    /// The same warp on all four axes.
    pub fn uniform(warp: AxisWarp) -> Self {
        AffectivePattern { axes: std::array::from_fn(|_| warp.clone()) }
    }

    /// Checks every axis warp.
    pub fn validate(&self, gamma: f64) -> Result<(), (Axis, PatternError)> {
        for (axis, w) in Axis::ALL.into_iter().zip(&self.axes) {
            w.validate(gamma).map_err(|e| (axis, e))?;
        }
        Ok(())
    }

    /// Applies the pattern to one axis value.
    pub fn apply_axis(&self, axis: Axis, a: f32, gamma: f32) -> f32 {
        self.axes[axis as usize].apply(a, gamma)
    }

    /// Applies the pattern to a vector: u~ = (f_x(a_x), ..., f_w(a_w)).
    pub fn apply(&self, u: EmotionVector, gamma: f32) -> EmotionVector {
        let a = u.axes();
        EmotionVector(std::array::from_fn(|i| self.axes[i].apply(a[i], gamma)))
    }
}

/// One axis warp in the form synthesis evaluates every frame: f32 parameters, gains and side
/// gains merged into one linear form, no allocation except a drawn curve's points.
#[derive(Clone, Debug, PartialEq)]
enum FastWarp {
    Identity,
    Linear { positive: f32, negative: f32 },
    Power { p: f32 },
    Bias { b: f32 },
    Curve(Vec<[f32; 2]>),
}

impl FastWarp {
    fn new(w: &AxisWarp) -> FastWarp {
        match w {
            AxisWarp::Identity => FastWarp::Identity,
            AxisWarp::Gain { k } => FastWarp::Linear { positive: *k as f32, negative: *k as f32 },
            AxisWarp::SideGain { positive, negative } => {
                FastWarp::Linear { positive: *positive as f32, negative: *negative as f32 }
            }
            AxisWarp::Power { p } => FastWarp::Power { p: *p as f32 },
            AxisWarp::Bias { b } => FastWarp::Bias { b: *b as f32 },
            AxisWarp::Curve { points } => FastWarp::Curve(points.iter().map(|[x, y]| [*x as f32, *y as f32]).collect()),
        }
    }

    #[inline(always)]
    fn apply(&self, a: f32, gamma: f32) -> f32 {
        let out = match self {
            FastWarp::Identity => return a,
            FastWarp::Linear { positive, negative } => a * if a >= 0.0 { *positive } else { *negative },
            FastWarp::Bias { b } => lean(a, *b, gamma),
            other => other.apply_rare(a, gamma),
        };
        let out = if out < -gamma { -gamma } else { out };
        if out > gamma { gamma } else { out }
    }

    /// Power curves and drawn curves, kept out of line so the common warps inline.
    #[cold]
    #[inline(never)]
    fn apply_rare(&self, a: f32, gamma: f32) -> f32 {
        match self {
            FastWarp::Power { p } => a.signum() * gamma * (a.abs() / gamma).powf(*p),
            FastWarp::Curve(points) => {
                let (Some(first), Some(last)) = (points.first(), points.last()) else {
                    return a;
                };
                if a <= first[0] {
                    first[1]
                } else if a >= last[0] {
                    last[1]
                } else {
                    let i = points.partition_point(|p| p[0] < a).max(1);
                    let ([x0, y0], [x1, y1]) = (points[i - 1], points[i]);
                    y0 + (a - x0) / (x1 - x0) * (y1 - y0)
                }
            }
            FastWarp::Identity => a,
            FastWarp::Linear { positive, negative } => a * if a >= 0.0 { *positive } else { *negative },
            FastWarp::Bias { b } => lean(a, *b, gamma),
        }
    }
}

/// An affective pattern prepared for per-frame evaluation; gives the same values as
/// [`AffectivePattern::apply`] (a test checks it). Identity, gains, side gains and biases are
/// one formula, f(a) = clamp(a k(a) + b (g^2 - a^2) / (2g)) with k(a) the positive or negative
/// gain, evaluated on the four axes at once; power and drawn curves take the general path.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledPattern {
    positive: f32x4,
    negative: f32x4,
    bias: f32x4,
    general: Option<[FastWarp; 4]>,
    identity: bool,
}

impl CompiledPattern {
    /// Prepares a (validated) pattern.
    pub fn new(p: &AffectivePattern) -> Self {
        let axes: [FastWarp; 4] = std::array::from_fn(|i| FastWarp::new(&p.axes[i]));
        let mut positive = [1.0f32; 4];
        let mut negative = [1.0f32; 4];
        let mut bias = [0.0f32; 4];
        let mut simple = true;
        for (i, w) in axes.iter().enumerate() {
            match w {
                FastWarp::Identity => {}
                FastWarp::Linear { positive: kp, negative: kn } => {
                    positive[i] = *kp;
                    negative[i] = *kn;
                }
                FastWarp::Bias { b } => bias[i] = *b,
                FastWarp::Power { .. } | FastWarp::Curve(_) => simple = false,
            }
        }
        CompiledPattern {
            positive: f32x4::from(positive),
            negative: f32x4::from(negative),
            bias: f32x4::from(bias),
            general: (!simple).then_some(axes),
            identity: p.axes.iter().all(AxisWarp::is_identity),
        }
    }

    /// Whether every axis is the identity.
    pub fn is_identity(&self) -> bool {
        self.identity
    }

    #[inline]
    fn apply_lanes(&self, u: f32x4, gamma: f32) -> f32x4 {
        if let Some(axes) = &self.general {
            let a = u.to_array();
            return f32x4::from([
                axes[0].apply(a[0], gamma),
                axes[1].apply(a[1], gamma),
                axes[2].apply(a[2], gamma),
                axes[3].apply(a[3], gamma),
            ]);
        }
        let g = f32x4::splat(gamma);
        let k = u.simd_lt(f32x4::ZERO).bitselect(self.negative, self.positive);
        let m = u.abs();
        let out = u * k + self.bias * m * (g - m) * f32x4::splat(1.0 / gamma);
        out.max(-g).min(g)
    }

    /// u~ = f(u).
    #[inline]
    pub fn apply(&self, u: EmotionVector, gamma: f32) -> EmotionVector {
        if self.identity {
            return u;
        }
        EmotionVector(self.apply_lanes(f32x4::from(u.axes()), gamma).to_array())
    }

    /// (1 - s) f0(u) + s f1(u), see [`lerp_apply`].
    #[inline]
    pub fn lerp_apply(&self, other: &CompiledPattern, s: f32, u: EmotionVector, gamma: f32) -> EmotionVector {
        let lanes = f32x4::from(u.axes());
        let a = self.apply_lanes(lanes, gamma);
        let b = other.apply_lanes(lanes, gamma);
        EmotionVector((a + f32x4::splat(s) * (b - a)).to_array())
    }
}

/// Interpolates two patterns at s in [0, 1]: f_s(a) = (1 - s) f_0(a) + s f_1(a). A convex
/// combination of non-decreasing maps into [-g, g] is again one, so keyframed patterns stay valid.
pub fn lerp_apply(p0: &AffectivePattern, p1: &AffectivePattern, s: f32, u: EmotionVector, gamma: f32) -> EmotionVector {
    let a = p0.apply(u, gamma).axes();
    let b = p1.apply(u, gamma).axes();
    EmotionVector(std::array::from_fn(|i| a[i] + s * (b[i] - a[i])))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_warps() -> Vec<AxisWarp> {
        vec![
            AxisWarp::Identity,
            AxisWarp::Gain { k: 0.5 },
            AxisWarp::Gain { k: 1.7 },
            AxisWarp::SideGain { positive: 1.4, negative: 0.6 },
            AxisWarp::Power { p: 0.5 },
            AxisWarp::Power { p: 2.0 },
            AxisWarp::Bias { b: 0.7 },
            AxisWarp::Bias { b: -1.0 },
            AxisWarp::Curve { points: vec![[-2.0, -1.0], [0.0, 0.0], [0.5, 1.2], [2.0, 2.0]] },
        ]
    }

    #[test]
    fn every_family_is_monotonic_and_stays_in_h() {
        let g = 2.0f32;
        for w in all_warps() {
            w.validate(2.0).unwrap();
            let mut prev = f32::NEG_INFINITY;
            for i in 0..=400 {
                let a = -g + i as f32 * (2.0 * g / 400.0);
                let y = w.apply(a, g);
                assert!(y >= prev - 1e-6, "{w:?} decreases at {a}");
                assert!(y.abs() <= g, "{w:?} leaves H at {a}");
                prev = y;
            }
        }
    }

    #[test]
    fn bad_warps_are_rejected_with_the_reason() {
        assert!(matches!(AxisWarp::Gain { k: -1.0 }.validate(2.0), Err(PatternError::OutOfRange { .. })));
        assert!(matches!(AxisWarp::Bias { b: 1.5 }.validate(2.0), Err(PatternError::OutOfRange { .. })));
        assert!(matches!(AxisWarp::Power { p: 0.0 }.validate(2.0), Err(PatternError::OutOfRange { .. })));
        let down = AxisWarp::Curve { points: vec![[-1.0, 1.0], [1.0, -1.0]] };
        assert!(matches!(down.validate(2.0), Err(PatternError::NotMonotonic { index: 1, .. })));
        let outside = AxisWarp::Curve { points: vec![[-3.0, 0.0], [1.0, 1.0]] };
        assert!(matches!(outside.validate(2.0), Err(PatternError::CurveOutsideH { .. })));
        assert!(matches!(AxisWarp::Gain { k: f64::NAN }.validate(2.0), Err(PatternError::NotFinite { .. })));
    }

    #[test]
    fn bias_leans_toward_a_family_but_keeps_the_ends_and_neutral() {
        let w = AxisWarp::Bias { b: 0.5 };
        assert_eq!(w.apply(0.0, 2.0), 0.0, "a lean adds no emotion to an axis at rest");
        assert!(w.apply(1.0, 2.0) > 1.0, "the favoured family is felt more");
        assert!(w.apply(-1.0, 2.0) > -1.0, "the other one less");
        assert!((w.apply(2.0, 2.0) - 2.0).abs() < 1e-6);
        assert!((w.apply(-2.0, 2.0) + 2.0).abs() < 1e-6);
    }

    #[test]
    fn compiled_patterns_evaluate_like_the_script_form() {
        for w in all_warps() {
            let p = AffectivePattern::uniform(w.clone());
            let c = CompiledPattern::new(&p);
            for i in 0..=80 {
                let a = -2.0 + i as f32 * 0.05;
                let u = EmotionVector([a, -a, a * 0.5, 0.0]);
                let (x, y) = (p.apply(u, 2.0).axes(), c.apply(u, 2.0).axes());
                for k in 0..4 {
                    assert!((x[k] - y[k]).abs() < 1e-5, "{w:?} at {a}: {} vs {}", x[k], y[k]);
                }
            }
        }
    }

    #[test]
    fn interpolated_patterns_stay_monotonic() {
        let p0 = AffectivePattern::uniform(AxisWarp::Gain { k: 0.3 });
        let p1 = AffectivePattern::uniform(AxisWarp::Power { p: 0.4 });
        let mut prev = f32::NEG_INFINITY;
        for i in 0..=100 {
            let a = -2.0 + i as f32 * 0.04;
            let y = lerp_apply(&p0, &p1, 0.5, EmotionVector([a, 0.0, 0.0, 0.0]), 2.0).axes()[0];
            assert!(y >= prev - 1e-6);
            prev = y;
        }
    }
}
