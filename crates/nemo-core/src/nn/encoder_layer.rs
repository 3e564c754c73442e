//! `nn.TransformerEncoderLayer(d, heads, ff, activation=relu, norm_first=False)` in eval mode
//! (dropout is the identity): `x = norm1(x + self_attn(x)); x = norm2(x + linear2(relu(linear1(x))))`.
//! Tensor names as PyTorch's: `self_attn.*`, `linear1`, `linear2`, `norm1`, `norm2`.

use super::{AttentionScratch, LayerNorm, Linear, MultiheadAttention, Scope, relu_in_place};
use crate::phases::{self, Phase};
use crate::tensor::compute::Compute;

#[derive(Debug, Clone)]
pub struct EncoderLayer {
    self_attn: MultiheadAttention,
    linear1: Linear,
    linear2: Linear,
    norm1: LayerNorm,
    norm2: LayerNorm,
}

#[derive(Debug, Clone)]
pub struct EncoderScratch {
    attention: AttentionScratch,
    branch: Vec<f32>,
    hidden: Vec<f32>,
}

impl EncoderScratch {
    pub fn new(sequences: usize, tokens: usize, d: usize, ff: usize) -> Self {
        let rows = sequences * tokens;
        Self {
            attention: AttentionScratch::new(sequences, tokens, d),
            branch: vec![0.0; rows * d],
            hidden: vec![0.0; rows * ff],
        }
    }
}

impl EncoderLayer {
    pub fn load(scope: &Scope, d: usize, heads: usize, ff: usize) -> Self {
        Self {
            self_attn: MultiheadAttention::load(&scope.pp("self_attn"), d, heads),
            linear1: Linear::load(&scope.pp("linear1"), d, ff),
            linear2: Linear::load(&scope.pp("linear2"), ff, d),
            norm1: LayerNorm::load(&scope.pp("norm1"), d),
            norm2: LayerNorm::load(&scope.pp("norm2"), d),
        }
    }

    /// x [sequences, tokens, d], in place.
    pub fn forward_in_place(
        &self,
        c: &Compute,
        x: &mut [f32],
        sequences: usize,
        tokens: usize,
        s: &mut EncoderScratch,
    ) {
        let rows = sequences * tokens;
        let (d, ff) = (self.linear2.outputs(), self.linear1.outputs());
        let (branch, hidden) = (&mut s.branch[..rows * d], &mut s.hidden[..rows * ff]);
        self.self_attn.forward(c, x, sequences, tokens, branch, &mut s.attention);
        self.norm1.forward_add_in_place(c, x, branch);
        phases::end(Phase::Norms);
        self.linear1.forward_tokens(c, x, rows, hidden);
        relu_in_place(hidden);
        self.linear2.forward_tokens(c, hidden, rows, branch);
        phases::end(Phase::FeedForward);
        self.norm2.forward_add_in_place(c, x, branch);
        phases::end(Phase::Norms);
    }

    /// The packed matrices in the order a step reads them.
    pub(crate) fn matrices_mut(&mut self) -> [&mut crate::tensor::packed::PackedMatrix; 4] {
        let [a, b] = self.self_attn.matrices_mut();
        [a, b, self.linear1.packed_mut(), self.linear2.packed_mut()]
    }

    pub fn to_bf16(&self) -> Self {
        Self {
            self_attn: self.self_attn.to_bf16(),
            linear1: self.linear1.to_bf16(),
            linear2: self.linear2.to_bf16(),
            norm1: self.norm1.clone(),
            norm2: self.norm2.clone(),
        }
    }

    /// Multiply-adds of one layer over `sequences` × `tokens`: the four products, and the
    /// attention's scores and weighted values (tokens² × d each per sequence). LayerNorm,
    /// softmax and ReLU are not FMA work and not counted.
    pub fn multiply_adds(&self, sequences: usize, tokens: usize) -> usize {
        let rows = sequences * tokens;
        let d = self.linear2.outputs();
        self.self_attn.multiply_adds(rows)
            + self.linear1.multiply_adds(rows)
            + self.linear2.multiply_adds(rows)
            + 2 * sequences * tokens * tokens * d
    }

    /// One layer's products over `sequences` × `tokens`, in the order they run: the attention's
    /// projections, its scores and weighted values (no weights), the feed-forward pair, and
    /// the layer norms' parameters (read, no multiply-adds). They add up to `multiply_adds`
    /// and `weight_bytes`.
    /// The phase each of `costs`' six entries runs in.
    pub const COST_PHASES: [Phase; 6] = [
        Phase::InProjection,
        Phase::Attention,
        Phase::OutProjection,
        Phase::FeedForward,
        Phase::FeedForward,
        Phase::Norms,
    ];

    pub fn costs(&self, sequences: usize, tokens: usize) -> [super::ProductCost; 6] {
        let rows = sequences * tokens;
        let d = self.linear2.outputs();
        let [in_proj, out_proj] = self.self_attn.costs(rows);
        let scores = super::ProductCost { weight_bytes: 0, multiply_adds: 2 * sequences * tokens * tokens * d };
        let norms = super::ProductCost { weight_bytes: 4 * 4 * d, multiply_adds: 0 };
        [in_proj, scores, out_proj, self.linear1.cost(rows), self.linear2.cost(rows), norms]
    }

    pub fn weight_bytes(&self) -> usize {
        self.self_attn.weight_bytes()
            + self.linear1.weight_bytes()
            + self.linear2.weight_bytes()
            + 4 * 4 * self.linear2.outputs()
    }
}
