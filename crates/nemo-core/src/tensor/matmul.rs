//! `Y[t, o] = bias[o] + W[o, :] · X[t, :]`, register-tiled, in the kernels' one accumulation
//! order.
//!
//! A tile keeps one 16-lane accumulator per (row, token) pair and walks the inputs in blocks
//! of 16, so every output is still "element i into lane i mod 16, then the fixed tree" — the
//! tile only decides how many independent dot products run side by side (enough to hide the
//! FMA latency, few enough to stay in registers). Inputs past the last whole block are
//! zero-padded to one more block: a lane that was never written is +0, and `fma(0, 0, lane)`
//! returns the lane unchanged (accumulators start at +0 and round-to-nearest never makes −0
//! from a +0 start), so padding gives the bits of the unpadded order.

// Raw pointers into slices whose lengths `matmul_rows` asserts before any loop; SIMD loads
// need them. The CPU features are checked by the callers' `Path`.
#![allow(unsafe_code)]

use std::ops::Range;

use super::kernels::LANES;
use super::simd::{Lanes16, Scalar16, WeightElem};

/// The most accumulators any tile holds (AVX-512: 16 rows × 1 token or 4 × 4).
const MAX_ACC: usize = 16;

/// One tile: `MR` rows from `o`, `NT` tokens from `t`, each accumulator over all inputs.
///
/// # Safety
/// `w` holds rows `o..o + MR` of `inputs`, `x` tokens `t..t + NT` of `inputs`; the CPU has
/// `V`'s features.
#[inline(always)]
unsafe fn tile<V: Lanes16, W: WeightElem, const MR: usize, const NT: usize>(w: &[W], x: &[f32], inputs: usize, o: usize, t: usize) -> [[V; NT]; MR] {
    let chunks = inputs / LANES;
    let rem = inputs % LANES;
    // SAFETY: see the function's contract; every offset below stays inside those rows.
    unsafe {
        let mut acc = [[V::zero(); NT]; MR];
        let wp = w.as_ptr().add(o * inputs);
        let xp = x.as_ptr().add(t * inputs);
        // Index loops over the const bounds: LLVM unrolls them fully and keeps every
        // accumulator in a register (iterator adaptors here made it spill to the stack).
        #[allow(clippy::needless_range_loop)]
        for c in 0..chunks {
            let off = c * LANES;
            let mut xv = [V::zero(); NT];
            for j in 0..NT {
                xv[j] = V::load(xp.add(j * inputs + off));
            }
            for r in 0..MR {
                let wv: V = W::load(wp.add(r * inputs + off));
                for j in 0..NT {
                    acc[r][j] = V::fma(wv, xv[j], acc[r][j]);
                }
            }
        }
        if rem > 0 {
            let base = chunks * LANES;
            let xv: [V; NT] = std::array::from_fn(|j| {
                let mut pad = [0.0f32; LANES];
                pad[..rem].copy_from_slice(&x[(t + j) * inputs + base..][..rem]);
                V::load(pad.as_ptr())
            });
            for (r, row) in acc.iter_mut().enumerate() {
                let mut pad = [0.0f32; LANES];
                for (p, v) in pad.iter_mut().zip(&w[(o + r) * inputs + base..][..rem]) {
                    *p = v.to_f32();
                }
                let wv = V::load(pad.as_ptr());
                for (a, xj) in row.iter_mut().zip(&xv) {
                    *a = V::fma(wv, *xj, *a);
                }
            }
        }
        acc
    }
}

/// Where outputs go: `y[t * token_stride + (o - first_row)]`.
pub(crate) struct Out<'a> {
    pub y: &'a mut [f32],
    pub token_stride: usize,
    pub first_row: usize,
}

/// Reduce a tile and write `sum + bias` (the bias after the tree, as `dot + b`).
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn finish<V: Lanes16, const MR: usize, const NT: usize>(acc: &[[V; NT]; MR], bias: Option<&[f32]>, o: usize, t: usize, out: &mut Out) {
    // SAFETY: forwarded contract.
    unsafe {
        let mut flat = [V::zero(); MAX_ACC];
        for (r, row) in acc.iter().enumerate() {
            flat[r * NT..(r + 1) * NT].copy_from_slice(row);
        }
        let mut sums = [0.0f32; MAX_ACC];
        V::reduce_all(&flat[..MR * NT], &mut sums[..MR * NT]);
        for r in 0..MR {
            let b = bias.map_or(0.0, |b| b[o + r]);
            for j in 0..NT {
                out.y[(t + j) * out.token_stride + (o + r - out.first_row)] = sums[r * NT + j] + b;
            }
        }
    }
}

/// Rows `rows` of the product for every token, in tiles of `R1` rows × 1 token and `TR` × `TT`.
///
/// # Safety
/// The CPU has `V`'s features. (Shapes are asserted here.)
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn matmul_rows<V: Lanes16, W: WeightElem, const R1: usize, const TR: usize, const TT: usize>(
    w: &[W],
    bias: Option<&[f32]>,
    inputs: usize,
    x: &[f32],
    tokens: usize,
    rows: Range<usize>,
    out: &mut Out,
) {
    assert!(R1 % TR == 0 && R1 <= MAX_ACC && TR * TT <= MAX_ACC);
    assert!(w.len() >= rows.end * inputs, "matmul: weight has fewer rows than asked for");
    assert_eq!(x.len(), tokens * inputs, "matmul: input is not [tokens, in]");
    assert!(bias.is_none_or(|b| b.len() >= rows.end), "matmul: bias shorter than the rows");
    assert!(rows.start >= out.first_row);
    if tokens > 0 && !rows.is_empty() {
        assert!(out.y.len() >= (tokens - 1) * out.token_stride + (rows.end - out.first_row), "matmul: output too small");
    }
    // SAFETY: the asserts above cover every row and token a tile reads.
    unsafe {
        let mut o = rows.start;
        while o + R1 <= rows.end {
            let mut t = 0;
            while t + TT <= tokens {
                for sub in (0..R1).step_by(TR) {
                    let acc = tile::<V, W, TR, TT>(w, x, inputs, o + sub, t);
                    finish::<V, TR, TT>(&acc, bias, o + sub, t, out);
                }
                t += TT;
            }
            while t < tokens {
                let acc = tile::<V, W, R1, 1>(w, x, inputs, o, t);
                finish::<V, R1, 1>(&acc, bias, o, t, out);
                t += 1;
            }
            o += R1;
        }
        while o < rows.end {
            for t in 0..tokens {
                let acc = tile::<V, W, 1, 1>(w, x, inputs, o, t);
                finish::<V, 1, 1>(&acc, bias, o, t, out);
            }
            o += 1;
        }
    }
}

pub(crate) fn matmul_scalar<W: WeightElem>(w: &[W], bias: Option<&[f32]>, inputs: usize, x: &[f32], tokens: usize, rows: Range<usize>, out: &mut Out) {
    // SAFETY: the portable path needs no CPU feature.
    unsafe { matmul_rows::<Scalar16, W, 4, 2, 2>(w, bias, inputs, x, tokens, rows, out) }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{matmul_avx2, matmul_avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::tensor::simd::{Avx2x2, Avx512};

    /// # Safety
    /// The CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(crate) unsafe fn matmul_avx2<W: WeightElem>(w: &[W], bias: Option<&[f32]>, inputs: usize, x: &[f32], tokens: usize, rows: Range<usize>, out: &mut Out) {
        // SAFETY: forwarded contract.
        unsafe { matmul_rows::<Avx2x2, W, 4, 2, 2>(w, bias, inputs, x, tokens, rows, out) }
    }

    /// # Safety
    /// The CPU has AVX-512 F, VL, BW and DQ.
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    pub(crate) unsafe fn matmul_avx512<W: WeightElem>(w: &[W], bias: Option<&[f32]>, inputs: usize, x: &[f32], tokens: usize, rows: Range<usize>, out: &mut Out) {
        // SAFETY: forwarded contract.
        unsafe { matmul_rows::<Avx512, W, 16, 4, 4>(w, bias, inputs, x, tokens, rows, out) }
    }
}

#[cfg(target_arch = "aarch64")]
pub(crate) fn matmul_neon<W: WeightElem>(w: &[W], bias: Option<&[f32]>, inputs: usize, x: &[f32], tokens: usize, rows: Range<usize>, out: &mut Out) {
    // SAFETY: NEON is part of every aarch64 target. 32 q-registers: 4 x 1 and 2 x 2 tiles keep
    // 16 accumulator registers.
    unsafe { matmul_rows::<crate::tensor::simd::Neon4, W, 4, 2, 2>(w, bias, inputs, x, tokens, rows, out) }
}
