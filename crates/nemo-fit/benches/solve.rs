//! Criterion benches of nemo-fit's L-BFGS on Rosenbrock-100 (start (−1.2, 1, …), memory 10,
//! gradient tolerance 1e-5 in max-norm, change tolerance 1e-15, as `scripts/bench_fit.sh`):
//! the whole solve, and one iteration from the middle of the run (a `step` of `max_iter` 1 on a
//! clone of a solver 100 iterations in: one evaluation at the start of the step plus one
//! iteration with its line search).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nemo_fit::{Lbfgs, LbfgsConfig, Objective};

#[path = "../tests/common/rosenbrock.rs"]
mod rosenbrock;

const DIMENSION: usize = 100;

struct Rosenbrock;

impl Objective<f64> for Rosenbrock {
    fn dimension(&self) -> usize {
        DIMENSION
    }

    fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
        rosenbrock::rosenbrock(x, gradient)
    }
}

fn config(max_iterations: usize) -> LbfgsConfig<f64> {
    LbfgsConfig::default()
        .with_history_size(10)
        .with_max_iterations(max_iterations)
        .with_max_evaluations(10 * max_iterations)
        .with_tolerance_grad(1e-5)
        .with_tolerance_change(1e-15)
}

fn start() -> Vec<f64> {
    (0..DIMENSION).map(|i| if i % 2 == 0 { -1.2 } else { 1.0 }).collect()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("rosenbrock100");
    group.bench_function("solve", |b| {
        b.iter(|| {
            let mut solver = Lbfgs::new(DIMENSION, config(100_000));
            let mut x = start();
            black_box(solver.step(&mut Rosenbrock, &mut x));
            x
        })
    });
    let mut warm = Lbfgs::new(DIMENSION, config(1));
    let mut x_warm = start();
    for _ in 0..100 {
        warm.step(&mut Rosenbrock, &mut x_warm);
    }
    group.bench_function("one_iteration", |b| {
        b.iter_batched(
            || (warm.clone(), x_warm.clone()),
            // Returned, so the clone is dropped outside the timed region.
            |(mut solver, mut x)| {
                let report = black_box(solver.step(&mut Rosenbrock, &mut x));
                (solver, x, report)
            },
            criterion::BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
