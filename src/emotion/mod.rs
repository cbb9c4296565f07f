//! VeeM, the emotion model (paper sections 3-5): the hypercube H and its vectors, names of any
//! point (Tables 1 and 2 and beyond), affective patterns as monotonic warps of H with presets,
//! and the dynamics of emotion episodes. Pure maths: no I/O, no GPU, no UI.

pub mod dynamics;
pub mod names;
pub mod pattern;
pub mod presets;
pub mod vector;

pub use dynamics::{CurveShape, EpisodeMode, ReactionCurve, TimedEpisode};
pub use names::{Band, EmotionName, name_of, parse_name};
pub use pattern::{AffectivePattern, AxisWarp, PatternError};
pub use presets::AffectLayer;
pub use vector::{Axis, DEFAULT_GAMMA, EmotionError, EmotionVector, Family, Hypercube};
