//! nemo-fit: a general L-BFGS solver with a strong-Wolfe line search that reproduces
//! `torch.optim.LBFGS(line_search_fn="strong_wolfe")` iterate by iterate, Barron's general
//! robust loss, and HMD-NeMo's last stage — the online refinement of the predicted body onto
//! what the headset observed.
//!
//! # The solver, for any smooth problem
//!
//! Implement [`Objective`] (one call returns the cost and writes the gradient), build an
//! [`Lbfgs`] once for the problem's dimension, and call [`Lbfgs::step`]; each call is one
//! `torch.optim.LBFGS.step()` with the same settings ([`LbfgsConfig`]'s `Default` is torch's) and
//! the state carried over, so a loop of steps is torch's loop of steps.
//!
//! ```
//! use nemo_fit::{Lbfgs, LbfgsConfig, Objective};
//!
//! /// f(x, y) = (1 − x)² + 100 (y − x²)², minimum 0 at (1, 1).
//! struct Rosenbrock;
//!
//! impl Objective<f64> for Rosenbrock {
//!     fn dimension(&self) -> usize {
//!         2
//!     }
//!     fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
//!         let (a, b) = (1.0 - x[0], x[1] - x[0] * x[0]);
//!         gradient[0] = -2.0 * a - 400.0 * x[0] * b;
//!         gradient[1] = 200.0 * b;
//!         a * a + 100.0 * b * b
//!     }
//! }
//!
//! // torch's defaults, except: run to convergence in one step, HMD-NeMo's history of 10, and a
//! // change tolerance below the cost's scale at the minimum so it runs into the valley.
//! let config = LbfgsConfig::default().with_max_iterations(200).with_history_size(10).with_tolerance_change(1e-15);
//! let mut solver = Lbfgs::new(2, config);
//! let mut x = [-1.2, 1.0];
//! let report = solver.step(&mut Rosenbrock, &mut x);
//! assert!(report.termination.converged(), "{report:?}");
//! assert!((x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6, "{x:?}");
//! ```
//!
//! What it does that argmin's L-BFGS (the usual Rust choice) leaves to its users, going by
//! their issues:
//! - **One cost-and-gradient call.** argmin asks `CostFunction::cost` and `Gradient::gradient`
//!   separately, so an objective whose gradient shares work with its cost (through forward
//!   kinematics, a network, a simulation) pays twice or caches by hand.
//! - **A curvature guard.** A pair `(s, y)` with `yᵀs ≤ 1e-10` is skipped rather than stored, so
//!   the inverse-Hessian estimate stays positive definite on nonconvex problems.
//! - **Clean exits.** A direction that does not descend ends the step with
//!   [`Termination::NotDescentDirection`]; a NaN or infinite cost or gradient ends it with
//!   [`Termination::NonFiniteCost`] and the parameters at the best finite point seen — never NaN.
//! - **No allocation in a step**: every buffer is sized in [`Lbfgs::new`]; generic over
//!   [`Real`] (f32 and f64).
//!
//! The line search is its own type ([`StrongWolfe`]), usable alone; the termination reasons are
//! an enum ([`Termination`]). `docs/fit.md` has the torch-equivalence measurements.
//!
//! # Robust loss
//!
//! [`robust::barron`] is Barron's general loss ρ(x, α, c) with its α = 0, 2, ±∞ limits selected
//! exactly; [`ScaledBarron`] is HMD-NeMo's scaled form with the paper's hand-tracking setting.

pub mod energy;
pub mod lbfgs;
mod linalg;
pub mod line_search;
pub mod problem;
pub mod refine;
pub mod robust;
pub mod termination;

pub use lbfgs::{Iterate, Lbfgs, LbfgsConfig, Report};
pub use line_search::{LineSearchResult, StrongWolfe, cubic_interpolate};
pub use problem::{Objective, Real};
pub use robust::{ScaledBarron, barron};
pub use termination::Termination;
