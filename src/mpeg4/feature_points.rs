//! The 84 MPEG-4 feature points (FDP set): group.index ids and what each marks on the neutral
//! face. Owns the id type and the table; where a point lies on a mesh belongs to `face/`.

use std::fmt;
use std::str::FromStr;

/// Number of feature points in the standard set.
pub const FEATURE_POINT_COUNT: usize = 84;

/// A feature point id such as 2.1 (group 2, index 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FeaturePointId {
    /// Group 2..=11.
    pub group: u8,
    /// Index within the group, from 1.
    pub index: u8,
}

impl fmt::Display for FeaturePointId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.group, self.index)
    }
}

impl FromStr for FeaturePointId {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (g, i) = s.split_once('.').ok_or_else(|| format!("feature point '{s}' is not of the form group.index"))?;
        let id = FeaturePointId {
            group: g.parse().map_err(|_| format!("feature point '{s}': group '{g}' is not a number"))?,
            index: i.parse().map_err(|_| format!("feature point '{s}': index '{i}' is not a number"))?,
        };
        if FEATURE_POINTS.iter().any(|p| p.id == id) {
            Ok(id)
        } else {
            Err(format!("'{s}' is not one of the 84 MPEG-4 feature points"))
        }
    }
}

/// One row of the feature-point table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeaturePoint {
    /// The id.
    pub id: FeaturePointId,
    /// What it marks on the neutral face ("left" is the face's own left).
    pub description: &'static str,
}

const fn fp(group: u8, index: u8, description: &'static str) -> FeaturePoint {
    FeaturePoint { id: FeaturePointId { group, index }, description }
}

/// All 84 feature points, by group then index.
pub static FEATURE_POINTS: [FeaturePoint; FEATURE_POINT_COUNT] = [
    fp(2, 1, "bottom of the chin (jaw)"),
    fp(2, 2, "middle point of inner upper lip contour"),
    fp(2, 3, "middle point of inner lower lip contour"),
    fp(2, 4, "left corner of inner lip contour"),
    fp(2, 5, "right corner of inner lip contour"),
    fp(2, 6, "inner upper lip, midpoint between 2.2 and 2.4"),
    fp(2, 7, "inner upper lip, midpoint between 2.2 and 2.5"),
    fp(2, 8, "inner lower lip, midpoint between 2.3 and 2.4"),
    fp(2, 9, "inner lower lip, midpoint between 2.3 and 2.5"),
    fp(2, 10, "chin boss"),
    fp(2, 11, "chin left corner"),
    fp(2, 12, "chin right corner"),
    fp(2, 13, "left corner of jaw bone"),
    fp(2, 14, "right corner of jaw bone"),
    fp(3, 1, "centre of upper inner left eyelid"),
    fp(3, 2, "centre of upper inner right eyelid"),
    fp(3, 3, "centre of lower inner left eyelid"),
    fp(3, 4, "centre of lower inner right eyelid"),
    fp(3, 5, "centre of the pupil, left eye"),
    fp(3, 6, "centre of the pupil, right eye"),
    fp(3, 7, "left (outer) corner of left eye"),
    fp(3, 8, "left (inner) corner of right eye"),
    fp(3, 9, "centre of lower outer left eyelid"),
    fp(3, 10, "centre of lower outer right eyelid"),
    fp(3, 11, "right (inner) corner of left eye"),
    fp(3, 12, "right (outer) corner of right eye"),
    fp(3, 13, "centre of upper outer left eyelid"),
    fp(3, 14, "centre of upper outer right eyelid"),
    fp(4, 1, "right (inner) corner of left eyebrow"),
    fp(4, 2, "left (inner) corner of right eyebrow"),
    fp(4, 3, "uppermost point of the left eyebrow"),
    fp(4, 4, "uppermost point of the right eyebrow"),
    fp(4, 5, "left (outer) corner of left eyebrow"),
    fp(4, 6, "right (outer) corner of right eyebrow"),
    fp(5, 1, "centre of the left cheek"),
    fp(5, 2, "centre of the right cheek"),
    fp(5, 3, "left cheek bone"),
    fp(5, 4, "right cheek bone"),
    fp(6, 1, "tip of the tongue"),
    fp(6, 2, "centre of the tongue body"),
    fp(6, 3, "left border of the tongue"),
    fp(6, 4, "right border of the tongue"),
    fp(7, 1, "top of spine, centre of head rotation"),
    fp(8, 1, "middle point of outer upper lip contour"),
    fp(8, 2, "middle point of outer lower lip contour"),
    fp(8, 3, "left corner of outer lip contour"),
    fp(8, 4, "right corner of outer lip contour"),
    fp(8, 5, "outer upper lip, midpoint between 8.3 and 8.1"),
    fp(8, 6, "outer upper lip, midpoint between 8.4 and 8.1"),
    fp(8, 7, "outer lower lip, midpoint between 8.3 and 8.2"),
    fp(8, 8, "outer lower lip, midpoint between 8.4 and 8.2"),
    fp(8, 9, "right high point of Cupid's bow"),
    fp(8, 10, "left high point of Cupid's bow"),
    fp(9, 1, "left nostril border"),
    fp(9, 2, "right nostril border"),
    fp(9, 3, "nose tip"),
    fp(9, 4, "bottom right edge of nose"),
    fp(9, 5, "bottom left edge of nose"),
    fp(9, 6, "right upper edge of nose bone"),
    fp(9, 7, "left upper edge of nose bone"),
    fp(9, 8, "top of the upper teeth"),
    fp(9, 9, "bottom of the lower teeth"),
    fp(9, 10, "bottom of the upper teeth"),
    fp(9, 11, "top of the lower teeth"),
    fp(9, 12, "middle lower edge of nose bone (nose bump)"),
    fp(9, 13, "left lower edge of nose bone"),
    fp(9, 14, "right lower edge of nose bone"),
    fp(9, 15, "bottom middle edge of nose"),
    fp(10, 1, "top of left ear"),
    fp(10, 2, "top of right ear"),
    fp(10, 3, "back of left ear"),
    fp(10, 4, "back of right ear"),
    fp(10, 5, "bottom of left ear lobe"),
    fp(10, 6, "bottom of right ear lobe"),
    fp(10, 7, "lower contact point between left lobe and face"),
    fp(10, 8, "lower contact point between right lobe and face"),
    fp(10, 9, "upper contact point between left ear and face"),
    fp(10, 10, "upper contact point between right ear and face"),
    fp(11, 1, "middle border between hair and forehead"),
    fp(11, 2, "right border between hair and forehead"),
    fp(11, 3, "left border between hair and forehead"),
    fp(11, 4, "top of skull"),
    fp(11, 5, "hair thickness over 11.4"),
    fp(11, 6, "back of skull"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_84_points_with_the_standard_group_sizes() {
        let sizes: Vec<usize> = (2..=11).map(|g| FEATURE_POINTS.iter().filter(|p| p.id.group == g).count()).collect();
        assert_eq!(sizes, vec![14, 14, 6, 4, 4, 1, 10, 15, 10, 6]);
    }

    #[test]
    fn ids_parse_and_print() {
        let id: FeaturePointId = "9.15".parse().unwrap();
        assert_eq!(id, FeaturePointId { group: 9, index: 15 });
        assert_eq!(id.to_string(), "9.15");
        assert!("9.16".parse::<FeaturePointId>().is_err());
        assert!("x".parse::<FeaturePointId>().is_err());
    }

    #[test]
    fn every_fap_names_real_feature_points() {
        for f in crate::mpeg4::FapId::all().filter(|f| !f.is_high_level()) {
            for p in f.info().feature_point.split_whitespace() {
                assert!(p.parse::<FeaturePointId>().is_ok(), "{f} names {p}");
            }
        }
    }
}
