//! nemo-fit's L-BFGS against `torch.optim.LBFGS(line_search_fn="strong_wolfe")`, iterate by
//! iterate, on the fixtures of `python/nemo_torch/fit_golden.py`.
//!
//! The objectives here repeat the script's Python-float arithmetic operation for operation, so
//! both sides see the same cost and gradient bits and a difference can only come from the
//! solver. The solver's reductions follow torch's CPU kernels (`src/linalg.rs`): MKL's AVX-512
//! `ddot` order for dot products, fused multiply-adds for `add_(…, alpha=…)`, ATen's cascade sum
//! for `abs().sum()`. With them every f64 iterate of every fixture problem, Rosenbrock-100's 517
//! included, is torch's to the last bit on the development VM (the test allows 1e-8 relative, the
//! issue's bound, and prints the largest error it saw: 0 on every problem).
//!
//! Why the orders matter, measured by swapping one kernel at a time (2026-12-16):
//! - a plain sequential dot (`Σ aᵢbᵢ` left to right, separate multiply and add): Rosenbrock-2D
//!   and the persisted-state run stay identical (for n = 2 MKL's order is the sequential one);
//!   the scaled quadratic drifts to 1e-11, the line-search problems to 1e-11 and 6e-15; on
//!   Rosenbrock-100 single-ulp differences in `gᵀd`, `yᵀs` and the two-loop's `sᵀq` are amplified
//!   along the valley: 516 iterations and 600 evaluations instead of torch's 517 and 615, iterates
//!   up to 0.2 apart (relative) mid-path, end points 3.6e-6 apart;
//! - `y + αx` with a separate multiply and add instead of torch's fused multiply-add: Rosenbrock-2D
//!   drifts to 7e-13, Rosenbrock-100 takes 517 iterations but 603 evaluations, end point 7.4e-6
//!   off.
//!
//! So the "same counts and final point within 1e-8" on Rosenbrock-100 holds only with
//! torch's orders, and only where MKL picks the kernel it picks here (AVX-512): on an AVX2-only
//! or ARM machine expect the sequential-dot numbers above, not bit equality.
//!
//! The f32 solver runs the same problems; its drift from torch's f64 path is printed and bounded
//! loosely (it is a different arithmetic, not a reimplementation error).

use std::path::PathBuf;

use nemo_fit::{Lbfgs, LbfgsConfig, Objective, Real};
use serde_json::Value;

const FORMAT_VERSION: u64 = 1;
const REGENERATE: &str = "cd /work/main && PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_golden";

fn fixture() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden/fit/lbfgs_torch.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|error| panic!("{}: {error}; regenerate with `{REGENERATE}`", path.display()));
    let document: Value = serde_json::from_str(&text).unwrap_or_else(|error| panic!("{}: {error}", path.display()));
    assert_eq!(
        document["format_version"].as_u64(),
        Some(FORMAT_VERSION),
        "fixture format changed; regenerate with `{REGENERATE}`"
    );
    // The generator checks that its machine's torch rounds dot, add_ and sum as src/linalg.rs
    // does; fixtures from a machine where it does not cannot be matched bit for bit.
    for kernel in ["dot", "add_alpha_fma", "abs_sum"] {
        assert_eq!(
            document["kernel_orders"][kernel].as_bool(),
            Some(true),
            "the fixtures were generated where torch's {kernel} rounds differently from src/linalg.rs"
        );
    }
    document
}

fn floats(value: &Value) -> Vec<f64> {
    value.as_array().map(|a| a.iter().filter_map(Value::as_f64).collect()).unwrap_or_default()
}

fn number(value: &Value, key: &str) -> f64 {
    value[key].as_f64().unwrap_or_else(|| panic!("fixture: missing number {key}"))
}

fn count(value: &Value, key: &str) -> usize {
    value[key].as_u64().unwrap_or_else(|| panic!("fixture: missing count {key}")) as usize
}

/// The script's objectives, same operations in the same order.
#[derive(Debug, Clone)]
enum Problem<F> {
    Rosenbrock { dimension: usize },
    Quadratic { curvatures: Vec<F>, center: Vec<F> },
    PseudoHuber { weights: Vec<F>, center: Vec<F> },
}

impl<F: Real> Problem<F> {
    /// The objective, or `None` for a kind this test does not know (the fitting energy's
    /// problems, which have their own test).
    fn from_fixture(objective: &Value, dimension: usize) -> Option<Self> {
        let cast = |key: &str| floats(&objective[key]).into_iter().map(F::of).collect::<Vec<F>>();
        match objective["kind"].as_str() {
            Some("rosenbrock") => Some(Self::Rosenbrock { dimension }),
            Some("quadratic") => Some(Self::Quadratic { curvatures: cast("curvatures"), center: cast("center") }),
            Some("pseudo_huber") => Some(Self::PseudoHuber { weights: cast("weights"), center: cast("center") }),
            _ => None,
        }
    }
}

impl<F: Real> Objective<F> for Problem<F> {
    fn dimension(&self) -> usize {
        match self {
            Self::Rosenbrock { dimension } => *dimension,
            Self::Quadratic { center, .. } | Self::PseudoHuber { center, .. } => center.len(),
        }
    }

    fn cost_and_gradient(&mut self, x: &[F], gradient: &mut [F]) -> F {
        let mut cost = F::zero();
        gradient.iter_mut().for_each(|g| *g = F::zero());
        match self {
            Self::Rosenbrock { dimension } => {
                for i in 0..*dimension - 1 {
                    let a = x[i + 1] - x[i] * x[i];
                    let b = F::one() - x[i];
                    cost = cost + (F::of(100.0) * a * a + b * b);
                    gradient[i] = gradient[i] + (F::of(-400.0) * x[i] * a - F::of(2.0) * b);
                    gradient[i + 1] = gradient[i + 1] + F::of(200.0) * a;
                }
            }
            Self::Quadratic { curvatures, center } => {
                for i in 0..center.len() {
                    let r = x[i] - center[i];
                    cost = cost + F::of(0.5) * curvatures[i] * r * r;
                    gradient[i] = curvatures[i] * r;
                }
            }
            Self::PseudoHuber { weights, center } => {
                for i in 0..center.len() {
                    let r = x[i] - center[i];
                    let root = (F::one() + r * r).sqrt();
                    cost = cost + weights[i] * (root - F::one());
                    gradient[i] = weights[i] * r / root;
                }
            }
        }
        cost
    }
}

fn config<F: Real>(fixture: &Value) -> LbfgsConfig<F> {
    LbfgsConfig::default()
        .with_learning_rate(F::of(number(fixture, "learning_rate")))
        .with_max_iterations(count(fixture, "max_iterations"))
        .with_max_evaluations(count(fixture, "max_evaluations"))
        .with_tolerance_grad(F::of(number(fixture, "tolerance_grad")))
        .with_tolerance_change(F::of(number(fixture, "tolerance_change")))
        .with_history_size(count(fixture, "history_size"))
}

/// One recorded iterate, in f64.
#[derive(Debug, Clone)]
struct Recorded {
    x: Vec<f64>,
    cost: f64,
    step: f64,
    iteration: usize,
    evaluations: usize,
}

/// Per step: (initial cost, total iterations, total evaluations).
type Steps = Vec<(f64, usize, usize)>;

fn solve<F: Real>(problem: &Value) -> (Vec<Recorded>, Steps, Vec<f64>) {
    let dimension = count(problem, "dimension");
    let name = problem["name"].as_str().unwrap_or("?");
    let mut objective = Problem::<F>::from_fixture(&problem["objective"], dimension)
        .unwrap_or_else(|| panic!("{name}: objective {:?} unknown to this test", problem["objective"]["kind"]));
    let mut solver = Lbfgs::<F>::new(dimension, config(&problem["config"]));
    let mut x: Vec<F> = floats(&problem["x0"]).into_iter().map(F::of).collect();
    let to_f64 = |v: F| v.to_f64().unwrap_or(f64::NAN);
    let mut iterates = Vec::new();
    let mut steps = Vec::new();
    let step_count = problem["steps"].as_array().map_or(0, Vec::len);
    for _ in 0..step_count {
        let report = solver.step_observed(&mut objective, &mut x, &mut |iterate| {
            iterates.push(Recorded {
                x: iterate.x.iter().map(|&v| to_f64(v)).collect(),
                cost: to_f64(iterate.cost),
                step: to_f64(iterate.step),
                iteration: iterate.iteration,
                evaluations: iterate.evaluations,
            });
        });
        steps.push((to_f64(report.initial_cost), report.total_iterations, report.total_evaluations));
    }
    (iterates, steps, x.iter().map(|&v| to_f64(v)).collect())
}

/// `max_i |a_i − b_i| / max_i |b_i|`: the error relative to the vector's scale (iterates pass
/// through zero component-wise, where a per-component relative error means nothing).
fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

fn scalar_error(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn torch_iterates(problem: &Value) -> Vec<Recorded> {
    problem["iterates"]
        .as_array()
        .map(|list| {
            list.iter()
                .map(|i| Recorded {
                    x: floats(&i["x"]),
                    cost: number(i, "cost"),
                    step: number(i, "step"),
                    iteration: count(i, "iteration"),
                    evaluations: count(i, "evaluations"),
                })
                .collect()
        })
        .unwrap_or_default()
}

fn torch_steps(problem: &Value) -> Steps {
    problem["steps"]
        .as_array()
        .map(|list| {
            list.iter().map(|s| (number(s, "initial_cost"), count(s, "n_iter"), count(s, "func_evals"))).collect()
        })
        .unwrap_or_default()
}

/// Problems checked iterate by iterate; Rosenbrock-100 is checked on its counts and end point.
const EVERY_ITERATE: [&str; 5] =
    ["rosenbrock_2d", "scaled_quadratic", "line_search_zoom", "line_search_extrapolate", "rosenbrock_2d_steps"];
const TOLERANCE: f64 = 1e-8;

fn problem<'a>(document: &'a Value, name: &str) -> &'a Value {
    document["problems"]
        .as_array()
        .and_then(|list| list.iter().find(|p| p["name"].as_str() == Some(name)))
        .unwrap_or_else(|| panic!("fixture has no problem {name}; regenerate with `{REGENERATE}`"))
}

#[test]
fn f64_reproduces_every_torch_iterate() {
    let document = fixture();
    for name in EVERY_ITERATE {
        let problem = problem(&document, name);
        let expected = torch_iterates(problem);
        let (iterates, steps, _) = solve::<f64>(problem);
        assert_eq!(iterates.len(), expected.len(), "{name}: iterate count");
        let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
        for (k, (ours, theirs)) in iterates.iter().zip(&expected).enumerate() {
            let x_error = relative_error(&ours.x, &theirs.x);
            let cost_error = scalar_error(ours.cost, theirs.cost);
            let step_error = scalar_error(ours.step, theirs.step);
            assert!(x_error <= TOLERANCE, "{name}: iterate {k}: x differs by {x_error:e} relative");
            assert!(cost_error <= TOLERANCE, "{name}: iterate {k}: cost {} vs torch {}", ours.cost, theirs.cost);
            assert_eq!(
                (ours.iteration, ours.evaluations),
                (theirs.iteration, theirs.evaluations),
                "{name}: iterate {k}: (n_iter, func_evals)"
            );
            worst = (worst.0.max(x_error), worst.1.max(cost_error), worst.2.max(step_error));
        }
        let expected_steps = torch_steps(problem);
        assert_eq!(steps.len(), expected_steps.len());
        for (k, (ours, theirs)) in steps.iter().zip(&expected_steps).enumerate() {
            assert_eq!((ours.1, ours.2), (theirs.1, theirs.2), "{name}: after step() {k}: (n_iter, func_evals)");
            assert!(
                scalar_error(ours.0, theirs.0) <= TOLERANCE,
                "{name}: step() {k} returned {} vs {}",
                ours.0,
                theirs.0
            );
        }
        eprintln!(
            "{name}: {} iterates, max relative error x {:e}, cost {:e}, step {:e}",
            iterates.len(),
            worst.0,
            worst.1,
            worst.2
        );
    }
}

#[test]
fn f64_rosenbrock_100_has_torch_counts_and_end_point() {
    let document = fixture();
    let problem = problem(&document, "rosenbrock_100d");
    let expected = torch_iterates(problem);
    let (iterates, steps, x) = solve::<f64>(problem);
    assert_eq!(steps, torch_steps(problem), "(initial cost, n_iter, func_evals) per step()");
    assert_eq!(iterates.len(), expected.len());
    let final_error = relative_error(&x, &floats(&problem["final_x"]));
    assert!(final_error <= TOLERANCE, "final point differs by {final_error:e} relative");
    let path_error = iterates.iter().zip(&expected).map(|(a, b)| relative_error(&a.x, &b.x)).fold(0.0_f64, f64::max);
    eprintln!(
        "rosenbrock_100d: {} iterates, {} evaluations; final x error {final_error:e}, worst iterate {path_error:e}",
        iterates.len(),
        steps.last().map_or(0, |s| s.2)
    );
}

#[test]
fn f32_drift_from_torch_f64() {
    // f32 follows its own path (rounding at 6e-8 instead of 1e-16, and tolerance_grad 1e-7 is
    // below what f32 gradients resolve); it must still reach the same minimum. Printed: the
    // iterations and evaluations it used and its end point's distance from torch's f64 end point.
    let document = fixture();
    let all = document["problems"].as_array().cloned().unwrap_or_default();
    for problem in &all {
        let name = problem["name"].as_str().unwrap_or("?");
        if Problem::<f32>::from_fixture(&problem["objective"], count(problem, "dimension")).is_none() {
            continue;
        }
        let (iterates, steps, x) = solve::<f32>(problem);
        let torch_final = floats(&problem["final_x"]);
        let drift = relative_error(&x, &torch_final);
        let torch_steps = torch_steps(problem);
        let (ours, theirs) =
            (steps.last().copied().unwrap_or_default(), torch_steps.last().copied().unwrap_or_default());
        eprintln!(
            "f32 {name}: n_iter {} (torch f64 {}), func_evals {} (torch f64 {}), end point drift {drift:e} relative, \
             first divergence above 1e-6 at iterate {:?}",
            ours.1,
            theirs.1,
            ours.2,
            theirs.2,
            iterates.iter().zip(torch_iterates(problem)).position(|(a, b)| relative_error(&a.x, &b.x) > 1e-6)
        );
        assert!(x.iter().all(|v| v.is_finite()), "f32 {name}: non-finite end point");
        // The problems that run to convergence in f64 must end near the same minimum in f32.
        let converged = (number(problem, "final_gradient_max_abs")) <= 1e-4;
        if converged {
            assert!(drift <= 1e-2, "f32 {name}: end point {drift:e} from torch's f64 one");
        }
    }
}
