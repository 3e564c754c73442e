//! Dot products, matrix–vector and matrix–matrix products in one fixed accumulation order.
//!
//! The order: element i of a dot product is accumulated, with a fused multiply-add, into
//! lane `i mod 16` of 16 partial sums (elements past the last whole block of 16 go to lanes
//! 0, 1, … in order); the lanes are then summed by a fixed tree (8 pairs, 4, 2, 1). The scalar
//! path does exactly that with `f32::mul_add`; AVX2 keeps the 16 lanes in two registers and
//! AVX-512 in one, and FMA rounds once like `mul_add`, so every path gives the same bits.
//! Blocking several rows or tokens together, or splitting rows over threads, never changes a
//! single dot product's order.

// SIMD intrinsics are `unsafe` in Rust; they are confined to this module, each call sits
// behind a run-time feature check (see `Path::detect`), and all memory access is through
// bounds-checked slices split before the loop.
#![allow(unsafe_code)]

use std::sync::OnceLock;

pub const LANES: usize = 16;

/// Which instructions compute the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Path {
    /// The fastest path this CPU runs (once per process); `NEMO_KERNELS=scalar` forces the
    /// portable one.
    pub fn detect() -> Path {
        static PATH: OnceLock<Path> = OnceLock::new();
        *PATH.get_or_init(|| {
            if std::env::var("NEMO_KERNELS").is_ok_and(|v| v == "scalar") {
                return Path::Scalar;
            }
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx512f") {
                    return Path::Avx512;
                }
                if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                    return Path::Avx2Fma;
                }
            }
            Path::Scalar
        })
    }

    /// Every path this CPU can run, the portable one first (for tests and benches).
    pub fn available() -> Vec<Path> {
        let mut v = vec![Path::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                v.push(Path::Avx2Fma);
            }
            if std::is_x86_feature_detected!("avx512f") {
                v.push(Path::Avx512);
            }
        }
        v
    }
}

#[inline]
fn reduce(acc: &[f32; LANES]) -> f32 {
    let mut a = *acc;
    let mut width = LANES / 2;
    while width > 0 {
        for i in 0..width {
            a[i] += a[i + width];
        }
        width /= 2;
    }
    a[0]
}

#[inline]
fn tail(acc: &mut [f32; LANES], a: &[f32], b: &[f32]) {
    for (l, (x, y)) in a.iter().zip(b).enumerate() {
        acc[l] = x.mul_add(*y, acc[l]);
    }
}

fn dot_scalar(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let blocks = a.len() / LANES;
    for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] = ca[l].mul_add(cb[l], acc[l]);
        }
    }
    tail(&mut acc, &a[blocks * LANES..], &b[blocks * LANES..]);
    reduce(&acc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn dot_avx2(a: &[f32], b: &[f32]) -> f32 {
    use std::arch::x86_64::*;
    let blocks = a.len() / LANES;
    let mut acc = [0.0f32; LANES];
    // SAFETY: every load reads 8 floats inside a 16-float chunk of `a`/`b`; the store writes
    // 16 floats into `acc`. The caller checked AVX2 and FMA.
    unsafe {
        let (mut lo, mut hi) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
            lo = _mm256_fmadd_ps(_mm256_loadu_ps(ca.as_ptr()), _mm256_loadu_ps(cb.as_ptr()), lo);
            hi = _mm256_fmadd_ps(_mm256_loadu_ps(ca.as_ptr().add(8)), _mm256_loadu_ps(cb.as_ptr().add(8)), hi);
        }
        _mm256_storeu_ps(acc.as_mut_ptr(), lo);
        _mm256_storeu_ps(acc.as_mut_ptr().add(8), hi);
    }
    tail(&mut acc, &a[blocks * LANES..], &b[blocks * LANES..]);
    reduce(&acc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn dot_avx512(a: &[f32], b: &[f32]) -> f32 {
    use std::arch::x86_64::*;
    let blocks = a.len() / LANES;
    let mut acc = [0.0f32; LANES];
    // SAFETY: every load reads one whole 16-float chunk; the store writes `acc`. The caller
    // checked AVX-512F.
    unsafe {
        let mut v = _mm512_setzero_ps();
        for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
            v = _mm512_fmadd_ps(_mm512_loadu_ps(ca.as_ptr()), _mm512_loadu_ps(cb.as_ptr()), v);
        }
        _mm512_storeu_ps(acc.as_mut_ptr(), v);
    }
    tail(&mut acc, &a[blocks * LANES..], &b[blocks * LANES..]);
    reduce(&acc)
}

/// `a · b` on `path`. Panics if the lengths differ (a programming error: layers check shapes
/// when they are built).
#[inline]
pub fn dot_on(path: Path, a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "dot of unequal lengths");
    match path {
        Path::Scalar => dot_scalar(a, b),
        // SAFETY: `Path::Avx2Fma`/`Avx512` exist only where `detect`/`available` saw the features.
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma => unsafe { dot_avx2(a, b) },
        #[cfg(target_arch = "x86_64")]
        Path::Avx512 => unsafe { dot_avx512(a, b) },
    }
}

/// `y[o] = bias[o] + W[o, :] · x` for W row-major [out, in] (PyTorch's `nn.Linear` layout).
pub fn matvec_on(path: Path, w: &[f32], bias: Option<&[f32]>, x: &[f32], y: &mut [f32]) {
    let inputs = x.len();
    assert_eq!(w.len(), inputs * y.len(), "matvec: weight is not [out, in]");
    for (o, row) in w.chunks_exact(inputs).enumerate() {
        y[o] = dot_on(path, row, x) + bias.map_or(0.0, |b| b[o]);
    }
}

/// `Y[t, o] = bias[o] + W[o, :] · X[t, :]` for `tokens` rows of X: each weight row is read once
/// for all tokens while it is in cache.
pub fn matmul_nt_on(path: Path, w: &[f32], bias: Option<&[f32]>, x: &[f32], tokens: usize, y: &mut [f32]) {
    let inputs = x.len() / tokens.max(1);
    let outputs = w.len() / inputs.max(1);
    assert_eq!(x.len(), tokens * inputs, "matmul: input is not [tokens, in]");
    assert_eq!(y.len(), tokens * outputs, "matmul: output is not [tokens, out]");
    for (o, row) in w.chunks_exact(inputs).enumerate() {
        let b = bias.map_or(0.0, |b| b[o]);
        for t in 0..tokens {
            y[t * outputs + o] = dot_on(path, row, &x[t * inputs..(t + 1) * inputs]) + b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u32) -> Vec<f32> {
        // A small LCG: deterministic inputs with mixed signs and magnitudes.
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((s >> 8) as f32 / (1 << 24) as f32 - 0.5) * 4.0
            })
            .collect()
    }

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
    fn matmul_equals_matvec_per_token() {
        let (w, x, bias) = (data(12 * 37, 3), data(5 * 37, 4), data(12, 5));
        for path in Path::available() {
            let mut y = vec![0.0; 5 * 12];
            matmul_nt_on(path, &w, Some(&bias), &x, 5, &mut y);
            for t in 0..5 {
                let mut row = vec![0.0; 12];
                matvec_on(path, &w, Some(&bias), &x[t * 37..(t + 1) * 37], &mut row);
                assert_eq!(&y[t * 12..(t + 1) * 12], &row[..]);
            }
        }
    }
}
