//! What the machine under the kernels can do, measured on the kernels' own instruction path:
//! how long reading a buffer takes (the memory floor of a frame that reads every weight once)
//! and how many fused multiply-adds per second the cores retire (the compute floor). `nemo
//! bench` puts the two together into a roofline (DESIGN.md, "Performance model").
//!
//! Both loops keep enough independent chains in flight that neither the adds' nor the FMAs'
//! latency limits them: the read sums 4 × 16 lanes (8 AVX2 or 4 AVX-512 registers, more than
//! the 6 adds two pipes with 3-cycle latency need), the FMA loop runs `fma_chains(path)` vectors
//! of 16 lanes: two FMA pipes × 4-cycle latency need 8 register chains in flight. AVX2 runs 6
//! (12 ymm: with the two splats 14 of its 16 registers); AVX-512 runs 12 zmm (14 of 32). With 6
//! zmm the probe retired 24 of a Zen 5 core's 32 lanes a cycle and read 0.75 of its peak (a
//! 64-avatar batch then ran "faster than its compute floor"; BENCHMARKS.md). `nemo bench`'s
//! earlier floor (sixteen chained lanes in a baseline x86-64 build, one stream) read 20 MB
//! 2.4× slower than this on the AMD EPYC of issue 22.

// SIMD intrinsics are `unsafe`: every loop here is reached only through a `Path` that
// `Path::detect`/`Path::available` saw the CPU support, and reads stay inside the slices given.
#![allow(unsafe_code)]

use std::hint::black_box;
use std::time::Instant;

use super::kernels::{LANES, Path};
use super::simd::{Lanes16, Scalar16};

/// Vectors of 16 lanes the FMA loop keeps in flight on AVX-512 (32 registers: module docs).
const FMA_CHAINS_AVX512: usize = 12;
/// The same on every other path (AVX2's 16 registers bound it).
const FMA_CHAINS: usize = 6;

/// The chains `fma_on` runs on `path`, which `fma_per_second` counts; the loop's test holds
/// the two together.
fn fma_chains(path: Path) -> usize {
    match path {
        #[cfg(target_arch = "x86_64")]
        Path::Avx512 => FMA_CHAINS_AVX512,
        _ => FMA_CHAINS,
    }
}

/// The read orders `read_seconds` tries: parts of the buffer walked side by side.
const READ_ORDERS: [usize; 3] = [1, 4, 8];
/// Floats the read sums per step: four vectors.
const READ_BLOCK: usize = 4 * LANES;

/// The sum of `data` (a value to keep, so the read is not optimised away), read as `S`
/// contiguous parts side by side: each step loads one block of 4 vectors from every part.
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn read_sum<V: Lanes16, const S: usize>(data: &[f32]) -> f32 {
    // SAFETY: every load covers 16 floats inside a whole block of its part of `data`.
    unsafe {
        let mut acc = [V::zero(); 4];
        let blocks = data.len() / READ_BLOCK / S;
        let p = data.as_ptr();
        for b in 0..blocks {
            for s in 0..S {
                let q = p.add((s * blocks + b) * READ_BLOCK);
                for (a, v) in acc.iter_mut().enumerate() {
                    *v = V::add(*v, V::load(q.add(a * LANES)));
                }
            }
        }
        let rest: f32 = data[blocks * S * READ_BLOCK..].iter().sum();
        V::add(V::add(acc[0], acc[1]), V::add(acc[2], acc[3])).sum_tree() + rest
    }
}

/// `iterations` × `C` × 16 fused multiply-adds: `C` independent chains.
///
/// # Safety
/// The CPU has `V`'s features.
#[inline(always)]
unsafe fn fma_loop<V: Lanes16, const C: usize>(iterations: usize, a: f32, b: f32) -> f32 {
    // SAFETY: register arithmetic only.
    unsafe {
        let (a, b) = (V::splat(a), V::splat(b));
        let mut acc = [V::zero(); C];
        for _ in 0..iterations {
            for v in acc.iter_mut() {
                *v = V::fma(*v, a, b);
            }
        }
        let mut s = acc[0];
        for v in &acc[1..] {
            s = V::add(s, *v);
        }
        s.sum_tree()
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use crate::tensor::simd::{Avx2x2, Avx512};

    /// # Safety
    /// The CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn read_avx2<const S: usize>(data: &[f32]) -> f32 {
        // SAFETY: forwarded contract.
        unsafe { read_sum::<Avx2x2, S>(data) }
    }

    /// # Safety
    /// The CPU has AVX-512 F, VL, BW and DQ.
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    pub(super) unsafe fn read_avx512<const S: usize>(data: &[f32]) -> f32 {
        // SAFETY: forwarded contract.
        unsafe { read_sum::<Avx512, S>(data) }
    }

    /// # Safety
    /// The CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn fma_avx2(iterations: usize, a: f32, b: f32) -> f32 {
        // SAFETY: forwarded contract.
        unsafe { fma_loop::<Avx2x2, FMA_CHAINS>(iterations, a, b) }
    }

    /// # Safety
    /// The CPU has AVX-512 F, VL, BW and DQ.
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
    pub(super) unsafe fn fma_avx512(iterations: usize, a: f32, b: f32) -> f32 {
        // SAFETY: forwarded contract.
        unsafe { fma_loop::<Avx512, FMA_CHAINS_AVX512>(iterations, a, b) }
    }
}

/// The sum of `data`, read on `path` as `S` parts side by side.
pub fn read_on<const S: usize>(path: Path, data: &[f32]) -> f32 {
    match path {
        // SAFETY: the portable path needs no CPU feature.
        Path::Scalar => unsafe { read_sum::<Scalar16, S>(data) },
        // SAFETY: `Path::Avx2Fma`/`Avx512` exist only where `detect`/`available` saw the features.
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma => unsafe { x86::read_avx2::<S>(data) },
        #[cfg(target_arch = "x86_64")]
        Path::Avx512 => unsafe { x86::read_avx512::<S>(data) },
        // SAFETY: NEON is part of every aarch64 target.
        #[cfg(target_arch = "aarch64")]
        Path::Neon => unsafe { read_sum::<super::simd::Neon4, S>(data) },
    }
}

/// One read of `data` on `path` in `streams` parts side by side (1, 4 or 8).
fn read_streams(path: Path, data: &[f32], streams: usize) -> f32 {
    match streams {
        1 => read_on::<1>(path, data),
        4 => read_on::<4>(path, data),
        _ => read_on::<8>(path, data),
    }
}

fn fma_on(path: Path, iterations: usize) -> f32 {
    // Inputs the compiler cannot see: the loop must run.
    let (a, b) = (black_box(0.999_999f32), black_box(1e-7f32));
    match path {
        // SAFETY: as in `read_on`.
        Path::Scalar => unsafe { fma_loop::<Scalar16, FMA_CHAINS>(iterations, a, b) },
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma => unsafe { x86::fma_avx2(iterations, a, b) },
        #[cfg(target_arch = "x86_64")]
        Path::Avx512 => unsafe { x86::fma_avx512(iterations, a, b) },
        #[cfg(target_arch = "aarch64")]
        Path::Neon => unsafe { fma_loop::<super::simd::Neon4, FMA_CHAINS>(iterations, a, b) },
    }
}

/// `n` floats of `value` on the pages the weights live on (`arena.rs`: 2 MiB where the OS
/// gives them), for a read that measures what the weights' own reads can reach: on 4 KiB
/// pages a 20 MB read also pays for the page walks the weights no longer make.
pub fn read_buffer(n: usize, value: f32) -> ReadBuffer {
    ReadBuffer { arena: super::arena::WeightArena::new(n, |w| w.fill(value.to_bits())), len: n }
}

/// A buffer from [`read_buffer`].
#[derive(Debug)]
pub struct ReadBuffer {
    arena: super::arena::WeightArena,
    len: usize,
}

impl std::ops::Deref for ReadBuffer {
    type Target = [f32];
    fn deref(&self) -> &[f32] {
        self.arena.f32s(0, self.len)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds one read of all of `data` takes, split into `threads` contiguous parts read at
/// once on `pool` (or on this thread when `pool` is `None`): the median of `repeats` reads, for
/// the fastest of the read orders tried (one stream, or 4 or 8 parts side by side: where the
/// buffer lives in L3 or DRAM more streams in flight read faster; on the AMD EPYC of issue 22,
/// 20 MB from L3 at 20–34 GB/s in one stream and 50 GB/s in four).
pub fn read_seconds(path: Path, data: &[f32], pool: Option<&rayon::ThreadPool>, repeats: usize) -> f64 {
    let threads = pool.map_or(1, rayon::ThreadPool::current_num_threads);
    let per = data.len().div_ceil(threads).max(1);
    READ_ORDERS
        .iter()
        .map(|&streams| {
            let once = || match pool {
                None => {
                    black_box(read_streams(path, data, streams));
                }
                Some(pool) => pool.install(|| {
                    rayon::scope(|s| {
                        for part in data.chunks(per) {
                            s.spawn(move |_| {
                                black_box(read_streams(path, part, streams));
                            });
                        }
                    })
                }),
            };
            once();
            median(
                (0..repeats.max(1))
                    .map(|_| {
                        let t = Instant::now();
                        once();
                        t.elapsed().as_secs_f64()
                    })
                    .collect(),
            )
        })
        .fold(f64::INFINITY, f64::min)
}

/// Fused multiply-adds per second (one FMA = one multiply-add on one f32 lane) on `path`,
/// every thread of `pool` (or this thread) running the loop at once: the best of `repeats`
/// runs of about `seconds` each.
pub fn fma_per_second(path: Path, pool: Option<&rayon::ThreadPool>, seconds: f64, repeats: usize) -> f64 {
    let threads = pool.map_or(1, rayon::ThreadPool::current_num_threads);
    let per_iteration = (fma_chains(path) * LANES) as f64;
    // Size the loop: time a short run first.
    let probe = 100_000;
    let t = Instant::now();
    black_box(fma_on(path, probe));
    let rate = probe as f64 / t.elapsed().as_secs_f64().max(1e-9);
    let iterations = ((rate * seconds) as usize).max(probe);
    let run = || {
        let t = Instant::now();
        match pool {
            None => {
                black_box(fma_on(path, iterations));
            }
            Some(pool) => pool.install(|| {
                rayon::scope(|s| {
                    for _ in 0..threads {
                        s.spawn(move |_| {
                            black_box(fma_on(path, iterations));
                        });
                    }
                })
            }),
        }
        t.elapsed().as_secs_f64()
    };
    let best = (0..repeats.max(1)).map(|_| run()).fold(f64::INFINITY, f64::min);
    threads as f64 * iterations as f64 * per_iteration / best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every path sums the same values (small integers: exact in any order), tails included.
    #[test]
    fn every_path_reads_every_element() {
        for n in [0, 1, 63, 64, 65, 1000, 4096 + 17] {
            let data: Vec<f32> = (0..n).map(|i| (i % 7) as f32).collect();
            let want: f32 = data.iter().sum();
            for path in Path::available() {
                for streams in READ_ORDERS {
                    assert_eq!(read_streams(path, &data, streams), want, "{path:?}, {streams} streams, {n} floats");
                }
            }
        }
    }

    /// The FMA loop computes what it claims: each chain is x ← x·a + b, `iterations` times.
    #[test]
    fn fma_loop_runs_its_chains() {
        for path in Path::available() {
            // From 0 with a = 1, b = 1: every lane of every chain counts the iterations.
            // SAFETY: `Path::available` lists only paths this CPU runs.
            let got = match path {
                Path::Scalar => unsafe { fma_loop::<Scalar16, FMA_CHAINS>(1000, 1.0, 1.0) },
                #[cfg(target_arch = "x86_64")]
                Path::Avx2Fma => unsafe { x86::fma_avx2(1000, 1.0, 1.0) },
                #[cfg(target_arch = "x86_64")]
                Path::Avx512 => unsafe { x86::fma_avx512(1000, 1.0, 1.0) },
                #[cfg(target_arch = "aarch64")]
                Path::Neon => unsafe { fma_loop::<crate::tensor::simd::Neon4, FMA_CHAINS>(1000, 1.0, 1.0) },
            };
            // What `fma_per_second` counts per iteration is what the loop runs.
            assert_eq!(got, (1000 * fma_chains(path) * LANES) as f32, "{path:?}");
        }
    }
}
