//! The 68 MPEG-4 facial animation parameters (ISO/IEC 14496-2 FBA) as data: number, name, unit,
//! group, direction of a positive value, uni/bidirectionality, the feature point each one moves and
//! a plausible range. Owns nothing else; the numbers come from `shared/reference/mpeg4-fa.md` §3.

use super::fapu::Fapu;

/// Number of FAPs in a frame (FAP 1 ... FAP 68).
pub const FAP_COUNT: usize = 68;

/// A FAP number, 1-based as in the standard. `FapId::new(3)` is `open_jaw`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FapId(u8);

impl FapId {
    /// FAP 1, the high-level viseme parameter.
    pub const VISEME: FapId = FapId(1);
    /// FAP 2, the high-level expression parameter.
    pub const EXPRESSION: FapId = FapId(2);

    /// A FAP by its 1-based number; `None` outside 1..=68.
    pub const fn new(number: u8) -> Option<FapId> {
        if number >= 1 && number as usize <= FAP_COUNT { Some(FapId(number)) } else { None }
    }

    /// A FAP from its 0-based index into a frame vector; `None` outside 0..68.
    pub const fn from_index(index: usize) -> Option<FapId> {
        if index < FAP_COUNT { Some(FapId(index as u8 + 1)) } else { None }
    }

    /// The 1-based number.
    pub const fn number(self) -> u8 {
        self.0
    }

    /// The 0-based index into a 68-entry frame vector.
    pub const fn index(self) -> usize {
        self.0 as usize - 1
    }

    /// The table row for this FAP.
    pub fn info(self) -> &'static FapInfo {
        &FAPS[self.index()]
    }

    /// Whether this is FAP 1 or FAP 2 (high-level parameters).
    pub const fn is_high_level(self) -> bool {
        self.0 <= 2
    }

    /// Looks a FAP up by its standard name (`"open_jaw"`).
    pub fn from_name(name: &str) -> Option<FapId> {
        FAPS.iter().position(|f| f.name == name).and_then(FapId::from_index)
    }

    /// All 68 FAPs in order.
    pub fn all() -> impl Iterator<Item = FapId> {
        (1..=FAP_COUNT as u8).map(FapId)
    }
}

impl std::fmt::Display for FapId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FAP {} ({})", self.0, self.info().name)
    }
}

/// Whether only non-negative values are meaningful.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Directionality {
    /// Only values >= 0 are meaningful.
    Unidirectional,
    /// Both signs are meaningful.
    Bidirectional,
    /// FAP 1 and 2: not a displacement.
    HighLevel,
}

/// One row of the FAP table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FapInfo {
    /// 1-based FAP number.
    pub number: u8,
    /// Standard name (`open_jaw`).
    pub name: &'static str,
    /// Unit of the value; `None` for the high-level FAPs 1 and 2.
    pub unit: Option<Fapu>,
    /// Uni- or bidirectional.
    pub directionality: Directionality,
    /// What a positive value does, from the face's own point of view.
    pub positive_direction: &'static str,
    /// FAP group 1..=10.
    pub group: u8,
    /// The feature point(s) this FAP moves (`"2.1"`), empty for FAPs 1 and 2.
    pub feature_point: &'static str,
    /// Largest plausible magnitude, in the FAP's unit (the slider bound of Greta's editor, a
    /// clamp range for synthesis, not a normative limit). Unidirectional FAPs use 0..=max.
    pub max_magnitude: f32,
}

impl FapInfo {
    /// The feature point it moves (the first named), `None` for FAPs 1 and 2.
    pub fn feature_point_id(&self) -> Option<super::FeaturePointId> {
        self.feature_point.split_whitespace().next().and_then(|s| s.parse().ok())
    }
}

#[allow(clippy::too_many_arguments)] // one argument per table column
const fn row(
    number: u8,
    name: &'static str,
    unit: Option<Fapu>,
    directionality: Directionality,
    positive_direction: &'static str,
    group: u8,
    feature_point: &'static str,
    max_magnitude: f32,
) -> FapInfo {
    FapInfo { number, name, unit, directionality, positive_direction, group, feature_point, max_magnitude }
}

use Directionality::{Bidirectional as B, HighLevel as H, Unidirectional as U};
use Fapu::{Au, Ens, Es, Irisd, Mns, Mw};

/// The 68 FAPs, index = number - 1.
pub static FAPS: [FapInfo; FAP_COUNT] = [
    row(1, "viseme", None, H, "-", 1, "", 0.0),
    row(2, "expression", None, H, "-", 1, "", 0.0),
    row(3, "open_jaw", Some(Mns), U, "down", 2, "2.1", 1080.0),
    row(4, "lower_t_midlip", Some(Mns), B, "down", 2, "2.2", 600.0),
    row(5, "raise_b_midlip", Some(Mns), B, "up", 2, "2.3", 1860.0),
    row(6, "stretch_l_cornerlip", Some(Mw), B, "left", 2, "2.4", 600.0),
    row(7, "stretch_r_cornerlip", Some(Mw), B, "right", 2, "2.5", 600.0),
    row(8, "lower_t_lip_lm", Some(Mns), B, "down", 2, "2.6", 600.0),
    row(9, "lower_t_lip_rm", Some(Mns), B, "down", 2, "2.7", 600.0),
    row(10, "raise_b_lip_lm", Some(Mns), B, "up", 2, "2.8", 1860.0),
    row(11, "raise_b_lip_rm", Some(Mns), B, "up", 2, "2.9", 1860.0),
    row(12, "raise_l_cornerlip", Some(Mns), B, "up", 2, "2.4", 600.0),
    row(13, "raise_r_cornerlip", Some(Mns), B, "up", 2, "2.5", 600.0),
    row(14, "thrust_jaw", Some(Mns), U, "forward", 2, "2.1", 600.0),
    row(15, "shift_jaw", Some(Mw), B, "right", 2, "2.1", 1080.0),
    row(16, "push_b_lip", Some(Mns), B, "forward", 2, "2.3", 1080.0),
    row(17, "push_t_lip", Some(Mns), B, "forward", 2, "2.2", 1080.0),
    row(18, "depress_chin", Some(Mns), B, "up", 2, "2.10", 420.0),
    row(19, "close_t_l_eyelid", Some(Irisd), B, "down", 3, "3.1", 1080.0),
    row(20, "close_t_r_eyelid", Some(Irisd), B, "down", 3, "3.2", 1080.0),
    row(21, "close_b_l_eyelid", Some(Irisd), B, "up", 3, "3.3", 600.0),
    row(22, "close_b_r_eyelid", Some(Irisd), B, "up", 3, "3.4", 600.0),
    row(23, "yaw_l_eyeball", Some(Au), B, "left", 3, "3.5", 153600.0),
    row(24, "yaw_r_eyeball", Some(Au), B, "left", 3, "3.6", 153600.0),
    row(25, "pitch_l_eyeball", Some(Au), B, "down", 3, "3.5", 115200.0),
    row(26, "pitch_r_eyeball", Some(Au), B, "down", 3, "3.6", 115200.0),
    row(27, "thrust_l_eyeball", Some(Es), B, "forward", 3, "3.5", 600.0),
    row(28, "thrust_r_eyeball", Some(Es), B, "forward", 3, "3.6", 600.0),
    row(29, "dilate_l_pupil", Some(Irisd), B, "growing", 3, "3.5", 600.0),
    row(30, "dilate_r_pupil", Some(Irisd), B, "growing", 3, "3.6", 600.0),
    row(31, "raise_l_i_eyebrow", Some(Ens), B, "up", 4, "4.1", 900.0),
    row(32, "raise_r_i_eyebrow", Some(Ens), B, "up", 4, "4.2", 900.0),
    row(33, "raise_l_m_eyebrow", Some(Ens), B, "up", 4, "4.3", 900.0),
    row(34, "raise_r_m_eyebrow", Some(Ens), B, "up", 4, "4.4", 900.0),
    row(35, "raise_l_o_eyebrow", Some(Ens), B, "up", 4, "4.5", 900.0),
    row(36, "raise_r_o_eyebrow", Some(Ens), B, "up", 4, "4.6", 900.0),
    row(37, "squeeze_l_eyebrow", Some(Es), B, "right", 4, "4.1", 900.0),
    row(38, "squeeze_r_eyebrow", Some(Es), B, "left", 4, "4.2", 900.0),
    row(39, "puff_l_cheek", Some(Es), B, "left", 5, "5.1", 900.0),
    row(40, "puff_r_cheek", Some(Es), B, "right", 5, "5.2", 900.0),
    row(41, "lift_l_cheek", Some(Ens), U, "up", 5, "5.3", 900.0),
    row(42, "lift_r_cheek", Some(Ens), U, "up", 5, "5.4", 900.0),
    row(43, "shift_tongue_tip", Some(Mw), B, "right", 6, "6.1", 1080.0),
    row(44, "raise_tongue_tip", Some(Mns), B, "up", 6, "6.1", 1080.0),
    row(45, "thrust_tongue_tip", Some(Mw), B, "forward", 6, "6.1", 1080.0),
    row(46, "raise_tongue", Some(Mns), B, "up", 6, "6.2", 1080.0),
    row(47, "tongue_roll", Some(Au), U, "concave upward", 6, "6.3 6.4", 300.0),
    row(48, "head_pitch", Some(Au), B, "down", 7, "7.1", 1860.0 * 170.0),
    row(49, "head_yaw", Some(Au), B, "left", 7, "7.1", 1860.0 * 170.0),
    row(50, "head_roll", Some(Au), B, "right", 7, "7.1", 1860.0 * 170.0),
    row(51, "lower_t_midlip_o", Some(Mns), B, "down", 8, "8.1", 600.0),
    row(52, "raise_b_midlip_o", Some(Mns), B, "up", 8, "8.2", 1860.0),
    row(53, "stretch_l_cornerlip_o", Some(Mw), B, "left", 8, "8.3", 600.0),
    row(54, "stretch_r_cornerlip_o", Some(Mw), B, "right", 8, "8.4", 600.0),
    row(55, "lower_t_lip_lm_o", Some(Mns), B, "down", 8, "8.5", 600.0),
    row(56, "lower_t_lip_rm_o", Some(Mns), B, "down", 8, "8.6", 600.0),
    row(57, "raise_b_lip_lm_o", Some(Mns), B, "up", 8, "8.7", 1860.0),
    row(58, "raise_b_lip_rm_o", Some(Mns), B, "up", 8, "8.8", 1860.0),
    row(59, "raise_l_cornerlip_o", Some(Mns), B, "up", 8, "8.3", 600.0),
    row(60, "raise_r_cornerlip_o", Some(Mns), B, "up", 8, "8.4", 600.0),
    row(61, "stretch_l_nose", Some(Ens), B, "left", 9, "9.1", 540.0),
    row(62, "stretch_r_nose", Some(Ens), B, "right", 9, "9.2", 540.0),
    row(63, "raise_nose", Some(Ens), B, "up", 9, "9.3", 680.0),
    row(64, "bend_nose", Some(Ens), B, "right", 9, "9.3", 900.0),
    row(65, "raise_l_ear", Some(Ens), B, "up", 10, "10.1", 900.0),
    row(66, "raise_r_ear", Some(Ens), B, "up", 10, "10.2", 900.0),
    row(67, "pull_l_ear", Some(Ens), B, "left", 10, "10.3", 900.0),
    row(68, "pull_r_ear", Some(Ens), B, "right", 10, "10.4", 900.0),
];

/// The 26 FAPs of the mouth region (groups 2 and 8) that visemes drive, in FAP order.
pub const MOUTH_FAPS: [u8; 26] =
    [3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60];

/// Whether a FAP is one of the 26 mouth FAPs.
pub fn is_mouth_fap(fap: FapId) -> bool {
    let g = fap.info().group;
    g == 2 || g == 8
}

/// The inclusive range of plausible values of a FAP (clamp bounds for synthesis).
pub fn plausible_range(fap: FapId) -> (f32, f32) {
    let info = fap.info();
    match info.directionality {
        Directionality::Unidirectional => (0.0, info.max_magnitude),
        Directionality::Bidirectional => (-info.max_magnitude, info.max_magnitude),
        Directionality::HighLevel => (0.0, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_numbered_in_order_with_ten_groups() {
        for (i, f) in FAPS.iter().enumerate() {
            assert_eq!(f.number as usize, i + 1);
        }
        let counts: Vec<usize> = (1..=10).map(|g| FAPS.iter().filter(|f| f.group == g).count()).collect();
        assert_eq!(counts, vec![2, 16, 12, 8, 4, 5, 3, 10, 4, 4]);
    }

    #[test]
    fn mouth_faps_are_groups_two_and_eight() {
        let from_groups: Vec<u8> = FapId::all().filter(|f| is_mouth_fap(*f)).map(FapId::number).collect();
        assert_eq!(from_groups, MOUTH_FAPS.to_vec());
    }

    #[test]
    fn names_look_up_both_ways() {
        for f in FapId::all() {
            assert_eq!(FapId::from_name(f.info().name), Some(f));
        }
        assert_eq!(FapId::from_name("open_jaw").map(FapId::number), Some(3));
        assert!(FapId::new(0).is_none() && FapId::new(69).is_none());
    }
}
