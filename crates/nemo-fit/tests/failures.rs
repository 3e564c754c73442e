//! The clean exits: a non-finite cost or gradient, a direction that does not descend, and a
//! reset. In every case the parameters stay finite and at the best point seen.

use nemo_fit::{Lbfgs, LbfgsConfig, Objective, Termination};

/// ½‖x‖², except that the cost (or, with `nan_gradient`, only the gradient) is NaN where
/// x₀ < `wall`.
struct WalledBowl {
    wall: f64,
    nan_gradient: bool,
}

impl Objective<f64> for WalledBowl {
    fn dimension(&self) -> usize {
        2
    }

    fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
        gradient.copy_from_slice(x);
        let cost = 0.5 * (x[0] * x[0] + x[1] * x[1]);
        if x[0] < self.wall {
            if self.nan_gradient {
                gradient[0] = f64::NAN;
                return cost;
            }
            return f64::NAN;
        }
        cost
    }
}

#[test]
fn nan_cost_in_the_line_search_stops_at_the_best_finite_point() {
    // From (3, 1) with lr 10 the very first trial lands far past the wall at x₀ = −0.5.
    let config = LbfgsConfig::default().with_learning_rate(10.0).with_max_iterations(50);
    for nan_gradient in [false, true] {
        let mut objective = WalledBowl { wall: -0.5, nan_gradient };
        let mut solver = Lbfgs::new(2, config);
        let mut x = [3.0, 1.0];
        let report = solver.step(&mut objective, &mut x);
        assert_eq!(report.termination, Termination::NonFiniteCost, "{report:?}");
        assert!(x.iter().all(|v| v.is_finite()), "{x:?}");
        assert!(x[0] >= -0.5, "left at a point past the wall: {x:?}");
        let mut gradient = [0.0; 2];
        let cost = WalledBowl { wall: f64::NEG_INFINITY, nan_gradient }.cost_and_gradient(&x, &mut gradient);
        assert_eq!(report.cost, cost, "reported cost is the returned point's");
        assert!(report.cost <= report.initial_cost);
    }
}

#[test]
fn nan_cost_at_the_start_leaves_x_alone() {
    let mut objective = WalledBowl { wall: 10.0, nan_gradient: false };
    let mut solver = Lbfgs::new(2, LbfgsConfig::default());
    let mut x = [3.0, 1.0];
    let report = solver.step(&mut objective, &mut x);
    assert_eq!(report.termination, Termination::NonFiniteCost);
    assert_eq!(x, [3.0, 1.0]);
    assert_eq!((report.iterations, report.evaluations), (0, 1));
}

#[test]
fn nan_in_f32_too() {
    struct Walled;
    impl Objective<f32> for Walled {
        fn dimension(&self) -> usize {
            1
        }
        fn cost_and_gradient(&mut self, x: &[f32], gradient: &mut [f32]) -> f32 {
            gradient[0] = x[0];
            if x[0] < 0.0 { f32::NAN } else { 0.5 * x[0] * x[0] }
        }
    }
    let mut solver = Lbfgs::new(1, LbfgsConfig::default().with_learning_rate(100.0));
    let mut x = [2.0_f32];
    let report = solver.step(&mut Walled, &mut x);
    assert_eq!(report.termination, Termination::NonFiniteCost);
    assert!(x[0].is_finite() && x[0] >= 0.0, "{x:?}");
}

/// ½·k·x² with k = 1e200: at x = 1 the cost (5e199) and gradient (1e200) are finite, but gᵀd
/// = −1e400 overflows, so no step along d can be judged.
struct Overflowing;

impl Objective<f64> for Overflowing {
    fn dimension(&self) -> usize {
        2
    }

    fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
        let k = 1e200;
        gradient[0] = k * x[0];
        gradient[1] = k * x[1];
        0.5 * k * x[0] * x[0] + 0.5 * k * x[1] * x[1]
    }
}

#[test]
fn direction_with_a_non_finite_slope_is_not_a_descent_direction() {
    let mut solver = Lbfgs::new(2, LbfgsConfig::default());
    let mut x = [1.0, 1.0];
    let report = solver.step(&mut Overflowing, &mut x);
    assert_eq!(report.termination, Termination::NotDescentDirection, "{report:?}");
    assert_eq!(x, [1.0, 1.0]);
    assert_eq!(report.cost, report.initial_cost);
}

struct Rosenbrock;

impl Objective<f64> for Rosenbrock {
    fn dimension(&self) -> usize {
        2
    }

    fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
        let (a, b) = (1.0 - x[0], x[1] - x[0] * x[0]);
        gradient[0] = -2.0 * a - 400.0 * x[0] * b;
        gradient[1] = 200.0 * b;
        a * a + 100.0 * b * b
    }
}

#[test]
fn reset_makes_the_solver_new_again_and_state_otherwise_persists() {
    let config = LbfgsConfig::default().with_max_iterations(5);
    let mut fresh = Lbfgs::new(2, config);
    let mut reused = Lbfgs::new(2, config);
    let (mut x_fresh, mut x_reused) = ([-1.2, 1.0], [-1.2, 1.0]);
    reused.step(&mut Rosenbrock, &mut x_reused);
    reused.step(&mut Rosenbrock, &mut x_reused);
    // A second step continues (memory kept): it differs from a first step from the same point.
    let mut x_probe = x_reused;
    let continued = reused.clone().step(&mut Rosenbrock, &mut x_probe);
    let mut x_restart = x_reused;
    let restarted = Lbfgs::new(2, config).step(&mut Rosenbrock, &mut x_restart);
    assert_ne!(x_probe, x_restart, "state did not carry over");
    assert!(continued.total_iterations > restarted.total_iterations);

    reused.reset();
    x_reused = [-1.2, 1.0];
    let a = fresh.step(&mut Rosenbrock, &mut x_fresh);
    let b = reused.step(&mut Rosenbrock, &mut x_reused);
    assert_eq!(a, b);
    assert_eq!(x_fresh, x_reused);
}

#[test]
fn budgets_end_the_step() {
    // max_iter 3 alone would leave torch's max_eval at 3·5/4 = 3, spent by the first search.
    let mut solver = Lbfgs::new(2, LbfgsConfig::default().with_max_iterations(3).with_max_evaluations(100));
    let mut x = [-1.2, 1.0];
    let report = solver.step(&mut Rosenbrock, &mut x);
    assert_eq!((report.termination, report.iterations), (Termination::MaxIterations, 3));
    let mut solver = Lbfgs::new(2, LbfgsConfig::default().with_max_iterations(100).with_max_evaluations(7));
    let mut x = [-1.2, 1.0];
    let report = solver.step(&mut Rosenbrock, &mut x);
    assert_eq!(report.termination, Termination::MaxEvaluations);
    // torch's last line search may run one evaluation past the budget.
    assert!((7..=8).contains(&report.evaluations), "{report:?}");
}
