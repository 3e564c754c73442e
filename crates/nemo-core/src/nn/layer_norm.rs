//! `nn.LayerNorm(d)` over the last dimension, eps 1e-5, with elementwise affine.

use super::Scope;
use crate::tensor::Tensor;
use crate::tensor::kernels::{Path, dot_on};

pub const LAYER_NORM_EPS: f32 = 1e-5;

#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
    ones: Vec<f32>,
}

impl LayerNorm {
    pub fn load(scope: &Scope, d: usize) -> Self {
        Self { weight: scope.get("weight", &[d]), bias: scope.get("bias", &[d]), ones: vec![1.0; d] }
    }

    /// Normalise each row of x [rows, d] in place. Mean and (biased) variance use the kernels'
    /// fixed summation order; `sqrt` is correctly rounded everywhere.
    pub fn forward_in_place(&self, path: Path, x: &mut [f32]) {
        let d = self.ones.len();
        let n = d as f32;
        for row in x.chunks_exact_mut(d) {
            let mean = dot_on(path, row, &self.ones) / n;
            for v in row.iter_mut() {
                *v -= mean;
            }
            let var = dot_on(path, row, row) / n;
            let inv = 1.0 / (var + LAYER_NORM_EPS).sqrt();
            for ((v, w), b) in row.iter_mut().zip(self.weight.data()).zip(self.bias.data()) {
                *v = *v * inv * w + b;
            }
        }
    }
}
