//! Rosenbrock in n-D, cost and gradient summed left to right: the benchmark problem of the
//! criterion bench and `examples/bench_solvers.rs` (`#[path]`-included by both).

/// The cost at `x`; writes the gradient into `gradient`.
pub fn rosenbrock(x: &[f64], gradient: &mut [f64]) -> f64 {
    gradient.iter_mut().for_each(|g| *g = 0.0);
    let mut cost = 0.0;
    for i in 0..x.len() - 1 {
        let a = x[i + 1] - x[i] * x[i];
        let b = 1.0 - x[i];
        cost += 100.0 * a * a + b * b;
        gradient[i] += -400.0 * x[i] * a - 2.0 * b;
        gradient[i + 1] += 200.0 * a;
    }
    cost
}
