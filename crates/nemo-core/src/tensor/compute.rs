//! Where the kernels run: one instruction path and a number of threads.
//!
//! Threads split a product by whole outputs — contiguous token ranges when there are many
//! tokens (many avatars), contiguous panel (16-output) ranges otherwise (one avatar: each
//! thread streams its share of the weights) — and every output is still computed by one thread in the one
//! accumulation order, so 1 and N threads give the same bits. Splitting runs on the frame's
//! [`Team`](super::team::Team) (one avatar) or the current rayon pool (many) with
//! `team::join`, which needs no allocation.
//!
//! The cuts are fixed, so the same thread reads the same half of every matrix frame after
//! frame and keeps it in its own core's caches. Halves handed out dynamically (whichever
//! thread was free took the next piece) were measured instead: in a frame the encoder's
//! 5-token products then ran slower on two threads than on one (0.85–0.94×, against
//! 1.29–1.43× with fixed halves; AMD EPYC guest, in-process A/B, 2026-12-22).

use std::cell::RefCell;
use std::ops::Range;

use super::kernels::{LANES, Path, matmul_panels_on};
use super::matmul::Out;
use super::packed::PackedRef;

/// Below this many multiply-adds a product stays on one thread: handing work to another
/// core costs about a microsecond.
const MIN_PARALLEL_FMA: usize = 48 * 1024;
/// Panel ranges are cut on whole tiles where they can. Token ranges are cut evenly: the
/// tiles inside each range are sized evenly (`matmul.rs`), so no boundary needs aligning,
/// and an aligned cut left 64 tokens split 24 / 40.
const PANEL_ALIGN: usize = 4;
/// Tokens per thread from which threads split tokens rather than panels.
const TOKENS_PER_THREAD: usize = 12;

/// A kernel path and how many threads may share one product.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Compute {
    pub path: Path,
    pub threads: usize,
}

/// Products one `Compute::vectors` call can take.
pub const MAX_VECTOR_JOBS: usize = 16;

/// One single-token product for [`Compute::vectors`]: `y = W x + b`, x [in], y [out].
#[derive(Debug)]
pub struct VectorJob<'a> {
    pub m: PackedRef<'a>,
    pub x: &'a [f32],
    pub y: &'a mut [f32],
}

/// A job's share of panels and the outputs they write.
struct Share<'a> {
    m: PackedRef<'a>,
    x: &'a [f32],
    y: &'a mut [f32],
    panels: Range<usize>,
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

    /// `Y[t, o] = W[o, :] · X[t, :] + bias[o]`: X [tokens, in], Y [tokens, out].
    pub fn linear(&self, m: &PackedRef, x: &[f32], tokens: usize, y: &mut [f32]) {
        let (inputs, outputs, panels) = (m.inputs, m.outputs, m.panels());
        assert_eq!(x.len(), tokens * inputs, "linear: input is not [tokens, in]");
        assert_eq!(y.len(), tokens * outputs, "linear: output is not [tokens, out]");
        let fma = tokens * outputs * inputs;
        if self.threads == 1 || fma < MIN_PARALLEL_FMA {
            matmul_panels_on(self.path, m, x, tokens, 0..panels, &mut Out { y, token_stride: outputs, first_row: 0 });
        } else if tokens >= TOKENS_PER_THREAD * self.threads {
            split_tokens(self.path, self.threads, m, x, y);
        } else if tokens == 1 {
            split_panels(self.path, self.threads, m, x, 1, 0..panels, y);
        } else {
            let mut scatter = |partial: &mut [f32]| {
                split_panels(self.path, self.threads, m, x, tokens, 0..panels, partial);
                scatter_panels(self.threads, m, tokens, 0..panels, partial, y);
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

impl Compute {
    /// Independent single-token products, split over the threads once for all of them: each
    /// thread computes its share of every product's panels. One split per product costs a
    /// join each (a frame's five GRUs are ten products); the outputs are the same bits.
    pub fn vectors<'a>(&self, jobs: impl IntoIterator<Item = VectorJob<'a>>) {
        let mut shares: [Option<Share<'a>>; MAX_VECTOR_JOBS] = [const { None }; MAX_VECTOR_JOBS];
        let mut count = 0;
        for job in jobs {
            assert!(count < MAX_VECTOR_JOBS, "vectors: more than {MAX_VECTOR_JOBS} products");
            assert!(
                job.x.len() == job.m.inputs && job.y.len() == job.m.outputs,
                "vectors: x is not [in] or y not [out]"
            );
            let panels = 0..job.m.panels();
            shares[count] = Some(Share { m: job.m, x: job.x, y: job.y, panels });
            count += 1;
        }
        split_vectors(self.path, self.threads, &mut shares[..count]);
    }
}

fn split_vectors(path: Path, threads: usize, shares: &mut [Option<Share>]) {
    if threads > 1 {
        let (mut left, mut right): ([Option<Share>; MAX_VECTOR_JOBS], [Option<Share>; MAX_VECTOR_JOBS]) =
            ([const { None }; MAX_VECTOR_JOBS], [const { None }; MAX_VECTOR_JOBS]);
        for (i, slot) in shares.iter_mut().enumerate() {
            let Some(s) = slot.take() else { continue };
            match cut_panels(&s.panels, threads) {
                Some(mid) => {
                    let (ya, yb) = s.y.split_at_mut(outputs_of(&s.m, &(s.panels.start..mid)).len());
                    left[i] = Some(Share { m: s.m, x: s.x, y: ya, panels: s.panels.start..mid });
                    right[i] = Some(Share { m: s.m, x: s.x, y: yb, panels: mid..s.panels.end });
                }
                None => left[i] = Some(s),
            }
        }
        let n = shares.len();
        super::team::join(
            || split_vectors(path, threads / 2, &mut left[..n]),
            || split_vectors(path, threads - threads / 2, &mut right[..n]),
        );
    } else {
        for s in shares.iter_mut().flatten() {
            let rows = outputs_of(&s.m, &s.panels);
            matmul_panels_on(
                path,
                &s.m,
                s.x,
                1,
                s.panels.clone(),
                &mut Out { y: s.y, token_stride: rows.len(), first_row: rows.start },
            );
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

fn split_tokens(path: Path, threads: usize, m: &PackedRef, x: &[f32], y: &mut [f32]) {
    let tokens = x.len() / m.inputs;
    match cut(&(0..tokens), threads, 1) {
        Some(mid) if threads > 1 => {
            let (xa, xb) = x.split_at(mid * m.inputs);
            let (ya, yb) = y.split_at_mut(mid * m.outputs);
            super::team::join(
                || split_tokens(path, threads / 2, m, xa, ya),
                || split_tokens(path, threads - threads / 2, m, xb, yb),
            );
        }
        _ => matmul_panels_on(path, m, x, tokens, 0..m.panels(), &mut Out { y, token_stride: m.outputs, first_row: 0 }),
    }
}

/// Where `split_panels` and `scatter_panels` cut a panel range: on a 4-panel boundary if the
/// range allows one, else on any panel. One function, so the two always cut alike.
fn cut_panels(panels: &Range<usize>, threads: usize) -> Option<usize> {
    cut(panels, threads, PANEL_ALIGN).or_else(|| cut(panels, threads, 1))
}

/// The outputs of panels `panels`, clipped to the matrix.
fn outputs_of(m: &PackedRef, panels: &Range<usize>) -> Range<usize> {
    panels.start * LANES..(panels.end * LANES).min(m.outputs)
}

/// Panels `panels` into `part` [tokens, their outputs] (token-major within the part); the
/// halves of a cut are consecutive blocks of `part`.
fn split_panels(
    path: Path,
    threads: usize,
    m: &PackedRef,
    x: &[f32],
    tokens: usize,
    panels: Range<usize>,
    part: &mut [f32],
) {
    match cut_panels(&panels, threads) {
        Some(mid) if threads > 1 => {
            let (pa, pb) = part.split_at_mut(tokens * outputs_of(m, &(panels.start..mid)).len());
            super::team::join(
                || split_panels(path, threads / 2, m, x, tokens, panels.start..mid, pa),
                || split_panels(path, threads - threads / 2, m, x, tokens, mid..panels.end, pb),
            );
        }
        _ => {
            let rows = outputs_of(m, &panels);
            matmul_panels_on(
                path,
                m,
                x,
                tokens,
                panels,
                &mut Out { y: part, token_stride: rows.len(), first_row: rows.start },
            );
        }
    }
}

/// Copy `split_panels`' blocks into Y [tokens, outputs], cutting exactly as it did.
fn scatter_panels(threads: usize, m: &PackedRef, tokens: usize, panels: Range<usize>, part: &[f32], y: &mut [f32]) {
    match cut_panels(&panels, threads) {
        Some(mid) if threads > 1 => {
            let (pa, pb) = part.split_at(tokens * outputs_of(m, &(panels.start..mid)).len());
            scatter_panels(threads / 2, m, tokens, panels.start..mid, pa, y);
            scatter_panels(threads - threads / 2, m, tokens, mid..panels.end, pb, y);
        }
        _ => {
            let rows = outputs_of(m, &panels);
            let width = rows.len();
            for t in 0..tokens {
                y[t * m.outputs + rows.start..][..width].copy_from_slice(&part[t * width..][..width]);
            }
        }
    }
}
