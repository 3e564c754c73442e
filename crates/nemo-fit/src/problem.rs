//! What a solver minimises: one call that returns the cost and writes the gradient.
//!
//! Cost and gradient come from one call because every real objective shares most of the work
//! between them (here: forward kinematics feeds both); a solver that asks for them separately
//! makes the user cache by hand or pay twice.

use num_traits::Float;

/// The floating-point types the solver runs in (f32 and f64).
pub trait Real: Float + std::fmt::Debug + std::iter::Sum + Send + Sync + 'static {
    /// A constant given in f64 (rounded to nearest for f32).
    fn of(value: f64) -> Self;
}

impl Real for f32 {
    fn of(value: f64) -> Self {
        value as f32
    }
}

impl Real for f64 {
    fn of(value: f64) -> Self {
        value
    }
}

/// A smooth function of `dimension()` parameters.
pub trait Objective<F: Real> {
    /// The number of parameters.
    fn dimension(&self) -> usize;

    /// The cost at `x`; writes ∂cost/∂x into `gradient` (same length as `x`). `&mut self`
    /// so an objective can keep its scratch buffers and never allocate per call.
    fn cost_and_gradient(&mut self, x: &[F], gradient: &mut [F]) -> F;
}
