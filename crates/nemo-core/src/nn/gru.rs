//! `nn.GRUCell(input, hidden)`: PyTorch's gate order r, z, n stacked in `weight_ih`
//! [3·hidden, input] and `weight_hh` [3·hidden, hidden]; the reset gate applies to the hidden
//! product *after* its bias: `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`,
//! `h' = (1 − z) ⊙ n + z ⊙ h`.

use super::{Linear, Scope};
use crate::tensor::compute::{Compute, VectorJob};
use crate::tensor::elementwise::gru_update_on;

/// Rows from which the gates are worth spreading over threads.
const PARALLEL_ROWS: usize = 8;

#[derive(Debug, Clone)]
pub struct GruCell {
    ih: Linear,
    hh: Linear,
    hidden: usize,
}

/// Buffers for one step of up to `batch` rows: the two gate pre-activations [batch, 3·hidden].
#[derive(Debug, Clone)]
pub struct GruScratch {
    gi: Vec<f32>,
    gh: Vec<f32>,
}

impl GruScratch {
    pub fn new(hidden: usize, batch: usize) -> Self {
        Self { gi: vec![0.0; batch * 3 * hidden], gh: vec![0.0; batch * 3 * hidden] }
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

    /// h ← GRU(x, h) for `rows` rows: x [rows, input], h [rows, hidden].
    pub fn step(&self, c: &Compute, x: &[f32], h: &mut [f32], rows: usize, s: &mut GruScratch) {
        let n = self.hidden;
        let (gi, gh) = (&mut s.gi[..rows * 3 * n], &mut s.gh[..rows * 3 * n]);
        self.ih.forward_tokens(c, x, rows, gi);
        self.hh.forward_tokens(c, h, rows, gh);
        crate::phases::end(crate::phases::Phase::GruGates);
        let path = c.path;
        let gates = |(h, (gi, gh)): (&mut [f32], (&[f32], &[f32]))| gru_update_on(path, h, gi, gh);
        let h = &mut h[..rows * n];
        if c.threads > 1 && rows >= PARALLEL_ROWS {
            // Elementwise: which thread does a row changes nothing.
            use rayon::prelude::*;
            h.par_chunks_exact_mut(n)
                .zip(gi.par_chunks_exact(3 * n).zip(gh.par_chunks_exact(3 * n)))
                .with_min_len(PARALLEL_ROWS / 2)
                .for_each(gates);
        } else {
            h.chunks_exact_mut(n).zip(gi.chunks_exact(3 * n).zip(gh.chunks_exact(3 * n))).for_each(gates);
        }
    }

    /// One row's two gate products as jobs for [`Compute::vectors`]: x [input] → gi [3·hidden],
    /// h [hidden] → gh [3·hidden]; then [`GruCell::update`].
    pub fn gate_jobs<'a>(
        &'a self,
        x: &'a [f32],
        h: &'a [f32],
        gi: &'a mut [f32],
        gh: &'a mut [f32],
    ) -> [VectorJob<'a>; 2] {
        [VectorJob { m: self.ih.view(), x, y: gi }, VectorJob { m: self.hh.view(), x: h, y: gh }]
    }

    /// h ← GRU update of one row from its gate pre-activations.
    pub fn update(&self, c: &Compute, h: &mut [f32], gi: &[f32], gh: &[f32]) {
        gru_update_on(c.path, h, gi, gh);
    }

    /// The same cell with bf16 weights.
    /// The packed matrices in the order a step reads them.
    pub(crate) fn matrices_mut(&mut self) -> [&mut crate::tensor::packed::PackedMatrix; 2] {
        [self.ih.packed_mut(), self.hh.packed_mut()]
    }

    pub fn to_bf16(&self) -> Self {
        Self { ih: self.ih.to_bf16(), hh: self.hh.to_bf16(), hidden: self.hidden }
    }

    pub fn weight_bytes(&self) -> usize {
        self.ih.weight_bytes() + self.hh.weight_bytes()
    }

    /// The two gate products of one step of `rows` rows.
    pub fn costs(&self, rows: usize) -> [super::ProductCost; 2] {
        [self.ih.cost(rows), self.hh.cost(rows)]
    }

    /// Multiply-adds of one step of `rows` rows (the gate products; the gates' own arithmetic
    /// is not FMA work and not counted).
    pub fn multiply_adds(&self, rows: usize) -> usize {
        self.ih.multiply_adds(rows) + self.hh.multiply_adds(rows)
    }
}
