//! Sixteen f32 lanes on each instruction set, behind one trait, so the tiled products in
//! `matmul.rs` are written once and compiled once per path.
//!
//! Every implementation computes the same thing lane by lane: `fma` is a fused multiply-add
//! (one rounding), `add` one IEEE addition; lanes never mix.

// SIMD intrinsics are `unsafe`; every function here is only reached through a path that
// `Path::detect`/`Path::available` saw the CPU support, and every pointer comes from a slice
// whose length the caller checked (see `matmul.rs`).
#![allow(unsafe_code)]

use super::kernels::LANES;
use super::packed::bf16_to_f32;

/// A weight element: an f32, or a pair of bf16 (two inputs' weights in one u32, see
/// `packed.rs`) widened exactly on load.
pub(crate) trait WeightElem: Copy + Send + Sync {
    /// Inputs one element holds per lane.
    const INPUTS: usize;
    /// The 16 lanes at `p`, widened: input `INPUTS·j` in `[0]`, `INPUTS·j + 1` in `[1]`
    /// (bf16 pairs only).
    ///
    /// # Safety
    /// `p` points at 16 readable elements; the CPU has `V`'s features.
    unsafe fn load<V: Lanes16>(p: *const Self) -> [V; 2];
}

impl WeightElem for f32 {
    const INPUTS: usize = 1;
    #[inline(always)]
    unsafe fn load<V: Lanes16>(p: *const Self) -> [V; 2] {
        // SAFETY: forwarded contract. The second vector is never read (and optimised away).
        unsafe { [V::load(p), V::zero()] }
    }
}

impl WeightElem for u32 {
    const INPUTS: usize = 2;
    #[inline(always)]
    unsafe fn load<V: Lanes16>(p: *const Self) -> [V; 2] {
        // SAFETY: forwarded contract.
        unsafe { V::load_bf16_pairs(p) }
    }
}

/// Sixteen f32 lanes.
pub(crate) trait Lanes16: Copy {
    /// Whether a tile widens and uses one panel's weights at a time (`matmul.rs`): where the
    /// register file cannot hold every panel's widened weights beside the accumulators.
    const WIDEN_PER_PANEL: bool = false;
    /// f32 tokens from which a product's tiles prefetch the next panel group (`matmul.rs`).
    const PREFETCH_FROM_TOKENS: usize = 8;
    /// Whether a lone token's tiles take their panels a quarter of the range apart, so that
    /// each weight stream runs on (`matmul.rs`, `run_spread`). Measured on AVX2 only; the
    /// AVX-512 tiles keep the layout their 1.05× was measured with.
    const LONG_STREAMS: bool = false;
    /// # Safety (all methods)
    /// The CPU has this path's features; pointers cover 16 elements.
    unsafe fn zero() -> Self;
    unsafe fn load(p: *const f32) -> Self;
    /// 16 bf16 pairs → (low halves, high halves) as f32: `pair << 16` and `pair & 0xFFFF_0000`.
    unsafe fn load_bf16_pairs(p: *const u32) -> [Self; 2];
    unsafe fn fma(a: Self, b: Self, acc: Self) -> Self;
    unsafe fn store(self, p: *mut f32);
    unsafe fn splat(v: f32) -> Self;
    unsafe fn add(a: Self, b: Self) -> Self;
    unsafe fn sub(a: Self, b: Self) -> Self;
    unsafe fn mul(a: Self, b: Self) -> Self;
    /// The 16 lanes summed by the fixed tree of `kernels.rs`: (i, i + 8), (i, i + 4),
    /// (i, i + 2), (0, 1).
    #[inline(always)]
    unsafe fn sum_tree(self) -> f32 {
        let mut lanes = [0.0f32; LANES];
        // SAFETY: 16 writable floats; the caller's contract covers the features.
        unsafe { self.store(lanes.as_mut_ptr()) };
        super::kernels::reduce(&lanes)
    }
    /// Ask for the cache line at `p` (any address: a prefetch never faults). A hint only: it
    /// changes no result.
    #[inline(always)]
    fn prefetch<T>(_p: *const T) {}
}

/// The portable path: plain arrays, `f32::mul_add` (correctly rounded everywhere).
#[derive(Clone, Copy)]
pub(crate) struct Scalar16([f32; LANES]);

impl Lanes16 for Scalar16 {
    #[inline(always)]
    unsafe fn zero() -> Self {
        Scalar16([0.0; LANES])
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        // SAFETY: the caller guarantees 16 readable floats at `p`.
        Scalar16(std::array::from_fn(|l| unsafe { *p.add(l) }))
    }
    #[inline(always)]
    unsafe fn load_bf16_pairs(p: *const u32) -> [Self; 2] {
        // SAFETY: the caller guarantees 16 readable elements at `p`.
        let pairs: [u32; LANES] = std::array::from_fn(|l| unsafe { *p.add(l) });
        [Scalar16(pairs.map(|v| bf16_to_f32(v as u16))), Scalar16(pairs.map(|v| f32::from_bits(v & 0xFFFF_0000)))]
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, acc: Self) -> Self {
        Scalar16(std::array::from_fn(|l| a.0[l].mul_add(b.0[l], acc.0[l])))
    }
    #[inline(always)]
    unsafe fn splat(v: f32) -> Self {
        Scalar16([v; LANES])
    }
    #[inline(always)]
    unsafe fn add(a: Self, b: Self) -> Self {
        Scalar16(std::array::from_fn(|l| a.0[l] + b.0[l]))
    }
    #[inline(always)]
    unsafe fn sub(a: Self, b: Self) -> Self {
        Scalar16(std::array::from_fn(|l| a.0[l] - b.0[l]))
    }
    #[inline(always)]
    unsafe fn mul(a: Self, b: Self) -> Self {
        Scalar16(std::array::from_fn(|l| a.0[l] * b.0[l]))
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        for (l, v) in self.0.iter().enumerate() {
            // SAFETY: the caller guarantees 16 writable floats at `p`.
            unsafe { *p.add(l) = *v };
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2x2, Avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::Lanes16;

    /// Two 8-lane AVX2 registers: lanes 0–7 and 8–15.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2x2(__m256, __m256);

    impl Lanes16 for Avx2x2 {
        const WIDEN_PER_PANEL: bool = true;
        // One frame's five encoder tokens (a one-panel tile of 5 tokens, one stream of
        // weights): f32 one thread 850–910 → 600–810 µs over three interleaved rounds on the
        // AMD EPYC (Zen 3, a noisy shared L3). From 3 (not 4): three f32 tokens (three
        // avatars) 0.65–0.76 of the time per product, alternated in one process.
        const PREFETCH_FROM_TOKENS: usize = 3;
        const LONG_STREAMS: bool = true;
        #[inline(always)]
        unsafe fn sum_tree(self) -> f32 {
            // SAFETY: AVX checked by the caller. Lanes 0–7 plus lanes 8–15, then the rest.
            unsafe { sum_tree8(_mm256_add_ps(self.0, self.1)) }
        }
        #[inline(always)]
        fn prefetch<T>(p: *const T) {
            // SAFETY: a prefetch reads nothing architecturally and never faults; SSE is baseline.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.cast()) }
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            // SAFETY: AVX2 checked by the caller.
            unsafe { Avx2x2(_mm256_setzero_ps(), _mm256_setzero_ps()) }
        }
        #[inline(always)]
        unsafe fn load(p: *const f32) -> Self {
            // SAFETY: 16 readable floats at `p`; AVX2 checked.
            unsafe { Avx2x2(_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8))) }
        }
        #[inline(always)]
        unsafe fn load_bf16_pairs(p: *const u32) -> [Self; 2] {
            // SAFETY: 16 readable u32 at `p`; AVX2 checked.
            unsafe {
                let (a, b) = (_mm256_loadu_si256(p.cast()), _mm256_loadu_si256(p.add(8).cast()));
                let high = _mm256_set1_epi32(0xFFFF_0000u32 as i32);
                let low = |v| _mm256_castsi256_ps(_mm256_slli_epi32::<16>(v));
                let high = |v| _mm256_castsi256_ps(_mm256_and_si256(v, high));
                [Avx2x2(low(a), low(b)), Avx2x2(high(a), high(b))]
            }
        }
        #[inline(always)]
        unsafe fn fma(a: Self, b: Self, acc: Self) -> Self {
            // SAFETY: FMA checked by the caller.
            unsafe { Avx2x2(_mm256_fmadd_ps(a.0, b.0, acc.0), _mm256_fmadd_ps(a.1, b.1, acc.1)) }
        }
        #[inline(always)]
        unsafe fn splat(v: f32) -> Self {
            // SAFETY: AVX checked by the caller.
            unsafe { Avx2x2(_mm256_set1_ps(v), _mm256_set1_ps(v)) }
        }
        #[inline(always)]
        unsafe fn add(a: Self, b: Self) -> Self {
            // SAFETY: AVX checked by the caller.
            unsafe { Avx2x2(_mm256_add_ps(a.0, b.0), _mm256_add_ps(a.1, b.1)) }
        }
        #[inline(always)]
        unsafe fn sub(a: Self, b: Self) -> Self {
            // SAFETY: AVX checked by the caller.
            unsafe { Avx2x2(_mm256_sub_ps(a.0, b.0), _mm256_sub_ps(a.1, b.1)) }
        }
        #[inline(always)]
        unsafe fn mul(a: Self, b: Self) -> Self {
            // SAFETY: AVX checked by the caller.
            unsafe { Avx2x2(_mm256_mul_ps(a.0, b.0), _mm256_mul_ps(a.1, b.1)) }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32) {
            // SAFETY: 16 writable floats at `p`.
            unsafe {
                _mm256_storeu_ps(p, self.0);
                _mm256_storeu_ps(p.add(8), self.1);
            }
        }
    }

    /// The tree's steps after (i, i + 8), on 8 lanes in a ymm register, in registers.
    ///
    /// # Safety
    /// The CPU has AVX.
    #[inline(always)]
    unsafe fn sum_tree8(s8: __m256) -> f32 {
        // SAFETY: forwarded contract.
        unsafe {
            let s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps::<1>(s8));
            let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
            _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2)))
        }
    }

    /// One AVX-512 register.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512);

    impl Lanes16 for Avx512 {
        #[inline(always)]
        unsafe fn sum_tree(self) -> f32 {
            // SAFETY: AVX-512 F/DQ checked by the caller. The low eight lanes plus the high.
            unsafe { sum_tree8(_mm256_add_ps(_mm512_castps512_ps256(self.0), _mm512_extractf32x8_ps::<1>(self.0))) }
        }
        #[inline(always)]
        fn prefetch<T>(p: *const T) {
            // SAFETY: a prefetch reads nothing architecturally and never faults; SSE is baseline.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.cast()) }
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            // SAFETY: AVX-512F checked by the caller.
            unsafe { Avx512(_mm512_setzero_ps()) }
        }
        #[inline(always)]
        unsafe fn load(p: *const f32) -> Self {
            // SAFETY: 16 readable floats at `p`.
            unsafe { Avx512(_mm512_loadu_ps(p)) }
        }
        #[inline(always)]
        unsafe fn load_bf16_pairs(p: *const u32) -> [Self; 2] {
            // SAFETY: 16 readable u32 at `p`.
            unsafe {
                let v = _mm512_loadu_si512(p.cast());
                let high = _mm512_and_si512(v, _mm512_set1_epi32(0xFFFF_0000u32 as i32));
                [Avx512(_mm512_castsi512_ps(_mm512_slli_epi32::<16>(v))), Avx512(_mm512_castsi512_ps(high))]
            }
        }
        #[inline(always)]
        unsafe fn fma(a: Self, b: Self, acc: Self) -> Self {
            // SAFETY: AVX-512F checked.
            unsafe { Avx512(_mm512_fmadd_ps(a.0, b.0, acc.0)) }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32) {
            // SAFETY: 16 writable floats at `p`.
            unsafe { _mm512_storeu_ps(p, self.0) }
        }
        #[inline(always)]
        unsafe fn splat(v: f32) -> Self {
            // SAFETY: AVX-512F checked.
            unsafe { Avx512(_mm512_set1_ps(v)) }
        }
        #[inline(always)]
        unsafe fn add(a: Self, b: Self) -> Self {
            // SAFETY: AVX-512F checked.
            unsafe { Avx512(_mm512_add_ps(a.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn sub(a: Self, b: Self) -> Self {
            // SAFETY: AVX-512F checked.
            unsafe { Avx512(_mm512_sub_ps(a.0, b.0)) }
        }
        #[inline(always)]
        unsafe fn mul(a: Self, b: Self) -> Self {
            // SAFETY: AVX-512F checked.
            unsafe { Avx512(_mm512_mul_ps(a.0, b.0)) }
        }
    }
}

#[cfg(target_arch = "aarch64")]
pub(crate) use arm::Neon4;

#[cfg(target_arch = "aarch64")]
mod arm {
    use std::arch::aarch64::*;

    use super::Lanes16;

    /// Four 4-lane NEON registers: lanes 0–3, 4–7, 8–11, 12–15.
    #[derive(Clone, Copy)]
    pub(crate) struct Neon4([float32x4_t; 4]);

    impl Lanes16 for Neon4 {
        const WIDEN_PER_PANEL: bool = true;
        #[inline(always)]
        unsafe fn zero() -> Self {
            // SAFETY: NEON is part of every aarch64 target.
            unsafe { Neon4([vdupq_n_f32(0.0); 4]) }
        }
        #[inline(always)]
        unsafe fn load(p: *const f32) -> Self {
            // SAFETY: 16 readable floats at `p`.
            unsafe { Neon4(std::array::from_fn(|k| vld1q_f32(p.add(4 * k)))) }
        }
        #[inline(always)]
        unsafe fn load_bf16_pairs(p: *const u32) -> [Self; 2] {
            // SAFETY: 16 readable u32 at `p`.
            unsafe {
                let v: [uint32x4_t; 4] = std::array::from_fn(|k| vld1q_u32(p.add(4 * k)));
                let high = vdupq_n_u32(0xFFFF_0000);
                [
                    Neon4(v.map(|q| vreinterpretq_f32_u32(vshlq_n_u32::<16>(q)))),
                    Neon4(v.map(|q| vreinterpretq_f32_u32(vandq_u32(q, high)))),
                ]
            }
        }
        #[inline(always)]
        unsafe fn fma(a: Self, b: Self, acc: Self) -> Self {
            // SAFETY: NEON; `vfmaq_f32(c, a, b)` = c + a·b with one rounding.
            unsafe { Neon4(std::array::from_fn(|k| vfmaq_f32(acc.0[k], a.0[k], b.0[k]))) }
        }
        #[inline(always)]
        unsafe fn splat(v: f32) -> Self {
            // SAFETY: NEON.
            unsafe { Neon4([vdupq_n_f32(v); 4]) }
        }
        #[inline(always)]
        unsafe fn add(a: Self, b: Self) -> Self {
            // SAFETY: NEON.
            unsafe { Neon4(std::array::from_fn(|k| vaddq_f32(a.0[k], b.0[k]))) }
        }
        #[inline(always)]
        unsafe fn sub(a: Self, b: Self) -> Self {
            // SAFETY: NEON.
            unsafe { Neon4(std::array::from_fn(|k| vsubq_f32(a.0[k], b.0[k]))) }
        }
        #[inline(always)]
        unsafe fn mul(a: Self, b: Self) -> Self {
            // SAFETY: NEON.
            unsafe { Neon4(std::array::from_fn(|k| vmulq_f32(a.0[k], b.0[k]))) }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32) {
            // SAFETY: 16 writable floats at `p`.
            unsafe {
                for k in 0..4 {
                    vst1q_f32(p.add(4 * k), self.0[k]);
                }
            }
        }
    }
}
