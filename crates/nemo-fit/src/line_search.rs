//! The strong-Wolfe line search of `torch.optim.lbfgs._strong_wolfe` (itself a port of
//! `lswolfe.lua` from Lua torch), operation for operation, and its `_cubic_interpolate`.
//!
//! Along `x + t·d` it first brackets: starting from the given `t` it extrapolates with a cubic
//! bounded to `[t + 0.01·(t − t_prev), 10·t]` until a trial fails the sufficient-decrease
//! (Armijo) test, stops rising, or has a non-negative slope; then it zooms into the bracket with
//! cubic interpolation, moving a trial 10 % of the bracket in from an edge when two trials in a
//! row land within 10 % of it ("insufficient progress"). It stops when the strong-Wolfe
//! conditions hold (`f(t) ≤ f(0) + c1·t·f'(0)` and `|f'(t)| ≤ −c2·f'(0)`), when the bracket is
//! narrower than `tolerance_change / max|d|`, or when its evaluation budget is spent, and returns
//! the lowest point of the bracket.
//!
//! Python's `min`/`max` keep their first argument on ties and on NaN; [`py_min`] and [`py_max`]
//! do the same, because `f64::min` would not.
//!
//! Unlike torch, a trial with a non-finite cost or directional derivative ends the search at
//! once and reports the best finite trial (see [`LineSearchResult::non_finite`]).

use crate::linalg::{dot, max_abs, point_along};
use crate::problem::{Objective, Real};

/// Python's `min(a, b)`: `b` only if `b < a`.
fn py_min<F: Real>(a: F, b: F) -> F {
    if b < a { b } else { a }
}

/// Python's `max(a, b)`: `b` only if `b > a`.
fn py_max<F: Real>(a: F, b: F) -> F {
    if b > a { b } else { a }
}

/// The minimiser of the cubic through `(x1, f1)` and `(x2, f2)` with slopes `g1` and `g2`,
/// clamped to `bounds` (default: the interval between `x1` and `x2`); the middle of the bounds
/// when the cubic has no real minimiser. torch's `_cubic_interpolate`, same operations.
pub fn cubic_interpolate<F: Real>(x1: F, f1: F, g1: F, x2: F, f2: F, g2: F, bounds: Option<(F, F)>) -> F {
    let (min_bound, max_bound) = match bounds {
        Some(bounds) => bounds,
        None if x1 <= x2 => (x1, x2),
        None => (x2, x1),
    };
    let three = F::of(3.0);
    let two = F::of(2.0);
    let d1 = g1 + g2 - three * (f1 - f2) / (x1 - x2);
    let d2_square = d1 * d1 - g1 * g2;
    if d2_square >= F::zero() {
        let d2 = d2_square.sqrt();
        let min_pos = if x1 <= x2 {
            x2 - (x2 - x1) * ((g2 + d2 - d1) / (g2 - g1 + two * d2))
        } else {
            x1 - (x1 - x2) * ((g1 + d2 - d1) / (g1 - g2 + two * d2))
        };
        py_min(py_max(min_pos, min_bound), max_bound)
    } else {
        (min_bound + max_bound) / two
    }
}

/// What [`StrongWolfe::search`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSearchResult<F> {
    /// The step length `t` taken along the direction.
    pub step: F,
    /// The cost at `x + step·d`.
    pub cost: F,
    /// Cost-and-gradient evaluations made (at least one).
    pub evaluations: usize,
    /// Whether the strong-Wolfe conditions hold at `step` (false when the search stopped on its
    /// bracket width or its budget).
    pub wolfe: bool,
    /// Whether the zoom phase evaluated at least one trial.
    pub zoomed: bool,
    /// A trial returned a non-finite cost or directional derivative; the search stopped there,
    /// `step` and `cost` are those of the lowest finite trial (`step` = 0 and the initial cost
    /// when there was none), and the gradient was left as it came in.
    pub non_finite: bool,
}

/// The strong-Wolfe line search, with torch's constants as defaults. Holds its scratch vectors
/// (the trial point and four gradients), so a search never allocates.
#[derive(Debug, Clone)]
pub struct StrongWolfe<F: Real> {
    /// Sufficient-decrease constant (torch: 1e-4).
    pub c1: F,
    /// Curvature constant (torch: 0.9).
    pub c2: F,
    /// The search stops when `|bracket| · max|d|` falls below this (torch: 1e-9).
    pub tolerance_change: F,
    x_trial: Vec<F>,
    gradient_new: Vec<F>,
    gradient_prev: Vec<F>,
    bracket_gradients: [Vec<F>; 2],
}

impl<F: Real> StrongWolfe<F> {
    /// torch's default budget of trials after the first (`max_ls`); [`crate::Lbfgs`] passes
    /// the evaluations left in its step instead, as torch's `step()` does.
    pub const DEFAULT_MAX_TRIALS: usize = 25;

    /// A search for problems of `dimension` parameters, with torch's constants.
    pub fn new(dimension: usize) -> Self {
        Self {
            c1: F::of(1e-4),
            c2: F::of(0.9),
            tolerance_change: F::of(1e-9),
            x_trial: vec![F::zero(); dimension],
            gradient_new: vec![F::zero(); dimension],
            gradient_prev: vec![F::zero(); dimension],
            bracket_gradients: [vec![F::zero(); dimension], vec![F::zero(); dimension]],
        }
    }

    /// Evaluates at `x + t·d` (each element one fused multiply-add, as torch's `add_`) into
    /// `gradient_new`; returns the cost and the directional derivative `∇f·d`.
    fn evaluate<O: Objective<F>>(&mut self, objective: &mut O, x: &[F], t: F, direction: &[F]) -> (F, F) {
        point_along(x, t, direction, &mut self.x_trial);
        let cost = objective.cost_and_gradient(&self.x_trial, &mut self.gradient_new);
        (cost, dot(&self.gradient_new, direction))
    }

    /// Searches along `direction` from `x`, where the cost is `cost`, the gradient `gradient`
    /// and the directional derivative `gtd` (< 0), starting with step `step`. `max_trials` is
    /// torch's `max_ls`: trials after the first, so at most `max_trials + 1` evaluations. On
    /// return `gradient` holds the gradient at `x + result.step · direction` (unchanged on a
    /// non-finite exit). `x` itself is not modified.
    ///
    /// Panics if `x`, `direction` or `gradient` is not of the dimension given to [`Self::new`].
    #[allow(clippy::too_many_arguments, reason = "torch's _strong_wolfe signature, kept for traceability")]
    pub fn search<O: Objective<F>>(
        &mut self,
        objective: &mut O,
        x: &[F],
        step: F,
        direction: &[F],
        cost: F,
        gradient: &mut [F],
        gtd: F,
        max_trials: usize,
    ) -> LineSearchResult<F> {
        let dimension = self.x_trial.len();
        assert!(
            x.len() == dimension && direction.len() == dimension && gradient.len() == dimension,
            "StrongWolfe::search: vectors must have the dimension the search was built for ({dimension})"
        );
        let (c1, c2) = (self.c1, self.c2);
        let zero = F::zero();
        let direction_max = max_abs(direction);
        let mut t = step;
        let (mut cost_new, mut gtd_new) = self.evaluate(objective, x, t, direction);
        let mut evaluations = 1;
        let (mut best_step, mut best_cost) = (zero, cost);
        let non_finite = |evaluations| LineSearchResult {
            step: zero,
            cost,
            evaluations,
            wolfe: false,
            zoomed: false,
            non_finite: true,
        };
        if !(cost_new.is_finite() && gtd_new.is_finite()) {
            return non_finite(evaluations);
        }
        if cost_new < best_cost {
            (best_step, best_cost) = (t, cost_new);
        }

        // Bracketing phase.
        let (mut t_prev, mut cost_prev, mut gtd_prev) = (zero, cost, gtd);
        self.gradient_prev.copy_from_slice(gradient);
        let mut done = false;
        let mut trials = 0;
        let mut bracket = [zero; 2];
        let mut bracket_cost = [zero; 2];
        let mut bracket_gtd = [zero; 2];
        let mut bracket_len = 2;
        while trials < max_trials {
            let armijo_fails_or_rising = cost_new > cost + c1 * t * gtd || (trials > 1 && cost_new >= cost_prev);
            if !armijo_fails_or_rising && gtd_new.abs() <= -c2 * gtd {
                bracket[0] = t;
                bracket_cost[0] = cost_new;
                std::mem::swap(&mut self.bracket_gradients[0], &mut self.gradient_new);
                bracket_len = 1;
                done = true;
                break;
            }
            if armijo_fails_or_rising || gtd_new >= zero {
                bracket = [t_prev, t];
                bracket_cost = [cost_prev, cost_new];
                std::mem::swap(&mut self.bracket_gradients[0], &mut self.gradient_prev);
                std::mem::swap(&mut self.bracket_gradients[1], &mut self.gradient_new);
                bracket_gtd = [gtd_prev, gtd_new];
                break;
            }
            let min_step = t + F::of(0.01) * (t - t_prev);
            let max_step = t * F::of(10.0);
            let previous = t;
            t = cubic_interpolate(t_prev, cost_prev, gtd_prev, t, cost_new, gtd_new, Some((min_step, max_step)));
            t_prev = previous;
            cost_prev = cost_new;
            std::mem::swap(&mut self.gradient_prev, &mut self.gradient_new);
            gtd_prev = gtd_new;
            (cost_new, gtd_new) = self.evaluate(objective, x, t, direction);
            evaluations += 1;
            trials += 1;
            if !(cost_new.is_finite() && gtd_new.is_finite()) {
                return LineSearchResult { step: best_step, cost: best_cost, ..non_finite(evaluations) };
            }
            if cost_new < best_cost {
                (best_step, best_cost) = (t, cost_new);
            }
        }
        if trials == max_trials {
            bracket = [zero, t];
            bracket_cost = [cost, cost_new];
            self.bracket_gradients[0].copy_from_slice(gradient);
            std::mem::swap(&mut self.bracket_gradients[1], &mut self.gradient_new);
            bracket_gtd = [gtd, gtd_new];
            bracket_len = 2;
        }

        // Zoom phase.
        let mut insufficient_progress = false;
        let (mut low, mut high) = if bracket_cost[0] <= bracket_cost[bracket_len - 1] { (0, 1) } else { (1, 0) };
        let mut zoomed = false;
        while !done && trials < max_trials {
            if (bracket[1] - bracket[0]).abs() * direction_max < self.tolerance_change {
                break;
            }
            t = cubic_interpolate(
                bracket[0],
                bracket_cost[0],
                bracket_gtd[0],
                bracket[1],
                bracket_cost[1],
                bracket_gtd[1],
                None,
            );
            let bracket_max = py_max(bracket[0], bracket[1]);
            let bracket_min = py_min(bracket[0], bracket[1]);
            let eps = F::of(0.1) * (bracket_max - bracket_min);
            if py_min(bracket_max - t, t - bracket_min) < eps {
                if insufficient_progress || t >= bracket_max || t <= bracket_min {
                    t = if (t - bracket_max).abs() < (t - bracket_min).abs() {
                        bracket_max - eps
                    } else {
                        bracket_min + eps
                    };
                    insufficient_progress = false;
                } else {
                    insufficient_progress = true;
                }
            } else {
                insufficient_progress = false;
            }
            (cost_new, gtd_new) = self.evaluate(objective, x, t, direction);
            evaluations += 1;
            trials += 1;
            zoomed = true;
            if !(cost_new.is_finite() && gtd_new.is_finite()) {
                return LineSearchResult { step: best_step, cost: best_cost, ..non_finite(evaluations) };
            }
            if cost_new < best_cost {
                (best_step, best_cost) = (t, cost_new);
            }
            if cost_new > cost + c1 * t * gtd || cost_new >= bracket_cost[low] {
                bracket[high] = t;
                bracket_cost[high] = cost_new;
                std::mem::swap(&mut self.bracket_gradients[high], &mut self.gradient_new);
                bracket_gtd[high] = gtd_new;
                (low, high) = if bracket_cost[0] <= bracket_cost[1] { (0, 1) } else { (1, 0) };
            } else {
                if gtd_new.abs() <= -c2 * gtd {
                    done = true;
                } else if gtd_new * (bracket[high] - bracket[low]) >= zero {
                    // The old low becomes the new high.
                    bracket[high] = bracket[low];
                    bracket_cost[high] = bracket_cost[low];
                    self.bracket_gradients.swap(0, 1);
                    bracket_gtd[high] = bracket_gtd[low];
                }
                bracket[low] = t;
                bracket_cost[low] = cost_new;
                std::mem::swap(&mut self.bracket_gradients[low], &mut self.gradient_new);
                bracket_gtd[low] = gtd_new;
            }
        }
        gradient.copy_from_slice(&self.bracket_gradients[low]);
        LineSearchResult {
            step: bracket[low],
            cost: bracket_cost[low],
            evaluations,
            wolfe: done,
            zoomed,
            non_finite: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_interpolation_finds_the_minimum_of_a_cubic() {
        // f(x) = x³ − 3x has its local minimum at x = 1; sample it at 0 and 2.
        let f = |x: f64| x * x * x - 3.0 * x;
        let g = |x: f64| 3.0 * x * x - 3.0;
        let t = cubic_interpolate(0.0, f(0.0), g(0.0), 2.0, f(2.0), g(2.0), None);
        assert!((t - 1.0).abs() < 1e-12, "{t}");
        // Bounds clamp it.
        let t = cubic_interpolate(0.0, f(0.0), g(0.0), 2.0, f(2.0), g(2.0), Some((1.5, 3.0)));
        assert_eq!(t, 1.5);
    }

    #[test]
    fn cubic_without_a_real_minimiser_returns_the_middle_of_the_bounds() {
        // d1 = g1 + g2 − 3(f1 − f2)/(x1 − x2) = 3 + 3 − 6 = 0, so d1² − g1·g2 = −9 < 0.
        let t = cubic_interpolate(0.0_f64, 0.0, 3.0, 1.0, 2.0, 3.0, Some((2.0, 4.0)));
        assert_eq!(t, 3.0);
    }
}
