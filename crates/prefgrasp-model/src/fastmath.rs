//! `exp` and `ln` in plain arithmetic, for the training hot path.
//!
//! Why not `f64::exp`: it calls the platform libm, which (a) cannot be
//! vectorised by the compiler, so the sigmoid of a batch costs a call per
//! value, and (b) on x86 runs ~40x slower while faer's matmul kernels leave
//! the vector unit's upper state dirty (see `network::clear_upper_simd_state`).
//! These versions are branch-free arithmetic, vectorise, give the same bits
//! on every platform (no libm differences, so training is reproducible
//! across machines), and are accurate to a few ulp.

/// High part of ln 2 (fdlibm's split: the low 32 mantissa bits are zero).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
/// ln 2 - LN2_HI.
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const LOG2E: f64 = std::f64::consts::LOG2_E;
/// 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `e^x`, relative error below ~4e-16 for `|x| <= 708`; inputs are clamped
/// to `[-708, 708]` (so the result is finite and positive, which is what
/// the sigmoid and the losses need). NaN propagates.
#[inline]
pub(crate) fn exp(x: f64) -> f64 {
    let x = x.clamp(-708.0, 708.0);
    // k = round(x / ln 2), r = x - k ln 2 in [-0.35, 0.35]
    let t = x * LOG2E + ROUND;
    let k = t - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    // Taylor series to r^13 / 13! (the next term is < 5e-18 here)
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^k from the integer in t's low bits (k in [-1022, 1022])
    let ki = t.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f64::from_bits(ki.wrapping_add(1023) << 52);
    p * scale
}

/// [`exp`] with its polynomial evaluated by fused multiply-adds when `F`
/// (one rounding per step instead of two: as accurate, half the
/// instructions). `exp_fused::<false>` is [`exp`] bit for bit. Only call
/// with `F = true` where the CPU has an FMA instruction (the kernels'
/// dispatch), or `mul_add` falls back to a slow software routine.
#[inline(always)]
pub(crate) fn exp_fused<const F: bool>(x: f64) -> f64 {
    #[inline(always)]
    fn step<const F: bool>(p: f64, r: f64, c: f64) -> f64 {
        if F { p.mul_add(r, c) } else { p * r + c }
    }
    let x = x.clamp(-708.0, 708.0);
    let t = x * LOG2E + ROUND;
    let k = t - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 6_227_020_800.0;
    p = step::<F>(p, r, 1.0 / 479_001_600.0);
    p = step::<F>(p, r, 1.0 / 39_916_800.0);
    p = step::<F>(p, r, 1.0 / 3_628_800.0);
    p = step::<F>(p, r, 1.0 / 362_880.0);
    p = step::<F>(p, r, 1.0 / 40_320.0);
    p = step::<F>(p, r, 1.0 / 5_040.0);
    p = step::<F>(p, r, 1.0 / 720.0);
    p = step::<F>(p, r, 1.0 / 120.0);
    p = step::<F>(p, r, 1.0 / 24.0);
    p = step::<F>(p, r, 1.0 / 6.0);
    p = step::<F>(p, r, 0.5);
    p = step::<F>(p, r, 1.0);
    p = step::<F>(p, r, 1.0);
    let ki = t.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f64::from_bits(ki.wrapping_add(1023) << 52);
    p * scale
}

/// [`sigmoid`] on [`exp_fused`].
#[inline(always)]
pub(crate) fn sigmoid_fused<const F: bool>(z: f64) -> f64 {
    1.0 / (1.0 + exp_fused::<F>(-z))
}

/// The logistic sigmoid `1 / (1 + e^-z)`.
#[inline]
pub(crate) fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + exp(-z))
}

/// `ln x` for positive normal `x`, relative error below ~4e-16; other
/// inputs (zero, subnormal, negative, infinite, NaN) go to `f64::ln`.
#[inline]
pub(crate) fn ln(x: f64) -> f64 {
    if !(f64::MIN_POSITIVE..f64::INFINITY).contains(&x) {
        return x.ln();
    }
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    // ln m = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.172
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let mut p = 1.0 / 23.0;
    p = p * s2 + 1.0 / 21.0;
    p = p * s2 + 1.0 / 19.0;
    p = p * s2 + 1.0 / 17.0;
    p = p * s2 + 1.0 / 15.0;
    p = p * s2 + 1.0 / 13.0;
    p = p * s2 + 1.0 / 11.0;
    p = p * s2 + 1.0 / 9.0;
    p = p * s2 + 1.0 / 7.0;
    p = p * s2 + 1.0 / 5.0;
    p = p * s2 + 1.0 / 3.0;
    p = p * s2 + 1.0;
    let ef = e as f64;
    ef * LN2_HI + (2.0 * s * p + ef * LN2_LO)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_std() {
        let mut worst: f64 = 0.0;
        let mut x = -708.0;
        while x <= 708.0 {
            let (a, b) = (exp(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
            x += 0.0137;
        }
        assert!(worst < 1e-15, "worst relative error {worst}");
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(-1e9) > 0.0 && exp(1e9).is_finite());
        assert!(exp(f64::NAN).is_nan());
        assert!((sigmoid(0.0) - 0.5).abs() < 1e-16);
        assert!(sigmoid(-1e9) >= 0.0 && sigmoid(1e9) <= 1.0);
    }

    #[test]
    fn fused_exp_matches_std() {
        let mut worst: f64 = 0.0;
        let mut x = -708.0;
        while x <= 708.0 {
            assert_eq!(exp_fused::<false>(x).to_bits(), exp(x).to_bits());
            let (a, b) = (exp_fused::<true>(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
            x += 0.0137;
        }
        assert!(worst < 1e-15, "worst relative error {worst}");
        assert!((sigmoid_fused::<true>(0.0) - 0.5).abs() < 1e-16);
    }

    #[test]
    fn ln_matches_std() {
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            let x = 1e-300 * 1.0377f64.powi(i);
            if !x.is_finite() {
                break;
            }
            let (a, b) = (ln(x), x.ln());
            worst = worst.max((a - b).abs() / b.abs().max(1e-300));
        }
        for x in [0.5, 0.999_999, 1.0, 1.000_001, 2.0, 3.0, 1e-3] {
            let (a, b) = (ln(x), f64::ln(x));
            assert!(
                (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1e-300) + 1e-300,
                "{x}"
            );
        }
        assert!(worst < 1e-15, "worst relative error {worst}");
        assert_eq!(ln(1.0), 0.0);
        assert!(ln(0.0) == f64::NEG_INFINITY && ln(-1.0).is_nan());
    }
}
