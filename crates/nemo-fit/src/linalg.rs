//! The vector operations the solver needs, each in the rounding order of the torch CPU kernel
//! that `torch.optim.LBFGS` calls for it, so that the f64 path is torch's path bit for bit.
//!
//! What torch 2.15 (pip wheel, MKL 2024.2, AVX-512 dispatch) does on the development VM, found
//! by comparing candidate orders against torch on random vectors of many lengths;
//! `kernel_orders()` in `python/nemo_torch/fit_golden.py` re-checks the models below on every
//! fixture regeneration and records the result, which `tests/torch_lbfgs.rs` requires:
//!
//! - `a.dot(b)` (f64) is MKL's `ddot`: four 8-lane accumulators fed with fused multiply-adds,
//!   element `i` of each 32-block into accumulator `(i / 8) % 4`, lane `i % 8`; the tail's whole
//!   8-vectors into accumulators 0, 1, 0 and its last `n % 8` elements into accumulator 0; then
//!   `(acc0 + acc1) + (acc2 + acc3)` lane by lane and a halving tree over the 8 lanes. [`dot`]
//!   reproduces this bit for bit on every random vector we tried (n = 1 to 160, 200, 300, 1000,
//!   12 vectors each). A different CPU
//!   (AVX2-only, ARM) makes MKL/OpenBLAS pick another order altogether.
//! - `a.add_(b, alpha=s)` uses a fused multiply-add `s·b + a` on every element (vector body and
//!   scalar tail alike): [`axpy`].
//! - `a.abs().sum()` is ATen's cascade sum (`SumKernel.cpp`): 4-lane vectors (this kernel is the
//!   AVX2 build even on AVX-512), 4 vector accumulators, a 4-level cascade every 16 rows, vector
//!   remainder into accumulator 0, then the scalar tail summed first and the four lanes added to
//!   it in order: [`sum_abs`]. Bit for bit for every n from 1 to 5,000 we tried.
//! - `max`, `abs`, `neg` and elementwise products are exact or correctly rounded, order-free.
//!
//! On f32 the same orders are used; they are not torch's f32 orders (torch's f32 path is not a
//! goal), only a fixed, documented order.

use crate::problem::Real;

/// Whether this CPU has FMA and AVX2, so the kernels below can run as inline fused
/// multiply-adds on 256-bit vectors. Without the target features (the workspace builds for
/// baseline x86-64) every `mul_add` is a call into the runtime's software-dispatched `fma`,
/// which made a Rosenbrock-100 iteration four times slower than argmin's. Same bits either way:
/// a fused multiply-add is exactly rounded whoever computes it.
fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `Σ aᵢbᵢ` in MKL's AVX-512 `ddot` order (see the module doc). `a` and `b` have equal lengths.
pub(crate) fn dot<F: Real>(a: &[F], b: &[F]) -> F {
    #[cfg(target_arch = "x86_64")]
    if has_fma() {
        #[allow(unsafe_code, reason = "calling a target_feature function; the CPU feature was checked just above")]
        // SAFETY: the only precondition of a `#[target_feature]` function is that the CPU has the
        // features, which `has_fma` has just confirmed.
        return unsafe { dot_fma(a, b) };
    }
    dot_portable(a, b)
}

/// [`dot_portable`] compiled with inline FMA and AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma,avx2")]
fn dot_fma<F: Real>(a: &[F], b: &[F]) -> F {
    dot_portable(a, b)
}

#[inline(always)]
fn dot_portable<F: Real>(a: &[F], b: &[F]) -> F {
    const LANES: usize = 8;
    const ACCUMULATORS: usize = 4;
    const BLOCK: usize = LANES * ACCUMULATORS;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [[F::zero(); LANES]; ACCUMULATORS];
    let blocks = n / BLOCK;
    for (block_a, block_b) in a.chunks_exact(BLOCK).zip(b.chunks_exact(BLOCK)) {
        for (row, accumulator) in acc.iter_mut().enumerate() {
            for (lane, value) in accumulator.iter_mut().enumerate() {
                let i = row * LANES + lane;
                *value = block_a[i].mul_add(block_b[i], *value);
            }
        }
    }
    // The tail: its whole 8-vectors into accumulators 0, 1, 0 (as MKL does), the last n % 8
    // into 0.
    const TAIL_ROWS: [usize; 3] = [0, 1, 0];
    let tail_start = blocks * BLOCK;
    for i in tail_start..n {
        let row = if i < n - n % LANES { TAIL_ROWS[(i - tail_start) / LANES] } else { 0 };
        let lane = i % LANES;
        acc[row][lane] = a[i].mul_add(b[i], acc[row][lane]);
    }
    let mut lanes = [F::zero(); LANES];
    for (lane, value) in lanes.iter_mut().enumerate() {
        *value = (acc[0][lane] + acc[1][lane]) + (acc[2][lane] + acc[3][lane]);
    }
    let mut width = LANES / 2;
    while width > 0 {
        for lane in 0..width {
            lanes[lane] = lanes[lane] + lanes[lane + width];
        }
        width /= 2;
    }
    lanes[0]
}

/// `y ← y + alpha·x`, each element one fused multiply-add, as torch's `y.add_(x, alpha=alpha)`.
pub(crate) fn axpy<F: Real>(alpha: F, x: &[F], y: &mut [F]) {
    #[cfg(target_arch = "x86_64")]
    if has_fma() {
        #[allow(unsafe_code, reason = "calling a target_feature function; the CPU feature was checked just above")]
        // SAFETY: as in `dot`.
        return unsafe { axpy_fma(alpha, x, y) };
    }
    axpy_portable(alpha, x, y);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma,avx2")]
fn axpy_fma<F: Real>(alpha: F, x: &[F], y: &mut [F]) {
    axpy_portable(alpha, x, y);
}

#[inline(always)]
fn axpy_portable<F: Real>(alpha: F, x: &[F], y: &mut [F]) {
    for (yi, &xi) in y.iter_mut().zip(x) {
        *yi = alpha.mul_add(xi, *yi);
    }
}

/// `out ← x + t·d`, each element one fused multiply-add: torch's `_directional_evaluate`, which
/// adds `t·d` to the parameters with `add_(d, alpha=t)`.
pub(crate) fn point_along<F: Real>(x: &[F], t: F, d: &[F], out: &mut [F]) {
    #[cfg(target_arch = "x86_64")]
    if has_fma() {
        #[allow(unsafe_code, reason = "calling a target_feature function; the CPU feature was checked just above")]
        // SAFETY: as in `dot`.
        return unsafe { point_along_fma(x, t, d, out) };
    }
    point_along_portable(x, t, d, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma,avx2")]
fn point_along_fma<F: Real>(x: &[F], t: F, d: &[F], out: &mut [F]) {
    point_along_portable(x, t, d, out);
}

#[inline(always)]
fn point_along_portable<F: Real>(x: &[F], t: F, d: &[F], out: &mut [F]) {
    for ((o, &xi), &di) in out.iter_mut().zip(x).zip(d) {
        *o = t.mul_add(di, xi);
    }
}

/// `max |vᵢ|` (0 for an empty slice). NaN propagates, as in torch's `abs().max()`: the caller
/// compares the result with a tolerance and a NaN compares false.
pub(crate) fn max_abs<F: Real>(v: &[F]) -> F {
    let mut largest = F::zero();
    for &value in v {
        let magnitude = value.abs();
        if magnitude.is_nan() {
            return magnitude;
        }
        if magnitude > largest {
            largest = magnitude;
        }
    }
    largest
}

/// `Σ |vᵢ|` in ATen's cascade-sum order (see the module doc), as torch's `v.abs().sum()`.
#[allow(clippy::needless_range_loop, reason = "the index loops mirror ATen's multi_row_sum, line for line")]
pub(crate) fn sum_abs<F: Real>(v: &[F]) -> F {
    const LANES: usize = 4;
    const ROWS_AT_ONCE: usize = 4;
    const LEVELS: usize = 4;
    let n = v.len();
    let vectors = n / LANES;
    let rows = vectors / ROWS_AT_ONCE;
    let ceil_log2 = if rows <= 2 { 1 } else { usize::BITS - (rows - 1).leading_zeros() } as usize;
    let level_power = (ceil_log2 / LEVELS).max(4);
    let level_step = 1usize << level_power;
    let level_mask = level_step - 1;
    let load = |vector: usize, lane: usize| v[vector * LANES + lane].abs();

    let mut acc = [[[F::zero(); LANES]; ROWS_AT_ONCE]; LEVELS];
    let add_row = |acc: &mut [[[F; LANES]; ROWS_AT_ONCE]; LEVELS], row: usize| {
        for (k, accumulator) in acc[0].iter_mut().enumerate() {
            for (lane, value) in accumulator.iter_mut().enumerate() {
                *value = *value + load(row * ROWS_AT_ONCE + k, lane);
            }
        }
    };
    let mut row = 0;
    while row + level_step <= rows {
        for _ in 0..level_step {
            add_row(&mut acc, row);
            row += 1;
        }
        for level in 1..LEVELS {
            for k in 0..ROWS_AT_ONCE {
                for lane in 0..LANES {
                    acc[level][k][lane] = acc[level][k][lane] + acc[level - 1][k][lane];
                    acc[level - 1][k][lane] = F::zero();
                }
            }
            if row & (level_mask << (level * level_power)) != 0 {
                break;
            }
        }
    }
    while row < rows {
        add_row(&mut acc, row);
        row += 1;
    }
    let mut partial = acc[0];
    for level in acc.iter().skip(1) {
        for k in 0..ROWS_AT_ONCE {
            for lane in 0..LANES {
                partial[k][lane] = partial[k][lane] + level[k][lane];
            }
        }
    }
    for vector in rows * ROWS_AT_ONCE..vectors {
        for lane in 0..LANES {
            partial[0][lane] = partial[0][lane] + load(vector, lane);
        }
    }
    for k in 1..ROWS_AT_ONCE {
        for lane in 0..LANES {
            partial[0][lane] = partial[0][lane] + partial[k][lane];
        }
    }
    let mut total = F::zero();
    for &value in &v[vectors * LANES..] {
        total = total + value.abs();
    }
    for &value in &partial[0] {
        total = total + value;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_of_two_is_the_plain_sum() {
        let a = [1.0e-3_f64, 3.0];
        let b = [7.0, 1.0e-5];
        assert_eq!(dot(&a, &b), 1.0e-3 * 7.0 + 3.0 * 1.0e-5);
    }

    #[test]
    fn reductions_agree_with_naive_ones_on_integers() {
        // Integers sum exactly in any order, so this checks the indexing, not the rounding.
        for n in [0, 1, 3, 8, 9, 31, 32, 33, 100, 257, 1000, 5000] {
            let a: Vec<f64> = (0..n).map(|i| ((i * 7) % 13) as f64 - 6.0).collect();
            let b: Vec<f64> = (0..n).map(|i| ((i * 5) % 11) as f64 - 5.0).collect();
            let naive_dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let naive_abs: f64 = a.iter().map(|x| x.abs()).sum();
            assert_eq!(dot(&a, &b), naive_dot, "dot, n = {n}");
            assert_eq!(sum_abs(&a), naive_abs, "sum_abs, n = {n}");
        }
    }

    #[test]
    fn the_fma_kernels_and_the_portable_ones_agree_bit_for_bit() {
        let a: Vec<f64> = (0..203).map(|i| ((i as f64) * 0.731).sin() * 10f64.powi(i % 7 - 3)).collect();
        let b: Vec<f64> = (0..203).map(|i| ((i as f64) * 1.37).cos() * 10f64.powi(i % 5 - 2)).collect();
        for n in [0, 1, 2, 7, 8, 9, 31, 32, 33, 47, 100, 203] {
            assert_eq!(dot(&a[..n], &b[..n]).to_bits(), dot_portable(&a[..n], &b[..n]).to_bits(), "n = {n}");
            let (mut y, mut y_portable) = (b[..n].to_vec(), b[..n].to_vec());
            axpy(0.37, &a[..n], &mut y);
            axpy_portable(0.37, &a[..n], &mut y_portable);
            assert_eq!(y, y_portable);
        }
    }

    #[test]
    fn max_abs_propagates_nan() {
        assert!(max_abs(&[1.0_f64, f64::NAN, 3.0]).is_nan());
        assert_eq!(max_abs(&[1.0_f64, -4.0, 3.0]), 4.0);
    }
}
