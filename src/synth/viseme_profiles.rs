//! FAP shapes of the 15 viseme classes over the 26 mouth FAPs (groups 2 and 8), designed from
//! articulation, since no published low-level table exists (mpeg4-fa.md section 6.5). Signs
//! follow the standard: open_jaw (3) > 0 opens; lower_t_* > 0 moves the upper lip down;
//! raise_b_* > 0 moves the lower lip up; stretch_* > 0 widens; push_* > 0 protrudes.
//!
//! - sil: the neutral mouth.
//! - PP (p, b, m): jaw almost shut, both lips pressed together (upper down, lower up) and pushed
//!   slightly forward, so the lips close even when a neighbour pulls them open.
//! - FF (f, v): the lower lip drawn up and back under the upper teeth (raise_b > 0, push_b < 0),
//!   the upper lip lifted a little to bare the teeth.
//! - TH (th, dh): jaw a little open for the tongue between the teeth, lips parted.
//! - DD (t, d), NN (n, l), KK (k, g): tongue articulations with little lip shape: jaw slightly to
//!   moderately open, lips following it; KK opens most (tongue back).
//! - CH (ch, jh, sh): teeth close, lips protruded and funnelled (narrow corners, push > 0).
//! - SS (s, z): teeth close, lips slightly spread.
//! - RR (r): slight rounding and protrusion.
//! - AA: the widest open jaw and lips. E: mid open, spread. IH: less open, more spread.
//! - OH: open and rounded (corners in, lips forward). OU: small rounded opening, strongest
//!   protrusion and narrowing.

use crate::mpeg4::fap::{FAP_COUNT, MOUTH_FAPS};
use crate::mpeg4::viseme::{VISEME_COUNT, Viseme};

/// Values for FAPs 3-18 then 51-60, the order of [`MOUTH_FAPS`].
type MouthShape = [f32; 26];

// Columns:       3     4     5     6     7     8     9    10    11    12    13    14 15    16    17    18 |  51    52    53    54    55    56    57    58    59    60
const SIL: MouthShape = [0.0; 26];
const PP: MouthShape = [
    10.0, 60.0, 80.0, 0.0, 0.0, 50.0, 50.0, 70.0, 70.0, 0.0, 0.0, 0.0, 0.0, 60.0, 60.0, 40.0, 40.0, 60.0, 0.0, 0.0,
    30.0, 30.0, 50.0, 50.0, 0.0, 0.0,
];
const FF: MouthShape = [
    80.0, -60.0, 100.0, 20.0, 20.0, -50.0, -50.0, 90.0, 90.0, 0.0, 0.0, 0.0, 0.0, -150.0, 0.0, 0.0, -50.0, 80.0, 20.0,
    20.0, -40.0, -40.0, 70.0, 70.0, 0.0, 0.0,
];
const TH: MouthShape = [
    150.0, -80.0, -150.0, 20.0, 20.0, -70.0, -70.0, -130.0, -130.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -60.0, -120.0,
    20.0, 20.0, -50.0, -50.0, -100.0, -100.0, 0.0, 0.0,
];
const DD: MouthShape = [
    140.0, -60.0, -120.0, 30.0, 30.0, -50.0, -50.0, -110.0, -110.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -50.0, -110.0,
    30.0, 30.0, -40.0, -40.0, -90.0, -90.0, 0.0, 0.0,
];
const KK: MouthShape = [
    180.0, -70.0, -160.0, 20.0, 20.0, -60.0, -60.0, -150.0, -150.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -60.0, -150.0,
    20.0, 20.0, -50.0, -50.0, -130.0, -130.0, 0.0, 0.0,
];
const CH: MouthShape = [
    100.0, -100.0, -120.0, -80.0, -80.0, -90.0, -90.0, -100.0, -100.0, 0.0, 0.0, 0.0, 0.0, 200.0, 200.0, 0.0, -100.0,
    -120.0, -80.0, -80.0, -80.0, -80.0, -100.0, -100.0, 0.0, 0.0,
];
const SS: MouthShape = [
    60.0, -60.0, -70.0, 60.0, 60.0, -50.0, -50.0, -60.0, -60.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -50.0, -60.0, 60.0,
    60.0, -40.0, -40.0, -50.0, -50.0, 0.0, 0.0,
];
const NN: MouthShape = [
    130.0, -50.0, -110.0, 20.0, 20.0, -40.0, -40.0, -100.0, -100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -40.0, -100.0,
    20.0, 20.0, -30.0, -30.0, -90.0, -90.0, 0.0, 0.0,
];
const RR: MouthShape = [
    110.0, -70.0, -100.0, -60.0, -60.0, -60.0, -60.0, -90.0, -90.0, 0.0, 0.0, 0.0, 0.0, 120.0, 120.0, 0.0, -60.0,
    -100.0, -60.0, -60.0, -50.0, -50.0, -90.0, -90.0, 0.0, 0.0,
];
const AA: MouthShape = [
    520.0, -120.0, -450.0, 40.0, 40.0, -100.0, -100.0, -420.0, -420.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -100.0,
    -420.0, 40.0, 40.0, -80.0, -80.0, -380.0, -380.0, 0.0, 0.0,
];
const E: MouthShape = [
    300.0, -100.0, -280.0, 100.0, 100.0, -80.0, -80.0, -260.0, -260.0, 30.0, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0, -80.0,
    -260.0, 100.0, 100.0, -70.0, -70.0, -240.0, -240.0, 30.0, 30.0,
];
const IH: MouthShape = [
    200.0, -80.0, -200.0, 130.0, 130.0, -70.0, -70.0, -180.0, -180.0, 30.0, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0, -60.0,
    -180.0, 130.0, 130.0, -60.0, -60.0, -160.0, -160.0, 30.0, 30.0,
];
const OH: MouthShape = [
    380.0, -130.0, -330.0, -150.0, -150.0, -110.0, -110.0, -300.0, -300.0, 0.0, 0.0, 0.0, 0.0, 180.0, 180.0, 0.0,
    -120.0, -320.0, -150.0, -150.0, -100.0, -100.0, -290.0, -290.0, 0.0, 0.0,
];
const OU: MouthShape = [
    160.0, -60.0, -120.0, -250.0, -250.0, -60.0, -60.0, -110.0, -110.0, 0.0, 0.0, 0.0, 0.0, 300.0, 300.0, 0.0, -50.0,
    -110.0, -250.0, -250.0, -50.0, -50.0, -100.0, -100.0, 0.0, 0.0,
];

/// The 26 mouth-FAP values of a viseme, in [`MOUTH_FAPS`] order.
pub fn mouth_shape(v: Viseme) -> &'static [f32; 26] {
    match v {
        Viseme::Sil => &SIL,
        Viseme::PP => &PP,
        Viseme::FF => &FF,
        Viseme::TH => &TH,
        Viseme::DD => &DD,
        Viseme::KK => &KK,
        Viseme::CH => &CH,
        Viseme::SS => &SS,
        Viseme::NN => &NN,
        Viseme::RR => &RR,
        Viseme::AA => &AA,
        Viseme::E => &E,
        Viseme::IH => &IH,
        Viseme::OH => &OH,
        Viseme::OU => &OU,
    }
}

/// The viseme as a full 68-FAP vector (zeros outside the mouth).
pub fn viseme_faps(v: Viseme) -> [f32; FAP_COUNT] {
    let mut out = [0.0; FAP_COUNT];
    for (k, &fap) in MOUTH_FAPS.iter().enumerate() {
        out[fap as usize - 1] = mouth_shape(v)[k];
    }
    out
}

/// The viseme as a frame: its mouth FAPs set, the rest neutral.
pub fn viseme_frame(v: Viseme) -> crate::mpeg4::FapFrame {
    let mut frame = crate::mpeg4::FapFrame::NEUTRAL;
    for (k, value) in viseme_faps(v).iter().enumerate() {
        if let Some(fap) = u8::try_from(k + 1).ok().and_then(crate::mpeg4::FapId::new)
            && *value != 0.0
        {
            frame.set(fap, *value);
        }
    }
    frame
}

/// All 15 shapes, indexed by viseme number.
pub fn all_shapes() -> [[f32; 26]; VISEME_COUNT] {
    std::array::from_fn(|i| *mouth_shape(Viseme::ALL[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpeg4::fap::{FapId, plausible_range};

    fn col(fap: u8) -> usize {
        MOUTH_FAPS.iter().position(|f| *f == fap).unwrap()
    }

    /// Gap between the inner lips at the middle (positive = open): the upper lip moving up
    /// (-FAP 4) plus the lower lip moving down (-FAP 5).
    fn inner_gap(v: Viseme) -> f32 {
        let s = mouth_shape(v);
        -s[col(4)] - s[col(5)]
    }

    #[test]
    fn shapes_stay_in_range() {
        for v in Viseme::ALL {
            for (k, &fap) in MOUTH_FAPS.iter().enumerate() {
                let (lo, hi) = plausible_range(FapId::new(fap).unwrap());
                let x = mouth_shape(v)[k];
                assert!(x >= lo && x <= hi, "{v} FAP {fap} = {x}");
            }
        }
    }

    #[test]
    fn articulation_rules_hold() {
        assert!(inner_gap(Viseme::PP) < 0.0, "p/b/m press the lips together");
        assert!(mouth_shape(Viseme::FF)[col(16)] < 0.0, "f/v tuck the lower lip back under the teeth");
        assert!(mouth_shape(Viseme::OU)[col(17)] > mouth_shape(Viseme::AA)[col(17)], "u rounds and protrudes");
        assert!(mouth_shape(Viseme::OU)[col(6)] < 0.0, "u narrows the corners");
        assert!(mouth_shape(Viseme::IH)[col(6)] > 0.0, "i spreads them");
        let widest = Viseme::ALL.into_iter().max_by(|a, b| inner_gap(*a).total_cmp(&inner_gap(*b))).unwrap();
        assert_eq!(widest, Viseme::AA);
        assert_eq!(inner_gap(Viseme::Sil), 0.0);
    }
}
