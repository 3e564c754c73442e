//! Kernel paths, dot products, and the entry points of the matrix products, each in one fixed
//! accumulation order on every path.
//!
//! Dot products (LayerNorm's sums, attention scores; `rows.rs`, re-exported here as `dot_on`):
//! element i is accumulated, with a fused multiply-add, into lane `i mod 16` of 16 partial sums
//! (elements past the last whole block of 16 go to lanes 0, 1, … in order, the block
//! zero-padded); the lanes are then summed by a fixed tree (8 pairs, 4, 2, 1, `reduce`). The
//! portable path does exactly that with `f32::mul_add`; AVX2 keeps the 16 lanes in two
//! registers and AVX-512 in one, and FMA rounds once like `mul_add`, so every path gives the
//! same bits. Matrix products (`matmul.rs`): each output is one FMA chain over its inputs
//! in order, then + bias.
//! Blocking several rows or tokens together (`matmul.rs`), or splitting rows or tokens over
//! threads (`compute.rs`), never changes a single dot product's order.

// SIMD intrinsics are `unsafe` in Rust; they are confined to the `tensor` modules that say so
// (this one, `simd.rs`, `matmul.rs`, `elementwise.rs`), each call sits behind a run-time
// feature check (see `Path::detect`), and memory is reached through slices whose lengths are
// checked before the loop.
#![allow(unsafe_code)]

use std::ops::Range;
use std::sync::OnceLock;

use super::matmul::Out;
use super::packed::{PackedData, PackedMatrix, PackedRef};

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

pub use super::rows::dot_on;

/// `y[o] = bias[o] + W[o, :] · x` for W row-major [out, in] (PyTorch's `nn.Linear` layout),
/// in the products' order (`matmul.rs`). Packs `w` on every call: for tests and one-offs;
/// layers keep a [`PackedMatrix`].
pub fn matvec_on(path: Path, w: &[f32], bias: Option<&[f32]>, x: &[f32], y: &mut [f32]) {
    assert_eq!(w.len(), x.len() * y.len(), "matvec: weight is not [out, in]");
    matmul_nt_on(path, w, bias, x, 1, y);
}

/// `Y[t, o] = W[o, :] · X[t, :] + bias[o]` for `tokens` rows of X (packs `w` on every call,
/// as `matvec_on`).
pub fn matmul_nt_on(path: Path, w: &[f32], bias: Option<&[f32]>, x: &[f32], tokens: usize, y: &mut [f32]) {
    let inputs = x.len() / tokens.max(1);
    let outputs = w.len() / inputs.max(1);
    assert_eq!(x.len(), tokens * inputs, "matmul: input is not [tokens, in]");
    assert_eq!(y.len(), tokens * outputs, "matmul: output is not [tokens, out]");
    let zeros = vec![0.0; outputs];
    let m = PackedMatrix::from_rows(w, bias.unwrap_or(&zeros), outputs, inputs);
    let view = m.view();
    matmul_panels_on(path, &view, x, tokens, 0..view.panels(), &mut Out { y, token_stride: outputs, first_row: 0 });
}

/// Panels `panels` of `X Wᵀ + b` for every token, written through `out`.
pub(crate) fn matmul_panels_on(
    path: Path,
    m: &PackedRef,
    x: &[f32],
    tokens: usize,
    panels: Range<usize>,
    out: &mut Out,
) {
    use super::matmul::matmul_scalar;
    #[cfg(target_arch = "x86_64")]
    use super::matmul::{matmul_avx2, matmul_avx512};
    match (path, m.data) {
        (Path::Scalar, PackedData::F32(w)) => matmul_scalar(w, m, x, tokens, panels, out),
        (Path::Scalar, PackedData::Bf16(w)) => matmul_scalar(w, m, x, tokens, panels, out),
        // SAFETY: `Path::Avx2Fma`/`Avx512` exist only where `detect`/`available` saw the features.
        #[cfg(target_arch = "x86_64")]
        (Path::Avx2Fma, PackedData::F32(w)) => unsafe { matmul_avx2(w, m, x, tokens, panels, out) },
        #[cfg(target_arch = "x86_64")]
        (Path::Avx2Fma, PackedData::Bf16(w)) => unsafe { matmul_avx2(w, m, x, tokens, panels, out) },
        #[cfg(target_arch = "x86_64")]
        (Path::Avx512, PackedData::F32(w)) => unsafe { matmul_avx512(w, m, x, tokens, panels, out) },
        #[cfg(target_arch = "x86_64")]
        (Path::Avx512, PackedData::Bf16(w)) => unsafe { matmul_avx512(w, m, x, tokens, panels, out) },
        #[cfg(target_arch = "aarch64")]
        (Path::Neon, PackedData::F32(w)) => super::matmul::matmul_neon(w, m, x, tokens, panels, out),
        #[cfg(target_arch = "aarch64")]
        (Path::Neon, PackedData::Bf16(w)) => super::matmul::matmul_neon(w, m, x, tokens, panels, out),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::tensor::test_data as data;

    /// The products' order, written out: one `mul_add` chain per output from +0, then + bias.
    fn chain(w: &[f32], x: &[f32]) -> f32 {
        w.iter().zip(x).fold(0.0f32, |acc, (a, b)| a.mul_add(*b, acc))
    }

    /// Every output of the tiled product is exactly its chain + bias: all tile shapes (full
    /// tiles, leftover panels and tokens, outputs not a multiple of 16), every path.
    #[test]
    fn tiled_products_are_the_written_out_chains() {
        for inputs in [1, 3, 6, 16, 17, 40, 128, 256] {
            for (outputs, tokens) in [
                (1, 1),
                (7, 3),
                (16, 1),
                (17, 5),
                (33, 4),
                (48, 9),
                (135, 2),
                (64, 13),
                (130, 7),
                (200, 1),
                (520, 1),
                (40, 26),
                (48, 2),
                (80, 3),
                (96, 4),
                (520, 4),
            ] {
                let (w, x, bias) = (data(outputs * inputs, 7), data(tokens * inputs, 8), data(outputs, 9));
                for path in Path::available() {
                    let mut y = vec![f32::NAN; tokens * outputs];
                    matmul_nt_on(path, &w, Some(&bias), &x, tokens, &mut y);
                    for t in 0..tokens {
                        for o in 0..outputs {
                            let want = chain(&w[o * inputs..][..inputs], &x[t * inputs..][..inputs]) + bias[o];
                            assert_eq!(
                                y[t * outputs + o].to_bits(),
                                want.to_bits(),
                                "{path:?} in {inputs} out {outputs} tokens {tokens} at ({t}, {o})"
                            );
                        }
                    }
                }
            }
        }
    }

    /// bf16 weights give exactly the f32 product of the widened weights: odd input counts
    /// (a pair with a zero half), one token and many, every path.
    #[test]
    fn bf16_weights_are_the_widened_f32_weights() {
        use crate::tensor::packed::{PackedMatrix, bf16_to_f32, f32_to_bf16};
        for (inputs, outputs, tokens) in
            [(40, 37, 6), (41, 37, 1), (3, 20, 13), (1, 16, 2), (255, 64, 12), (41, 48, 3), (40, 80, 4), (255, 33, 2)]
        {
            let w = data(outputs * inputs, 10);
            let widened: Vec<f32> = w.iter().map(|v| bf16_to_f32(f32_to_bf16(*v))).collect();
            let (x, bias) = (data(tokens * inputs, 11), data(outputs, 12));
            let mut want = vec![0.0; tokens * outputs];
            matmul_nt_on(Path::Scalar, &widened, Some(&bias), &x, tokens, &mut want);
            let bf16 = PackedMatrix::from_rows(&w, &bias, outputs, inputs).to_bf16();
            for path in Path::available() {
                let mut y = vec![0.0; tokens * outputs];
                let view = bf16.view();
                matmul_panels_on(
                    path,
                    &view,
                    &x,
                    tokens,
                    0..view.panels(),
                    &mut Out { y: &mut y, token_stride: outputs, first_row: 0 },
                );
                assert_eq!(y, want, "{path:?}, in {inputs} out {outputs} tokens {tokens}");
            }
        }
    }

    /// 1, 2, 3 and 4 threads, splitting panels (few tokens) or tokens (many): the same bits.
    #[test]
    fn any_thread_count_gives_the_same_bits() {
        use super::super::compute::Compute;
        use crate::tensor::packed::PackedMatrix;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().expect("a thread pool");
        for (inputs, outputs, tokens) in
            [(256, 768, 1), (256, 512, 5), (128, 768, 64), (512, 135, 3), (1280, 512, 33), (256, 200, 2)]
        {
            let (w, x, bias) = (data(outputs * inputs, 12), data(tokens * inputs, 13), data(outputs, 14));
            let m = PackedMatrix::from_rows(&w, &bias, outputs, inputs);
            for path in Path::available() {
                let mut want = vec![0.0; tokens * outputs];
                Compute::serial(path).linear(&m.view(), &x, tokens, &mut want);
                for threads in 2..=4 {
                    let mut y = vec![f32::NAN; tokens * outputs];
                    pool.install(|| Compute::new(path, threads).linear(&m.view(), &x, tokens, &mut y));
                    assert_eq!(y, want, "{path:?}, {threads} threads, [{tokens}, {inputs}] x [{outputs}, {inputs}]");
                }
            }
        }
    }

    /// Several single-token products in one split: each output as its own product gives it.
    #[test]
    fn joined_vector_products_are_each_product_alone() {
        use super::super::compute::{Compute, VectorJob};
        use crate::tensor::packed::PackedMatrix;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().expect("a thread pool");
        let shapes = [(128, 768), (256, 768), (3, 32), (512, 135), (256, 9)];
        let mats: Vec<PackedMatrix> = shapes
            .iter()
            .enumerate()
            .map(|(i, (k, o))| PackedMatrix::from_rows(&data(k * o, 20 + i as u32), &data(*o, 30 + i as u32), *o, *k))
            .collect();
        let xs: Vec<Vec<f32>> = shapes.iter().enumerate().map(|(i, (k, _))| data(*k, 40 + i as u32)).collect();
        for path in Path::available() {
            let want: Vec<Vec<f32>> = mats
                .iter()
                .zip(&xs)
                .map(|(m, x)| {
                    let mut y = vec![0.0; m.outputs()];
                    Compute::serial(path).linear(&m.view(), x, 1, &mut y);
                    y
                })
                .collect();
            for threads in 1..=4 {
                let mut ys: Vec<Vec<f32>> = mats.iter().map(|m| vec![f32::NAN; m.outputs()]).collect();
                let jobs = mats.iter().zip(&xs).zip(ys.iter_mut()).map(|((m, x), y)| VectorJob { m: m.view(), x, y });
                pool.install(|| Compute::new(path, threads).vectors(jobs));
                assert_eq!(ys, want, "{path:?}, {threads} threads");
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
