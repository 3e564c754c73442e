//! A step allocates nothing: every buffer is sized in `Lbfgs::new`. Checked with a global
//! allocator that counts the allocations the test's own thread makes while a step runs.

#![allow(unsafe_code, reason = "a counting global allocator has to implement the unsafe GlobalAlloc trait")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use nemo_fit::{Lbfgs, LbfgsConfig, Objective};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: forwards to the system allocator unchanged; the counter is a side effect.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

struct Rosenbrock(usize);

impl<F: nemo_fit::Real> Objective<F> for Rosenbrock {
    fn dimension(&self) -> usize {
        self.0
    }

    fn cost_and_gradient(&mut self, x: &[F], gradient: &mut [F]) -> F {
        gradient.iter_mut().for_each(|g| *g = F::zero());
        let mut cost = F::zero();
        for i in 0..self.0 - 1 {
            let a = x[i + 1] - x[i] * x[i];
            let b = F::one() - x[i];
            cost = cost + F::of(100.0) * a * a + b * b;
            gradient[i] = gradient[i] + F::of(-400.0) * x[i] * a - F::of(2.0) * b;
            gradient[i + 1] = gradient[i + 1] + F::of(200.0) * a;
        }
        cost
    }
}

fn allocations_during(run: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    run();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

fn check<F: nemo_fit::Real>() {
    let dimension = 100;
    // History 5 so the ring wraps many times.
    let mut solver = Lbfgs::<F>::new(dimension, LbfgsConfig::default().with_history_size(5).with_max_iterations(50));
    let mut x: Vec<F> = (0..dimension).map(|i| F::of(if i % 2 == 0 { -1.2 } else { 1.0 })).collect();
    let mut objective = Rosenbrock(dimension);
    let mut iterates = 0;
    let count = allocations_during(|| {
        for _ in 0..4 {
            solver.step_observed(&mut objective, &mut x, &mut |_| iterates += 1);
        }
        solver.reset();
        solver.step(&mut objective, &mut x);
    });
    assert!(iterates > 100, "only {iterates} iterations: the test would prove little");
    assert_eq!(count, 0, "{count} allocations inside step()");
    // The counter does count this thread's allocations.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
}

#[test]
fn step_allocates_nothing() {
    check::<f64>();
    check::<f32>();
}
