//! `nn.Linear`: `y = x Wᵀ + b`, weight stored [out, in] as PyTorch stores it.

use super::Scope;
use crate::tensor::Tensor;
use crate::tensor::kernels::{Path, matmul_nt_on, matvec_on};

#[derive(Debug, Clone)]
pub struct Linear {
    /// [out, in]
    weight: Tensor,
    /// [out]
    bias: Tensor,
}

impl Linear {
    /// `prefix.weight` [out, in] and `prefix.bias` [out].
    pub fn load(scope: &Scope, inputs: usize, outputs: usize) -> Self {
        Self { weight: scope.get("weight", &[outputs, inputs]), bias: scope.get("bias", &[outputs]) }
    }

    /// From tensors already checked to be [out, in] and [out] (GRUCell's gates reuse this).
    pub(crate) fn from_parts(weight: Tensor, bias: Tensor) -> Self {
        Self { weight, bias }
    }

    pub fn inputs(&self) -> usize {
        self.weight.shape()[1]
    }

    pub fn outputs(&self) -> usize {
        self.weight.shape()[0]
    }

    /// One vector: x [in] → y [out].
    pub fn forward(&self, path: Path, x: &[f32], y: &mut [f32]) {
        matvec_on(path, self.weight.data(), Some(self.bias.data()), x, y);
    }

    /// Several rows: x [tokens, in] → y [tokens, out].
    pub fn forward_tokens(&self, path: Path, x: &[f32], tokens: usize, y: &mut [f32]) {
        matmul_nt_on(path, self.weight.data(), Some(self.bias.data()), x, tokens, y);
    }

    /// Bytes of weights, for the memory-bandwidth floor.
    pub fn weight_bytes(&self) -> usize {
        4 * (self.weight.len() + self.bias.len())
    }
}
