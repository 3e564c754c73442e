//! `nn.Linear`: `y = x Wᵀ + b`, weight stored [out, in] as PyTorch stores it; optionally kept
//! as bf16 (halving the bytes one frame streams; the arithmetic stays f32).

use super::Scope;
use crate::tensor::Tensor;
use crate::tensor::compute::Compute;
use crate::tensor::kernels::Weights;

#[derive(Debug, Clone)]
enum Storage {
    F32(Tensor),
    /// Round-to-nearest-even upper halves of the f32 weights.
    Bf16(Vec<u16>),
}

#[derive(Debug, Clone)]
pub struct Linear {
    /// [out, in]
    weight: Storage,
    /// [out], always f32 (a bias is read once per output).
    bias: Tensor,
    inputs: usize,
    outputs: usize,
}

/// f32 → bf16 by round to nearest, ties to even (what `torch.Tensor.bfloat16()` does); NaN
/// stays NaN.
pub fn f32_to_bf16(v: f32) -> u16 {
    let bits = v.to_bits();
    if v.is_nan() {
        return ((bits >> 16) | 0x40) as u16;
    }
    let round = 0x7FFF + ((bits >> 16) & 1);
    (bits.wrapping_add(round) >> 16) as u16
}

impl Linear {
    /// `prefix.weight` [out, in] and `prefix.bias` [out].
    pub fn load(scope: &Scope, inputs: usize, outputs: usize) -> Self {
        Self::from_parts(scope.get("weight", &[outputs, inputs]), scope.get("bias", &[outputs]))
    }

    /// From tensors already checked to be [out, in] and [out] (GRUCell's gates reuse this).
    pub(crate) fn from_parts(weight: Tensor, bias: Tensor) -> Self {
        let (outputs, inputs) = match weight.shape() {
            [o, i] => (*o, *i),
            _ => (0, 0),
        };
        Self { weight: Storage::F32(weight), bias, inputs, outputs }
    }

    /// The same layer with its weight rounded to bf16.
    pub fn to_bf16(&self) -> Self {
        let weight = match &self.weight {
            Storage::F32(w) => Storage::Bf16(w.data().iter().map(|v| f32_to_bf16(*v)).collect()),
            Storage::Bf16(w) => Storage::Bf16(w.clone()),
        };
        Self { weight, bias: self.bias.clone(), inputs: self.inputs, outputs: self.outputs }
    }

    pub fn inputs(&self) -> usize {
        self.inputs
    }

    pub fn outputs(&self) -> usize {
        self.outputs
    }

    fn weights(&self) -> Weights<'_> {
        match &self.weight {
            Storage::F32(w) => Weights::F32(w.data()),
            Storage::Bf16(w) => Weights::Bf16(w),
        }
    }

    /// One vector: x [in] → y [out].
    pub fn forward(&self, c: &Compute, x: &[f32], y: &mut [f32]) {
        self.forward_tokens(c, x, 1, y);
    }

    /// Several rows: x [tokens, in] → y [tokens, out].
    pub fn forward_tokens(&self, c: &Compute, x: &[f32], tokens: usize, y: &mut [f32]) {
        c.linear(self.weights(), Some(self.bias.data()), x, tokens, y);
    }

    /// Bytes of weights one product reads, for the memory-bandwidth floor.
    pub fn weight_bytes(&self) -> usize {
        let per = match self.weight {
            Storage::F32(_) => 4,
            Storage::Bf16(_) => 2,
        };
        per * self.inputs * self.outputs + 4 * self.bias.len()
    }
}

#[cfg(test)]
mod tests {
    use super::f32_to_bf16;

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(f32_to_bf16(1.0), 0x3F80);
        // 1 + 2^-8 is halfway between bf16 1.0 and 1.0078125: ties to even (1.0).
        assert_eq!(f32_to_bf16(f32::from_bits(0x3F80_8000)), 0x3F80);
        // Just above halfway rounds up.
        assert_eq!(f32_to_bf16(f32::from_bits(0x3F80_8001)), 0x3F81);
        // Halfway with an odd lower bit rounds up to even.
        assert_eq!(f32_to_bf16(f32::from_bits(0x3F81_8000)), 0x3F82);
        assert_eq!(f32_to_bf16(-2.5), 0xC020);
        assert!(f32::from_bits(u32::from(f32_to_bf16(f32::NAN)) << 16).is_nan());
        assert_eq!(f32_to_bf16(f32::INFINITY), 0x7F80);
    }
}
