//! Row kernels: LayerNorm over rows and self-attention inside short sequences, written once
//! over the 16-lane trait (`simd.rs`) and compiled per path, like the products.
//!
//! Their sums are the dot products' order (`kernels.rs`): lane `i mod 16` accumulates element
//! i with a fused multiply-add, the last block zero-padded, then the fixed tree. Everything
//! else is element by element — the same IEEE operations in the same order in every lane —
//! so every path gives the portable path's bits. (Before, these loops called the dot product
//! through a dispatch per call and ran their element-wise parts on baseline SSE: a tenth of
//! a 64-avatar frame.)

// SIMD loads through raw pointers into slices whose lengths are checked before each loop;
// each path's function is only called where `Path` saw its CPU features.
#![allow(unsafe_code)]

use super::kernels::{LANES, Path};
use super::math::exp;
use super::simd::{Lanes16, Scalar16};

/// Tokens one sequence may hold (HMD-NeMo has five).
pub const MAX_TOKENS: usize = 16;

/// `Σ a[i]·b[i]` in the dot products' order (`kernels.rs`); with `b` None, `Σ a[i]` as the
/// dot product with ones (`fma(a, 1, acc)` is the correctly rounded `acc + a`). A length that
/// is a multiple of 16 skips the empty padded block, whose `fma(0, 0, lane)` could only turn a
/// −0 lane into +0.
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn dot_or_sum<V: Lanes16>(a: &[f32], b: Option<&[f32]>) -> f32 {
    assert!(b.is_none_or(|b| b.len() == a.len()), "dot of unequal lengths");
    let blocks = a.len() / LANES;
    // SAFETY: block i reads a[16i..16i + 16] inside `a`/`b`; the tail reads padded arrays.
    unsafe {
        let mut acc = V::zero();
        for i in 0..blocks {
            let w = match b {
                Some(b) => V::load(b.as_ptr().add(i * LANES)),
                None => V::splat(1.0),
            };
            acc = V::fma(V::load(a.as_ptr().add(i * LANES)), w, acc);
        }
        let rest = a.len() - blocks * LANES;
        if rest > 0 {
            let (mut ta, mut tb) = ([0.0f32; LANES], [0.0f32; LANES]);
            ta[..rest].copy_from_slice(&a[blocks * LANES..]);
            match b {
                Some(b) => tb[..rest].copy_from_slice(&b[blocks * LANES..]),
                None => tb[..rest].fill(1.0),
            }
            acc = V::fma(V::load(ta.as_ptr()), V::load(tb.as_ptr()), acc);
        }
        acc.sum_tree()
    }
}

/// `Σ a[i]·b[i]` in the dot products' order.
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn dot<V: Lanes16>(a: &[f32], b: &[f32]) -> f32 {
    // SAFETY: forwarded contract.
    unsafe { dot_or_sum::<V>(a, Some(b)) }
}

/// `y[i] = f(x[i])` for the 16-lane `f` and, lane by lane, the scalar `g` doing the same
/// operations on the elements past the last whole block.
#[inline(always)]
unsafe fn map_in_place<V: Lanes16>(
    x: &mut [f32],
    mut f: impl FnMut(V, usize) -> V,
    mut g: impl FnMut(f32, usize) -> f32,
) {
    let blocks = x.len() / LANES;
    // SAFETY: block i covers x[16i..16i + 16].
    unsafe {
        for i in 0..blocks {
            let p = x.as_mut_ptr().add(i * LANES);
            f(V::load(p), i * LANES).store(p);
        }
    }
    for (i, v) in x.iter_mut().enumerate().skip(blocks * LANES) {
        *v = g(*v, i);
    }
}

/// LayerNorm of each row of `x` [rows, d] in place, after adding `residual` (same shape)
/// if given: mean and biased variance in the dot order,
/// `x = (x − mean) · (1 / √(var + eps)) · weight + bias`.
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn layer_norm<V: Lanes16>(x: &mut [f32], residual: Option<&[f32]>, weight: &[f32], bias: &[f32], eps: f32) {
    let d = weight.len();
    for (r, row) in x.chunks_exact_mut(d).enumerate() {
        let n = d as f32;
        // SAFETY: forwarded contract.
        unsafe {
            if let Some(res) = residual {
                let res = &res[r * d..][..d];
                map_in_place::<V>(row, |v, i| V::add(v, V::load(res.as_ptr().add(i))), |v, i| v + res[i]);
            }
            let sum = dot_or_sum::<V>(row, None);
            let mean = sum / n;
            let m = V::splat(mean);
            map_in_place::<V>(row, |v, _| V::sub(v, m), |v, _| v - mean);
            let var = dot::<V>(row, row) / n;
            let inv = 1.0 / (var + eps).sqrt();
            let iv = V::splat(inv);
            map_in_place::<V>(
                row,
                |v, i| V::add(V::mul(V::mul(v, iv), V::load(weight.as_ptr().add(i))), V::load(bias.as_ptr().add(i))),
                |v, i| v * inv * weight[i] + bias[i],
            );
        }
    }
}

/// Self-attention inside each sequence of `qkv` [sequences, tokens, 3·d] (q, k, v of every
/// head side by side, PyTorch's fused projection) into `mixed` [sequences, tokens, d]:
/// scores `q·k · scale` (dot order), softmax with the maximum subtracted, then
/// `mixed = Σⱼ pⱼ vⱼ` from +0 in key order, one multiply and one add per step.
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn attend<V: Lanes16>(qkv: &[f32], mixed: &mut [f32], tokens: usize, heads: usize, d: usize, scale: f32) {
    let hd = d / heads;
    // One head's scores, exponentials and probabilities for every (query i, key j) at
    // i·tokens + j, and per slot its row's maximum, then its row's sum: exp and the
    // division run over all slots at once (25 for five tokens: two vectors, where a row at
    // a time took five, each waiting on the one before). Slots past tokens² are computed
    // and never read. Set up once per call, reused by every sequence and head.
    let (mut p, mut row) = ([0.0f32; MAX_TOKENS * MAX_TOKENS], [0.0f32; MAX_TOKENS * MAX_TOKENS]);
    let slots = (tokens * tokens).next_multiple_of(LANES);
    for (qkv, mixed) in qkv.chunks_exact(tokens * 3 * d).zip(mixed.chunks_exact_mut(tokens * d)) {
        let at = |t: usize, part: usize, h: usize| &qkv[t * 3 * d + part * d + h * hd..][..hd];
        for h in 0..heads {
            for i in 0..tokens {
                let mut max = f32::NEG_INFINITY;
                for j in 0..tokens {
                    // SAFETY: forwarded contract.
                    let v = unsafe { dot::<V>(at(i, 0, h), at(j, 1, h)) } * scale;
                    p[i * tokens + j] = v;
                    max = max.max(v);
                }
                row[i * tokens..][..tokens].fill(max);
            }
            for (v, max) in p[..slots].iter_mut().zip(&row[..slots]) {
                *v = exp(*v - max);
            }
            for i in 0..tokens {
                let sum = p[i * tokens..][..tokens].iter().fold(0.0f32, |acc, e| acc + e);
                row[i * tokens..][..tokens].fill(sum);
            }
            for (v, sum) in p[..slots].iter_mut().zip(&row[..slots]) {
                *v /= sum;
            }
            for i in 0..tokens {
                let probs = &p[i * tokens..][..tokens];
                let out = &mut mixed[i * d + h * hd..][..hd];
                let blocks = hd / LANES;
                // SAFETY: block c covers channels 16c..16c + 16 of this head in `out` and in
                // every value row.
                unsafe {
                    for c in 0..blocks {
                        let mut acc = V::zero();
                        for (j, p) in probs.iter().enumerate() {
                            acc = V::add(acc, V::mul(V::splat(*p), V::load(at(j, 2, h).as_ptr().add(c * LANES))));
                        }
                        acc.store(out.as_mut_ptr().add(c * LANES));
                    }
                }
                for (c, o) in out.iter_mut().enumerate().skip(blocks * LANES) {
                    let mut acc = 0.0f32;
                    for (j, p) in probs.iter().enumerate() {
                        acc += p * at(j, 2, h)[c];
                    }
                    *o = acc;
                }
            }
        }
    }
}

macro_rules! on_path {
    ($path:expr, $f:ident ( $($arg:expr),* )) => {
        match $path {
            // SAFETY: the portable path needs no CPU feature.
            Path::Scalar => unsafe { $f::<Scalar16>($($arg),*) },
            // SAFETY: `Path::Avx2Fma`/`Avx512` exist only where `detect`/`available` saw the
            // features.
            #[cfg(target_arch = "x86_64")]
            Path::Avx2Fma => unsafe { x86::avx2::$f($($arg),*) },
            #[cfg(target_arch = "x86_64")]
            Path::Avx512 => unsafe { x86::avx512::$f($($arg),*) },
            // SAFETY: NEON is part of every aarch64 target.
            #[cfg(target_arch = "aarch64")]
            Path::Neon => unsafe { $f::<super::simd::Neon4>($($arg),*) },
        }
    };
}

/// `a · b` on `path`, in the dot products' order. Panics if the lengths differ (a programming
/// error: layers check shapes when they are built).
pub fn dot_on(path: Path, a: &[f32], b: &[f32]) -> f32 {
    on_path!(path, dot(a, b))
}

/// LayerNorm of every row of `x + residual` (or of `x`) [rows, weight.len()] into `x`, on
/// `path`.
pub fn layer_norm_on(path: Path, x: &mut [f32], residual: Option<&[f32]>, weight: &[f32], bias: &[f32], eps: f32) {
    assert!(
        weight.len() == bias.len() && !weight.is_empty() && x.len().is_multiple_of(weight.len()),
        "layer norm: x is not [rows, d]"
    );
    assert!(residual.is_none_or(|r| r.len() == x.len()), "layer norm: the residual is not x's shape");
    on_path!(path, layer_norm(x, residual, weight, bias, eps))
}

/// Self-attention inside each sequence (see `attend`), on `path`.
pub fn attend_on(path: Path, qkv: &[f32], mixed: &mut [f32], tokens: usize, heads: usize, d: usize, scale: f32) {
    assert!((1..=MAX_TOKENS).contains(&tokens), "attention over {tokens} tokens (1 to {MAX_TOKENS})");
    assert!(heads > 0 && d.is_multiple_of(heads), "attention: {d} channels do not split into {heads} heads");
    assert!(
        qkv.len().is_multiple_of(tokens * 3 * d) && mixed.len() * 3 == qkv.len(),
        "attention: qkv is not [sequences, tokens, 3d] or mixed not [sequences, tokens, d]"
    );
    on_path!(path, attend(qkv, mixed, tokens, heads, d, scale))
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    macro_rules! compiled_for {
        ($name:ident, $features:literal, $lanes:ty) => {
            pub(super) mod $name {
                /// # Safety
                /// The CPU has the features.
                #[target_feature(enable = $features)]
                pub(in super::super) unsafe fn dot(a: &[f32], b: &[f32]) -> f32 {
                    // SAFETY: forwarded contract.
                    unsafe { super::super::dot::<$lanes>(a, b) }
                }

                /// # Safety
                /// The CPU has the features.
                #[target_feature(enable = $features)]
                pub(in super::super) unsafe fn layer_norm(
                    x: &mut [f32],
                    residual: Option<&[f32]>,
                    weight: &[f32],
                    bias: &[f32],
                    eps: f32,
                ) {
                    // SAFETY: forwarded contract.
                    unsafe { super::super::layer_norm::<$lanes>(x, residual, weight, bias, eps) }
                }

                /// # Safety
                /// The CPU has the features.
                #[target_feature(enable = $features)]
                pub(in super::super) unsafe fn attend(
                    qkv: &[f32],
                    mixed: &mut [f32],
                    tokens: usize,
                    heads: usize,
                    d: usize,
                    scale: f32,
                ) {
                    // SAFETY: forwarded contract.
                    unsafe { super::super::attend::<$lanes>(qkv, mixed, tokens, heads, d, scale) }
                }
            }
        };
    }
    compiled_for!(avx2, "avx2,fma", crate::tensor::simd::Avx2x2);
    compiled_for!(avx512, "avx512f,avx512vl,avx512bw,avx512dq", crate::tensor::simd::Avx512);
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::tensor::test_data as data;

    #[test]
    fn every_path_gives_the_same_bits() {
        for n in [0, 1, 7, 15, 16, 17, 31, 128, 255, 256, 1000] {
            let (a, b) = (data(n, 1), data(n, 2));
            let want = dot_on(Path::Scalar, &a, &b);
            for path in Path::available() {
                assert_eq!(dot_on(path, &a, &b).to_bits(), want.to_bits(), "n = {n}, {path:?}");
            }
            let exact: f64 = a.iter().zip(&b).map(|(x, y)| f64::from(*x) * f64::from(*y)).sum();
            assert!((f64::from(want) - exact).abs() < 1e-4 * (1.0 + exact.abs()), "n = {n}");
        }
    }

    #[test]
    fn layer_norm_is_the_same_bits_on_every_path_and_right() {
        for d in [1, 7, 16, 33, 256] {
            let (x, w, b) = (data(3 * d, 1), data(d, 2), data(d, 3));
            let mut want = x.clone();
            layer_norm_on(Path::Scalar, &mut want, None, &w, &b, 1e-5);
            // With a residual: the sum, then the same.
            let (half, rest): (Vec<f32>, Vec<f32>) = x.iter().map(|v| (v * 0.5, v - v * 0.5)).unzip();
            let mut summed = half.clone();
            layer_norm_on(Path::Scalar, &mut summed, Some(&rest), &w, &b, 1e-5);
            let mut direct: Vec<f32> = half.iter().zip(&rest).map(|(a, b)| a + b).collect();
            layer_norm_on(Path::Scalar, &mut direct, None, &w, &b, 1e-5);
            assert_eq!(summed, direct, "d = {d}");
            let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits());
            for path in Path::available() {
                let mut got = x.clone();
                layer_norm_on(path, &mut got, None, &w, &b, 1e-5);
                assert!(same(&got, &want), "{path:?}, d = {d}");
                let mut got = half.clone();
                layer_norm_on(path, &mut got, Some(&rest), &w, &b, 1e-5);
                assert!(same(&got, &summed), "{path:?}, d = {d}, with a residual");
            }
            for (row, out) in x.chunks(d).zip(want.chunks(d)) {
                let mean = row.iter().map(|v| f64::from(*v)).sum::<f64>() / d as f64;
                let var = row.iter().map(|v| (f64::from(*v) - mean).powi(2)).sum::<f64>() / d as f64;
                for i in 0..d {
                    let exact = (f64::from(row[i]) - mean) / (var + 1e-5).sqrt() * f64::from(w[i]) + f64::from(b[i]);
                    assert!((f64::from(out[i]) - exact).abs() < 1e-5, "d = {d}: {} vs {exact}", out[i]);
                }
            }
        }
    }

    #[test]
    fn attention_is_the_same_bits_on_every_path_and_right() {
        for (tokens, heads, hd) in [(1, 1, 16), (5, 4, 64), (5, 2, 24), (16, 3, 7)] {
            let (d, sequences) = (heads * hd, 2);
            let qkv = data(sequences * tokens * 3 * d, 4);
            let scale = 1.0 / (hd as f32).sqrt();
            let mut want = vec![f32::NAN; sequences * tokens * d];
            attend_on(Path::Scalar, &qkv, &mut want, tokens, heads, d, scale);
            for path in Path::available() {
                let mut got = vec![f32::NAN; want.len()];
                attend_on(path, &qkv, &mut got, tokens, heads, d, scale);
                assert!(
                    got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{path:?}, {tokens} tokens, {heads} x {hd}"
                );
            }
            let at = |s: usize, t: usize, part: usize, h: usize, c: usize| {
                f64::from(qkv[(s * tokens + t) * 3 * d + part * d + h * hd + c])
            };
            for s in 0..sequences {
                for h in 0..heads {
                    for i in 0..tokens {
                        let scores: Vec<f64> = (0..tokens)
                            .map(|j| {
                                (0..hd).map(|c| at(s, i, 0, h, c) * at(s, j, 1, h, c)).sum::<f64>() * f64::from(scale)
                            })
                            .collect();
                        let max = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        let e: Vec<f64> = scores.iter().map(|v| (v - max).exp()).collect();
                        let sum: f64 = e.iter().sum();
                        for c in 0..hd {
                            let exact: f64 = (0..tokens).map(|j| e[j] / sum * at(s, j, 2, h, c)).sum();
                            let got = f64::from(want[(s * tokens + i) * d + h * hd + c]);
                            assert!((got - exact).abs() < 1e-5, "{tokens} tokens, {heads} x {hd}: {got} vs {exact}");
                        }
                    }
                }
            }
        }
    }
}
