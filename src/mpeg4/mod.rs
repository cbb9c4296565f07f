//! The MPEG-4 facial animation standard as data and files: the 68 FAPs, the 84 feature points,
//! the FAPUs, FACS action units as FAPs, the 15 viseme classes with their phoneme maps, the 6
//! expressions, the `FapFrame` every later stage consumes, and the ASCII `.fap` format. Pure:
//! no I/O beyond strings.

pub mod action_units;
pub mod expression;
pub mod fap;
pub mod fap_file;
pub mod fapu;
pub mod feature_points;
pub mod frame;
pub mod viseme;

pub use expression::Expression;
pub use fap::{FAP_COUNT, FAPS, FapId, FapInfo, MOUTH_FAPS};
pub use fap_file::{FapFile, FapRecord, FapWriter};
pub use fapu::{Fapu, FapuDistances};
pub use feature_points::{FEATURE_POINTS, FeaturePointId};
pub use frame::{FapFrame, FapMask};
pub use viseme::{PhoneAlphabet, Viseme};
