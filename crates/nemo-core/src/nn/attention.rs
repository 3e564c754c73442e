//! `nn.MultiheadAttention(d, heads)` as self-attention over a few tokens, with PyTorch's fused
//! input projection: `in_proj_weight` [3·d, d] holds W_q, W_k, W_v stacked (in that order),
//! `in_proj_bias` [3·d], then `out_proj` (an `nn.Linear`). No masks, no dropout.

use super::{Linear, Scope};
use crate::tensor::compute::Compute;
use crate::tensor::kernels::dot_on;
use crate::tensor::math::exp;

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

/// Tokens one sequence may hold (HMD-NeMo has five).
pub const MAX_TOKENS: usize = 16;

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
    pub fn forward(&self, c: &Compute, x: &[f32], sequences: usize, tokens: usize, y: &mut [f32], s: &mut AttentionScratch) {
        let (d, hd) = (self.d, self.d / self.heads);
        let scale = 1.0 / (hd as f32).sqrt();
        assert!(tokens <= MAX_TOKENS, "attention over {tokens} tokens (at most {MAX_TOKENS})");
        let rows = sequences * tokens;
        self.in_proj.forward_tokens(c, x, rows, &mut s.qkv[..rows * 3 * d]);
        let heads = self.heads;
        let path = c.path;
        #[allow(clippy::needless_range_loop)]
        let sequence = |(qkv, mixed): (&[f32], &mut [f32])| {
            let at = |t: usize, part: usize, h: usize| &qkv[t * 3 * d + part * d + h * hd..][..hd];
            let mut scores = [0.0f32; MAX_TOKENS];
            for h in 0..heads {
                for i in 0..tokens {
                    // Softmax over the keys, max-subtracted.
                    let mut max = f32::NEG_INFINITY;
                    for j in 0..tokens {
                        let v = dot_on(path, at(i, 0, h), at(j, 1, h)) * scale;
                        scores[j] = v;
                        max = max.max(v);
                    }
                    let mut sum = 0.0;
                    for v in &mut scores[..tokens] {
                        *v = exp(*v - max);
                        sum += *v;
                    }
                    let out = &mut mixed[i * d + h * hd..][..hd];
                    out.fill(0.0);
                    for j in 0..tokens {
                        let p = scores[j] / sum;
                        for (o, v) in out.iter_mut().zip(at(j, 2, h)) {
                            *o += p * v;
                        }
                    }
                }
            }
        };
        let (qkv, mixed) = (&s.qkv[..rows * 3 * d], &mut s.mixed[..rows * d]);
        if c.threads > 1 && sequences >= 4 {
            // Each sequence attends to itself only: which thread runs it changes nothing.
            use rayon::prelude::*;
            qkv.par_chunks_exact(tokens * 3 * d).zip(mixed.par_chunks_exact_mut(tokens * d)).with_min_len(2).for_each(sequence);
        } else {
            qkv.chunks_exact(tokens * 3 * d).zip(mixed.chunks_exact_mut(tokens * d)).for_each(sequence);
        }
        self.out_proj.forward_tokens(c, &s.mixed[..rows * d], rows, y);
    }

    pub fn to_bf16(&self) -> Self {
        Self { in_proj: self.in_proj.to_bf16(), out_proj: self.out_proj.to_bf16(), heads: self.heads, d: self.d }
    }

    pub fn weight_bytes(&self) -> usize {
        self.in_proj.weight_bytes() + self.out_proj.weight_bytes()
    }
}
