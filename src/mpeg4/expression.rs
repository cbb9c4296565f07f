//! The six MPEG-4 expressions of FAP 2 (`expression_select` 1..=6, 0 = neutral) and their
//! textual definitions from the standard. Their low-level FAP shapes live in `synth::profiles`.

/// An MPEG-4 expression (`expression_select`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Expression {
    /// 0: no expression.
    Neutral = 0,
    /// 1.
    Joy,
    /// 2.
    Sadness,
    /// 3.
    Anger,
    /// 4.
    Fear,
    /// 5.
    Disgust,
    /// 6.
    Surprise,
}

impl Expression {
    /// All seven values in `expression_select` order.
    pub const ALL: [Expression; 7] = [
        Expression::Neutral,
        Expression::Joy,
        Expression::Sadness,
        Expression::Anger,
        Expression::Fear,
        Expression::Disgust,
        Expression::Surprise,
    ];

    /// From an `expression_select` value.
    pub fn from_number(n: u8) -> Option<Expression> {
        Expression::ALL.get(n as usize).copied()
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        ["neutral", "joy", "sadness", "anger", "fear", "disgust", "surprise"][self as usize]
    }

    /// The standard's textual description of the face.
    pub fn description(self) -> &'static str {
        match self {
            Expression::Neutral => "no expression",
            Expression::Joy => "brows relaxed; mouth open with the corners pulled back toward the ears",
            Expression::Sadness => "inner brows bent upward; eyes slightly closed; mouth relaxed",
            Expression::Anger => {
                "inner brows pulled down and together; eyes wide open; lips pressed together or opened to show the teeth"
            }
            Expression::Fear => "brows raised and pulled together; inner brows bent upward; eyes tense and alert",
            Expression::Disgust => "brows and eyelids relaxed; upper lip raised and curled, often asymmetrically",
            Expression::Surprise => "brows raised; upper lids wide open, lower lids relaxed; jaw opened",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_names_match_the_standard_order() {
        assert_eq!(Expression::from_number(3), Some(Expression::Anger));
        assert_eq!(Expression::from_number(7), None);
        assert_eq!(Expression::Surprise.name(), "surprise");
        assert!(Expression::ALL.iter().all(|e| !e.description().is_empty()));
    }
}
