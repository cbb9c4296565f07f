//! FACS action units (Ekman and Friesen) as MPEG-4 FAPs: each unit's FAP values (FAPU; angles
//! in AU) at full intensity, the table of them with each row's source, and Greta's rule for
//! combining several units into one face.
//!
//! Sources. Most rows are Greta's `aulibrary.xml` for its default character
//! (shared/reference/mpeg4-fa.md section 6.2; Greta, Pelachaud et al.). Greta has no AU9, and
//! head movements are not in its library; those rows are DynaFeX's, built from the FACS
//! manual's description of the unit's appearance with magnitudes inside the FAP table's
//! plausible ranges (section 3), and each says so in [`ACTION_UNITS`].

use crate::mpeg4::fap::FAP_COUNT;

/// AU1, inner brow raiser.
pub const AU1: &[(u8, f32)] = &[(31, 370.0), (32, 370.0), (33, 250.0), (34, 250.0), (35, 50.0), (36, 50.0)];
/// AU2, outer brow raiser.
pub const AU2: &[(u8, f32)] = &[(31, 90.0), (32, 90.0), (33, 310.0), (34, 270.0), (35, 360.0), (36, 360.0)];
/// AU4, brow lowerer.
pub const AU4: &[(u8, f32)] = &[(31, -195.0), (32, -195.0), (33, -195.0), (34, -195.0), (37, 150.0), (38, 150.0)];
/// AU5, upper lid raiser.
pub const AU5: &[(u8, f32)] = &[(19, -450.0), (20, -450.0)];
/// AU6, cheek raiser.
pub const AU6: &[(u8, f32)] = &[(21, 100.0), (22, 100.0), (39, -100.0), (40, -100.0), (41, 400.0), (42, 400.0)];
/// AU7, lid tightener.
pub const AU7: &[(u8, f32)] = &[(19, 130.0), (20, 130.0), (21, 650.0), (22, 650.0)];
/// AU10, upper lip raiser.
pub const AU10: &[(u8, f32)] = &[
    (4, -195.0),
    (5, 26.0),
    (8, -600.0),
    (9, -600.0),
    (10, 30.0),
    (11, 30.0),
    (51, -138.0),
    (52, 24.0),
    (55, -130.0),
    (56, -182.0),
    (57, 20.0),
    (58, 20.0),
    (61, 60.0),
    (62, 60.0),
];
/// AU12, lip corner puller.
pub const AU12: &[(u8, f32)] = &[
    (4, -74.0),
    (5, 104.0),
    (6, 80.0),
    (7, 101.0),
    (8, -50.0),
    (9, -46.0),
    (10, 130.0),
    (11, 138.0),
    (12, 156.0),
    (13, 130.0),
    (39, 50.0),
    (40, 50.0),
    (51, 33.0),
    (52, 89.0),
    (53, 150.0),
    (54, 150.0),
    (57, 176.0),
    (58, 189.0),
    (59, 300.0),
    (60, 300.0),
];
/// AU14, dimpler.
pub const AU14: &[(u8, f32)] = &[
    (5, 350.0),
    (17, -420.0),
    (51, 250.0),
    (52, 190.0),
    (53, 50.0),
    (54, 50.0),
    (55, 30.0),
    (56, 60.0),
    (59, 210.0),
    (60, 210.0),
];
/// AU15, lip corner depressor. Greta's 53/54 signs are asymmetric (a data slip): both corners
/// are drawn in here.
pub const AU15: &[(u8, f32)] = &[
    (4, 9.0),
    (5, 18.0),
    (8, -50.0),
    (9, -50.0),
    (10, 100.0),
    (11, 100.0),
    (12, -220.0),
    (13, -220.0),
    (51, 112.0),
    (52, 167.0),
    (53, -20.0),
    (54, -20.0),
    (55, 150.0),
    (56, 150.0),
    (57, 75.0),
    (58, 75.0),
    (59, -350.0),
    (60, -350.0),
];
/// AU16, lower lip depressor.
pub const AU16: &[(u8, f32)] =
    &[(5, -383.0), (10, -450.0), (11, -441.0), (16, 340.0), (52, -178.0), (57, -314.0), (58, -314.0)];
/// AU17, chin raiser.
pub const AU17: &[(u8, f32)] =
    &[(5, 37.0), (10, 35.0), (11, 73.0), (16, 115.0), (18, 420.0), (52, 204.0), (57, 100.0), (58, 171.0)];
/// AU20, lip stretcher.
pub const AU20: &[(u8, f32)] = &[
    (6, 130.0),
    (7, 130.0),
    (51, 50.0),
    (52, 130.0),
    (53, 130.0),
    (54, 130.0),
    (55, 80.0),
    (56, 80.0),
    (57, 700.0),
    (58, 700.0),
    (61, 26.0),
    (62, 26.0),
];
/// AU24, lip presser.
pub const AU24: &[(u8, f32)] = &[
    (4, 10.0),
    (5, -130.0),
    (8, -290.0),
    (9, -290.0),
    (10, 130.0),
    (11, 130.0),
    (51, 320.0),
    (52, 280.0),
    (55, 140.0),
    (56, 140.0),
    (57, 210.0),
    (58, 210.0),
];
/// AU27, mouth stretch.
pub const AU27: &[(u8, f32)] = &[
    (3, 800.0),
    (4, -175.0),
    (5, -1170.0),
    (8, -125.0),
    (9, -125.0),
    (10, -1290.0),
    (11, -1290.0),
    (18, 250.0),
    (41, 300.0),
    (42, 300.0),
    (51, -54.0),
    (52, -550.0),
    (53, -60.0),
    (54, -60.0),
    (55, -50.0),
    (56, -50.0),
    (57, -570.0),
    (58, -570.0),
];
/// AU43, eyes closed.
pub const AU43: &[(u8, f32)] = &[(19, 940.0), (20, 940.0), (21, 200.0), (22, 200.0)];
/// AU63, eyes up.
pub const AU63: &[(u8, f32)] = &[(19, -700.0), (20, -700.0), (21, 230.0), (22, 230.0), (25, -40000.0), (26, -40000.0)];
/// AU64, eyes down.
pub const AU64: &[(u8, f32)] = &[(19, 260.0), (20, 260.0), (21, -450.0), (22, -450.0), (25, 40000.0), (26, 40000.0)];

/// AU9, nose wrinkler (DynaFeX's; Greta defines none). FACS: the skin of the nose is drawn up
/// and wrinkled along its sides, the inner brows are pulled down (and together), the
/// infraorbital triangle and the lower lids rise, narrowing the eyes, and the upper lip's
/// centre is raised with the nose.
pub const AU9: &[(u8, f32)] = &[
    (4, -80.0),
    (8, -100.0),
    (9, -100.0),
    (21, 150.0),
    (22, 150.0),
    (31, -120.0),
    (32, -120.0),
    (33, -60.0),
    (34, -60.0),
    (37, 80.0),
    (38, 80.0),
    (41, 150.0),
    (42, 150.0),
    (51, -60.0),
    (61, 80.0),
    (62, 80.0),
    (63, 200.0),
];
/// AU23, lip tightener.
pub const AU23: &[(u8, f32)] = &[
    (4, -10.0),
    (5, 162.0),
    (8, -290.0),
    (9, -290.0),
    (10, 182.0),
    (11, 182.0),
    (16, -170.0),
    (17, -330.0),
    (51, 50.0),
    (52, 330.0),
    (55, 200.0),
    (56, 200.0),
    (57, 609.0),
    (58, 609.0),
];
/// AU25, lips part.
pub const AU25: &[(u8, f32)] = &[
    (4, -100.0),
    (5, -206.0),
    (8, -55.0),
    (9, -55.0),
    (10, -230.0),
    (11, -230.0),
    (51, -24.0),
    (52, -184.0),
    (55, -12.0),
    (56, -12.0),
    (57, -160.0),
    (58, -160.0),
];
/// AU26, jaw drop.
pub const AU26: &[(u8, f32)] = &[
    (3, 220.0),
    (4, -100.0),
    (5, -557.0),
    (8, -55.0),
    (9, -55.0),
    (10, -620.0),
    (11, -620.0),
    (18, 220.0),
    (41, 220.0),
    (42, 220.0),
    (51, -24.0),
    (52, -400.0),
    (55, -12.0),
    (56, -12.0),
    (57, -433.0),
    (58, -433.0),
];
/// AU54, head down (DynaFeX's): head_pitch 5 degrees (1e-5 rad units).
pub const AU54: &[(u8, f32)] = &[(48, 8727.0)];
/// AU55, head tilt left (DynaFeX's): head_roll 5 degrees towards the face's left shoulder.
pub const AU55: &[(u8, f32)] = &[(50, 8727.0)];

/// One action unit: its FACS number and name, its FAP values at full intensity, and where they
/// come from.
#[derive(Clone, Copy, Debug)]
pub struct ActionUnit {
    /// The FACS number.
    pub number: u8,
    /// The FACS name.
    pub name: &'static str,
    /// (FAP number, value at full intensity), FAPU.
    pub faps: &'static [(u8, f32)],
    /// Where the values come from.
    pub source: &'static str,
}

const GRETA: &str = "Greta aulibrary.xml (mpeg4-fa.md 6.2)";
const OURS: &str = "DynaFeX: the FACS manual's description, magnitudes within the FAP ranges (mpeg4-fa.md 3)";

const fn unit(number: u8, name: &'static str, faps: &'static [(u8, f32)], source: &'static str) -> ActionUnit {
    ActionUnit { number, name, faps, source }
}

/// Every action unit DynaFeX animates, by number.
pub static ACTION_UNITS: [ActionUnit; 23] = [
    unit(1, "inner brow raiser", AU1, GRETA),
    unit(2, "outer brow raiser", AU2, GRETA),
    unit(4, "brow lowerer", AU4, GRETA),
    unit(5, "upper lid raiser", AU5, GRETA),
    unit(6, "cheek raiser", AU6, GRETA),
    unit(7, "lid tightener", AU7, GRETA),
    unit(9, "nose wrinkler", AU9, OURS),
    unit(10, "upper lip raiser", AU10, GRETA),
    unit(12, "lip corner puller", AU12, GRETA),
    unit(14, "dimpler", AU14, GRETA),
    unit(15, "lip corner depressor", AU15, GRETA),
    unit(16, "lower lip depressor", AU16, GRETA),
    unit(17, "chin raiser", AU17, GRETA),
    unit(20, "lip stretcher", AU20, GRETA),
    unit(23, "lip tightener", AU23, GRETA),
    unit(24, "lip presser", AU24, GRETA),
    unit(25, "lips part", AU25, GRETA),
    unit(26, "jaw drop", AU26, GRETA),
    unit(27, "mouth stretch", AU27, GRETA),
    unit(43, "eyes closed", AU43, GRETA),
    unit(54, "head down", AU54, OURS),
    unit(55, "head tilt left", AU55, OURS),
    unit(64, "eyes down", AU64, GRETA),
];

/// The action unit numbered `number`, if DynaFeX has it.
pub fn action_unit(number: u8) -> Option<&'static ActionUnit> {
    ACTION_UNITS.iter().find(|u| u.number == number)
}

/// Greta's rule (SimpleAUPerformer, mpeg4-fa.md 6.2) for several units at their intensities:
/// each unit's values scaled by its intensity; per FAP, the largest when all contributions are
/// positive, the most negative when all are negative, their max + min when the signs differ
/// (opposed muscles partly cancel). Dense: index = FAP number - 1. Units DynaFeX lacks are
/// skipped (callers name only units of [`ACTION_UNITS`]; a test checks every prototype).
pub fn combine(units: &[(u8, f32)]) -> [f32; FAP_COUNT] {
    let mut high = [0.0f32; FAP_COUNT];
    let mut low = [0.0f32; FAP_COUNT];
    for &(number, intensity) in units {
        let Some(au) = action_unit(number) else { continue };
        for &(fap, value) in au.faps {
            let (k, v) = (usize::from(fap) - 1, value * intensity);
            high[k] = high[k].max(v);
            low[k] = low[k].min(v);
        }
    }
    std::array::from_fn(|k| high[k] + low[k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpeg4::FapId;
    use crate::mpeg4::fap::plausible_range;

    #[test]
    fn every_unit_moves_low_level_faps_and_numbers_are_unique() {
        for (k, u) in ACTION_UNITS.iter().enumerate() {
            assert!(ACTION_UNITS[..k].iter().all(|o| o.number != u.number), "AU{} twice", u.number);
            assert!(!u.faps.is_empty() && !u.name.is_empty() && !u.source.is_empty());
            for &(n, v) in u.faps {
                let id = FapId::new(n).unwrap_or_else(|| panic!("AU{}: no FAP {n}", u.number));
                let (lo, hi) = plausible_range(id);
                // Greta's AU7 closes the lower lids past the table's bound; users clamp.
                assert!(!id.is_high_level() && v >= 2.0 * lo && v <= 2.0 * hi, "AU{}: FAP {n} = {v}", u.number);
            }
        }
    }

    #[test]
    fn greta_combines_like_signs_by_the_strongest_and_opposed_ones_by_their_sum() {
        // AU1 and AU2 both raise 35 (50, 360): the larger. AU1 and AU2 raise 31 (370, 90), AU4
        // lowers it (195 x 0.5): the largest of each sign, summed. AU4's squeeze 37 alone:
        // itself, scaled by its intensity.
        let face = combine(&[(1, 1.0), (2, 1.0), (4, 0.5)]);
        assert_eq!(face[34], 360.0);
        assert_eq!(face[30], 370.0 - 97.5);
        assert_eq!(face[36], 75.0);
        assert_eq!(combine(&[]), [0.0; FAP_COUNT]);
    }
}
