//! Apple ARKit's 52 blendshapes: their names in ARKit's order (the order Live Link Face uses),
//! the FACS action unit each stands for, and each one's MPEG-4 FAP signature: the FAP values
//! (in FAPU) the face shows when that shape alone is at weight 1. The signatures come from the
//! AU -> FAP table of Greta's `aulibrary.xml` (shared/reference/mpeg4-fa.md section 6.2), split
//! by side for the Left/Right shapes (a midline FAP half to each); shapes with no row there are
//! built from the FACS description and the FAP's plausible extreme (section 3), and each row
//! says which.

use crate::mpeg4::FapId;
use crate::mpeg4::fap::FAP_COUNT;

/// The 52 names, in ARKit's (and Live Link Face's) order.
pub const ARKIT_NAMES: [&str; 52] = [
    "eyeBlinkLeft",
    "eyeLookDownLeft",
    "eyeLookInLeft",
    "eyeLookOutLeft",
    "eyeLookUpLeft",
    "eyeSquintLeft",
    "eyeWideLeft",
    "eyeBlinkRight",
    "eyeLookDownRight",
    "eyeLookInRight",
    "eyeLookOutRight",
    "eyeLookUpRight",
    "eyeSquintRight",
    "eyeWideRight",
    "jawForward",
    "jawLeft",
    "jawRight",
    "jawOpen",
    "mouthClose",
    "mouthFunnel",
    "mouthPucker",
    "mouthLeft",
    "mouthRight",
    "mouthSmileLeft",
    "mouthSmileRight",
    "mouthFrownLeft",
    "mouthFrownRight",
    "mouthDimpleLeft",
    "mouthDimpleRight",
    "mouthStretchLeft",
    "mouthStretchRight",
    "mouthRollLower",
    "mouthRollUpper",
    "mouthShrugLower",
    "mouthShrugUpper",
    "mouthPressLeft",
    "mouthPressRight",
    "mouthLowerDownLeft",
    "mouthLowerDownRight",
    "mouthUpperUpLeft",
    "mouthUpperUpRight",
    "browDownLeft",
    "browDownRight",
    "browInnerUp",
    "browOuterUpLeft",
    "browOuterUpRight",
    "cheekPuff",
    "cheekSquintLeft",
    "cheekSquintRight",
    "noseSneerLeft",
    "noseSneerRight",
    "tongueOut",
];

/// Which part of a bilateral FAP set a shape takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The face's own left FAPs, and half of each midline FAP.
    Left,
    /// The right FAPs, and half of each midline FAP.
    Right,
    /// Everything.
    Both,
}

/// Where a FAP sits on the face, from its standard name (`_l_`, `_lm` left; `_r_`, `_rm` right).
pub fn fap_side(fap: FapId) -> Side {
    let name = fap.info().name;
    let has = |tags: &[&str]| tags.iter().any(|t| name.contains(t) || name.ends_with(t.trim_end_matches('_')));
    if has(&["_l_", "_lm_", "_lm"]) {
        Side::Left
    } else if has(&["_r_", "_rm_", "_rm"]) {
        Side::Right
    } else {
        Side::Both
    }
}

/// One row of the ARKit table.
#[derive(Clone, Copy, Debug)]
pub struct ArkitRow {
    /// ARKit's name.
    pub name: &'static str,
    /// The FACS action unit(s), as blendshapes.md's table gives them.
    pub facs: &'static str,
    /// (FAP number, value in FAPU) pairs of the whole movement, both sides.
    pub faps: &'static [(u8, f32)],
    /// The side this shape keeps of `faps`.
    pub side: Side,
    /// Where the FAP values come from.
    pub source: &'static str,
}

const GRETA: &str = "Greta aulibrary.xml (mpeg4-fa.md 6.2)";
const OURS: &str = "FACS description; magnitudes at the FAP's plausible extreme (mpeg4-fa.md 3)";

use crate::mpeg4::action_units::{
    AU1, AU2, AU4, AU5, AU6, AU7, AU10, AU12, AU14, AU15, AU16, AU17, AU20, AU24, AU27, AU43, AU63, AU64,
};

// AU27's lip movement undone with the jaw left open: ARKit's mouthClose.
const AU27_LIPS_CLOSED: &[(u8, f32)] = &[
    (4, 175.0),
    (5, 1170.0),
    (8, 125.0),
    (9, 125.0),
    (10, 1290.0),
    (11, 1290.0),
    (51, 54.0),
    (52, 550.0),
    (53, 60.0),
    (54, 60.0),
    (55, 50.0),
    (56, 50.0),
    (57, 570.0),
    (58, 570.0),
];
// Eyeball yaw is positive towards the face's left for both eyes (FAPs 23, 24).
const EYES_TO_LEFT: &[(u8, f32)] = &[(23, 60000.0), (24, 60000.0)];
const EYES_TO_RIGHT: &[(u8, f32)] = &[(23, -60000.0), (24, -60000.0)];

const fn row(
    name: &'static str,
    facs: &'static str,
    faps: &'static [(u8, f32)],
    side: Side,
    source: &'static str,
) -> ArkitRow {
    ArkitRow { name, facs, faps, side, source }
}

/// The table, one row per name of [`ARKIT_NAMES`], in that order.
pub static ARKIT_TABLE: [ArkitRow; 52] = [
    row("eyeBlinkLeft", "AU45 (AU43)", AU43, Side::Left, GRETA),
    row("eyeLookDownLeft", "AU64", AU64, Side::Left, GRETA),
    // The left eye looks in (to the nose) by turning to the face's right.
    row("eyeLookInLeft", "AU61/62", EYES_TO_RIGHT, Side::Left, GRETA),
    row("eyeLookOutLeft", "AU61/62", EYES_TO_LEFT, Side::Left, GRETA),
    row("eyeLookUpLeft", "AU63", AU63, Side::Left, GRETA),
    row("eyeSquintLeft", "AU7", AU7, Side::Left, GRETA),
    row("eyeWideLeft", "AU5", AU5, Side::Left, GRETA),
    row("eyeBlinkRight", "AU45 (AU43)", AU43, Side::Right, GRETA),
    row("eyeLookDownRight", "AU64", AU64, Side::Right, GRETA),
    row("eyeLookInRight", "AU61/62", EYES_TO_LEFT, Side::Right, GRETA),
    row("eyeLookOutRight", "AU61/62", EYES_TO_RIGHT, Side::Right, GRETA),
    row("eyeLookUpRight", "AU63", AU63, Side::Right, GRETA),
    row("eyeSquintRight", "AU7", AU7, Side::Right, GRETA),
    row("eyeWideRight", "AU5", AU5, Side::Right, GRETA),
    row("jawForward", "AU29", &[(14, 600.0)], Side::Both, OURS),
    // shift_jaw is positive to the face's right.
    row("jawLeft", "AU30", &[(15, -1080.0)], Side::Both, OURS),
    row("jawRight", "AU30", &[(15, 1080.0)], Side::Both, OURS),
    row("jawOpen", "AU26/27", AU27, Side::Both, GRETA),
    row("mouthClose", "lips together with jaw open", AU27_LIPS_CLOSED, Side::Both, "Greta AU27's lip FAPs, negated"),
    row(
        "mouthFunnel",
        "AU22",
        &[(16, 400.0), (17, 400.0), (6, -200.0), (7, -200.0), (4, -150.0), (5, -150.0)],
        Side::Both,
        OURS,
    ),
    row("mouthPucker", "AU18", &[(16, 300.0), (17, 300.0), (6, -350.0), (7, -350.0)], Side::Both, OURS),
    // Both corners to the face's left: the left one stretches, the right one draws in.
    row("mouthLeft", "lips sideways", &[(6, 300.0), (7, -300.0), (53, 300.0), (54, -300.0)], Side::Both, OURS),
    row("mouthRight", "lips sideways", &[(6, -300.0), (7, 300.0), (53, -300.0), (54, 300.0)], Side::Both, OURS),
    row("mouthSmileLeft", "AU12", AU12, Side::Left, GRETA),
    row("mouthSmileRight", "AU12", AU12, Side::Right, GRETA),
    row("mouthFrownLeft", "AU15", AU15, Side::Left, GRETA),
    row("mouthFrownRight", "AU15", AU15, Side::Right, GRETA),
    row("mouthDimpleLeft", "AU14", AU14, Side::Left, GRETA),
    row("mouthDimpleRight", "AU14", AU14, Side::Right, GRETA),
    row("mouthStretchLeft", "AU20", AU20, Side::Left, GRETA),
    row("mouthStretchRight", "AU20", AU20, Side::Right, GRETA),
    row("mouthRollLower", "AU28", &[(16, -500.0), (5, 200.0), (52, 200.0)], Side::Both, OURS),
    row("mouthRollUpper", "AU28", &[(17, -500.0), (4, 200.0), (51, 200.0)], Side::Both, OURS),
    row("mouthShrugLower", "AU17", AU17, Side::Both, GRETA),
    row("mouthShrugUpper", "AU17 (upper)", &[(4, -200.0), (51, -200.0), (8, -100.0), (9, -100.0)], Side::Both, OURS),
    row("mouthPressLeft", "AU24", AU24, Side::Left, GRETA),
    row("mouthPressRight", "AU24", AU24, Side::Right, GRETA),
    row("mouthLowerDownLeft", "AU16", AU16, Side::Left, GRETA),
    row("mouthLowerDownRight", "AU16", AU16, Side::Right, GRETA),
    row("mouthUpperUpLeft", "AU10", AU10, Side::Left, GRETA),
    row("mouthUpperUpRight", "AU10", AU10, Side::Right, GRETA),
    row("browDownLeft", "AU4", AU4, Side::Left, GRETA),
    row("browDownRight", "AU4", AU4, Side::Right, GRETA),
    row("browInnerUp", "AU1", AU1, Side::Both, GRETA),
    row("browOuterUpLeft", "AU2", AU2, Side::Left, GRETA),
    row("browOuterUpRight", "AU2", AU2, Side::Right, GRETA),
    row("cheekPuff", "AU34", &[(39, 900.0), (40, 900.0)], Side::Both, OURS),
    row("cheekSquintLeft", "AU6", AU6, Side::Left, GRETA),
    row("cheekSquintRight", "AU6", AU6, Side::Right, GRETA),
    // AU9 has no Greta row: the nose's wings and tip rise and the upper lip beside them with it.
    row("noseSneerLeft", "AU9", &[(61, 270.0), (63, 340.0), (8, -300.0), (55, -300.0)], Side::Left, OURS),
    row("noseSneerRight", "AU9", &[(62, 270.0), (63, 340.0), (9, -300.0), (56, -300.0)], Side::Right, OURS),
    row("tongueOut", "AU19", &[(45, 1080.0), (3, 300.0)], Side::Both, OURS),
];

impl ArkitRow {
    /// The shape's FAP values at weight 1 (68 entries, FAPU).
    pub fn signature(&self) -> [f32; FAP_COUNT] {
        let mut out = [0.0f32; FAP_COUNT];
        for &(number, value) in self.faps {
            let Some(fap) = FapId::new(number) else { continue };
            let share = match (self.side, fap_side(fap)) {
                (Side::Both, _) => 1.0,
                (Side::Left, Side::Both) | (Side::Right, Side::Both) => 0.5,
                (a, b) if a == b => 1.0,
                _ => 0.0,
            };
            out[fap.index()] += share * value;
        }
        out
    }
}

/// A shape name as rigs spell it, brought to ARKit's: prefixes (`blendShape1.`, `ARKit_`) and
/// separators dropped, `_L`/`_R`/`Left`/`Right` in any case read as sides; `None` when it is not
/// one of the 52.
pub fn arkit_index(name: &str) -> Option<usize> {
    let base = name.rsplit(['.', ':', '|']).next().unwrap_or(name);
    let lower = base.to_ascii_lowercase();
    let lower = lower.strip_prefix("arkit_").or_else(|| lower.strip_prefix("arkit")).unwrap_or(&lower).to_string();
    let (stem, side) = if let Some(s) = lower.strip_suffix("_l").or_else(|| lower.strip_suffix(".l")) {
        (s.to_string(), "left")
    } else if let Some(s) = lower.strip_suffix("_r").or_else(|| lower.strip_suffix(".r")) {
        (s.to_string(), "right")
    } else {
        (lower.clone(), "")
    };
    let key: String = format!("{stem}{side}").chars().filter(|c| c.is_ascii_alphanumeric()).collect();
    ARKIT_NAMES.iter().position(|n| n.to_ascii_lowercase() == key)
}

/// ARKit's name in PascalCase, as Live Link Face's CSV header spells it (`EyeBlinkLeft`).
pub fn pascal_case(name: &str) -> String {
    let mut chars = name.chars();
    chars.next().map(|c| c.to_ascii_uppercase().to_string() + chars.as_str()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_follows_arkit_order_and_every_shape_moves_something() {
        for (row, name) in ARKIT_TABLE.iter().zip(ARKIT_NAMES) {
            assert_eq!(row.name, name);
            assert!(row.signature().iter().any(|v| *v != 0.0), "{name} moves nothing");
        }
    }

    #[test]
    fn left_and_right_halves_add_up_to_the_whole_action_unit() {
        let left = ARKIT_TABLE[23].signature();
        let right = ARKIT_TABLE[24].signature();
        for &(n, v) in AU12 {
            let i = usize::from(n) - 1;
            assert!((left[i] + right[i] - v).abs() < 1e-3, "FAP {n}");
        }
        // The left smile pulls the left corner only.
        assert_eq!(left[6], 0.0);
        assert_eq!(left[5], 80.0);
    }

    #[test]
    fn faps_know_their_side_from_their_names() {
        let side = |n| fap_side(FapId::new(n).unwrap());
        assert_eq!(side(6), Side::Left); // stretch_l_cornerlip
        assert_eq!(side(9), Side::Right); // lower_t_lip_rm
        assert_eq!(side(8), Side::Left); // lower_t_lip_lm
        assert_eq!(side(57), Side::Left); // raise_b_lip_lm_o
        assert_eq!(side(3), Side::Both); // open_jaw
        assert_eq!(side(63), Side::Both); // raise_nose
        assert_eq!(side(31), Side::Left); // raise_l_i_eyebrow
    }

    #[test]
    fn rig_spellings_of_a_shape_find_it() {
        for name in [
            "mouthSmileLeft",
            "mouthSmile_L",
            "MouthSmileLeft",
            "blendShape1.mouthSmileLeft",
            "ARKit_mouthSmileLeft",
            "mouth_smile_l",
        ] {
            assert_eq!(arkit_index(name), Some(23), "{name}");
        }
        assert_eq!(arkit_index("jawOpen"), Some(17));
        assert_eq!(arkit_index("JawOpen"), Some(17));
        assert_eq!(arkit_index("browInnerUp"), Some(43));
        assert_eq!(arkit_index("cheekRaiser_L"), None);
        assert_eq!(pascal_case("eyeBlinkLeft"), "EyeBlinkLeft");
    }
}
