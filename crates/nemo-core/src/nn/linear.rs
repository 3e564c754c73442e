//! `nn.Linear`: `y = x Wᵀ + b`, loaded from PyTorch's [out, in] weight and kept packed for the
//! kernels (`tensor/packed.rs`); optionally as bf16 (halving the bytes one frame streams; the
//! arithmetic stays f32).

use super::Scope;
use crate::tensor::Tensor;
use crate::tensor::compute::Compute;
use crate::tensor::packed::PackedMatrix;

#[derive(Debug, Clone)]
pub struct Linear {
    packed: PackedMatrix,
}

impl Linear {
    /// `prefix.weight` [out, in] and `prefix.bias` [out].
    pub fn load(scope: &Scope, inputs: usize, outputs: usize) -> Self {
        Self::from_parts(scope.get("weight", &[outputs, inputs]), scope.get("bias", &[outputs]))
    }

    /// From tensors already checked to be [out, in] and [out] (GRUCell's gates reuse this;
    /// `Scope::get` returns zeros of the asked shape for a missing tensor, so shapes hold).
    pub(crate) fn from_parts(weight: Tensor, bias: Tensor) -> Self {
        let (outputs, inputs) = match weight.shape() {
            [o, i] => (*o, *i),
            _ => (0, 0),
        };
        Self { packed: PackedMatrix::from_rows(weight.data(), bias.data(), outputs, inputs) }
    }

    /// The packed weights, to move them into a model's one buffer (`HmdNemo::load`).
    pub(crate) fn packed_mut(&mut self) -> &mut PackedMatrix {
        &mut self.packed
    }

    /// The same layer with its weight rounded to bf16.
    pub fn to_bf16(&self) -> Self {
        Self { packed: self.packed.to_bf16() }
    }

    pub fn inputs(&self) -> usize {
        self.packed.inputs()
    }

    pub fn outputs(&self) -> usize {
        self.packed.outputs()
    }

    /// One vector: x [in] → y [out].
    pub fn forward(&self, c: &Compute, x: &[f32], y: &mut [f32]) {
        self.forward_tokens(c, x, 1, y);
    }

    /// Several rows: x [tokens, in] → y [tokens, out].
    pub fn forward_tokens(&self, c: &Compute, x: &[f32], tokens: usize, y: &mut [f32]) {
        c.linear(&self.packed.view(), x, tokens, y);
    }

    /// The packed weights, for several products in one [`Compute::vectors`] call.
    pub fn view(&self) -> crate::tensor::packed::PackedRef<'_> {
        self.packed.view()
    }

    /// Bytes of weights one product reads, for the memory-bandwidth floor.
    pub fn weight_bytes(&self) -> usize {
        self.packed.weight_bytes()
    }

    /// The product over `tokens` rows: its weights' bytes and multiply-adds.
    pub fn cost(&self, tokens: usize) -> super::ProductCost {
        super::ProductCost { weight_bytes: self.weight_bytes(), multiply_adds: self.multiply_adds(tokens) }
    }

    /// Multiply-adds of one product over `tokens` rows, for the compute floor.
    pub fn multiply_adds(&self, tokens: usize) -> usize {
        tokens * self.inputs() * self.outputs()
    }
}
