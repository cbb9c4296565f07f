//! The emotion hypercube H = [-g, g]^4 (paper section 3): the four axes of opposed Plutchik
//! families, the eight families, and `EmotionVector`, a checked point of H. Values outside H or
//! not finite are rejected, never clamped on input.

use std::fmt;
use thiserror::Error;

/// An emotion axis: a pair of opposed Plutchik families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Axis {
    /// x: joy (+) / sadness (-).
    X = 0,
    /// y: anger (+) / fear (-).
    Y = 1,
    /// z: trust (+) / disgust (-).
    Z = 2,
    /// w: surprise (+) / anticipation (-).
    W = 3,
}

impl Axis {
    /// The four axes in order.
    pub const ALL: [Axis; 4] = [Axis::X, Axis::Y, Axis::Z, Axis::W];

    /// Lower-case letter.
    pub fn letter(self) -> char {
        ['x', 'y', 'z', 'w'][self as usize]
    }

    /// The family on the positive (`true`) or negative side.
    pub fn family(self, positive: bool) -> Family {
        match (self, positive) {
            (Axis::X, true) => Family::Joy,
            (Axis::X, false) => Family::Sadness,
            (Axis::Y, true) => Family::Anger,
            (Axis::Y, false) => Family::Fear,
            (Axis::Z, true) => Family::Trust,
            (Axis::Z, false) => Family::Disgust,
            (Axis::W, true) => Family::Surprise,
            (Axis::W, false) => Family::Anticipation,
        }
    }
}

/// One of Plutchik's eight basic emotion families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// x+.
    Joy,
    /// y+.
    Anger,
    /// z+.
    Trust,
    /// w+.
    Surprise,
    /// x-.
    Sadness,
    /// y-.
    Fear,
    /// z-.
    Disgust,
    /// w-.
    Anticipation,
}

impl Family {
    /// The eight families in the paper's Table 1 order.
    pub const ALL: [Family; 8] = [
        Family::Joy,
        Family::Anger,
        Family::Trust,
        Family::Surprise,
        Family::Sadness,
        Family::Fear,
        Family::Disgust,
        Family::Anticipation,
    ];

    /// The axis the family lies on.
    pub fn axis(self) -> Axis {
        match self {
            Family::Joy | Family::Sadness => Axis::X,
            Family::Anger | Family::Fear => Axis::Y,
            Family::Trust | Family::Disgust => Axis::Z,
            Family::Surprise | Family::Anticipation => Axis::W,
        }
    }

    /// +1 for the positive side of its axis, -1 for the negative.
    pub fn sign(self) -> f32 {
        match self {
            Family::Joy | Family::Anger | Family::Trust | Family::Surprise => 1.0,
            _ => -1.0,
        }
    }

    /// The opposed family on the same axis.
    pub fn opposite(self) -> Family {
        self.axis().family(self.sign() < 0.0)
    }

    /// The basic emotion's name (`"joy"`).
    pub fn name(self) -> &'static str {
        match self {
            Family::Joy => "joy",
            Family::Anger => "anger",
            Family::Trust => "trust",
            Family::Surprise => "surprise",
            Family::Sadness => "sadness",
            Family::Fear => "fear",
            Family::Disgust => "disgust",
            Family::Anticipation => "anticipation",
        }
    }

    /// The unit vector of the basic emotion (intensity 1).
    pub fn unit_vector(self) -> [f32; 4] {
        let mut a = [0.0; 4];
        a[self.axis() as usize] = self.sign();
        a
    }
}

/// Errors for points and bounds of the hypercube.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EmotionError {
    /// g must be finite and at least 1.
    #[error("the hypercube bound g must be a finite number >= 1, got {0}")]
    BadGamma(f64),
    /// An axis value is NaN or infinite.
    #[error("axis {axis} value {value} is not a finite number")]
    NotFinite {
        /// Axis letter.
        axis: char,
        /// The value.
        value: f64,
    },
    /// An axis value lies outside [-g, g].
    #[error("axis {axis} value {value} lies outside the hypercube [-{gamma}, {gamma}]")]
    OutOfRange {
        /// Axis letter.
        axis: char,
        /// The value.
        value: f64,
        /// The bound g.
        gamma: f64,
    },
    /// A name that is not in Table 1, Table 2 or the composite grammar.
    #[error(
        "unknown emotion '{0}' (try a basic emotion such as joy, a Table 1 name such as serenity, a derived name such as love, or 'love with a hint of surprise')"
    )]
    UnknownName(String),
    /// A composite name that sets one axis twice.
    #[error("'{name}' sets axis {axis} twice")]
    AxisTwice {
        /// The composite name.
        name: String,
        /// The axis letter.
        axis: char,
    },
}

/// The bound g of the hypercube H = [-g, g]^4, g >= 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hypercube {
    gamma: f32,
}

impl Default for Hypercube {
    fn default() -> Self {
        Hypercube { gamma: DEFAULT_GAMMA as f32 }
    }
}

/// The default bound g: room for extrapolated emotions (ecstasy, rage) up to twice a basic one.
pub const DEFAULT_GAMMA: f64 = 2.0;

impl Hypercube {
    /// H with bound `gamma`; rejects g < 1 and non-finite g.
    pub fn new(gamma: f64) -> Result<Hypercube, EmotionError> {
        if gamma.is_finite() && gamma >= 1.0 {
            Ok(Hypercube { gamma: gamma as f32 })
        } else {
            Err(EmotionError::BadGamma(gamma))
        }
    }

    /// The bound g.
    pub fn gamma(self) -> f32 {
        self.gamma
    }

    /// Checks four axis values lie in H and are finite.
    pub fn vector(self, axes: [f64; 4]) -> Result<EmotionVector, EmotionError> {
        for (axis, value) in Axis::ALL.into_iter().zip(axes) {
            if !value.is_finite() {
                return Err(EmotionError::NotFinite { axis: axis.letter(), value });
            }
            if value.abs() > self.gamma as f64 + 1e-9 {
                return Err(EmotionError::OutOfRange { axis: axis.letter(), value, gamma: self.gamma as f64 });
            }
        }
        Ok(EmotionVector(axes.map(|a| a as f32)))
    }

    /// Clamps a computed (not user-given) vector into H: used after sums of episodes.
    pub fn clamp(self, v: [f32; 4]) -> EmotionVector {
        let g = self.gamma;
        let c = |a: f32| {
            if a.is_nan() {
                0.0
            } else if a < -g {
                -g
            } else if a > g {
                g
            } else {
                a
            }
        };
        EmotionVector([c(v[0]), c(v[1]), c(v[2]), c(v[3])])
    }
}

/// A point u = (ax, ay, az, aw) of the hypercube, the character's state of emotion.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EmotionVector(pub(crate) [f32; 4]);

impl EmotionVector {
    /// The neutral emotion (the origin).
    pub const NEUTRAL: EmotionVector = EmotionVector([0.0; 4]);

    /// The four axis values.
    pub fn axes(self) -> [f32; 4] {
        self.0
    }

    /// One axis value.
    pub fn get(self, axis: Axis) -> f32 {
        self.0[axis as usize]
    }

    /// The basic emotion of `family` at intensity `magnitude` (>= 0). Not range-checked: use
    /// [`Hypercube::vector`] for user input.
    pub fn from_family(family: Family, magnitude: f32) -> EmotionVector {
        let mut a = [0.0; 4];
        a[family.axis() as usize] = family.sign() * magnitude;
        EmotionVector(a)
    }

    /// The vector scaled by `k`.
    pub fn scaled(self, k: f32) -> EmotionVector {
        EmotionVector(self.0.map(|a| a * k))
    }
}

impl fmt::Display for EmotionVector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z, w] = self.0;
        write!(f, "({x}, {y}, {z}, {w})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_outside_h_or_not_finite_are_rejected() {
        let h = Hypercube::new(1.5).unwrap();
        assert!(h.vector([1.5, -1.5, 0.0, 0.2]).is_ok());
        assert_eq!(h.vector([0.0, 1.6, 0.0, 0.0]), Err(EmotionError::OutOfRange { axis: 'y', value: 1.6, gamma: 1.5 }));
        assert!(matches!(h.vector([f64::NAN, 0.0, 0.0, 0.0]), Err(EmotionError::NotFinite { axis: 'x', .. })));
        assert!(Hypercube::new(0.9).is_err());
        assert!(Hypercube::new(f64::INFINITY).is_err());
    }

    #[test]
    fn families_pair_up_on_axes() {
        for f in Family::ALL {
            assert_eq!(f.opposite().opposite(), f);
            assert_eq!(f.opposite().axis(), f.axis());
            assert_eq!(f.axis().family(f.sign() > 0.0), f);
        }
    }
}
