//! The two-stage FAP blend of paper section 7, exactly as stated, plus an optional continuous
//! variant.
//!
//! Stage 1 (emotion): no emotion vector -> neutral values, mask 0 for the 26 mouth FAPs and
//! FAP 1, 1 elsewhere; one vector -> the vector itself, mask 1 everywhere but FAP 1; two vectors
//! -> their mean, except FAP 1 and FAP 2 which are set to 0, with the one-vector mask. (More than
//! two vectors: the same mean, our extension.)
//!
//! Stage 2 (emotion x viseme): the viseme mask is 1 on the 26 mouth FAPs when a viseme vector is
//! given, else all 0. Per FAP i: MASK_vis = 0 -> MASK_emo * FAP_emo; MASK_vis != 0 and
//! MASK_emo = 0 -> MASK_vis * FAP_vis; both != 0 -> (1 - beta) MASK_emo FAP_emo + beta MASK_vis
//! FAP_vis. The output mask is the union of the two masks.
//!
//! The paper's rule jumps when an emotion appears (the mouth drops from the full viseme to
//! beta of it) and when speech starts or stops. `stage2_smooth` uses beta_eff = s (1 - (1 - beta)
//! e) with s the speech share of the coarticulation dominance and e = min(1, |u|_max / 0.25), and
//! the speech-only viseme shape: it equals the paper's rule in steady speech and is continuous.

use crate::mpeg4::fap::{FAP_COUNT, FapId};
use crate::mpeg4::frame::{FapFrame, FapMask};

/// Output of stage 1: the emotion FAPs (FAP_emo) and their mask (MASK_emo). Values outside the
/// mask are 0.
pub type EmotionStage = FapFrame;

/// The stage-1 mask when no emotion vector is given.
pub const NEUTRAL_EMOTION_MASK: FapMask = FapMask::MOUTH.complement().without(FapId::VISEME);

/// The stage-1 mask when one or more vectors are given.
pub const EMOTION_MASK: FapMask = FapMask::ALL.without(FapId::VISEME);

/// Stage 1 over 0, 1, 2 (or more) emotion FAP vectors, as the paper states it: the reference
/// the synthesiser's [`stage1_in_place`] (which combines the vectors as it goes) is tested
/// against.
#[cfg(test)]
pub(crate) fn stage1(vectors: &[&[f32; FAP_COUNT]]) -> EmotionStage {
    match vectors {
        [] => EmotionStage { values: [0.0; FAP_COUNT], mask: NEUTRAL_EMOTION_MASK },
        [one] => EmotionStage { values: **one, mask: EMOTION_MASK },
        many => {
            let n = many.len() as f32;
            let mut values = [0.0; FAP_COUNT];
            for v in many {
                for i in 0..FAP_COUNT {
                    values[i] += v[i] / n;
                }
            }
            values[FapId::VISEME.index()] = 0.0;
            values[FapId::EXPRESSION.index()] = 0.0;
            EmotionStage { values, mask: EMOTION_MASK }
        }
    }
}

/// Stage 1 in place for an emotion already combined into `out.values` (`present`) or for no
/// emotion (`!present`): sets the mask and FAPs 1 and 2 (or the neutral values). FAP 2 is set
/// to 0 for one vector too, where the paper keeps it: the same, since emotion profiles carry no
/// high-level FAPs.
#[inline]
pub fn stage1_in_place(present: bool, out: &mut EmotionStage) {
    if present {
        out.values[FapId::VISEME.index()] = 0.0;
        out.values[FapId::EXPRESSION.index()] = 0.0;
        out.mask = EMOTION_MASK;
    } else {
        out.values = [0.0; FAP_COUNT];
        out.mask = NEUTRAL_EMOTION_MASK;
    }
}

/// Stage 2, the paper's rule. `viseme` is a 68-FAP vector whose mouth FAPs carry the viseme.
pub fn stage2(emo: &EmotionStage, viseme: Option<&[f32; FAP_COUNT]>, beta: f32) -> FapFrame {
    let vis_mask = if viseme.is_some() { FapMask::MOUTH } else { FapMask::NONE };
    let emo_flags = emo.mask.to_flags();
    let vis_flags = vis_mask.to_flags();
    let zeros = [0.0f32; FAP_COUNT];
    let vis = viseme.unwrap_or(&zeros);
    let mut out = [0.0f32; FAP_COUNT];
    for i in 0..FAP_COUNT {
        let m_emo = if emo_flags[i] { 1.0 } else { 0.0 };
        let m_vis = if vis_flags[i] { 1.0 } else { 0.0 };
        out[i] = if m_vis == 0.0 {
            m_emo * emo.values[i]
        } else if m_emo == 0.0 {
            m_vis * vis[i]
        } else {
            (1.0 - beta) * m_emo * emo.values[i] + beta * m_vis * vis[i]
        };
    }
    FapFrame { values: out, mask: emo.mask.union(vis_mask) }
}

/// Stage 2, the continuous variant (module docs), in place: `frame` holds stage 1's output and
/// receives the result. `speech_shape` is in [`crate::mpeg4::MOUTH_FAPS`] order.
pub fn stage2_smooth_in_place(
    frame: &mut FapFrame,
    speech_shape: Option<(&[f32; 26], f32)>,
    beta: f32,
    emotion_strength: f32,
) {
    if let Some((shape, speech)) = speech_shape {
        blend_mouth(frame, shape, 1.0, speech, beta, emotion_strength);
    }
}

/// The mouth part of the continuous rule: mouth FAP k becomes (1 - b) emotion + b scale
/// shape[k], b = speech (1 - (1 - beta) e). `shape` holds at least the 26 mouth FAPs.
#[inline]
pub fn blend_mouth(frame: &mut FapFrame, shape: &[f32], scale: f32, speech: f32, beta: f32, emotion_strength: f32) {
    // Stage 1 leaves every value outside its mask at 0, so the emotion FAPs pass as they are.
    let e = (emotion_strength / 0.25).clamp(0.0, 1.0);
    let b = speech.clamp(0.0, 1.0) * (1.0 - (1.0 - beta) * e);
    let bs = b * scale;
    // The mouth FAPs are two runs, 3..=18 and 51..=60 (indices 2..18 and 50..60).
    let (inner, outer) = shape.split_at(16);
    for (v, s) in frame.values[2..18].iter_mut().zip(inner) {
        *v = (1.0 - b) * *v + bs * s;
    }
    for (v, s) in frame.values[50..60].iter_mut().zip(outer) {
        *v = (1.0 - b) * *v + bs * s;
    }
    frame.mask = frame.mask.union(FapMask::MOUTH);
}

/// Stage 2, the continuous variant, returning a new frame.
pub fn stage2_smooth(
    emo: &EmotionStage,
    speech_shape: Option<(&[f32; 26], f32)>,
    beta: f32,
    emotion_strength: f32,
) -> FapFrame {
    let mut frame = *emo;
    stage2_smooth_in_place(&mut frame, speech_shape, beta, emotion_strength);
    frame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mouth_faps_are_the_two_runs_the_smooth_rule_assumes() {
        let runs: Vec<u8> = (3..=18).chain(51..=60).collect();
        assert_eq!(runs, crate::mpeg4::MOUTH_FAPS.to_vec());
    }

    fn mouth_index() -> usize {
        FapId::new(3).unwrap().index()
    }
    fn brow_index() -> usize {
        FapId::new(31).unwrap().index()
    }

    #[test]
    fn stage1_in_place_is_the_papers_stage1() {
        let (mut a, mut b) = ([0.0; FAP_COUNT], [0.0; FAP_COUNT]);
        a[brow_index()] = 100.0;
        b[mouth_index()] = -40.0;
        b[brow_index()] = 20.0;
        for vectors in [vec![], vec![&a], vec![&a, &b]] {
            // The synthesiser sums the vectors' mean into the frame first.
            let mut out = EmotionStage { values: [0.0; FAP_COUNT], mask: FapMask::NONE };
            for v in &vectors {
                for i in 0..FAP_COUNT {
                    out.values[i] += v[i] / vectors.len() as f32;
                }
            }
            stage1_in_place(!vectors.is_empty(), &mut out);
            let reference = stage1(&vectors);
            assert_eq!(out.mask, reference.mask, "{} vectors", vectors.len());
            assert_eq!(out.values, reference.values, "{} vectors", vectors.len());
        }
    }

    #[test]
    fn stage1_without_emotion_masks_out_the_mouth_and_fap1() {
        let s = stage1(&[]);
        assert_eq!(s.values, [0.0; FAP_COUNT]);
        assert_eq!(s.mask.count(), 68 - 26 - 1);
        assert!(!s.mask.contains(FapId::VISEME));
        assert!(s.mask.contains(FapId::EXPRESSION));
        assert!(!s.mask.contains(FapId::new(3).unwrap()) && !s.mask.contains(FapId::new(60).unwrap()));
    }

    #[test]
    fn stage1_with_one_vector_passes_it_through_with_all_but_fap1() {
        let mut v = [0.0; FAP_COUNT];
        v[brow_index()] = 100.0;
        let s = stage1(&[&v]);
        assert_eq!(s.values, v);
        assert_eq!(s.mask, FapMask::ALL.without(FapId::VISEME));
    }

    #[test]
    fn stage1_with_two_vectors_takes_the_mean_and_zeroes_faps_1_and_2() {
        let mut a = [0.0; FAP_COUNT];
        let mut b = [0.0; FAP_COUNT];
        a[brow_index()] = 100.0;
        b[brow_index()] = 300.0;
        a[0] = 5.0;
        b[1] = 7.0;
        let s = stage1(&[&a, &b]);
        assert_eq!(s.values[brow_index()], 200.0);
        assert_eq!((s.values[0], s.values[1]), (0.0, 0.0));
        assert_eq!(s.mask, FapMask::ALL.without(FapId::VISEME));
    }

    #[test]
    fn stage2_rule_1_no_viseme_keeps_the_masked_emotion() {
        let mut v = [0.0; FAP_COUNT];
        v[mouth_index()] = 200.0;
        v[brow_index()] = 50.0;
        let f = stage2(&stage1(&[&v]), None, 0.65);
        assert_eq!(f.values[mouth_index()], 200.0);
        assert_eq!(f.values[brow_index()], 50.0);
    }

    #[test]
    fn stage2_rule_2_viseme_without_emotion_takes_the_viseme() {
        let mut vis = [0.0; FAP_COUNT];
        vis[mouth_index()] = 400.0;
        let f = stage2(&stage1(&[]), Some(&vis), 0.65);
        assert_eq!(f.values[mouth_index()], 400.0);
        assert!(f.mask.contains(FapId::new(3).unwrap()));
    }

    #[test]
    fn stage2_rule_3_both_blend_with_beta() {
        let mut emo = [0.0; FAP_COUNT];
        emo[mouth_index()] = 100.0;
        emo[brow_index()] = 80.0;
        let mut vis = [0.0; FAP_COUNT];
        vis[mouth_index()] = 500.0;
        let f = stage2(&stage1(&[&emo]), Some(&vis), 0.65);
        assert!((f.values[mouth_index()] - (0.35 * 100.0 + 0.65 * 500.0)).abs() < 1e-3);
        assert_eq!(f.values[brow_index()], 80.0, "outside the mouth the viseme mask is 0");
        let all_viseme = stage2(&stage1(&[&emo]), Some(&vis), 1.0);
        assert_eq!(all_viseme.values[mouth_index()], 500.0, "beta = 1: visemes override the emotion");
    }

    #[test]
    fn smooth_variant_matches_the_paper_in_steady_speech_and_is_neutral_in_silence() {
        let mut emo = [0.0; FAP_COUNT];
        emo[mouth_index()] = 100.0;
        let s1 = stage1(&[&emo]);
        let mut shape = [0.0; 26];
        shape[0] = 500.0;
        let f = stage2_smooth(&s1, Some((&shape, 1.0)), 0.65, 1.0);
        assert!((f.values[mouth_index()] - (0.35 * 100.0 + 0.65 * 500.0)).abs() < 1e-3);
        let quiet = stage2_smooth(&s1, Some((&shape, 0.0)), 0.65, 1.0);
        assert_eq!(quiet.values[mouth_index()], 100.0);
    }
}
