//! Hand-written f32 tensors and the kernels HMD-NeMo's forward pass needs.
//!
//! A [`Tensor`] is contiguous, row-major and shape-checked. Kernels (`kernels.rs`) fix one
//! accumulation order — 16 interleaved partial sums combined by a fixed tree — that every
//! code path (scalar, AVX2 + FMA, AVX-512) follows exactly, and the transcendental functions
//! (`math.rs`) are nemo's own, so the same input gives the same bits on every CPU, SIMD path
//! and thread count.

pub(crate) mod arena;
pub mod compute;
pub mod elementwise;
pub mod kernels;
pub mod math;
mod matmul;
pub mod packed;
pub mod probe;
pub mod rows;
mod simd;
pub mod team;

/// Deterministic test inputs in [−2, 2): a small LCG, mixed signs and magnitudes.
#[cfg(test)]
pub(crate) fn test_data(n: usize, seed: u32) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((s >> 8) as f32 / (1 << 24) as f32 - 0.5) * 4.0
        })
        .collect()
}

/// A contiguous, row-major f32 tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    shape: Vec<usize>,
    data: Vec<f32>,
}

/// A shape that does not fit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shape mismatch: {what}: expected {expected:?}, found {found:?}")]
pub struct ShapeError {
    pub what: String,
    pub expected: Vec<usize>,
    pub found: Vec<usize>,
}

impl Tensor {
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Result<Self, ShapeError> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            return Err(ShapeError {
                what: format!("{} values", data.len()),
                expected: shape,
                found: vec![data.len()],
            });
        }
        Ok(Self { shape, data })
    }

    pub fn zeros(shape: &[usize]) -> Self {
        Self { shape: shape.to_vec(), data: vec![0.0; shape.iter().product()] }
    }

    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    pub fn data(&self) -> &[f32] {
        &self.data
    }

    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }

    pub fn into_data(self) -> Vec<f32> {
        self.data
    }

    pub fn len(&self) -> usize {
        self.data.len()
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Row `i` of a 2-D tensor.
    pub fn row(&self, i: usize) -> &[f32] {
        let cols = self.shape.last().copied().unwrap_or(0);
        &self.data[i * cols..(i + 1) * cols]
    }

    /// Check this tensor's shape against `expected`, naming it `what` in the error.
    pub fn expect_shape(&self, what: &str, expected: &[usize]) -> Result<(), ShapeError> {
        if self.shape == expected {
            Ok(())
        } else {
            Err(ShapeError { what: what.to_string(), expected: expected.to_vec(), found: self.shape.clone() })
        }
    }
}
