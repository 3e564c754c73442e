//! `nn.MultiheadAttention(d, heads)` as self-attention over a few tokens, with PyTorch's fused
//! input projection: `in_proj_weight` [3·d, d] holds W_q, W_k, W_v stacked (in that order),
//! `in_proj_bias` [3·d], then `out_proj` (an `nn.Linear`). No masks, no dropout.

use super::{Linear, Scope};
use crate::phases::{self, Phase};
use crate::tensor::compute::Compute;
use crate::tensor::rows::attend_on;

#[derive(Debug, Clone)]
pub struct MultiheadAttention {
    in_proj: Linear,
    out_proj: Linear,
    heads: usize,
    d: usize,
}

/// Buffers for `sequences` sequences of `tokens` tokens of width d.
#[derive(Debug, Clone)]
pub struct AttentionScratch {
    qkv: Vec<f32>,
    mixed: Vec<f32>,
}

impl AttentionScratch {
    pub fn new(sequences: usize, tokens: usize, d: usize) -> Self {
        Self { qkv: vec![0.0; sequences * tokens * 3 * d], mixed: vec![0.0; sequences * tokens * d] }
    }
}

impl MultiheadAttention {
    pub fn load(scope: &Scope, d: usize, heads: usize) -> Self {
        let in_proj = Linear::from_parts(scope.get("in_proj_weight", &[3 * d, d]), scope.get("in_proj_bias", &[3 * d]));
        Self { in_proj, out_proj: Linear::load(&scope.pp("out_proj"), d, d), heads, d }
    }

    /// x [sequences, tokens, d] → y [sequences, tokens, d]; each sequence attends to itself.
    pub fn forward(
        &self,
        c: &Compute,
        x: &[f32],
        sequences: usize,
        tokens: usize,
        y: &mut [f32],
        s: &mut AttentionScratch,
    ) {
        let (d, hd) = (self.d, self.d / self.heads);
        let scale = 1.0 / (hd as f32).sqrt();
        let rows = sequences * tokens;
        self.in_proj.forward_tokens(c, x, rows, &mut s.qkv[..rows * 3 * d]);
        phases::end(Phase::InProjection);
        let (qkv, mixed) = (&s.qkv[..rows * 3 * d], &mut s.mixed[..rows * d]);
        let (path, heads) = (c.path, self.heads);
        if c.threads > 1 && sequences >= 4 {
            // Each sequence attends to itself only: which thread runs it changes nothing.
            use rayon::prelude::*;
            qkv.par_chunks(2 * tokens * 3 * d)
                .zip(mixed.par_chunks_mut(2 * tokens * d))
                .for_each(|(qkv, mixed)| attend_on(path, qkv, mixed, tokens, heads, d, scale));
        } else {
            attend_on(path, qkv, mixed, tokens, heads, d, scale);
        }
        phases::end(Phase::Attention);
        self.out_proj.forward_tokens(c, &s.mixed[..rows * d], rows, y);
        phases::end(Phase::OutProjection);
    }

    /// The packed matrices in the order a step reads them.
    pub(crate) fn matrices_mut(&mut self) -> [&mut crate::tensor::packed::PackedMatrix; 2] {
        [self.in_proj.packed_mut(), self.out_proj.packed_mut()]
    }

    pub fn to_bf16(&self) -> Self {
        Self { in_proj: self.in_proj.to_bf16(), out_proj: self.out_proj.to_bf16(), heads: self.heads, d: self.d }
    }

    /// The input and output projections over `rows` tokens.
    pub fn costs(&self, rows: usize) -> [super::ProductCost; 2] {
        [self.in_proj.cost(rows), self.out_proj.cost(rows)]
    }

    /// Multiply-adds of the input and output projections over `rows` tokens.
    pub fn multiply_adds(&self, rows: usize) -> usize {
        self.in_proj.multiply_adds(rows) + self.out_proj.multiply_adds(rows)
    }

    pub fn weight_bytes(&self) -> usize {
        self.in_proj.weight_bytes() + self.out_proj.weight_bytes()
    }
}
