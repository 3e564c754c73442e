//! Deterministic exp, expm1, tanh and sigmoid: IEEE additions, multiplications, divisions
//! and bit manipulation only — no platform libm, no fused multiply-add (which a CPU without
//! FMA would emulate in libm), no rounding intrinsics — so every CPU computes the same bits.
//! Accuracy (tested against f64 over the whole useful range): a few ulp, far inside the 1e-5
//! parity budget.

const LN2_HI: f32 = 0.693_145_75; // ln 2 split so that n·LN2_HI is exact for |n| < 2^7
const LN2_LO: f32 = 1.428_606_8e-6;
const LOG2_E: f32 = std::f32::consts::LOG2_E;
const ROUNDER: f32 = 12_582_912.0;

/// e^r for |r| ≤ ln2/2: Taylor to degree 7 in Horner form.
#[inline(always)]
fn exp_reduced(r: f32) -> f32 {
    let mut p = 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p * r + 1.0
}

/// e^x. Saturates to +inf above 88.72 and to 0 below −103.97; NaN stays NaN.
///
/// Branch-free (the special cases are selected after the arithmetic, which runs on x clamped
/// to [−104, 89] — equal to x wherever its result is kept), so loops over it vectorise; the
/// operations and their order are the same in every lane, so the bits are too.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    // A NaN passes through the clamp; its arithmetic is discarded by the last select.
    let xc = x.clamp(-104.0, 89.0);
    // Round to nearest (ties to even) by the 1.5·2^23 trick: exact for |t| < 2^22.
    let t = xc * LOG2_E;
    let shifted = t + ROUNDER;
    let n = shifted - ROUNDER;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    let p = exp_reduced(r);
    // n as an integer, read off the bits: `shifted` lies in [2^23, 2^24) where one ulp is 1,
    // so its bits count n up from ROUNDER's. (`n as i32` is the same number, but a saturating
    // float → int cast does not vectorise on x86: LLVM ran it lane by lane, a third of the GRU
    // update's time.)
    let n = shifted.to_bits() as i32 - ROUNDER.to_bits() as i32;
    // 2^n in two steps so subnormal results (n < −126) stay exact.
    let a = if n < -126 {
        n + 64
    } else if n > 127 {
        n - 1
    } else {
        n
    };
    let b = if n < -126 {
        -64
    } else if n > 127 {
        1
    } else {
        0
    };
    let v = p * f32::from_bits(((a + 127) as u32) << 23) * f32::from_bits(((b + 127) as u32) << 23);
    let v = if x > 88.72 { f32::INFINITY } else { v };
    let v = if x < -103.97 { 0.0 } else { v };
    if x.is_nan() { x } else { v }
}

/// e^x − 1, accurate near 0 (both branches computed, one selected: branch-free).
#[inline(always)]
pub fn expm1(x: f32) -> f32 {
    let small = expm1_taylor(x);
    let big = exp(x) - 1.0;
    if x.abs() < 0.35 { small } else { big }
}

/// e^x − 1 for |x| < 0.35: Taylor to degree 9 in Horner form (truncation error below 2e-9
/// relative at |x| = 0.35).
#[inline(always)]
fn expm1_taylor(x: f32) -> f32 {
    let mut p = 1.0 / 362_880.0;
    p = p * x + 1.0 / 40_320.0;
    p = p * x + 1.0 / 5040.0;
    p = p * x + 1.0 / 720.0;
    p = p * x + 1.0 / 120.0;
    p = p * x + 1.0 / 24.0;
    p = p * x + 1.0 / 6.0;
    p = p * x + 0.5;
    p = p * x + 1.0;
    p * x
}

/// tanh(x) = expm1(2x) / (expm1(2x) + 2); ±1 beyond |x| = 9.1 (where f32 tanh rounds to 1).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let e = expm1(2.0 * x);
    let v = e / (e + 2.0);
    let v = if x.abs() > 9.1 { 1.0f32.copysign(x) } else { v };
    if x.is_nan() { x } else { v }
}

/// The logistic sigmoid 1 / (1 + e^−x).
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_rel(f: impl Fn(f32) -> f32, g: impl Fn(f64) -> f64, lo: f32, hi: f32) -> f64 {
        let mut worst = 0.0f64;
        for k in 0..=200_000 {
            let x = lo + (hi - lo) * k as f32 / 200_000.0;
            let want = g(f64::from(x));
            let got = f64::from(f(x));
            let scale = want.abs().max(1e-30);
            worst = worst.max((got - want).abs() / scale);
        }
        worst
    }

    /// The functions as first written, with early returns (commit 985f092, 2026-12-12; made
    /// branch-free in b2325a3; they share the polynomials, which are not what changed): the
    /// branch-free ones must give exactly their bits, on a sweep of every 61st f32 bit pattern
    /// (NaNs, infinities, subnormals, both signs included).
    mod branchy {
        use super::super::{LN2_HI, LN2_LO, LOG2_E, ROUNDER, exp_reduced, expm1_taylor};

        pub fn exp(x: f32) -> f32 {
            if x.is_nan() {
                return x;
            }
            if x > 88.72 {
                return f32::INFINITY;
            }
            if x < -103.97 {
                return 0.0;
            }
            let t = x * LOG2_E;
            let n = (t + ROUNDER) - ROUNDER;
            let r = (x - n * LN2_HI) - n * LN2_LO;
            let p = exp_reduced(r);
            let n = n as i32;
            let (a, b) = if n < -126 {
                (n + 64, -64)
            } else if n > 127 {
                (n - 1, 1)
            } else {
                (n, 0)
            };
            p * f32::from_bits(((a + 127) as u32) << 23) * f32::from_bits(((b + 127) as u32) << 23)
        }

        pub fn expm1(x: f32) -> f32 {
            if x.abs() < 0.35 { expm1_taylor(x) } else { exp(x) - 1.0 }
        }

        pub fn tanh(x: f32) -> f32 {
            if x.is_nan() {
                return x;
            }
            if x.abs() > 9.1 {
                return 1.0f32.copysign(x);
            }
            let e = expm1(2.0 * x);
            e / (e + 2.0)
        }
    }

    #[test]
    fn branch_free_functions_give_the_branchy_bits() {
        for bits in (0..=u32::MAX).step_by(61) {
            let x = f32::from_bits(bits);
            assert_eq!(exp(x).to_bits(), branchy::exp(x).to_bits(), "exp({x:e})");
            assert_eq!(expm1(x).to_bits(), branchy::expm1(x).to_bits(), "expm1({x:e})");
            assert_eq!(tanh(x).to_bits(), branchy::tanh(x).to_bits(), "tanh({x:e})");
        }
    }

    #[test]
    fn exp_is_accurate_to_a_few_ulp() {
        assert!(max_rel(exp, f64::exp, -87.0, 88.0) < 4.0 * f64::from(f32::EPSILON));
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-200.0), 0.0);
        assert_eq!(exp(100.0), f32::INFINITY);
        assert!(exp(f32::NAN).is_nan());
        // Subnormal results: within one unit of the last place there (2^-149).
        for x in [-90.0f32, -100.0, -103.0] {
            let want = (f64::from(x)).exp() as f32;
            assert!((exp(x) - want).abs() <= f32::from_bits(1), "exp({x}) = {} vs {want}", exp(x));
        }
    }

    #[test]
    fn tanh_sigmoid_expm1_are_accurate() {
        assert!(max_rel(tanh, f64::tanh, -12.0, 12.0) < 8.0 * f64::from(f32::EPSILON));
        assert!(max_rel(expm1, f64::exp_m1, -5.0, 5.0) < 8.0 * f64::from(f32::EPSILON));
        assert!(max_rel(sigmoid, |x| 1.0 / (1.0 + (-x).exp()), -30.0, 30.0) < 8.0 * f64::from(f32::EPSILON));
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(50.0), 1.0);
        assert_eq!(tanh(-50.0), -1.0);
        assert_eq!(sigmoid(-200.0), 0.0);
    }
}
