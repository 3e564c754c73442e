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

/// A weight element: f32, or bf16 (the upper half of an f32) converted exactly on load.
pub(crate) trait WeightElem: Copy + Send + Sync {
    /// # Safety
    /// `p` points at 16 readable elements; the CPU has `V`'s features.
    unsafe fn load<V: Lanes16>(p: *const Self) -> V;
}

impl WeightElem for f32 {
    #[inline(always)]
    unsafe fn load<V: Lanes16>(p: *const Self) -> V {
        // SAFETY: forwarded contract.
        unsafe { V::load(p) }
    }
}

impl WeightElem for u16 {
    #[inline(always)]
    unsafe fn load<V: Lanes16>(p: *const Self) -> V {
        // SAFETY: forwarded contract.
        unsafe { V::load_bf16(p) }
    }
}

/// Sixteen f32 lanes.
pub(crate) trait Lanes16: Copy {
    /// # Safety (all methods)
    /// The CPU has this path's features; pointers cover 16 elements.
    unsafe fn zero() -> Self;
    unsafe fn load(p: *const f32) -> Self;
    unsafe fn load_bf16(p: *const u16) -> Self;
    unsafe fn fma(a: Self, b: Self, acc: Self) -> Self;
    unsafe fn store(self, p: *mut f32);
    unsafe fn splat(v: f32) -> Self;
    unsafe fn add(a: Self, b: Self) -> Self;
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
    unsafe fn load_bf16(p: *const u16) -> Self {
        // SAFETY: the caller guarantees 16 readable elements at `p`.
        Scalar16(std::array::from_fn(|l| bf16_to_f32(unsafe { *p.add(l) })))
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
        unsafe fn load_bf16(p: *const u16) -> Self {
            // SAFETY: 16 readable u16 at `p`; AVX2 checked. bf16 → f32 is a 16-bit left shift.
            unsafe {
                let lo = _mm256_cvtepu16_epi32(_mm_loadu_si128(p.cast()));
                let hi = _mm256_cvtepu16_epi32(_mm_loadu_si128(p.add(8).cast()));
                Avx2x2(_mm256_castsi256_ps(_mm256_slli_epi32::<16>(lo)), _mm256_castsi256_ps(_mm256_slli_epi32::<16>(hi)))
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
        unsafe fn store(self, p: *mut f32) {
            // SAFETY: 16 writable floats at `p`.
            unsafe {
                _mm256_storeu_ps(p, self.0);
                _mm256_storeu_ps(p.add(8), self.1);
            }
        }
    }

    /// One AVX-512 register.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512);

    impl Lanes16 for Avx512 {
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
        unsafe fn load_bf16(p: *const u16) -> Self {
            // SAFETY: 16 readable u16 at `p`. bf16 → f32 is a 16-bit left shift.
            unsafe { Avx512(_mm512_castsi512_ps(_mm512_slli_epi32::<16>(_mm512_cvtepu16_epi32(_mm256_loadu_si256(p.cast()))))) }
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
        unsafe fn load_bf16(p: *const u16) -> Self {
            // SAFETY: 16 readable u16 at `p`. bf16 → f32 is a 16-bit left shift (widening).
            unsafe {
                let (a, b) = (vld1q_u16(p), vld1q_u16(p.add(8)));
                Neon4([
                    vreinterpretq_f32_u32(vshll_n_u16::<16>(vget_low_u16(a))),
                    vreinterpretq_f32_u32(vshll_high_n_u16::<16>(a)),
                    vreinterpretq_f32_u32(vshll_n_u16::<16>(vget_low_u16(b))),
                    vreinterpretq_f32_u32(vshll_high_n_u16::<16>(b)),
                ])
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
