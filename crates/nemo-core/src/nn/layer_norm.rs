//! `nn.LayerNorm(d)` over the last dimension, eps 1e-5, with elementwise affine.

use super::Scope;
use crate::tensor::Tensor;
use crate::tensor::compute::Compute;
use crate::tensor::rows::layer_norm_on;

pub const LAYER_NORM_EPS: f32 = 1e-5;

/// Rows per thread when the rows are spread.
const ROWS_PER_TASK: usize = 8;

#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl LayerNorm {
    pub fn load(scope: &Scope, d: usize) -> Self {
        Self { weight: scope.get("weight", &[d]), bias: scope.get("bias", &[d]) }
    }

    /// Normalise each row of x [rows, d] in place. Mean and (biased) variance use the kernels'
    /// fixed summation order; `sqrt` is correctly rounded everywhere.
    pub fn forward_in_place(&self, c: &Compute, x: &mut [f32]) {
        self.forward(c, x, None);
    }

    /// `x = LayerNorm(x + residual)`: the transformer's "add & norm" in one pass over x.
    pub fn forward_add_in_place(&self, c: &Compute, x: &mut [f32], residual: &[f32]) {
        self.forward(c, x, Some(residual));
    }

    fn forward(&self, c: &Compute, x: &mut [f32], residual: Option<&[f32]>) {
        let (w, b) = (self.weight.data(), self.bias.data());
        let d = w.len();
        if c.threads > 1 && x.len() >= 2 * ROWS_PER_TASK * d {
            // Rows are independent: which thread normalises one changes nothing.
            use rayon::prelude::*;
            let chunk = ROWS_PER_TASK * d;
            match residual {
                Some(r) => x
                    .par_chunks_mut(chunk)
                    .zip(r.par_chunks(chunk))
                    .for_each(|(rows, r)| layer_norm_on(c.path, rows, Some(r), w, b, LAYER_NORM_EPS)),
                None => {
                    x.par_chunks_mut(chunk).for_each(|rows| layer_norm_on(c.path, rows, None, w, b, LAYER_NORM_EPS))
                }
            }
        } else {
            layer_norm_on(c.path, x, residual, w, b, LAYER_NORM_EPS);
        }
    }
}
