//! Times nemo-fit's L-BFGS and argmin's (More–Thuente and Hager–Zhang line searches) on the
//! same problems to the same gradient tolerance, and prints one JSON object per solver and
//! case on stdout (read by `python/nemo_torch/bench_fit.py`, run by `scripts/bench_fit.sh`).
//!
//! `cargo run --release -p nemo-fit --example bench_solvers -- [repetitions]`
//!
//! Every solver: memory 10, stop when the gradient norm is below the case's tolerance
//! (max-norm for nemo-fit, torch and scipy; argmin only offers the 2-norm, which is the
//! stricter test), cost-change tests off (nemo-fit: `tolerance_change` 1e-15; argmin:
//! `tol_cost` 0). A case is a function returning its rows; add one to `CASES`.
//!
//! Cases:
//! - `rosenbrock_100`: Rosenbrock-100 from (−1.2, 1, −1.2, 1, …), tolerance 1e-5.
//! - `fit_frame`: one frame's fitting energy, the problem `l2_left_robust_right` of
//!   `tests/golden/fit/energy_torch.json` (33 parameters, from its x0), tolerance 1e-4
//!   (`FIT_GRADIENT_TOLERANCE`; 1e-5 takes torch 448 iterations, see `bench_fit.py`).
//!   nemo-fit evaluates `FittingEnergy` directly. argmin's `CostFunction` and `Gradient` both
//!   wrap the same `FittingEnergy::cost_and_gradient` call (one keeps the cost, the other the
//!   gradient), so each argmin evaluation of cost and gradient costs two energy calls; its
//!   evaluation column counts them apart.

use std::cell::RefCell;
use std::hint::black_box;
use std::io::Write;
use std::rc::Rc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use argmin::core::{CostFunction, Error, Executor, Gradient, IterState, Solver, State};
use argmin::solver::linesearch::{HagerZhangLineSearch, MoreThuenteLineSearch};
use argmin::solver::quasinewton::LBFGS;
use nemo_fit::energy::FittingEnergy;
use nemo_fit::energy::kinematics::PARAMETER_COUNT;
use nemo_fit::{Lbfgs, LbfgsConfig, Objective};
use serde_json::{Value, json};

#[path = "../tests/common/energy_fixture.rs"]
mod energy_fixture;
#[path = "../tests/common/rosenbrock.rs"]
mod rosenbrock;

use rosenbrock::rosenbrock;

const DIMENSION: usize = 100;
const HISTORY: usize = 10;
const GRADIENT_TOLERANCE: f64 = 1e-5;
const MAX_ITERATIONS: usize = 100_000;
const FIT_GRADIENT_TOLERANCE: f64 = 1e-4;
const FIT_PROBLEM: &str = "l2_left_robust_right";

fn start() -> Vec<f64> {
    (0..DIMENSION).map(|i| if i % 2 == 0 { -1.2 } else { 1.0 }).collect()
}

fn max_abs_gradient(x: &[f64]) -> f64 {
    let mut gradient = vec![0.0; x.len()];
    rosenbrock(x, &mut gradient);
    gradient.iter().fold(0.0, |m, g| m.max(g.abs()))
}

struct NemoRosenbrock;

impl Objective<f64> for NemoRosenbrock {
    fn dimension(&self) -> usize {
        DIMENSION
    }
    fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
        rosenbrock(x, gradient)
    }
}

struct ArgminRosenbrock;

/// argmin's own counters need its `counting` wrapper; these count the calls directly.
static ARGMIN_COSTS: AtomicUsize = AtomicUsize::new(0);
static ARGMIN_GRADIENTS: AtomicUsize = AtomicUsize::new(0);

impl CostFunction for ArgminRosenbrock {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
        ARGMIN_COSTS.fetch_add(1, Ordering::Relaxed);
        let mut gradient = vec![0.0; x.len()];
        Ok(rosenbrock(x, &mut gradient))
    }
}

impl Gradient for ArgminRosenbrock {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, Error> {
        ARGMIN_GRADIENTS.fetch_add(1, Ordering::Relaxed);
        let mut gradient = vec![0.0; x.len()];
        rosenbrock(x, &mut gradient);
        Ok(gradient)
    }
}

/// One solve: (x, iterations, evaluations as text).
type Solve = Box<dyn Fn() -> Result<(Vec<f64>, usize, String), Error>>;

fn nemo_fit() -> Solve {
    Box::new(|| {
        let config = LbfgsConfig::default()
            .with_history_size(HISTORY)
            .with_max_iterations(MAX_ITERATIONS)
            .with_max_evaluations(10 * MAX_ITERATIONS)
            .with_tolerance_grad(GRADIENT_TOLERANCE)
            .with_tolerance_change(1e-15);
        let mut solver = Lbfgs::new(DIMENSION, config);
        let mut x = start();
        let report = solver.step(&mut NemoRosenbrock, &mut x);
        Ok((x, report.iterations, format!("{} cost+gradient", report.evaluations)))
    })
}

/// Iterations and evaluations of a finished argmin run (counters reset by `argmin_reset`).
fn argmin_outcome(state: &argmin::core::IterState<Vec<f64>, Vec<f64>, (), (), (), f64>) -> (Vec<f64>, usize, String) {
    let evaluations = format!(
        "{} cost + {} gradient",
        ARGMIN_COSTS.load(Ordering::Relaxed),
        ARGMIN_GRADIENTS.load(Ordering::Relaxed)
    );
    (state.get_best_param().cloned().unwrap_or_default(), state.get_iter() as usize, evaluations)
}

fn argmin_reset() {
    ARGMIN_COSTS.store(0, Ordering::Relaxed);
    ARGMIN_GRADIENTS.store(0, Ordering::Relaxed);
}

/// One argmin L-BFGS solve from `x0` (memory `HISTORY`, gradient tolerance `tolerance_grad`,
/// cost-change test off) with the line search given, and what it did.
fn argmin_run<O, L>(
    problem: O,
    line_search: L,
    tolerance_grad: f64,
    x0: Vec<f64>,
) -> Result<(Vec<f64>, usize, String), Error>
where
    LBFGS<L, Vec<f64>, Vec<f64>, f64>: Solver<O, IterState<Vec<f64>, Vec<f64>, (), (), (), f64>>,
{
    argmin_reset();
    let solver = LBFGS::new(line_search, HISTORY).with_tolerance_grad(tolerance_grad)?.with_tolerance_cost(0.0)?;
    let result =
        Executor::new(problem, solver).configure(|state| state.param(x0).max_iters(MAX_ITERATIONS as u64)).run()?;
    Ok(argmin_outcome(result.state()))
}

fn argmin_more_thuente() -> Solve {
    Box::new(|| argmin_run(ArgminRosenbrock, MoreThuenteLineSearch::new(), GRADIENT_TOLERANCE, start()))
}

fn argmin_hager_zhang() -> Solve {
    Box::new(|| argmin_run(ArgminRosenbrock, HagerZhangLineSearch::new(), GRADIENT_TOLERANCE, start()))
}

/// A case's cost and max |gradient| at a point (the table's last columns).
type Check = Rc<dyn Fn(&[f64]) -> (f64, f64)>;

fn rosenbrock_check() -> Check {
    Rc::new(|x| {
        let mut gradient = vec![0.0; x.len()];
        (rosenbrock(x, &mut gradient), max_abs_gradient(x))
    })
}

fn time(case: &str, name: &str, solve: &Solve, check: &Check, repetitions: usize) -> Value {
    let mut times_ms = Vec::with_capacity(repetitions);
    let mut last = None;
    for _ in 0..repetitions {
        let begin = Instant::now();
        let outcome = black_box(solve());
        times_ms.push(begin.elapsed().as_secs_f64() * 1e3);
        last = Some(outcome);
    }
    times_ms.sort_by(f64::total_cmp);
    let median_ms = times_ms[times_ms.len() / 2];
    match last {
        Some(Ok((x, iterations, evaluations))) => {
            let (cost, max_abs_gradient) = check(&x);
            json!({
                "case": case, "solver": name, "median_ms": median_ms,
                "per_iteration_us": median_ms * 1e3 / iterations.max(1) as f64, "iterations": iterations,
                "evaluations": evaluations, "final_cost": cost, "final_max_abs_gradient": max_abs_gradient,
                "repetitions": repetitions,
            })
        }
        Some(Err(error)) => json!({"case": case, "solver": name, "error": error.to_string()}),
        None => json!({"case": case, "solver": name, "error": "no repetitions"}),
    }
}

fn rosenbrock_100(repetitions: usize) -> Vec<Value> {
    let solvers: [(&str, Solve); 3] = [
        ("nemo-fit", nemo_fit()),
        ("argmin More-Thuente", argmin_more_thuente()),
        ("argmin Hager-Zhang", argmin_hager_zhang()),
    ];
    let check = rosenbrock_check();
    solvers.iter().map(|(name, solve)| time("rosenbrock_100", name, solve, &check, repetitions)).collect()
}

// ---- fit_frame: one frame's fitting energy from the torch-golden fixtures ----

/// One fixture frame and its start point, owned (the energy borrows it).
struct FitCase {
    frame: energy_fixture::Case,
    x0: Vec<f64>,
}

impl FitCase {
    fn energy(&self) -> FittingEnergy<'_> {
        self.frame.energy()
    }
}

/// The fixture problem `FIT_PROBLEM` (`tests/common/energy_fixture.rs` parses it).
fn fit_case() -> FitCase {
    let v = energy_fixture::fixtures();
    let problem = v["problems"]
        .as_array()
        .and_then(|p| p.iter().find(|p| p["name"] == FIT_PROBLEM))
        .unwrap_or_else(|| panic!("energy_torch.json: no problem {FIT_PROBLEM}"));
    FitCase { frame: energy_fixture::case(&problem["frame"]), x0: energy_fixture::floats(&problem["x0"]) }
}

/// argmin's view of the energy: `cost` and `gradient` each make one full
/// `cost_and_gradient` call (the energy computes both together) and keep their half.
struct ArgminEnergy<'a> {
    energy: RefCell<FittingEnergy<'a>>,
}

impl ArgminEnergy<'_> {
    fn evaluate(&self, x: &[f64]) -> (f64, Vec<f64>) {
        let mut gradient = vec![0.0; PARAMETER_COUNT];
        let cost = self.energy.borrow_mut().cost_and_gradient(x, &mut gradient);
        (cost, gradient)
    }
}

impl CostFunction for ArgminEnergy<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
        ARGMIN_COSTS.fetch_add(1, Ordering::Relaxed);
        Ok(self.evaluate(x).0)
    }
}

impl Gradient for ArgminEnergy<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, Error> {
        ARGMIN_GRADIENTS.fetch_add(1, Ordering::Relaxed);
        Ok(self.evaluate(x).1)
    }
}

fn fit_frame(repetitions: usize) -> Vec<Value> {
    let case = Rc::new(fit_case());
    let nemo: Solve = {
        let case = case.clone();
        Box::new(move || {
            let config = LbfgsConfig::default()
                .with_history_size(HISTORY)
                .with_learning_rate(1.0)
                .with_max_iterations(MAX_ITERATIONS)
                .with_max_evaluations(10 * MAX_ITERATIONS)
                .with_tolerance_grad(FIT_GRADIENT_TOLERANCE)
                .with_tolerance_change(1e-15);
            let mut solver = Lbfgs::new(PARAMETER_COUNT, config);
            let mut energy = case.energy();
            let mut x = case.x0.clone();
            let report = solver.step(&mut energy, &mut x);
            Ok((x, report.iterations, format!("{} cost+gradient", report.evaluations)))
        })
    };
    let more_thuente: Solve = {
        let case = case.clone();
        Box::new(move || {
            let problem = ArgminEnergy { energy: RefCell::new(case.energy()) };
            argmin_run(problem, MoreThuenteLineSearch::new(), FIT_GRADIENT_TOLERANCE, case.x0.clone())
        })
    };
    let hager_zhang: Solve = {
        let case = case.clone();
        Box::new(move || {
            let problem = ArgminEnergy { energy: RefCell::new(case.energy()) };
            argmin_run(problem, HagerZhangLineSearch::new(), FIT_GRADIENT_TOLERANCE, case.x0.clone())
        })
    };
    let check: Check = {
        let case = case.clone();
        Rc::new(move |x| {
            let mut gradient = [0.0; PARAMETER_COUNT];
            let cost = case.energy().cost_and_gradient(x, &mut gradient);
            (cost, gradient.iter().fold(0.0, |m, g| m.max(g.abs())))
        })
    };
    let solvers: [(&str, Solve); 3] =
        [("nemo-fit", nemo), ("argmin More-Thuente", more_thuente), ("argmin Hager-Zhang", hager_zhang)];
    solvers.iter().map(|(name, solve)| time("fit_frame", name, solve, &check, repetitions)).collect()
}

/// The cases; each returns one row per solver.
const CASES: [fn(usize) -> Vec<Value>; 2] = [rosenbrock_100, fit_frame];

fn main() {
    let repetitions = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(21);
    for case in CASES {
        for row in case(repetitions) {
            // A closed pipe (`| head`) ends the program quietly.
            if writeln!(std::io::stdout(), "{row}").is_err() {
                return;
            }
        }
    }
}
