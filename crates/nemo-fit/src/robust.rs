//! Barron's general and adaptive robust loss (Barron, "A General and Adaptive Robust Loss
//! Function", CVPR 2019), value and derivative in one call, and HMD-NeMo's scaled form of it.
//!
//! With `z = (x/c)²`:
//!
//! ```text
//! ρ(x, α, c) = |α−2|/α · ((z/|α−2| + 1)^(α/2) − 1)
//!   α = 2:   z/2                 α = 0:   log(z/2 + 1)
//!   α = −∞:  1 − exp(−z/2)       α = +∞:  exp(z/2) − 1
//! ```
//!
//! As the reference implementation (`robust_loss_pytorch.general.lossfun`) does, the four
//! special values are selected exactly, `|α−2|` and `|α|` are clamped to at least float32's
//! epsilon ε (the sign of α = 0 taken as +) so that nearby α divide safely, `log1p`'s argument
//! is clamped at 33e37 and `expm1`'s at 87.5; beyond a clamp the value is constant and the
//! derivative 0, as autograd through the reference's `min` gives. Two deliberate differences,
//! both where the reference loses accuracy:
//! - the general case is `β/α · expm1(α/2 · log1p(z/β))` rather than
//!   `β/α · (pow(z/β + 1, α/2) − 1)`: equal in exact arithmetic, but `pow(·) − 1` cancels for
//!   small z and for α near 0 (1e-11 relative error at α = −50, x/c = 0.01);
//! - the clamped `α_safe` is used in the exponent as well as in the divisor. The reference puts
//!   the unclamped α in the exponent, which for 0 < |α| < ε scales ρ by α/ε (wrong by orders of
//!   magnitude); with `α_safe` in both places ρ there is ρ(±ε), within about ε of ρ(0).
//!
//! `docs/fit.md` shows the loss and its derivative for several α (`docs/images/barron-loss.png`).

use crate::problem::Real;

/// `ρ` and `dρ/dz` as functions of `z = (x/c)²`.
fn rho_of_z<F: Real>(z: F, alpha: F) -> (F, F) {
    let half = F::of(0.5);
    let one = F::one();
    let two = F::of(2.0);
    if alpha == F::neg_infinity() {
        let e = (-half * z).exp();
        (-(-half * z).exp_m1(), half * e)
    } else if alpha == F::zero() {
        let argument = half * z;
        let clamp = F::of(33e37);
        if argument > clamp { ((clamp).ln_1p(), F::zero()) } else { (argument.ln_1p(), half / (argument + one)) }
    } else if alpha == two {
        (half * z, half)
    } else if alpha == F::infinity() {
        let argument = half * z;
        let clamp = F::of(87.5);
        if argument > clamp { (clamp.exp_m1(), F::zero()) } else { (argument.exp_m1(), half * argument.exp()) }
    } else {
        let epsilon = F::of(f64::from(f32::EPSILON));
        let beta = (alpha - two).abs().max(epsilon);
        let alpha_safe = if alpha >= F::zero() { one } else { -one } * alpha.abs().max(epsilon);
        let log_base = (z / beta).ln_1p();
        let value = beta / alpha_safe * (half * alpha_safe * log_base).exp_m1();
        // dρ/dz = ½ · (z/β + 1)^(α/2 − 1).
        let derivative = half * ((half * alpha_safe - one) * log_base).exp();
        (value, derivative)
    }
}

/// Barron's `ρ(x, α, c)` and `dρ/dx`, for any α including ±∞; `scale` (c) > 0.
pub fn barron<F: Real>(x: F, alpha: F, scale: F) -> (F, F) {
    let ratio = x / scale;
    let (value, derivative_z) = rho_of_z(ratio * ratio, alpha);
    // dz/dx = 2x/c².
    (value, derivative_z * F::of(2.0) * ratio / scale)
}

/// HMD-NeMo's robust energy `E_r(R; a, b, c) = b·|a−2|/a·(((R/c)²/|a−2| + 1)^(a/2) − 1)`, that is
/// `b·ρ(R, a, c)`, for a residual length `R` (metres in the fitting energy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledBarron<F> {
    /// Shape α: 2 is a quadratic, 0 Cauchy-like, −∞ Welsch; smaller is more robust.
    pub a: F,
    /// Weight: the energy's height far out is `b·|a−2|/|a|` for a < 0.
    pub b: F,
    /// Scale: the residual where the quadratic bowl gives way (same units as R).
    pub c: F,
}

impl ScaledBarron<f64> {
    /// The paper's setting for hand tracking: a = −10, b = 2e−4, c = 2e−3 (R in metres).
    pub const HMD_NEMO_HT: Self = Self { a: -10.0, b: 2e-4, c: 2e-3 };
}

impl<F: Real> ScaledBarron<F> {
    /// The paper's hand-tracking setting in `F`.
    pub fn hmd_nemo_ht() -> Self {
        Self { a: F::of(-10.0), b: F::of(2e-4), c: F::of(2e-3) }
    }

    /// `E_r` and `dE_r/d(R²)` from a squared residual `r_sq` = R² (what an energy over squared
    /// norms needs: the chain rule then multiplies by `d(R²)/dθ = 2Rᵀ dR/dθ`).
    pub fn value_and_derivative_sq(&self, r_sq: F) -> (F, F) {
        let (value, derivative_z) = rho_of_z(r_sq / (self.c * self.c), self.a);
        (self.b * value, self.b * derivative_z / (self.c * self.c))
    }

    /// `E_r` and `dE_r/dR` from a residual `r` (R may be negative: E is even in it).
    pub fn value_and_derivative(&self, r: F) -> (F, F) {
        let (value, derivative) = barron(r, self.a, self.c);
        (self.b * value, self.b * derivative)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Values against 50-digit references are in tests/robust_reference.rs.
    const ALPHAS: [f64; 9] = [-50.0, -10.0, -2.0, -0.5, 0.5, 1.0, 1.5, 3.0, 8.0];
    const XS: [f64; 7] = [-3.0, -0.7, -0.01, 0.0, 0.2, 1.3, 4.0];

    #[test]
    fn special_values_are_the_limits() {
        for x in XS {
            let z = (x / 0.9_f64).powi(2);
            assert_eq!(barron(x, 2.0, 0.9).0, 0.5 * z);
            assert_eq!(barron(x, 0.0, 0.9).0, (0.5 * z).ln_1p());
            assert_eq!(barron(x, f64::NEG_INFINITY, 0.9).0, -(-0.5 * z).exp_m1());
            assert_eq!(barron(x, f64::INFINITY, 0.9).0, (0.5 * z).exp_m1());
            // The general formula converges to them: |ρ(α) − ρ(α₀)| = O(|α − α₀|).
            for (alpha0, near) in [(2.0, 2.0 + 1e-5), (2.0, 2.0 - 1e-5), (0.0, 1e-5), (0.0, -1e-5)] {
                let (limit, _) = barron(x, alpha0, 0.9);
                let (value, _) = barron(x, near, 0.9);
                assert!((value - limit).abs() <= 1e-4 * limit.abs().max(1e-12), "α {near} x {x}: {value} vs {limit}");
            }
            let (limit, _) = barron(x, f64::NEG_INFINITY, 0.9);
            let (value, _) = barron(x, -1e7, 0.9);
            assert!((value - limit).abs() <= 1e-5 * limit.max(1e-12), "α −1e7 x {x}: {value} vs {limit}");
        }
    }

    #[test]
    fn derivative_matches_central_differences() {
        let h = 1e-6;
        for alpha in ALPHAS.iter().copied().chain([0.0, 2.0, f64::NEG_INFINITY, f64::INFINITY, 1e-6, 2.0 + 1e-6]) {
            for x in XS {
                let (_, derivative) = barron(x, alpha, 0.9);
                let numeric = (barron(x + h, alpha, 0.9).0 - barron(x - h, alpha, 0.9).0) / (2.0 * h);
                let tolerance = 1e-7 * numeric.abs().max(1.0);
                assert!((derivative - numeric).abs() <= tolerance, "α {alpha} x {x}: {derivative} vs {numeric}");
            }
        }
    }

    #[test]
    fn scaled_form_is_b_times_rho_and_its_derivatives_agree() {
        let energy = ScaledBarron::HMD_NEMO_HT;
        for r in [0.0, 1e-4, 1e-3, 2e-3, 5e-3, 0.02, 0.1] {
            let (value, derivative_r) = energy.value_and_derivative(r);
            let (value_sq, derivative_sq) = energy.value_and_derivative_sq(r * r);
            let reference = 2e-4 * barron(r, -10.0, 2e-3).0;
            assert_eq!(value, reference, "R {r}");
            assert!((value_sq - value).abs() <= 1e-14 * value.max(1e-30) + 1e-30);
            // dE/dR = dE/d(R²)·2R.
            assert!((derivative_r - derivative_sq * 2.0 * r).abs() <= 1e-12 * derivative_r.abs() + 1e-30);
            // Central differences in R² (beyond R ≈ 0.02 m the energy is flat to within its
            // rounding and a difference quotient says nothing).
            if r <= 0.02 {
                let r_sq = r * r;
                let h = 1e-5 * r_sq.max(1e-12);
                let lower = (r_sq - h).max(0.0);
                let numeric_sq = (energy.value_and_derivative_sq(r_sq + h).0 - energy.value_and_derivative_sq(lower).0)
                    / (r_sq + h - lower);
                assert!(
                    (derivative_sq - numeric_sq).abs() <= 1e-5 * derivative_sq.abs(),
                    "R {r}: {derivative_sq} vs {numeric_sq}"
                );
            }
        }
        // Far out the energy saturates at b·|a−2|/|a| = 2e−4·12/10.
        let (far, _) = energy.value_and_derivative(10.0);
        assert!((far - 2.4e-4).abs() < 1e-12, "{far}");
    }

    #[test]
    fn clamps_hold_the_value_and_zero_the_derivative() {
        // α = +∞: expm1's argument z/2 is clamped at 87.5 (x/c = √175 ≈ 13.2).
        let (inside, slope) = barron(13.0_f64, f64::INFINITY, 1.0);
        assert!(slope > 0.0 && inside.is_finite());
        let (beyond, slope) = barron(14.0_f64, f64::INFINITY, 1.0);
        assert_eq!((beyond, slope), (87.5_f64.exp_m1(), 0.0));
        // α tiny: ρ(α) is ρ(±ε), close to ρ(0) — not α/ε times it, as the reference would give.
        let (tiny, _) = barron(1.0_f64, 1e-12, 1.0);
        let (zero, _) = barron(1.0_f64, 0.0, 1.0);
        assert!((tiny - zero).abs() <= 1e-6 * zero, "{tiny} vs {zero}");
        let (value, derivative) = barron(1e-30_f64, -10.0, 1.0);
        assert!(value.is_finite() && derivative.is_finite());
    }

    #[test]
    fn f32_agrees_with_f64() {
        for alpha in ALPHAS {
            for x in XS {
                let (value, derivative) = barron(x as f32, alpha as f32, 0.9);
                let (value64, derivative64) = barron(x, alpha, 0.9);
                assert!(((value as f64) - value64).abs() <= 1e-5 * value64.abs().max(1e-6), "α {alpha} x {x}");
                assert!(
                    ((derivative as f64) - derivative64).abs() <= 1e-5 * derivative64.abs().max(1e-6),
                    "α {alpha} x {x}"
                );
            }
        }
    }
}
