//! Names for points of H (paper Tables 1 and 2, extended to three and four axes) and the reverse,
//! names to vectors.
//!
//! Intensity bands for a continuous axis value a (documented in README and ARCHITECTURE):
//! `|a| < 0.1` is treated as absent; `0.1 <= |a| < 0.7` is the attenuation (serenity ...);
//! `0.7 <= |a| <= 1.3` is the basic emotion (joy ...); `|a| > 1.3` is the extrapolation
//! (ecstasy ...). Names parse to the band's canonical value: 0.5, 1.0 and 1.5.
//!
//! Two axes give Table 2's derived name, qualified "mild" or "intense" by the band of the mean of
//! the two magnitudes. The paper leaves joy + surprise "absent"; we use Plutchik's own dyad name,
//! "delight". Three or four axes: the dominant pair (the two largest magnitudes) names the
//! emotion and the others follow as "with a hint of X" (attenuated), "with X" (basic) or
//! "with strong X" (extrapolated), joined by "and".

use super::vector::{Axis, EmotionError, EmotionVector, Family};
use std::fmt;

/// Below this magnitude an axis is absent from a name.
pub const ABSENT_BELOW: f32 = 0.1;
/// From this magnitude an axis is the basic emotion.
pub const BASIC_FROM: f32 = 0.7;
/// Above this magnitude an axis is extrapolated.
pub const EXTRAPOLATED_ABOVE: f32 = 1.3;

/// The three intensity levels of Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Band {
    /// |a| < 1: serenity, annoyance ...
    Attenuated,
    /// |a| = 1: joy, anger ...
    Basic,
    /// |a| > 1: ecstasy, rage ...
    Extrapolated,
}

impl Band {
    /// The band of a magnitude, `None` when absent.
    pub fn of(magnitude: f32) -> Option<Band> {
        let m = magnitude.abs();
        if m < ABSENT_BELOW {
            None
        } else if m < BASIC_FROM {
            Some(Band::Attenuated)
        } else if m <= EXTRAPOLATED_ABOVE {
            Some(Band::Basic)
        } else {
            Some(Band::Extrapolated)
        }
    }

    /// The value a name in this band parses to.
    pub fn canonical(self) -> f32 {
        match self {
            Band::Attenuated => 0.5,
            Band::Basic => 1.0,
            Band::Extrapolated => 1.5,
        }
    }
}

/// Table 1: (family, attenuation, basic, extrapolation).
pub static TABLE1: [(Family, &str, &str, &str); 8] = [
    (Family::Joy, "serenity", "joy", "ecstasy"),
    (Family::Anger, "annoyance", "anger", "rage"),
    (Family::Trust, "acceptance", "trust", "admiration"),
    (Family::Surprise, "distraction", "surprise", "amazement"),
    (Family::Sadness, "pensiveness", "sadness", "grief"),
    (Family::Fear, "apprehension", "fear", "terror"),
    (Family::Disgust, "boredom", "disgust", "loathing"),
    (Family::Anticipation, "interest", "anticipation", "vigilance"),
];

/// Table 2: the 24 derived emotions of the six planes. The paper's "absent" (joy + surprise)
/// is filled with Plutchik's dyad name "delight".
pub static TABLE2: [(Family, Family, &str); 24] = [
    (Family::Joy, Family::Fear, "thrill"),
    (Family::Joy, Family::Anger, "negative pride"),
    (Family::Sadness, Family::Fear, "despair"),
    (Family::Sadness, Family::Anger, "envy"),
    (Family::Joy, Family::Trust, "love"),
    (Family::Joy, Family::Disgust, "morbidness"),
    (Family::Sadness, Family::Trust, "sentimentalism"),
    (Family::Sadness, Family::Disgust, "remorse"),
    (Family::Joy, Family::Anticipation, "optimism"),
    (Family::Joy, Family::Surprise, "delight"),
    (Family::Sadness, Family::Anticipation, "pessimism"),
    (Family::Sadness, Family::Surprise, "disappointment"),
    (Family::Fear, Family::Trust, "submission"),
    (Family::Fear, Family::Disgust, "distress"),
    (Family::Anger, Family::Trust, "dominance"),
    (Family::Anger, Family::Disgust, "contempt"),
    (Family::Fear, Family::Anticipation, "anxiety"),
    (Family::Fear, Family::Surprise, "awe"),
    (Family::Anger, Family::Anticipation, "aggression"),
    (Family::Anger, Family::Surprise, "outrage"),
    (Family::Trust, Family::Anticipation, "positive pride"),
    (Family::Trust, Family::Surprise, "curiosity"),
    (Family::Disgust, Family::Anticipation, "cynicism"),
    (Family::Disgust, Family::Surprise, "defeat"),
];

/// The Table 1 name of a family at a band.
pub fn table1_name(family: Family, band: Band) -> &'static str {
    let row = TABLE1.iter().find(|r| r.0 == family).unwrap_or(&TABLE1[0]);
    match band {
        Band::Attenuated => row.1,
        Band::Basic => row.2,
        Band::Extrapolated => row.3,
    }
}

/// The Table 2 name of two non-opposed families (in either order).
pub fn derived_name(a: Family, b: Family) -> Option<&'static str> {
    TABLE2.iter().find(|(i, j, _)| (*i == a && *j == b) || (*i == b && *j == a)).map(|r| r.2)
}

/// One non-absent axis of a vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Component {
    /// The family (axis and side).
    pub family: Family,
    /// |a|.
    pub magnitude: f32,
    /// Its band.
    pub band: Band,
}

/// A structured name: what the UI shows and what `Display` writes as text.
#[derive(Clone, Debug, PartialEq)]
pub struct EmotionName {
    /// The named part: none (neutral), one component, or the dominant pair.
    pub primary: Vec<Component>,
    /// The remaining components, strongest first.
    pub rest: Vec<Component>,
}

impl EmotionName {
    /// The headline word(s) without the rest: "serenity", "mild love", "neutral".
    pub fn primary_text(&self) -> String {
        match self.primary.as_slice() {
            [] => "neutral".to_string(),
            [c] => table1_name(c.family, c.band).to_string(),
            [a, b] => {
                let name = derived_name(a.family, b.family).unwrap_or("mixed");
                match Band::of((a.magnitude + b.magnitude) / 2.0) {
                    Some(Band::Attenuated) => format!("mild {name}"),
                    Some(Band::Extrapolated) => format!("intense {name}"),
                    _ => name.to_string(),
                }
            }
            _ => "mixed".to_string(),
        }
    }
}

impl fmt::Display for EmotionName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.primary_text())?;
        for (i, c) in self.rest.iter().enumerate() {
            f.write_str(if i == 0 { " with " } else { " and " })?;
            match c.band {
                Band::Attenuated => write!(f, "a hint of {}", c.family.name())?,
                Band::Basic => f.write_str(c.family.name())?,
                Band::Extrapolated => write!(f, "strong {}", c.family.name())?,
            }
        }
        Ok(())
    }
}

/// Names any vector of H.
pub fn name_of(v: EmotionVector) -> EmotionName {
    let mut comps: Vec<Component> = Axis::ALL
        .into_iter()
        .filter_map(|axis| {
            let a = v.get(axis);
            Band::of(a).map(|band| Component { family: axis.family(a > 0.0), magnitude: a.abs(), band })
        })
        .collect();
    // Strongest first; ties keep axis order (sort is stable).
    comps.sort_by(|p, q| q.magnitude.total_cmp(&p.magnitude));
    let split = comps.len().min(2);
    let rest = comps.split_off(split);
    EmotionName { primary: comps, rest }
}

fn family_by_basic_name(word: &str) -> Option<Family> {
    Family::ALL.into_iter().find(|f| f.name() == word)
}

/// Parses a headline ("serenity", "love", "mild love", "intense awe", "neutral") into components.
fn parse_primary(text: &str) -> Option<Vec<(Family, f32)>> {
    if text == "neutral" || text == "none" {
        return Some(Vec::new());
    }
    for (family, att, basic, ext) in TABLE1 {
        for (name, band) in [(att, Band::Attenuated), (basic, Band::Basic), (ext, Band::Extrapolated)] {
            if text == name {
                return Some(vec![(family, band.canonical())]);
            }
        }
    }
    let (band, derived) = if let Some(rest) = text.strip_prefix("mild ") {
        (Band::Attenuated, rest)
    } else if let Some(rest) = text.strip_prefix("intense ") {
        (Band::Extrapolated, rest)
    } else {
        (Band::Basic, text)
    };
    TABLE2.iter().find(|r| r.2 == derived).map(|(a, b, _)| vec![(*a, band.canonical()), (*b, band.canonical())])
}

/// Parses "a hint of surprise", "surprise", "strong surprise" or a Table 1 name ("serenity").
fn parse_rest(text: &str) -> Option<(Family, f32)> {
    if let Some(w) = text.strip_prefix("a hint of ") {
        return family_by_basic_name(w).map(|f| (f, Band::Attenuated.canonical()));
    }
    if let Some(w) = text.strip_prefix("strong ") {
        return family_by_basic_name(w).map(|f| (f, Band::Extrapolated.canonical()));
    }
    match parse_primary(text)?.as_slice() {
        [one] => Some(*one),
        _ => None,
    }
}

/// Parses any name this module writes (and Table 1/2 names in any case and spacing) to a vector.
/// Canonical intensities: attenuated 0.5, basic 1.0, extrapolated 1.5. The result is not checked
/// against a hypercube bound: do that with [`super::Hypercube::vector`].
pub fn parse_name(name: &str) -> Result<EmotionVector, EmotionError> {
    let norm = name.split_whitespace().collect::<Vec<_>>().join(" ").to_lowercase().replace(['_', '-'], " ");
    let unknown = || EmotionError::UnknownName(name.trim().to_string());
    let (head, tail) = match norm.split_once(" with ") {
        Some((h, t)) => (h.to_string(), Some(t.to_string())),
        None => (norm.clone(), None),
    };
    let mut parts = parse_primary(&head).ok_or_else(unknown)?;
    if let Some(tail) = tail {
        for piece in tail.split(" and ") {
            parts.push(parse_rest(piece.trim()).ok_or_else(unknown)?);
        }
    }
    let mut axes = [0.0f32; 4];
    let mut seen = [false; 4];
    for (family, magnitude) in parts {
        let i = family.axis() as usize;
        if seen[i] {
            return Err(EmotionError::AxisTwice { name: name.trim().to_string(), axis: family.axis().letter() });
        }
        seen[i] = true;
        axes[i] = family.sign() * magnitude;
    }
    Ok(EmotionVector(axes))
}

/// Every single name of Tables 1 and 2 with its qualifiers: 24 Table 1 names, 24 derived names
/// and their mild and intense forms, and "neutral".
pub fn all_names() -> Vec<String> {
    let mut out = vec!["neutral".to_string()];
    for (_, a, b, c) in TABLE1 {
        out.extend([a, b, c].map(String::from));
    }
    for (_, _, d) in TABLE2 {
        out.extend([format!("mild {d}"), d.to_string(), format!("intense {d}")]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(a: [f32; 4]) -> EmotionVector {
        EmotionVector(a)
    }

    #[test]
    fn one_axis_takes_its_table1_name_by_band() {
        assert_eq!(name_of(v([0.4, 0.0, 0.0, 0.0])).to_string(), "serenity");
        assert_eq!(name_of(v([0.0, -1.0, 0.0, 0.0])).to_string(), "fear");
        assert_eq!(name_of(v([0.0, 1.8, 0.0, 0.0])).to_string(), "rage");
        assert_eq!(name_of(v([0.05, 0.0, 0.0, 0.0])).to_string(), "neutral");
    }

    #[test]
    fn two_axes_take_the_derived_name_qualified_by_intensity() {
        assert_eq!(name_of(v([0.8, 0.0, 1.0, 0.0])).to_string(), "love");
        assert_eq!(name_of(v([0.3, 0.0, 0.4, 0.0])).to_string(), "mild love");
        assert_eq!(name_of(v([0.0, -1.6, 0.0, 1.5])).to_string(), "intense awe");
        assert_eq!(name_of(v([1.0, 0.0, 0.0, 1.0])).to_string(), "delight");
    }

    #[test]
    fn three_and_four_axes_name_the_dominant_pair_plus_the_rest() {
        assert_eq!(name_of(v([1.0, 0.0, 1.0, 0.4])).to_string(), "love with a hint of surprise");
        assert_eq!(name_of(v([0.9, -0.2, 1.0, 1.4])).to_string(), "curiosity with joy and a hint of fear");
        let n = name_of(v([1.0, 0.0, 1.0, 0.4]));
        assert_eq!(n.primary.len(), 2);
        assert_eq!(n.rest[0].family, Family::Surprise);
    }

    #[test]
    fn names_parse_to_canonical_vectors() {
        assert_eq!(parse_name("love").unwrap(), v([1.0, 0.0, 1.0, 0.0]));
        assert_eq!(parse_name("  Mild   Love ").unwrap(), v([0.5, 0.0, 0.5, 0.0]));
        assert_eq!(parse_name("ecstasy").unwrap(), v([1.5, 0.0, 0.0, 0.0]));
        assert_eq!(parse_name("love with a hint of surprise").unwrap(), v([1.0, 0.0, 1.0, 0.5]));
        assert_eq!(parse_name("negative_pride").unwrap(), v([1.0, 1.0, 0.0, 0.0]));
        assert!(matches!(parse_name("joy with serenity"), Err(EmotionError::AxisTwice { axis: 'x', .. })));
        assert!(matches!(parse_name("hunger"), Err(EmotionError::UnknownName(_))));
    }

    #[test]
    fn every_listed_name_round_trips_through_a_vector() {
        let names = all_names();
        assert_eq!(names.len(), 1 + 24 + 72);
        for n in names {
            let vector = parse_name(&n).unwrap();
            assert_eq!(name_of(vector).to_string(), n);
        }
    }
}
