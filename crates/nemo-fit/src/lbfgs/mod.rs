//! L-BFGS as `torch.optim.LBFGS(..., line_search_fn="strong_wolfe")` runs it, one
//! [`Lbfgs::step`] per torch `step()`.
//!
//! Every operation of torch's `step()` is here in torch's order: the first-ever iteration steps
//! along `−g` with `t = min(1, 1/‖g‖₁)·lr`; later ones along the two-loop direction with `t = lr`;
//! a pair `(s, y)` enters the memory only if `yᵀs > 1e-10`, which also sets the initial inverse
//! Hessian scale `H₀ = yᵀs / yᵀy`; the iteration stops before searching when `gᵀd >
//! −tolerance_change`; after each search torch's five exit tests run in its order. The
//! line-search budget is what is left of `max_eval` in this step, as in torch, so a step can
//! overshoot `max_eval` by one evaluation. The state (memory, last direction and step, last
//! gradient, iteration and evaluation counters) persists across `step` calls, so a sequence of
//! `step`s follows torch's sequence; [`Lbfgs::reset`] starts afresh.
//!
//! Reductions use the orders of torch's CPU kernels (`crate::linalg`), so in f64 the iterates are
//! torch's bit for bit on the machine where those orders were measured.

mod history;

pub use history::History;

use crate::linalg::{axpy, dot, max_abs, sum_abs};
use crate::line_search::StrongWolfe;
use crate::problem::{Objective, Real};
use crate::termination::Termination;

/// The solver's settings; `Default` is torch's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbfgsConfig<F> {
    /// `lr`: the first trial step of every line search after the first iteration (torch: 1).
    pub learning_rate: F,
    /// `max_iter`: iterations per [`Lbfgs::step`] (torch: 20).
    pub max_iterations: usize,
    /// `max_eval`: cost-and-gradient evaluations per step; `None` = `max_iter·5/4` (torch's
    /// `None`).
    pub max_evaluations: Option<usize>,
    /// `tolerance_grad`: stop when `max |∇f| ≤` this (torch: 1e-7).
    pub tolerance_grad: F,
    /// `tolerance_change`: stop when the step or the cost change is below this; also the line
    /// search's bracket tolerance (torch: 1e-9).
    pub tolerance_change: F,
    /// `history_size`: pairs in the memory (torch: 100; HMD-NeMo: 10).
    pub history_size: usize,
}

impl<F: Real> Default for LbfgsConfig<F> {
    fn default() -> Self {
        Self {
            learning_rate: F::one(),
            max_iterations: 20,
            max_evaluations: None,
            tolerance_grad: F::of(1e-7),
            tolerance_change: F::of(1e-9),
            history_size: 100,
        }
    }
}

impl<F: Real> LbfgsConfig<F> {
    /// Sets `lr`.
    pub fn with_learning_rate(mut self, learning_rate: F) -> Self {
        self.learning_rate = learning_rate;
        self
    }

    /// Sets `max_iter`.
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Sets `max_eval`.
    pub fn with_max_evaluations(mut self, max_evaluations: usize) -> Self {
        self.max_evaluations = Some(max_evaluations);
        self
    }

    /// Sets `tolerance_grad`.
    pub fn with_tolerance_grad(mut self, tolerance_grad: F) -> Self {
        self.tolerance_grad = tolerance_grad;
        self
    }

    /// Sets `tolerance_change`.
    pub fn with_tolerance_change(mut self, tolerance_change: F) -> Self {
        self.tolerance_change = tolerance_change;
        self
    }

    /// Sets `history_size`.
    pub fn with_history_size(mut self, history_size: usize) -> Self {
        self.history_size = history_size;
        self
    }

    /// `max_eval` as torch resolves it.
    pub fn resolved_max_evaluations(&self) -> usize {
        self.max_evaluations.unwrap_or(self.max_iterations * 5 / 4)
    }
}

/// One iterate, as handed to the observer of [`Lbfgs::step_observed`] after each iteration.
#[derive(Debug, Clone, Copy)]
pub struct Iterate<'a, F> {
    /// The parameters after the iteration's step.
    pub x: &'a [F],
    /// The cost there.
    pub cost: F,
    /// The step length the line search chose.
    pub step: F,
    /// Iterations since construction or [`Lbfgs::reset`] (torch's `state["n_iter"]`).
    pub iteration: usize,
    /// Evaluations since construction or reset, this iteration's line search included (torch's
    /// `state["func_evals"]` once the iteration is counted).
    pub evaluations: usize,
}

/// What one [`Lbfgs::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report<F> {
    /// Why it stopped.
    pub termination: Termination,
    /// The cost at the start of the step (what torch's `step()` returns).
    pub initial_cost: F,
    /// The cost at the parameters as returned.
    pub cost: F,
    /// Iterations in this step (torch's local `n_iter`).
    pub iterations: usize,
    /// Evaluations in this step (torch's `current_evals`).
    pub evaluations: usize,
    /// Iterations since construction or reset.
    pub total_iterations: usize,
    /// Evaluations since construction or reset.
    pub total_evaluations: usize,
}

/// The L-BFGS solver: its memory, its line search and every buffer a step needs, allocated in
/// [`Lbfgs::new`]; a step allocates nothing.
#[derive(Debug, Clone)]
pub struct Lbfgs<F: Real> {
    config: LbfgsConfig<F>,
    line_search: StrongWolfe<F>,
    history: History<F>,
    /// `al` of the two-loop recursion.
    alphas: Vec<F>,
    direction: Vec<F>,
    gradient: Vec<F>,
    previous_gradient: Vec<F>,
    /// torch's `t`: the last step length (after a `gᵀd` exit, the reset trial step).
    step_length: F,
    /// torch's `H_diag`.
    hessian_scale: F,
    /// torch's `state["n_iter"]`.
    total_iterations: usize,
    /// torch's `state["func_evals"]`.
    total_evaluations: usize,
}

impl<F: Real> Lbfgs<F> {
    /// A solver for `dimension` parameters.
    pub fn new(dimension: usize, config: LbfgsConfig<F>) -> Self {
        let mut line_search = StrongWolfe::new(dimension);
        line_search.tolerance_change = config.tolerance_change;
        Self {
            config,
            line_search,
            history: History::new(dimension, config.history_size),
            alphas: vec![F::zero(); config.history_size],
            direction: vec![F::zero(); dimension],
            gradient: vec![F::zero(); dimension],
            previous_gradient: vec![F::zero(); dimension],
            step_length: F::zero(),
            hessian_scale: F::one(),
            total_iterations: 0,
            total_evaluations: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &LbfgsConfig<F> {
        &self.config
    }

    /// The number of parameters.
    pub fn dimension(&self) -> usize {
        self.direction.len()
    }

    /// The gradient at the last evaluated iterate (after a step: at the returned parameters,
    /// unless the step ended on [`Termination::NonFiniteCost`]).
    pub fn gradient(&self) -> &[F] {
        &self.gradient
    }

    /// Forgets the memory and the counters, as a freshly constructed torch optimiser.
    pub fn reset(&mut self) {
        self.history.clear();
        self.step_length = F::zero();
        self.hessian_scale = F::one();
        self.total_iterations = 0;
        self.total_evaluations = 0;
    }

    /// One torch `step()`: up to `max_iter` iterations from `x`, which is updated in place.
    ///
    /// Panics if `x.len()` or `objective.dimension()` differs from the solver's dimension.
    pub fn step<O: Objective<F>>(&mut self, objective: &mut O, x: &mut [F]) -> Report<F> {
        self.step_observed(objective, x, &mut |_| {})
    }

    /// [`Self::step`], calling `observer` after every iteration with the new iterate.
    pub fn step_observed<O: Objective<F>>(
        &mut self,
        objective: &mut O,
        x: &mut [F],
        observer: &mut impl FnMut(&Iterate<F>),
    ) -> Report<F> {
        let dimension = self.dimension();
        assert!(
            x.len() == dimension && objective.dimension() == dimension,
            "Lbfgs::step: x has {} and the objective {} parameters, the solver {dimension}",
            x.len(),
            objective.dimension()
        );
        let config = self.config;
        let max_evaluations = config.resolved_max_evaluations();
        let zero = F::zero();

        let mut cost = objective.cost_and_gradient(x, &mut self.gradient);
        let initial_cost = cost;
        let mut evaluations = 1;
        self.total_evaluations += 1;
        let report = |termination, cost, iterations, evaluations, solver: &Self| Report {
            termination,
            initial_cost,
            cost,
            iterations,
            evaluations,
            total_iterations: solver.total_iterations,
            total_evaluations: solver.total_evaluations,
        };
        let gradient_max = max_abs(&self.gradient);
        if !(cost.is_finite() && gradient_max.is_finite()) {
            return report(Termination::NonFiniteCost, cost, 0, evaluations, self);
        }
        if gradient_max <= config.tolerance_grad {
            return report(Termination::GradientTolerance, cost, 0, evaluations, self);
        }

        let mut iterations = 0;
        let mut termination = Termination::MaxIterations;
        while iterations < config.max_iterations {
            iterations += 1;
            self.total_iterations += 1;

            if self.total_iterations == 1 {
                for (d, &g) in self.direction.iter_mut().zip(&self.gradient) {
                    *d = -g;
                }
                self.history.clear();
                self.hessian_scale = F::one();
            } else {
                self.update_memory();
                self.two_loop_direction();
            }
            self.previous_gradient.copy_from_slice(&self.gradient);
            let previous_cost = cost;

            self.step_length = if self.total_iterations == 1 {
                let inverse_l1 = F::one() / sum_abs(&self.gradient);
                (if inverse_l1 < F::one() { inverse_l1 } else { F::one() }) * config.learning_rate
            } else {
                config.learning_rate
            };
            let gtd = dot(&self.gradient, &self.direction);
            if !(gtd < zero && gtd.is_finite()) {
                termination = Termination::NotDescentDirection;
                break;
            }
            if gtd > -config.tolerance_change {
                termination = Termination::DirectionalDerivativeTolerance;
                break;
            }

            let trials_left = max_evaluations.saturating_sub(evaluations);
            let search = self.line_search.search(
                objective,
                x,
                self.step_length,
                &self.direction,
                cost,
                &mut self.gradient,
                gtd,
                trials_left,
            );
            self.step_length = search.step;
            axpy(search.step, &self.direction, x);
            cost = search.cost;
            evaluations += search.evaluations;
            self.total_evaluations += search.evaluations;
            if search.non_finite {
                termination = Termination::NonFiniteCost;
                break;
            }
            observer(&Iterate {
                x,
                cost,
                step: search.step,
                iteration: self.total_iterations,
                evaluations: self.total_evaluations,
            });

            if iterations == config.max_iterations {
                termination = Termination::MaxIterations;
                break;
            }
            if evaluations >= max_evaluations {
                termination = Termination::MaxEvaluations;
                break;
            }
            if max_abs(&self.gradient) <= config.tolerance_grad {
                termination = Termination::GradientTolerance;
                break;
            }
            let decreased = cost < previous_cost;
            let largest_move = self.direction.iter().fold(zero, |largest, &d| {
                let moved = (d * search.step).abs();
                if moved > largest || moved.is_nan() { moved } else { largest }
            });
            if largest_move <= config.tolerance_change {
                termination = if decreased { Termination::StepTolerance } else { Termination::LineSearchFailed };
                break;
            }
            if (cost - previous_cost).abs() < config.tolerance_change {
                termination = if decreased { Termination::ChangeTolerance } else { Termination::LineSearchFailed };
                break;
            }
        }
        report(termination, cost, iterations, evaluations, self)
    }

    /// `y = g − g_prev`, `s = t·d`; the pair joins the memory if `yᵀs > 1e-10` (torch's curvature
    /// guard: a pair with `yᵀs ≤ 0` would make the inverse-Hessian estimate indefinite), and then
    /// also sets `H_diag = yᵀs / yᵀy`.
    fn update_memory(&mut self) {
        let step_length = self.step_length;
        let (s, y) = self.history.scratch_mut();
        for ((yi, &g), &g_prev) in y.iter_mut().zip(&self.gradient).zip(&self.previous_gradient) {
            *yi = g - g_prev;
        }
        for (si, &d) in s.iter_mut().zip(&self.direction) {
            *si = d * step_length;
        }
        let (s, y) = self.history.scratch();
        let ys = dot(y, s);
        if ys > F::of(1e-10) {
            let yy = dot(y, y);
            self.history.commit(F::one() / ys);
            self.hessian_scale = ys / yy;
        }
    }

    /// The two-loop recursion into `direction`, as torch writes it (one buffer `q`, then `r`).
    fn two_loop_direction(&mut self) {
        let count = self.history.len();
        let q = &mut self.direction;
        for (qi, &g) in q.iter_mut().zip(&self.gradient) {
            *qi = -g;
        }
        for index in (0..count).rev() {
            let (s, y, rho) = self.history.get(index);
            let alpha = dot(s, q) * rho;
            self.alphas[index] = alpha;
            axpy(-alpha, y, q);
        }
        let scale = self.hessian_scale;
        for qi in q.iter_mut() {
            *qi = *qi * scale;
        }
        for index in 0..count {
            let (s, y, rho) = self.history.get(index);
            let beta = dot(y, q) * rho;
            axpy(self.alphas[index] - beta, s, q);
        }
    }
}
