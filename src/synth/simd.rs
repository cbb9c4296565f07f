//! Eight-lane e^(-x) for the per-frame path (the coarticulation dominance of 7 neighbours),
//! written with `wide`'s portable SIMD types. Plain polynomials: no special cases beyond what the
//! callers need, accurate far beyond what a FAP value can show, and independent of the system's
//! libm so every machine of one architecture synthesises the same frames.

use wide::{f32x8, i32x8};

/// e^(-x) per lane for x in [0, 80] (clamped), to about 1e-6 relative: 2^(-x log2 e) split into
/// a whole power of two, set in the exponent bits, and the Taylor series of 2^f for the fraction.
#[inline]
pub fn exp_neg(x: f32x8) -> f32x8 {
    let x = x.max(f32x8::ZERO).min(f32x8::splat(80.0));
    let y = -x * f32x8::splat(std::f32::consts::LOG2_E);
    // floor(y) for y <= 0: truncate toward zero, then step down where that rounded up.
    let truncated = y.trunc_int().round_float();
    let whole = truncated - (truncated.simd_gt(y) & f32x8::ONE);
    let f = y - whole;
    let c = |v: f32| f32x8::splat(v);
    let p = c(1.0)
        + f * (c(std::f32::consts::LN_2)
            + f * (c(0.240_226_5)
                + f * (c(0.055_504_1)
                    + f * (c(0.009_618_1) + f * (c(0.001_333_4) + f * (c(0.000_154_0) + f * c(0.000_015_25)))))));
    let bits: i32x8 = (whole.trunc_int() + i32x8::splat(127)) << 23;
    wide::bytemuck::cast::<i32x8, f32x8>(bits) * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_neg_matches_exp() {
        for i in 0..=1000 {
            let x0 = i as f32 * 0.08;
            let lanes: [f32; 8] = std::array::from_fn(|k| x0 + k as f32 * 0.01);
            let fast = exp_neg(f32x8::from(lanes)).to_array();
            for (x, f) in lanes.iter().zip(fast) {
                let exact = (-x.min(80.0)).exp();
                assert!((f - exact).abs() <= (2e-6 + 1e-7 * x) * exact, "{x}: {f} vs {exact}");
            }
        }
    }
}
