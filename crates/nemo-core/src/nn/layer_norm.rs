//! `nn.LayerNorm(d)` over the last dimension, eps 1e-5, with elementwise affine.

use super::Scope;
use crate::tensor::Tensor;
use crate::tensor::compute::Compute;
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
    pub fn forward_in_place(&self, c: &Compute, x: &mut [f32]) {
        let d = self.ones.len();
        if c.threads > 1 && x.len() >= 16 * d {
            // Rows are independent: which thread normalises one changes nothing.
            use rayon::prelude::*;
            x.par_chunks_exact_mut(d).with_min_len(8).for_each(|row| self.row(c.path, row));
        } else {
            x.chunks_exact_mut(d).for_each(|row| self.row(c.path, row));
        }
    }

    fn row(&self, path: Path, row: &mut [f32]) {
        let n = self.ones.len() as f32;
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
