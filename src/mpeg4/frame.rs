//! `FapFrame`, the unit every later stage consumes: 68 FAP values in FAPU plus a mask saying
//! which FAPs take part in the frame. Owns the frame and mask types and nothing about how values
//! are produced.

use super::fap::{FAP_COUNT, FapId, MOUTH_FAPS};

/// A set of FAPs, one bit per FAP (bit 0 = FAP 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct FapMask(u128);

impl FapMask {
    /// No FAP.
    pub const NONE: FapMask = FapMask(0);
    /// All 68 FAPs.
    pub const ALL: FapMask = FapMask((1u128 << FAP_COUNT) - 1);
    /// The 26 mouth FAPs, computed once at compile time.
    pub const MOUTH: FapMask = FapMask::mouth();

    /// The 26 mouth FAPs (groups 2 and 8).
    pub const fn mouth() -> FapMask {
        let mut bits = 0u128;
        let mut i = 0;
        while i < MOUTH_FAPS.len() {
            bits |= 1u128 << (MOUTH_FAPS[i] - 1);
            i += 1;
        }
        FapMask(bits)
    }

    /// Whether `fap` is in the set.
    pub const fn contains(self, fap: FapId) -> bool {
        self.0 & (1u128 << fap.index()) != 0
    }

    /// Whether the FAP at 0-based `index` is in the set.
    pub const fn contains_index(self, index: usize) -> bool {
        index < FAP_COUNT && self.0 & (1u128 << index) != 0
    }

    /// Adds or removes one FAP.
    pub fn set(&mut self, fap: FapId, on: bool) {
        if on {
            self.0 |= 1u128 << fap.index();
        } else {
            self.0 &= !(1u128 << fap.index());
        }
    }

    /// The set with `fap` added.
    pub const fn with(self, fap: FapId) -> FapMask {
        FapMask(self.0 | (1u128 << fap.index()))
    }

    /// The set with `fap` removed.
    pub const fn without(self, fap: FapId) -> FapMask {
        FapMask(self.0 & !(1u128 << fap.index()))
    }

    /// Union.
    pub const fn union(self, other: FapMask) -> FapMask {
        FapMask(self.0 | other.0)
    }

    /// Intersection.
    pub const fn intersection(self, other: FapMask) -> FapMask {
        FapMask(self.0 & other.0)
    }

    /// Complement within the 68 FAPs.
    pub const fn complement(self) -> FapMask {
        FapMask(!self.0 & FapMask::ALL.0)
    }

    /// Number of FAPs in the set.
    pub const fn count(self) -> u32 {
        self.0.count_ones()
    }

    /// The FAPs in the set, in order.
    pub fn iter(self) -> impl Iterator<Item = FapId> {
        FapId::all().filter(move |f| self.contains(*f))
    }

    /// The mask as 68 flags, index = FAP number - 1.
    pub fn to_flags(self) -> [bool; FAP_COUNT] {
        let mut bits = self.0;
        let mut flags = [false; FAP_COUNT];
        for f in &mut flags {
            *f = bits & 1 != 0;
            bits >>= 1;
        }
        flags
    }

    /// A mask from 68 flags.
    pub fn from_flags(flags: &[bool; FAP_COUNT]) -> FapMask {
        let mut bits = 0u128;
        for (i, on) in flags.iter().enumerate() {
            if *on {
                bits |= 1u128 << i;
            }
        }
        FapMask(bits)
    }
}

/// One frame of facial animation: 68 FAP values in FAPU (AU for angles) and the mask of the FAPs
/// that take part. Values of FAPs outside the mask are 0. FAPs 1 and 2 carry 0 here: the
/// high-level fields of a `.fap` file live in `fap_file::FapRecord`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FapFrame {
    /// Value per FAP, index = FAP number - 1.
    pub values: [f32; FAP_COUNT],
    /// Which FAPs take part.
    pub mask: FapMask,
}

impl Default for FapFrame {
    fn default() -> Self {
        FapFrame::NEUTRAL
    }
}

impl FapFrame {
    /// The neutral face with nothing masked in.
    pub const NEUTRAL: FapFrame = FapFrame { values: [0.0; FAP_COUNT], mask: FapMask::NONE };

    /// The value of one FAP (0 when not masked in).
    pub fn value(&self, fap: FapId) -> f32 {
        self.values[fap.index()]
    }

    /// Sets one FAP and masks it in.
    pub fn set(&mut self, fap: FapId, value: f32) {
        self.values[fap.index()] = value;
        self.mask.set(fap, true);
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.values.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mouth_mask_has_26_faps_and_complement_has_42() {
        assert_eq!(FapMask::mouth().count(), 26);
        assert_eq!(FapMask::mouth().complement().count(), 42);
        assert_eq!(FapMask::ALL.count(), 68);
    }

    #[test]
    fn set_and_flags_round_trip() {
        let mut m = FapMask::NONE;
        m.set(FapId::new(3).unwrap(), true);
        m.set(FapId::new(68).unwrap(), true);
        assert_eq!(FapMask::from_flags(&m.to_flags()), m);
        assert_eq!(m.iter().map(FapId::number).collect::<Vec<_>>(), vec![3, 68]);
        m.set(FapId::new(3).unwrap(), false);
        assert_eq!(m.count(), 1);
    }
}
