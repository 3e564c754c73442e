//! `Y[t, o] = (Σₖ W[o, k] · X[t, k]) + bias[o]` on packed panels (`packed.rs`), register-tiled,
//! in nemo's one accumulation order for products: **each output is one chain of fused
//! multiply-adds over k = 0, 1, …, K−1 from +0, then the bias is added.**
//!
//! The 16 lanes of a vector are 16 different outputs, so no lane is ever summed with another:
//! no reduction, nothing that could depend on the vector width. A tile runs several panels and
//! several tokens side by side (independent chains, enough to hide FMA latency; few enough to
//! stay in registers); the input of token t at k is broadcast to all lanes. Every path —
//! portable, AVX2 + FMA, AVX-512, NEON — computes each chain in the same order with one
//! rounding per step, so they give the same bits.

// Raw pointers into slices whose lengths `matmul_panels` asserts before any loop; SIMD loads
// need them. The CPU features are checked by the callers' `Path`.
#![allow(unsafe_code)]

use std::ops::Range;

use super::kernels::LANES;
use super::packed::PackedRef;
use super::simd::{Lanes16, Scalar16, WeightElem};

/// One tile: panels `p0 + i · stride` for i < `P`, tokens `t0..t0 + MT`, over all inputs; with
/// `prefetch` > 0 each weight load also asks the cache for the line that many elements
/// further on.
///
/// # Safety
/// `w` holds those panels of `inputs` (`W::INPUTS` per element) × 16 and `x` those tokens of
/// `inputs`; the CPU has `V`'s features.
#[inline(always)]
unsafe fn tile<V: Lanes16, W: WeightElem, const P: usize, const MT: usize, const K: usize>(
    w: &[W],
    inputs: usize,
    x: &[f32],
    p0: usize,
    stride: usize,
    t0: usize,
    prefetch: usize,
) -> [[V; P]; MT] {
    // K > 0: `inputs` is known when compiling, so each token's input is a fixed offset from
    // one pointer (with a run-time row length LLVM kept twelve row addresses in flight, a
    // third of the loop's instructions integer adds and stack reloads beside 24 FMAs).
    debug_assert!(K == 0 || K == inputs, "tile compiled for {K} inputs called with {inputs}");
    let inputs = if K > 0 { K } else { inputs };
    // SAFETY: see the contract; every offset stays inside those panels and tokens.
    unsafe {
        let mut acc = [[V::zero(); P]; MT];
        let steps = inputs.div_ceil(W::INPUTS);
        let wp = w.as_ptr().add(p0 * steps * LANES);
        let xp = x.as_ptr().add(t0 * inputs);
        // Index loops over const bounds: LLVM unrolls them and keeps the accumulators in
        // registers.
        #[allow(clippy::needless_range_loop)]
        for j in 0..steps {
            if prefetch > 0 {
                for p in 0..P {
                    V::prefetch(wp.wrapping_add((p * stride * steps + j) * LANES + prefetch));
                }
            }
            if V::WIDEN_PER_PANEL {
                // Each panel's weights widened and used before the next panel's are loaded:
                // P bf16 pairs widened at once (2·P vectors) beside P·MT accumulators spilled
                // on 16 ymm registers (AVX2: 12.5 → ~30 G multiply-adds/s, one token).
                for p in 0..P {
                    let wv = W::load::<V>(wp.add((p * stride * steps + j) * LANES));
                    // Inputs W::INPUTS·j, then the next (a bf16 pair): each chain in input order.
                    for (h, w) in wv.iter().enumerate().take(W::INPUTS) {
                        let k = j * W::INPUTS + h;
                        if k == inputs {
                            break;
                        }
                        for t in 0..MT {
                            acc[t][p] = V::fma(*w, V::splat(*xp.add(t * inputs + k)), acc[t][p]);
                        }
                    }
                }
                continue;
            }
            let mut wv = [[V::zero(); P]; 2];
            for p in 0..P {
                let [a, b] = W::load(wp.add((p * stride * steps + j) * LANES));
                wv[0][p] = a;
                wv[1][p] = b;
            }
            // Inputs W::INPUTS·j, then the next (a bf16 pair): the chain stays in input order.
            for h in 0..W::INPUTS {
                let k = j * W::INPUTS + h;
                if k == inputs {
                    break;
                }
                for t in 0..MT {
                    let xb = V::splat(*xp.add(t * inputs + k));
                    for p in 0..P {
                        acc[t][p] = V::fma(wv[h][p], xb, acc[t][p]);
                    }
                }
            }
        }
        acc
    }
}

/// Where outputs go: `y[t * token_stride + (o - first_row)]` for the outputs a call covers.
pub(crate) struct Out<'a> {
    pub y: &'a mut [f32],
    pub token_stride: usize,
    pub first_row: usize,
}

/// Add the bias and write a tile's valid outputs (panel i of the tile is `p0 + i · stride`).
///
/// # Safety
/// The CPU has `V`'s features; `out` covers those panels (asserted by the caller).
#[inline(always)]
unsafe fn finish<V: Lanes16, const P: usize, const MT: usize>(
    acc: &[[V; P]; MT],
    m: &PackedRef,
    p0: usize,
    stride: usize,
    t0: usize,
    out: &mut Out,
) {
    // SAFETY: forwarded contract; full panels are written with one store inside `y`.
    unsafe {
        for (t, row) in acc.iter().enumerate() {
            for (p, a) in row.iter().enumerate() {
                let o = (p0 + p * stride) * LANES;
                let v = V::add(*a, V::load(m.bias.as_ptr().add(o)));
                let at = (t0 + t) * out.token_stride + (o - out.first_row);
                if o + LANES <= m.outputs {
                    v.store(out.y[at..at + LANES].as_mut_ptr());
                } else {
                    let mut lanes = [0.0f32; LANES];
                    v.store(lanes.as_mut_ptr());
                    let valid = m.outputs - o;
                    out.y[at..at + valid].copy_from_slice(&lanes[..valid]);
                }
            }
        }
    }
}

/// Panels `panels` of the product for tokens `t0..t0 + MT`, `P` panels per tile.
///
/// # Safety
/// As `tile`.
#[inline(always)]
unsafe fn run_tokens<V: Lanes16, W: WeightElem, const P: usize, const MT: usize, const K: usize>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    t0: usize,
    panels: &Range<usize>,
    out: &mut Out,
    prefetch: usize,
) {
    // SAFETY: forwarded contract.
    unsafe {
        let mut p = panels.start;
        while p + P <= panels.end {
            let acc = tile::<V, W, P, MT, K>(w, m.inputs, x, p, 1, t0, prefetch);
            finish::<V, P, MT>(&acc, m, p, 1, t0, out);
            p += P;
        }
        while p < panels.end {
            let acc = tile::<V, W, 1, MT, K>(w, m.inputs, x, p, 1, t0, 0);
            finish::<V, 1, MT>(&acc, m, p, 1, t0, out);
            p += 1;
        }
    }
}

/// Tokens `0..MT` over panels `panels` in tiles of `P` panels taken a `P`-th of the range
/// apart: tile i reads panels `start + i`, `start + q + i`, … with q = len / P, so its P
/// weight streams each run on through q consecutive panels (panels are contiguous in memory)
/// instead of stopping after one. The rest, fewer than P panels, one at a time. Each output's
/// chain is the same as in neighbouring tiles, so are the bits.
///
/// Why (`V::LONG_STREAMS`, AVX2), a lone token (P = 4): from L3, 4-panel tiles over
/// neighbouring panels read their weights at 24–31 GB/s (f32) and 14–26 GB/s (bf16), against
/// 48–56 GB/s for a plain read in four streams on the same AMD EPYC (rings of 17 MB of one
/// shape): each tile started four new streams of 8–20 KB for the hardware prefetcher to find
/// again. A whole frame, in-process A/B: one thread 5.6–6.0 % (f32) and 5.1–6.4 % (bf16)
/// faster, two threads 2.3 % and 1.5 %. Two tokens: `two_tokens_for`.
///
/// # Safety
/// As `tile`, for every panel in `panels`.
#[inline(always)]
unsafe fn run_spread<V: Lanes16, W: WeightElem, const P: usize, const MT: usize, const K: usize>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    panels: &Range<usize>,
    out: &mut Out,
) {
    // SAFETY: forwarded contract.
    unsafe {
        let q = panels.len() / P;
        for i in 0..q {
            let p = panels.start + i;
            let acc = tile::<V, W, P, MT, K>(w, m.inputs, x, p, q, 0, 0);
            finish::<V, P, MT>(&acc, m, p, q, 0, out);
        }
        run_tokens::<V, W, 1, MT, K>(w, m, x, 0, &(panels.start + P * q..panels.end), out, 0);
    }
}

/// The product over panels `panels` for every token: tiles of `P1` panels for a lone token,
/// `PM` panels × up to `MT` (≤ 12) tokens otherwise.
///
/// # Safety
/// The CPU has `V`'s features. (Shapes are asserted here.)
#[inline(always)]
pub(crate) unsafe fn matmul_panels<V: Lanes16, W: WeightElem, const P1: usize, const PM: usize, const MT: usize>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    tokens: usize,
    panels: Range<usize>,
    out: &mut Out,
) {
    assert!((1..=12).contains(&MT));
    assert!(
        panels.end <= m.panels() && w.len() >= m.panels() * m.inputs.div_ceil(W::INPUTS) * LANES,
        "matmul: weight has fewer panels than asked for"
    );
    assert!(m.bias.len() >= m.panels() * LANES, "matmul: bias not padded to whole panels");
    assert_eq!(x.len(), tokens * m.inputs, "matmul: input is not [tokens, in]");
    if tokens > 0 && !panels.is_empty() {
        let first = panels.start * LANES;
        let last = (panels.end * LANES).min(m.outputs);
        assert!(first >= out.first_row, "matmul: output starts after the first row");
        assert!(out.y.len() >= (tokens - 1) * out.token_stride + (last - out.first_row), "matmul: output too small");
    }
    // SAFETY: the asserts above cover every panel and token a tile touches.
    unsafe {
        match (tokens, m.inputs) {
            (1, _) if V::LONG_STREAMS => run_spread::<V, W, P1, 1, 0>(w, m, x, &panels, out),
            (1, _) => run_tokens::<V, W, P1, 1, 0>(w, m, x, 0, &panels, out, 0),
            (2, 128) if V::LONG_STREAMS => two_tokens_for::<V, W, 128>(w, m, x, &panels, out),
            (2, 256) if V::LONG_STREAMS => two_tokens_for::<V, W, 256>(w, m, x, &panels, out),
            (2, 512) if V::LONG_STREAMS => two_tokens_for::<V, W, 512>(w, m, x, &panels, out),
            (2, _) if V::LONG_STREAMS => two_tokens_for::<V, W, 0>(w, m, x, &panels, out),
            (_, 128) => many_tokens::<V, W, P1, PM, MT, 128>(w, m, x, tokens, panels, out),
            (_, 256) => many_tokens::<V, W, P1, PM, MT, 256>(w, m, x, tokens, panels, out),
            (_, 512) => many_tokens::<V, W, P1, PM, MT, 512>(w, m, x, tokens, panels, out),
            _ => many_tokens::<V, W, P1, PM, MT, 0>(w, m, x, tokens, panels, out),
        }
    }
}

/// Two tokens (two avatars stepped together): `run_spread` in tiles of three panels for f32
/// and two for bf16 pairs, so that each weight, feeding two FMAs, comes from one of several
/// streams that run on. `K` as in `tile`.
///
/// Why (`V::LONG_STREAMS`, AVX2): `many_tokens`' one-panel tiles read one stream at a time,
/// and a lone stream from L3 runs at 22–35 GB/s on the AMD EPYC; two FMAs per weight cannot
/// hide that. Two avatars took 1.87× one (one thread, f32: 1177 against 629 µs a frame). Per
/// product, alternated with the one-panel tiles in one process (rings of 17 MB of one shape,
/// 768 × 256, 768 × 128, 512 × 1280, 256 × 512, 512 × 256): f32 in 3-panel tiles 0.63–0.68 of
/// the time (2-panel 0.72–0.76, a one-panel tile with prefetch 0.68–0.76); bf16, which widens
/// each panel's weights in registers, in 2-panel tiles 0.64–0.73 (3-panel 1.15–1.17). Three
/// and four tokens kept their one-panel tiles: 2 × 3 and 2 × 2 tiles were 1.13–1.78× slower.
///
/// # Safety
/// As `matmul_panels`, whose asserts cover every tile.
#[inline(always)]
unsafe fn two_tokens_for<V: Lanes16, W: WeightElem, const K: usize>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    panels: &Range<usize>,
    out: &mut Out,
) {
    // SAFETY: forwarded contract.
    unsafe {
        if W::INPUTS == 1 {
            run_spread::<V, W, 3, 2, K>(w, m, x, panels, out)
        } else {
            run_spread::<V, W, 2, 2, K>(w, m, x, panels, out)
        }
    }
}

/// `matmul_panels` for more than one token; `K` as in `tile` (the widths HMD-NeMo's layers
/// read, 128, 256 and 512, compiled each; any other at run time).
///
/// # Safety
/// As `matmul_panels`, whose asserts cover every tile.
#[inline(always)]
unsafe fn many_tokens<V: Lanes16, W: WeightElem, const P1: usize, const PM: usize, const MT: usize, const K: usize>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    tokens: usize,
    panels: Range<usize>,
    out: &mut Out,
) {
    // SAFETY: forwarded contract.
    unsafe {
        // Where every weight feeds enough FMAs (`V::PREFETCH_FROM_TOKENS` f32 tokens; bf16
        // from half as many), the FMAs are slow enough that the hardware prefetcher falls
        // behind: the first token tile over a panel group asks for the next group. Measured
        // on the Xeon (AVX-512): 32 avatars' 768 × 256 GRU product from memory 116 → 98 µs;
        // one bf16 frame (5 tokens) 404 → 375 µs; a lone f32 frame 1.6 % slower with it. On
        // the AMD EPYC (AVX2), where a 5-token tile walks one panel at a time, it pays for the
        // f32 frame too (`simd.rs`). (For one token, the products are memory-bound and a
        // software prefetch only took load slots: 700 → 805 µs on the Xeon.)
        let uses = tokens * W::INPUTS * std::mem::size_of::<f32>() / std::mem::size_of::<W>();
        let compute_bound = uses >= V::PREFETCH_FROM_TOKENS;
        let next_group = if compute_bound { PM * m.inputs.div_ceil(W::INPUTS) * LANES } else { 0 };
        // Panels outside, tokens inside: each group of PM panels is read from memory once and
        // stays in L1 while every token tile passes over it (the tokens come from L2). Tokens
        // outside streamed the whole matrix once per tile: for 32 avatars' 512 × 1280 decoder
        // (2.6 MB, more than L2) three times from L3.
        //
        // As few token tiles as MT allows, sized evenly (160 tokens: 8 × 12 + 6 × 11, not
        // 13 × 12 + 4): a short last tile has too few independent chains to keep both FMA
        // units busy.
        let tiles = tokens.div_ceil(MT);
        let mut p = panels.start;
        while p < panels.end {
            let group = p..(p + PM).min(panels.end);
            let mut t = 0;
            for i in 0..tiles {
                let n = tokens * (i + 1) / tiles - t;
                let pf = if i == 0 { next_group } else { 0 };
                match n {
                    1 => run_tokens::<V, W, P1, 1, K>(w, m, x, t, &group, out, 0),
                    2 => run_tokens::<V, W, PM, 2, K>(w, m, x, t, &group, out, pf),
                    3 => run_tokens::<V, W, PM, 3, K>(w, m, x, t, &group, out, pf),
                    4 => run_tokens::<V, W, PM, 4, K>(w, m, x, t, &group, out, pf),
                    5 => run_tokens::<V, W, PM, 5, K>(w, m, x, t, &group, out, pf),
                    6 => run_tokens::<V, W, PM, 6, K>(w, m, x, t, &group, out, pf),
                    7 => run_tokens::<V, W, PM, 7, K>(w, m, x, t, &group, out, pf),
                    8 => run_tokens::<V, W, PM, 8, K>(w, m, x, t, &group, out, pf),
                    9 => run_tokens::<V, W, PM, 9, K>(w, m, x, t, &group, out, pf),
                    10 => run_tokens::<V, W, PM, 10, K>(w, m, x, t, &group, out, pf),
                    11 => run_tokens::<V, W, PM, 11, K>(w, m, x, t, &group, out, pf),
                    _ => run_tokens::<V, W, PM, 12, K>(w, m, x, t, &group, out, pf),
                }
                t += n;
            }
            p = group.end;
        }
    }
}

pub(crate) fn matmul_scalar<W: WeightElem>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    tokens: usize,
    panels: Range<usize>,
    out: &mut Out,
) {
    // SAFETY: the portable path needs no CPU feature.
    unsafe { matmul_panels::<Scalar16, W, 2, 1, 2>(w, m, x, tokens, panels, out) }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{matmul_avx2, matmul_avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::tensor::simd::{Avx2x2, Avx512};

    /// 16 ymm registers, two per 16-lane vector: 4 panels × 1 token or 1 × 4 keep 8
    /// accumulator registers.
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(crate) unsafe fn matmul_avx2<W: WeightElem>(
        w: &[W],
        m: &PackedRef,
        x: &[f32],
        tokens: usize,
        panels: Range<usize>,
        out: &mut Out,
    ) {
        // SAFETY: forwarded contract.
        unsafe { matmul_panels::<Avx2x2, W, 4, 1, 5>(w, m, x, tokens, panels, out) }
    }

    /// 32 zmm registers: 8 panels × 1 token, or 2 panels × 12 tokens (24 accumulators, 2
    /// weight vectors, 1 broadcast). Two panels of a 256-input layer are 32 KB, so they stay in
    /// L1 while every group of 12 tokens passes over them (4 × 6 tiles streamed 64 KB per group
    /// from L2: 10–20 % slower for 64 avatars, measured).
    ///
    /// # Safety
    /// The CPU has AVX-512 F, VL, BW and DQ.
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    pub(crate) unsafe fn matmul_avx512<W: WeightElem>(
        w: &[W],
        m: &PackedRef,
        x: &[f32],
        tokens: usize,
        panels: Range<usize>,
        out: &mut Out,
    ) {
        // SAFETY: forwarded contract.
        unsafe { matmul_panels::<Avx512, W, 8, 2, 12>(w, m, x, tokens, panels, out) }
    }
}

/// 32 q registers, four per 16-lane vector: 4 panels × 1 token, 1 × 6.
#[cfg(target_arch = "aarch64")]
pub(crate) fn matmul_neon<W: WeightElem>(
    w: &[W],
    m: &PackedRef,
    x: &[f32],
    tokens: usize,
    panels: Range<usize>,
    out: &mut Out,
) {
    // SAFETY: NEON is part of every aarch64 target.
    unsafe { matmul_panels::<crate::tensor::simd::Neon4, W, 4, 1, 6>(w, m, x, tokens, panels, out) }
}
