//! `nn.GRUCell(input, hidden)`: PyTorch's gate order r, z, n stacked in `weight_ih`
//! [3·hidden, input] and `weight_hh` [3·hidden, hidden]; the reset gate applies to the hidden
//! product *after* its bias: `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`,
//! `h' = (1 − z) ⊙ n + z ⊙ h`.

use super::{Linear, Scope};
use crate::tensor::kernels::Path;
use crate::tensor::math::{sigmoid, tanh};

#[derive(Debug, Clone)]
pub struct GruCell {
    ih: Linear,
    hh: Linear,
    hidden: usize,
}

/// Buffers for one step: the two gate pre-activations [3·hidden].
#[derive(Debug, Clone)]
pub struct GruScratch {
    gi: Vec<f32>,
    gh: Vec<f32>,
}

impl GruScratch {
    pub fn new(hidden: usize) -> Self {
        Self { gi: vec![0.0; 3 * hidden], gh: vec![0.0; 3 * hidden] }
    }
}

impl GruCell {
    /// `prefix.weight_ih`, `prefix.weight_hh`, `prefix.bias_ih`, `prefix.bias_hh`.
    pub fn load(scope: &Scope, input: usize, hidden: usize) -> Self {
        let linear = |w: &str, b: &str, n: usize| {
            // Same layout as nn.Linear, under GRUCell's names.
            let weight = scope.get(w, &[3 * hidden, n]);
            let bias = scope.get(b, &[3 * hidden]);
            Linear::from_parts(weight, bias)
        };
        Self { ih: linear("weight_ih", "bias_ih", input), hh: linear("weight_hh", "bias_hh", hidden), hidden }
    }

    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// h ← GRU(x, h).
    pub fn step(&self, path: Path, x: &[f32], h: &mut [f32], s: &mut GruScratch) {
        let n = self.hidden;
        self.ih.forward(path, x, &mut s.gi);
        self.hh.forward(path, h, &mut s.gh);
        for k in 0..n {
            let r = sigmoid(s.gi[k] + s.gh[k]);
            let z = sigmoid(s.gi[n + k] + s.gh[n + k]);
            let cand = tanh(s.gi[2 * n + k] + r * s.gh[2 * n + k]);
            h[k] = (1.0 - z) * cand + z * h[k];
        }
    }

    pub fn weight_bytes(&self) -> usize {
        self.ih.weight_bytes() + self.hh.weight_bytes()
    }
}
