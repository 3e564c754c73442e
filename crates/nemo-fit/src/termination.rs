//! Why a solver step ended.
//!
//! The first six are torch's own exits from `LBFGS.step()`, in the order torch tests them; the
//! last three are where torch would carry on with NaNs or stall silently and nemo-fit stops
//! cleanly instead, leaving the parameters at the best finite point it has seen.

/// Why [`crate::Lbfgs::step`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Termination {
    /// `max |∇f| ≤ tolerance_grad` (torch's "optimal condition"), at the start of the step or
    /// after a line search.
    GradientTolerance,
    /// `gᵀd > −tolerance_change` with `gᵀd < 0`: the direction still descends, but by less than
    /// the tolerance (torch's "directional derivative is below tolerance").
    DirectionalDerivativeTolerance,
    /// `max |t·d| ≤ tolerance_change`: the step moved no parameter by more than the tolerance
    /// (torch's first "lack of progress" test).
    StepTolerance,
    /// `|f_new − f_old| < tolerance_change` (torch's second "lack of progress" test).
    ChangeTolerance,
    /// `max_iter` iterations in this step.
    MaxIterations,
    /// At least `max_eval` cost-and-gradient evaluations in this step (the last line search may
    /// overshoot the budget by one evaluation, as torch's does).
    MaxEvaluations,
    /// The line search ended (on its bracket width or its evaluation budget) without lowering the
    /// cost. Torch stops on the same iteration through its step or change test; this names the
    /// real cause.
    LineSearchFailed,
    /// The objective returned a non-finite cost or gradient (a NaN or infinite directional
    /// derivative counts). The parameters are left at the lowest-cost point with a finite cost and
    /// gradient seen in this step; torch would carry the NaN into the parameters.
    NonFiniteCost,
    /// `gᵀd ≥ 0` or not finite: the quasi-Newton direction does not descend (rounding in a
    /// badly conditioned history can do this). Torch stops here too, through its
    /// directional-derivative test; the parameters are not moved.
    NotDescentDirection,
}

impl Termination {
    /// Whether the step ended because a convergence tolerance was met (as opposed to a budget
    /// or a failure).
    pub fn converged(self) -> bool {
        matches!(
            self,
            Self::GradientTolerance
                | Self::DirectionalDerivativeTolerance
                | Self::StepTolerance
                | Self::ChangeTolerance
        )
    }
}
