//! Where the kernels run: one instruction path and a number of threads.
//!
//! Threads split a product by whole outputs — contiguous token ranges when there are many
//! tokens (many avatars), contiguous row ranges otherwise (one avatar: each thread streams its
//! share of the weights) — and every output is still computed by one thread in the one
//! accumulation order, so 1 and N threads give the same bits. Splitting runs on the current
//! rayon pool with `rayon::join`, which needs no allocation.

use std::cell::RefCell;
use std::ops::Range;

use super::kernels::{Path, Weights, matmul_rows_on};
use super::matmul::Out;

/// Below this many multiply-adds a product stays on one thread: handing work to another
/// core costs about a microsecond.
const MIN_PARALLEL_FMA: usize = 48 * 1024;
/// Thread boundaries fall on whole tiles (16 rows, 4 tokens) so no tile is cut short.
const ROW_ALIGN: usize = 16;
const TOKEN_ALIGN: usize = 4;

/// A kernel path and how many threads may share one product.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Compute {
    pub path: Path,
    pub threads: usize,
}

thread_local! {
    /// Per-thread partial outputs of a row split over several tokens (grown once).
    static PARTIAL: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

impl Compute {
    /// One thread on `path`.
    pub fn serial(path: Path) -> Self {
        Self { path, threads: 1 }
    }

    /// `threads` threads (at least 1) on `path`; the caller runs the work inside a rayon pool
    /// of that many threads (`Session::set_threads` does).
    pub fn new(path: Path, threads: usize) -> Self {
        Self { path, threads: threads.max(1) }
    }

    /// `Y[t, o] = bias[o] + W[o, :] · X[t, :]`: W [out, in] row-major, X [tokens, in], Y
    /// [tokens, out].
    pub fn linear(&self, w: Weights, bias: Option<&[f32]>, x: &[f32], tokens: usize, y: &mut [f32]) {
        let inputs = x.len() / tokens.max(1);
        let outputs = w.len() / inputs.max(1);
        assert_eq!(x.len(), tokens * inputs, "linear: input is not [tokens, in]");
        assert_eq!(w.len(), outputs * inputs, "linear: weight is not [out, in]");
        assert_eq!(y.len(), tokens * outputs, "linear: output is not [tokens, out]");
        let fma = tokens * outputs * inputs;
        if self.threads == 1 || fma < MIN_PARALLEL_FMA {
            matmul_rows_on(self.path, w, bias, inputs, x, tokens, 0..outputs, &mut Out { y, token_stride: outputs, first_row: 0 });
        } else if tokens >= TOKEN_ALIGN * self.threads {
            split_tokens(self.path, self.threads, w, bias, inputs, outputs, x, y);
        } else if tokens == 1 {
            split_rows(self.path, self.threads, w, bias, inputs, x, 1, 0..outputs, y);
        } else {
            let mut scatter = |partial: &mut [f32]| {
                split_rows(self.path, self.threads, w, bias, inputs, x, tokens, 0..outputs, partial);
                scatter_rows(self.threads, tokens, outputs, 0..outputs, partial, y);
            };
            PARTIAL.with(|cell| match cell.try_borrow_mut() {
                Ok(mut buf) => {
                    if buf.len() < tokens * outputs {
                        buf.resize(tokens * outputs, 0.0);
                    }
                    scatter(&mut buf[..tokens * outputs]);
                }
                // Re-entered from a stolen job on this thread: a buffer of its own.
                Err(_) => scatter(&mut vec![0.0; tokens * outputs]),
            });
        }
    }
}

/// Where a range of `len` items is cut for `threads` threads (first half gets
/// `threads / 2` of them), on an `align` boundary; `None` when it is too small to cut.
fn cut(range: &Range<usize>, threads: usize, align: usize) -> Option<usize> {
    let len = range.len();
    let share = len * (threads / 2) / threads;
    let mid = range.start + share / align * align;
    (mid > range.start && mid < range.end).then_some(mid)
}

#[allow(clippy::too_many_arguments)]
fn split_tokens(path: Path, threads: usize, w: Weights, bias: Option<&[f32]>, inputs: usize, outputs: usize, x: &[f32], y: &mut [f32]) {
    let tokens = x.len() / inputs;
    match cut(&(0..tokens), threads, TOKEN_ALIGN) {
        Some(mid) if threads > 1 => {
            let (xa, xb) = x.split_at(mid * inputs);
            let (ya, yb) = y.split_at_mut(mid * outputs);
            rayon::join(
                || split_tokens(path, threads / 2, w, bias, inputs, outputs, xa, ya),
                || split_tokens(path, threads - threads / 2, w, bias, inputs, outputs, xb, yb),
            );
        }
        _ => matmul_rows_on(path, w, bias, inputs, x, tokens, 0..outputs, &mut Out { y, token_stride: outputs, first_row: 0 }),
    }
}

/// Rows `rows` into `part` [tokens, rows.len()] (token-major within the part); the halves of a
/// cut are consecutive blocks of `part`.
#[allow(clippy::too_many_arguments)]
fn split_rows(path: Path, threads: usize, w: Weights, bias: Option<&[f32]>, inputs: usize, x: &[f32], tokens: usize, rows: Range<usize>, part: &mut [f32]) {
    match cut(&rows, threads, ROW_ALIGN) {
        Some(mid) if threads > 1 => {
            let (pa, pb) = part.split_at_mut(tokens * (mid - rows.start));
            rayon::join(
                || split_rows(path, threads / 2, w, bias, inputs, x, tokens, rows.start..mid, pa),
                || split_rows(path, threads - threads / 2, w, bias, inputs, x, tokens, mid..rows.end, pb),
            );
        }
        _ => {
            let (first_row, width) = (rows.start, rows.len());
            matmul_rows_on(path, w, bias, inputs, x, tokens, rows, &mut Out { y: part, token_stride: width, first_row });
        }
    }
}

/// Copy `split_rows`' blocks into Y [tokens, outputs], cutting exactly as it did.
fn scatter_rows(threads: usize, tokens: usize, outputs: usize, rows: Range<usize>, part: &[f32], y: &mut [f32]) {
    match cut(&rows, threads, ROW_ALIGN) {
        Some(mid) if threads > 1 => {
            let (pa, pb) = part.split_at(tokens * (mid - rows.start));
            scatter_rows(threads / 2, tokens, outputs, rows.start..mid, pa, y);
            scatter_rows(threads - threads / 2, tokens, outputs, mid..rows.end, pb, y);
        }
        _ => {
            let width = rows.len();
            for t in 0..tokens {
                y[t * outputs + rows.start..][..width].copy_from_slice(&part[t * width..][..width]);
            }
        }
    }
}
