//! The roofline a step is held against (DESIGN.md, "Performance model"): a frame can be no
//! faster than reading its weights once (the memory floor) nor than its multiply-adds at the
//! cores' FMA peak (the compute floor); its floor is the larger. Both are measured here, on
//! the kernels' own instruction path and thread count, in the same run as the step.
//!
//! A third number says how far that floor can be reached: a frame's products run one after
//! another (each reads the one before), so a memory-bound product cannot overlap a
//! compute-bound one. The in-sequence floor holds each product alone against the same two
//! limits and adds them up; it is never below the floor, and the gap between them is what no
//! kernel can close.

use nemo_core::nn::ProductCost;
use nemo_core::tensor::kernels::Path;
use nemo_core::tensor::probe::{fma_per_second, read_buffer, read_on, read_seconds};
use serde_json::json;

/// Which floor is the larger.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    Memory,
    Compute,
}

impl std::fmt::Display for Bound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Bound::Memory => "memory",
            Bound::Compute => "compute",
        })
    }
}

/// The floors of one step (one avatar, or a batch) on this machine.
#[derive(Debug, Clone)]
pub struct Roofline {
    pub weight_bytes: usize,
    pub multiply_adds: usize,
    /// Reading a buffer the size of the weights, again and again (where the weights fit in
    /// the caches, from there): the floor of a step whose weights stay cached between frames.
    pub memory_floor_us: f64,
    /// The weights' bytes at the bandwidth of a read far beyond the last-level cache: the
    /// floor of a step whose weights were evicted since the last frame.
    pub dram_floor_us: f64,
    pub dram_bytes_per_s: f64,
    pub compute_floor_us: f64,
    /// Each product at the larger of its bytes at the memory floor's bandwidth (or DRAM's,
    /// cold) and its multiply-adds at the FMA peak, one after the other.
    pub sequential_floor_us: f64,
    /// Multiply-adds per second, all threads (one FMA on one f32 lane is one).
    pub fma_per_s: f64,
    /// The floors are for a cold cache (`nemo bench --cold`).
    pub cold: bool,
    /// Avatars per step: each product's weights are read once for all of them.
    pub batch: usize,
}

/// Buffer for the DRAM bandwidth, in last-level caches: far enough beyond that no part of it
/// is still cached when the read comes back to it.
const DRAM_BUFFER_LLCS: usize = 4;

impl Roofline {
    /// Measure the floors of a step of `batch` avatars that runs `products` (one avatar's;
    /// each product reads its weights once for the whole batch) on `path` with `pool`'s
    /// threads (or this thread).
    pub fn measure(
        path: Path,
        pool: Option<&rayon::ThreadPool>,
        products: &[ProductCost],
        batch: usize,
        last_level_bytes: usize,
        cold: bool,
    ) -> Self {
        let weight_bytes = products.iter().map(|p| p.weight_bytes).sum::<usize>();
        let multiply_adds = batch * products.iter().map(|p| p.multiply_adds).sum::<usize>();
        // On the weights' own kind of pages (2 MiB where the OS gives them).
        let weights_like = read_buffer(weight_bytes / 4, 1.0);
        let memory_floor_us = read_seconds(path, &weights_like, pool, 200) * 1e6;
        drop(weights_like);
        let dram = read_buffer(DRAM_BUFFER_LLCS * last_level_bytes.max(16 << 20) / 4, 1.0);
        let dram_s = read_seconds(path, &dram, pool, 10);
        let dram_bytes_per_s = (dram.len() * 4) as f64 / dram_s;
        drop(dram);
        let fma_per_s = fma_per_second(path, pool, 0.1, 5);
        let mut roof = Self {
            weight_bytes,
            multiply_adds,
            memory_floor_us,
            dram_floor_us: weight_bytes as f64 / dram_bytes_per_s * 1e6,
            dram_bytes_per_s,
            compute_floor_us: multiply_adds as f64 / fma_per_s * 1e6,
            sequential_floor_us: 0.0,
            fma_per_s,
            cold,
            batch,
        };
        roof.sequential_floor_us = products.iter().map(|p| roof.product_floor_us(p)).sum();
        roof
    }

    /// One product alone at the larger of its bytes at the memory floor's bandwidth (DRAM's,
    /// cold) and its multiply-adds, for the whole batch, at the FMA peak.
    pub fn product_floor_us(&self, p: &ProductCost) -> f64 {
        let bytes_per_s = if self.cold {
            self.dram_bytes_per_s
        } else {
            self.weight_bytes as f64 / (self.memory_floor_us * 1e-6).max(1e-12)
        };
        (p.weight_bytes as f64 / bytes_per_s).max((self.batch * p.multiply_adds) as f64 / self.fma_per_s) * 1e6
    }

    /// The floor the step is held against, and which bound it is.
    pub fn floor_us(&self) -> (f64, Bound) {
        let memory = if self.cold { self.dram_floor_us } else { self.memory_floor_us };
        if memory >= self.compute_floor_us { (memory, Bound::Memory) } else { (self.compute_floor_us, Bound::Compute) }
    }

    pub fn to_json(&self) -> serde_json::Value {
        let (floor, bound) = self.floor_us();
        json!({
            "floor_us": floor, "bound": bound.to_string(), "cold": self.cold,
            "memory_floor_us": self.memory_floor_us, "dram_floor_us": self.dram_floor_us,
            "dram_gb_per_s": self.dram_bytes_per_s / 1e9, "compute_floor_us": self.compute_floor_us,
            "sequential_floor_us": self.sequential_floor_us,
            "flops_per_frame": 2 * self.multiply_adds, "multiply_adds_per_frame": self.multiply_adds,
            "fma_peak_g_per_s": self.fma_per_s / 1e9, "weight_bytes": self.weight_bytes,
        })
    }
}

/// Reads of a buffer twice the last-level cache between frames, so that a frame finds none of
/// its weights cached (an engine that renders between two frames; `nemo bench --cold`).
pub struct Evictor {
    buffer: Vec<f32>,
    path: Path,
}

impl Evictor {
    pub fn new(path: Path, last_level_bytes: usize) -> Self {
        Self { buffer: vec![1.0f32; 2 * last_level_bytes.max(32 << 20) / 4], path }
    }

    /// Read the buffer on every thread of `pool` (each core's own L2 too), or on this thread.
    pub fn evict(&self, pool: Option<&rayon::ThreadPool>) {
        let path = self.path;
        match pool {
            None => {
                std::hint::black_box(read_on::<8>(path, &self.buffer));
            }
            Some(pool) => {
                let per = self.buffer.len().div_ceil(pool.current_num_threads());
                pool.install(|| {
                    rayon::scope(|s| {
                        for part in self.buffer.chunks(per) {
                            s.spawn(move |_| {
                                std::hint::black_box(read_on::<8>(path, part));
                            });
                        }
                    })
                });
            }
        }
    }
}
