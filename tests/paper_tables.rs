//! Every entry of the paper's Table 1 (basic emotions by intensity) and Table 2 (derived
//! emotions of the six planes), checked both ways: name -> vector and vector -> name. The tables
//! are restated here from the paper's text, independently of the library's own copy.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use dynafex::emotion::{EmotionVector, Hypercube, name_of, parse_name};

/// Paper Table 1: (axis index, sign, attenuation, basic, extrapolation).
const TABLE1: [(usize, f64, &str, &str, &str); 8] = [
    (0, 1.0, "serenity", "joy", "ecstasy"),
    (1, 1.0, "annoyance", "anger", "rage"),
    (2, 1.0, "acceptance", "trust", "admiration"),
    (3, 1.0, "distraction", "surprise", "amazement"),
    (0, -1.0, "pensiveness", "sadness", "grief"),
    (1, -1.0, "apprehension", "fear", "terror"),
    (2, -1.0, "boredom", "disgust", "loathing"),
    (3, -1.0, "interest", "anticipation", "vigilance"),
];

/// Paper Table 2: (basic i, basic j, derived). "absent" in the paper is joy + surprise.
const TABLE2: [(&str, &str, &str); 24] = [
    ("joy", "fear", "thrill"),
    ("joy", "anger", "negative pride"),
    ("sadness", "fear", "despair"),
    ("sadness", "anger", "envy"),
    ("joy", "trust", "love"),
    ("joy", "disgust", "morbidness"),
    ("sadness", "trust", "sentimentalism"),
    ("sadness", "disgust", "remorse"),
    ("joy", "anticipation", "optimism"),
    ("joy", "surprise", "absent"),
    ("sadness", "anticipation", "pessimism"),
    ("sadness", "surprise", "disappointment"),
    ("fear", "trust", "submission"),
    ("fear", "disgust", "distress"),
    ("anger", "trust", "dominance"),
    ("anger", "disgust", "contempt"),
    ("fear", "anticipation", "anxiety"),
    ("fear", "surprise", "awe"),
    ("anger", "anticipation", "aggression"),
    ("anger", "surprise", "outrage"),
    ("trust", "anticipation", "positive pride"),
    ("trust", "surprise", "curiosity"),
    ("disgust", "anticipation", "cynicism"),
    ("disgust", "surprise", "defeat"),
];

fn vector(a: [f64; 4]) -> EmotionVector {
    Hypercube::new(2.0).unwrap().vector(a).unwrap()
}

fn basic_vector(name: &str) -> [f64; 4] {
    let (axis, sign, ..) = TABLE1.iter().find(|r| r.3 == name).unwrap();
    let mut a = [0.0; 4];
    a[*axis] = *sign;
    a
}

#[test]
fn every_table1_entry_names_its_band_and_parses_back() {
    for (axis, sign, attenuated, basic, extrapolated) in TABLE1 {
        for (name, magnitude, samples) in
            [(attenuated, 0.5, [0.15, 0.4, 0.69]), (basic, 1.0, [0.7, 1.0, 1.3]), (extrapolated, 1.5, [1.31, 1.6, 2.0])]
        {
            for m in samples {
                let mut a = [0.0; 4];
                a[axis] = sign * m;
                assert_eq!(name_of(vector(a)).to_string(), name, "{a:?}");
            }
            let mut expected = [0.0f32; 4];
            expected[axis] = (sign * magnitude) as f32;
            assert_eq!(parse_name(name).unwrap().axes(), expected, "{name}");
        }
    }
}

#[test]
fn every_table2_entry_names_its_plane_sector_and_parses_back() {
    for (i, j, derived) in TABLE2 {
        let (vi, vj) = (basic_vector(i), basic_vector(j));
        let a: [f64; 4] = std::array::from_fn(|k| vi[k] + vj[k]);
        let name = name_of(vector(a)).to_string();
        let expected = if derived == "absent" { "delight" } else { derived };
        assert_eq!(name, expected, "{i} + {j}");
        assert_eq!(parse_name(expected).unwrap().axes(), a.map(|x| x as f32));
        // Attenuated and extrapolated pairs are qualified.
        let half = a.map(|x| x * 0.5);
        assert_eq!(name_of(vector(half)).to_string(), format!("mild {expected}"));
        let strong = a.map(|x| x * 1.6);
        assert_eq!(name_of(vector(strong)).to_string(), format!("intense {expected}"));
    }
}

#[test]
fn the_six_planes_each_have_four_sectors() {
    let mut planes = std::collections::BTreeMap::new();
    for (i, j, _) in TABLE2 {
        let (vi, vj) = (basic_vector(i), basic_vector(j));
        let axes: Vec<usize> = (0..4).filter(|k| vi[*k] != 0.0 || vj[*k] != 0.0).collect();
        *planes.entry(axes).or_insert(0) += 1;
    }
    assert_eq!(planes.len(), 6);
    assert!(planes.values().all(|n| *n == 4));
}
