//! Dot products, matrix–vector and matrix–matrix products in one fixed accumulation order.
//!
//! The order: element i of a dot product is accumulated, with a fused multiply-add, into
//! lane `i mod 16` of 16 partial sums (elements past the last whole block of 16 go to lanes
//! 0, 1, … in order); the lanes are then summed by a fixed tree (8 pairs, 4, 2, 1). The scalar
//! path does exactly that with `f32::mul_add`; AVX2 keeps the 16 lanes in two registers and
//! AVX-512 in one, and FMA rounds once like `mul_add`, so every path gives the same bits.
//! Blocking several rows or tokens together (`matmul.rs`), or splitting rows or tokens over
//! threads (`compute.rs`), never changes a single dot product's order.

// SIMD intrinsics are `unsafe` in Rust; they are confined to this module, each call sits
// behind a run-time feature check (see `Path::detect`), and all memory access is through
// bounds-checked slices split before the loop.
#![allow(unsafe_code)]

use std::ops::Range;
use std::sync::OnceLock;

use super::matmul::Out;

pub const LANES: usize = 16;

/// Which instructions compute the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// Every aarch64 CPU has NEON.
    #[cfg(target_arch = "aarch64")]
    Neon,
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
                if avx512() {
                    return Path::Avx512;
                }
                if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                    return Path::Avx2Fma;
                }
            }
            #[cfg(target_arch = "aarch64")]
            {
                return Path::Neon;
            }
            #[allow(unreachable_code)]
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
            if avx512() {
                v.push(Path::Avx512);
            }
        }
        #[cfg(target_arch = "aarch64")]
        v.push(Path::Neon);
        v
    }
}

/// AVX-512 as the kernels compile it: F, and VL/BW/DQ (every AVX-512 CPU since Skylake-SP has
/// them; without them LLVM leaves zmm16–31 unused and the tiles spill their accumulators).
#[cfg(target_arch = "x86_64")]
fn avx512() -> bool {
    std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx512vl")
        && std::is_x86_feature_detected!("avx512bw")
        && std::is_x86_feature_detected!("avx512dq")
}

/// The fixed tree over 16 lanes: (i, i+8), then (i, i+4), (i, i+2), (i, i+1).
#[inline]
pub(crate) fn reduce(acc: &[f32; LANES]) -> f32 {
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
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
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
        #[cfg(target_arch = "aarch64")]
        Path::Neon => {
            // One 1 x 1 tile (the dot product is never -0, so its "+ 0.0" bias changes nothing).
            let mut y = [0.0f32];
            matmul_rows_on(path, Weights::F32(a), None, a.len(), b, 1, 0..1, &mut Out { y: &mut y, token_stride: 1, first_row: 0 });
            y[0]
        }
    }
}

/// `y[o] = bias[o] + W[o, :] · x` for W row-major [out, in] (PyTorch's `nn.Linear` layout).
pub fn matvec_on(path: Path, w: &[f32], bias: Option<&[f32]>, x: &[f32], y: &mut [f32]) {
    assert_eq!(w.len(), x.len() * y.len(), "matvec: weight is not [out, in]");
    matmul_nt_on(path, w, bias, x, 1, y);
}

/// `Y[t, o] = bias[o] + W[o, :] · X[t, :]` for `tokens` rows of X, register-tiled
/// (`matmul.rs`): each output is the same dot product `dot_on` computes.
pub fn matmul_nt_on(path: Path, w: &[f32], bias: Option<&[f32]>, x: &[f32], tokens: usize, y: &mut [f32]) {
    let inputs = x.len() / tokens.max(1);
    let outputs = w.len() / inputs.max(1);
    assert_eq!(x.len(), tokens * inputs, "matmul: input is not [tokens, in]");
    assert_eq!(y.len(), tokens * outputs, "matmul: output is not [tokens, out]");
    matmul_rows_on(path, Weights::F32(w), bias, inputs, x, tokens, 0..outputs, &mut Out { y, token_stride: outputs, first_row: 0 });
}

/// A weight matrix as stored: f32, or bf16 (each value the upper 16 bits of an f32; the
/// products still run in f32).
#[derive(Debug, Clone, Copy)]
pub enum Weights<'a> {
    F32(&'a [f32]),
    Bf16(&'a [u16]),
}

impl Weights<'_> {
    pub fn len(&self) -> usize {
        match self {
            Weights::F32(w) => w.len(),
            Weights::Bf16(w) => w.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Rows `rows` of `X Wᵀ + b` for every token, written through `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn matmul_rows_on(path: Path, w: Weights, bias: Option<&[f32]>, inputs: usize, x: &[f32], tokens: usize, rows: Range<usize>, out: &mut Out) {
    use super::matmul::matmul_scalar;
    #[cfg(target_arch = "x86_64")]
    use super::matmul::{matmul_avx2, matmul_avx512};
    match (path, w) {
        (Path::Scalar, Weights::F32(w)) => matmul_scalar(w, bias, inputs, x, tokens, rows, out),
        (Path::Scalar, Weights::Bf16(w)) => matmul_scalar(w, bias, inputs, x, tokens, rows, out),
        // SAFETY: `Path::Avx2Fma`/`Avx512` exist only where `detect`/`available` saw the features.
        #[cfg(target_arch = "x86_64")]
        (Path::Avx2Fma, Weights::F32(w)) => unsafe { matmul_avx2(w, bias, inputs, x, tokens, rows, out) },
        #[cfg(target_arch = "x86_64")]
        (Path::Avx2Fma, Weights::Bf16(w)) => unsafe { matmul_avx2(w, bias, inputs, x, tokens, rows, out) },
        #[cfg(target_arch = "x86_64")]
        (Path::Avx512, Weights::F32(w)) => unsafe { matmul_avx512(w, bias, inputs, x, tokens, rows, out) },
        #[cfg(target_arch = "x86_64")]
        (Path::Avx512, Weights::Bf16(w)) => unsafe { matmul_avx512(w, bias, inputs, x, tokens, rows, out) },
        #[cfg(target_arch = "aarch64")]
        (Path::Neon, Weights::F32(w)) => super::matmul::matmul_neon(w, bias, inputs, x, tokens, rows, out),
        #[cfg(target_arch = "aarch64")]
        (Path::Neon, Weights::Bf16(w)) => super::matmul::matmul_neon(w, bias, inputs, x, tokens, rows, out),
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

    /// Every output of the tiled product is exactly `dot_on(Scalar) + bias`: all tile shapes
    /// (full tiles, leftover rows and tokens), input lengths with and without a tail, every
    /// path.
    #[test]
    fn tiled_products_are_the_scalar_dot_products() {
        for inputs in [3, 6, 16, 17, 40, 128, 256] {
            for (outputs, tokens) in [(1, 1), (7, 3), (16, 1), (17, 5), (33, 4), (48, 9), (135, 2), (64, 13)] {
                let (w, x, bias) = (data(outputs * inputs, 7), data(tokens * inputs, 8), data(outputs, 9));
                for path in Path::available() {
                    let mut y = vec![f32::NAN; tokens * outputs];
                    matmul_nt_on(path, &w, Some(&bias), &x, tokens, &mut y);
                    for t in 0..tokens {
                        for o in 0..outputs {
                            let want = dot_on(Path::Scalar, &w[o * inputs..][..inputs], &x[t * inputs..][..inputs]) + bias[o];
                            assert_eq!(y[t * outputs + o].to_bits(), want.to_bits(), "{path:?} in {inputs} out {outputs} tokens {tokens} at ({t}, {o})");
                        }
                    }
                }
            }
        }
    }

    /// bf16 weights give exactly the f32 product of the widened weights.
    #[test]
    fn bf16_weights_are_the_widened_f32_weights() {
        let (inputs, outputs, tokens) = (40, 37, 6);
        let bf16: Vec<u16> = data(outputs * inputs, 10).iter().map(|v| (v.to_bits() >> 16) as u16).collect();
        let widened: Vec<f32> = bf16.iter().map(|b| f32::from_bits(u32::from(*b) << 16)).collect();
        let x = data(tokens * inputs, 11);
        let mut want = vec![0.0; tokens * outputs];
        matmul_nt_on(Path::Scalar, &widened, None, &x, tokens, &mut want);
        for path in Path::available() {
            let mut y = vec![0.0; tokens * outputs];
            matmul_rows_on(path, Weights::Bf16(&bf16), None, inputs, &x, tokens, 0..outputs, &mut Out { y: &mut y, token_stride: outputs, first_row: 0 });
            assert_eq!(y, want, "{path:?}");
        }
    }

    /// 1, 2, 3 and 4 threads, splitting rows (few tokens) or tokens (many): the same bits.
    #[test]
    fn any_thread_count_gives_the_same_bits() {
        use super::super::compute::Compute;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().expect("a thread pool");
        for (inputs, outputs, tokens) in [(256, 768, 1), (256, 512, 5), (128, 768, 64), (512, 135, 3), (1280, 512, 33)] {
            let (w, x, bias) = (data(outputs * inputs, 12), data(tokens * inputs, 13), data(outputs, 14));
            for path in Path::available() {
                let mut want = vec![0.0; tokens * outputs];
                Compute::serial(path).linear(Weights::F32(&w), Some(&bias), &x, tokens, &mut want);
                for threads in 2..=4 {
                    let mut y = vec![f32::NAN; tokens * outputs];
                    pool.install(|| Compute::new(path, threads).linear(Weights::F32(&w), Some(&bias), &x, tokens, &mut y));
                    assert_eq!(y, want, "{path:?}, {threads} threads, [{tokens}, {inputs}] x [{outputs}, {inputs}]");
                }
            }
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
