//! The network's weights and one frame of its forward pass, with PyTorch's state_dict names
//! (`embed.{i}.{rot,pos,rot_vel,pos_vel}`, `init_hidden.{i}`, `gru.{i}`,
//! `encoder.layers.{l}.*`, `tamt.{k}.{base.0,base.2,to_token.0,forecaster.0,forecaster.2,initial_token}`,
//! `decoder.{0,2}`).

use std::path::Path;
use std::sync::Arc;

use super::{EMBED, ENCODER_LAYERS, FEATURES, FEED_FORWARD, FORECAST, HEADS, HIDDEN, INPUTS, OUTPUT};
use crate::checkpoint::{CheckpointError, load_weights};
use crate::nn::{
    EncoderLayer, EncoderScratch, GruCell, GruScratch, LEAKY_RELU_SLOPE, Linear, ProductCost, Scope, WeightError,
    WeightStore, leaky_relu_in_place,
};
use crate::phases::{self, Phase};
use crate::tensor::arena::WeightArena;
use crate::tensor::compute::Compute;
use crate::tensor::math::tanh;
use crate::tensor::packed::{PackedMatrix, share_one_buffer};

/// Feature groups of one input and the width of each group's embedding.
const GROUPS: [(usize, usize); 4] = [(0, 6), (6, 9), (9, 15), (15, 18)];
const GROUP_NAMES: [&str; 4] = ["rot", "pos", "rot_vel", "pos_vel"];
const GROUP_WIDTH: usize = EMBED / 4;
/// Input slots a hidden hand's token replaces: (world, head space) per hand.
const HAND_SLOTS: [[usize; 2]; 2] = [[1, 3], [2, 4]];

#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Weights(#[from] WeightError),
}

#[derive(Debug, Clone)]
struct Tamt {
    base0: Linear,
    base2: Linear,
    to_token: Linear,
    forecaster0: Linear,
    forecaster2: Linear,
    initial_token: Vec<f32>,
}

impl Tamt {
    /// One hand's TAMT for `n` streams: the [head, hand] tokens of `tokens` [n, 5, 256] →
    /// `pending` [n, 128] (the hand's token for the next frame) and `s.forecast` [n, 9].
    fn step(&self, c: &Compute, tokens: &[f32], hand: usize, n: usize, s: &mut TamtScratch, pending: &mut [f32]) {
        for b in 0..n {
            let tok = &tokens[b * INPUTS * HIDDEN..][..INPUTS * HIDDEN];
            s.input[b * 2 * HIDDEN..][..HIDDEN].copy_from_slice(&tok[..HIDDEN]);
            s.input[b * 2 * HIDDEN + HIDDEN..][..HIDDEN].copy_from_slice(&tok[hand * HIDDEN..][..HIDDEN]);
        }
        self.base0.forward_tokens(c, &s.input, n, &mut s.base);
        leaky_relu_in_place(&mut s.base, LEAKY_RELU_SLOPE);
        self.base2.forward_tokens(c, &s.base, n, &mut s.base2);
        leaky_relu_in_place(&mut s.base2, LEAKY_RELU_SLOPE);
        self.to_token.forward_tokens(c, &s.base2, n, pending);
        leaky_relu_in_place(pending, LEAKY_RELU_SLOPE);
        self.forecaster0.forward_tokens(c, &s.base2, n, &mut s.base);
        leaky_relu_in_place(&mut s.base, LEAKY_RELU_SLOPE);
        self.forecaster2.forward_tokens(c, &s.base, n, &mut s.forecast);
    }
}

/// HMD-NeMo's weights.
#[derive(Debug, Clone)]
pub struct HmdNemo {
    embed: Vec<[Linear; 4]>,
    init_hidden: Vec<Linear>,
    gru: Vec<GruCell>,
    encoder: Vec<EncoderLayer>,
    tamt: Vec<Tamt>,
    decoder0: Linear,
    decoder2: Linear,
}

/// The network's state for `n` streams between frames, input-major so each GRU's rows are
/// contiguous.
#[derive(Debug, Clone)]
pub(crate) struct BatchState {
    pub(crate) started: Vec<bool>,
    /// [5, n, 256]
    pub(crate) hidden: Vec<f32>,
    /// [2, n, 128]: each hand's token for the next frame.
    pub(crate) pending: Vec<f32>,
}

impl BatchState {
    pub(crate) fn new(n: usize) -> Self {
        Self { started: vec![false; n], hidden: vec![0.0; INPUTS * n * HIDDEN], pending: vec![0.0; 2 * n * EMBED] }
    }

    pub(crate) fn streams(&self) -> usize {
        self.started.len()
    }

    /// Forget stream `i`'s past (its next frame starts it again).
    pub(crate) fn reset(&mut self, i: usize) {
        self.started[i] = false;
    }
}

/// One frame's outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkOutput {
    /// 22 local rotations in 6D (the pelvis's in the heading frame), then the root position
    /// in the heading frame [m].
    pub pose: [f32; OUTPUT],
    /// Each hand's forecast rotation 6D + position for the next frame.
    pub forecast: [[f32; FORECAST]; 2],
}

impl Default for NetworkOutput {
    fn default() -> Self {
        Self { pose: [0.0; OUTPUT], forecast: [[0.0; FORECAST]; 2] }
    }
}

/// Intermediates of one frame, for parity tests against the PyTorch fixtures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    pub embedding: Vec<f32>,
    pub gru_input: Vec<f32>,
    pub initial_hidden: Vec<f32>,
    pub hidden: Vec<f32>,
    pub encoder_layers: Vec<Vec<f32>>,
    pub next_token: Vec<f32>,
}

/// Working buffers for `n` streams, allocated once.
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    /// One feature group of every stream [n, ≤ 6] and its embedding [n, 32].
    group_in: Vec<f32>,
    group_out: Vec<f32>,
    /// [5, n, 128]
    embedding: Vec<f32>,
    /// [5, n, 128]: the GRUs' inputs, hidden hands substituted.
    x: Vec<f32>,
    /// [n, 5, 256]
    tokens: Vec<f32>,
    gru: GruScratch,
    /// One stream's gate pre-activations of all five GRUs, [2, 5, 768] (gi, then gh), for the
    /// one-split path; empty for batches.
    gates: Vec<f32>,
    encoder: EncoderScratch,
    /// [n, 512]: the decoder's hidden layer.
    wide: Vec<f32>,
    /// Each hand's TAMT buffers (the two hands run side by side on a pool).
    tamt: [TamtScratch; 2],
    /// [n, 135].
    pose: Vec<f32>,
}

/// One hand's TAMT buffers for `n` streams.
#[derive(Debug, Clone)]
struct TamtScratch {
    /// [n, 512]: the [head, hand] tokens.
    input: Vec<f32>,
    /// [n, 256] each: the base MLP's two layers, then the forecaster's hidden layer.
    base: Vec<f32>,
    base2: Vec<f32>,
    /// [n, 9].
    forecast: Vec<f32>,
}

impl TamtScratch {
    fn new(n: usize) -> Self {
        Self {
            input: vec![0.0; n * 2 * HIDDEN],
            base: vec![0.0; n * 256],
            base2: vec![0.0; n * 256],
            forecast: vec![0.0; n * FORECAST],
        }
    }
}

impl Scratch {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            group_in: vec![0.0; n * 6],
            group_out: vec![0.0; n * GROUP_WIDTH],
            embedding: vec![0.0; INPUTS * n * EMBED],
            x: vec![0.0; INPUTS * n * EMBED],
            tokens: vec![0.0; n * INPUTS * HIDDEN],
            gru: GruScratch::new(HIDDEN, n),
            gates: vec![0.0; if n == 1 { 2 * INPUTS * 3 * HIDDEN } else { 0 }],
            encoder: EncoderScratch::new(n, INPUTS, HIDDEN, FEED_FORWARD),
            wide: vec![0.0; n * 512],
            tamt: [TamtScratch::new(n), TamtScratch::new(n)],
            pose: vec![0.0; n * OUTPUT],
        }
    }
}

impl HmdNemo {
    /// Load from `weights/nemo.pt` (torch.save) or `.safetensors`; every name and shape is
    /// checked, and all problems are reported together.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        let store = load_weights(path)?;
        Self::from_store(&store)
    }

    pub fn from_store(store: &WeightStore) -> Result<Self, LoadError> {
        let root = store.root();
        let mut model = Self::build(&root);
        store.finish()?;
        model.share_one_buffer();
        Ok(model)
    }

    /// Every matrix's weights moved into one buffer on huge pages, in a frame's reading
    /// order (`tensor/arena.rs`: where the weights come from DRAM, a frame no longer walks
    /// the page tables five thousand times).
    fn share_one_buffer(&mut self) -> Arc<WeightArena> {
        share_one_buffer(&mut self.matrices_mut())
    }

    /// Every packed matrix, in a frame's reading order.
    fn matrices_mut(&mut self) -> Vec<&mut PackedMatrix> {
        let mut all: Vec<&mut PackedMatrix> = Vec::new();
        all.extend(self.embed.iter_mut().flatten().map(Linear::packed_mut));
        all.extend(self.init_hidden.iter_mut().map(Linear::packed_mut));
        all.extend(self.gru.iter_mut().flat_map(GruCell::matrices_mut));
        all.extend(self.encoder.iter_mut().flat_map(EncoderLayer::matrices_mut));
        for t in &mut self.tamt {
            all.extend(
                [&mut t.base0, &mut t.base2, &mut t.to_token, &mut t.forecaster0, &mut t.forecaster2]
                    .map(Linear::packed_mut),
            );
        }
        all.extend([self.decoder0.packed_mut(), self.decoder2.packed_mut()]);
        all
    }

    fn build(root: &Scope) -> Self {
        let embed = (0..INPUTS)
            .map(|i| {
                let s = root.pp("embed").pp(i);
                std::array::from_fn(|g| Linear::load(&s.pp(GROUP_NAMES[g]), GROUPS[g].1 - GROUPS[g].0, GROUP_WIDTH))
            })
            .collect();
        let tamt = (0..2)
            .map(|k| {
                let s = root.pp("tamt").pp(k);
                Tamt {
                    base0: Linear::load(&s.pp("base.0"), 2 * HIDDEN, 256),
                    base2: Linear::load(&s.pp("base.2"), 256, 256),
                    to_token: Linear::load(&s.pp("to_token.0"), 256, EMBED),
                    forecaster0: Linear::load(&s.pp("forecaster.0"), 256, 256),
                    forecaster2: Linear::load(&s.pp("forecaster.2"), 256, FORECAST),
                    initial_token: s.get("initial_token", &[EMBED]).into_data(),
                }
            })
            .collect();
        Self {
            embed,
            init_hidden: (0..INPUTS).map(|i| Linear::load(&root.pp("init_hidden").pp(i), EMBED, HIDDEN)).collect(),
            gru: (0..INPUTS).map(|i| GruCell::load(&root.pp("gru").pp(i), EMBED, HIDDEN)).collect(),
            encoder: (0..ENCODER_LAYERS)
                .map(|l| EncoderLayer::load(&root.pp("encoder.layers").pp(l), HIDDEN, HEADS, FEED_FORWARD))
                .collect(),
            tamt,
            decoder0: Linear::load(&root.pp("decoder.0"), INPUTS * HIDDEN, 512),
            decoder2: Linear::load(&root.pp("decoder.2"), 512, OUTPUT),
        }
    }

    /// Bytes of weights one frame reads.
    pub fn weight_bytes(&self) -> usize {
        self.embed.iter().flatten().map(Linear::weight_bytes).sum::<usize>()
            + self.gru.iter().map(GruCell::weight_bytes).sum::<usize>()
            + self.encoder.iter().map(EncoderLayer::weight_bytes).sum::<usize>()
            + self
                .tamt
                .iter()
                .map(|t| {
                    t.base0.weight_bytes()
                        + t.base2.weight_bytes()
                        + t.to_token.weight_bytes()
                        + t.forecaster0.weight_bytes()
                        + t.forecaster2.weight_bytes()
                })
                .sum::<usize>()
            + self.decoder0.weight_bytes()
            + self.decoder2.weight_bytes()
    }

    /// Multiply-adds of one stream's frame (after its first: the initial hidden states are
    /// not counted), from the layers' shapes: the compute floor's numerator. FLOPs are twice
    /// this.
    pub fn multiply_adds_per_frame(&self) -> usize {
        self.embed.iter().flatten().map(|l| l.multiply_adds(1)).sum::<usize>()
            + self.gru.iter().map(|g| g.multiply_adds(1)).sum::<usize>()
            + self.encoder.iter().map(|l| l.multiply_adds(1, INPUTS)).sum::<usize>()
            + self
                .tamt
                .iter()
                .map(|t| {
                    [&t.base0, &t.base2, &t.to_token, &t.forecaster0, &t.forecaster2]
                        .iter()
                        .map(|l| l.multiply_adds(1))
                        .sum::<usize>()
                })
                .sum::<usize>()
            + self.decoder0.multiply_adds(1)
            + self.decoder2.multiply_adds(1)
    }

    /// One stream's frame (after its first) as the products it runs, in order; they add up to
    /// `weight_bytes` and `multiply_adds_per_frame`. A frame is a chain: the GRUs' inputs are
    /// the embeddings, the encoder's the GRUs' states, TAMT's and the decoder's the encoder's
    /// tokens, so no product can start before the one it reads has finished.
    pub fn products_per_frame(&self) -> Vec<ProductCost> {
        self.products_by_phase().into_iter().map(|(_, cost)| cost).collect()
    }

    /// `products_per_frame` with the [`Phase`] each product runs in (`nemo bench --phases`
    /// holds each phase's time against its own products' floor).
    pub fn products_by_phase(&self) -> Vec<(Phase, ProductCost)> {
        let mut all: Vec<(Phase, ProductCost)> =
            self.embed.iter().flatten().map(|l| (Phase::Embedding, l.cost(1))).collect();
        all.extend(self.gru.iter().flat_map(|g| g.costs(1)).map(|c| (Phase::GruGates, c)));
        all.extend(self.encoder.iter().flat_map(|l| EncoderLayer::COST_PHASES.into_iter().zip(l.costs(1, INPUTS))));
        for t in &self.tamt {
            all.extend(
                [&t.base0, &t.base2, &t.to_token, &t.forecaster0, &t.forecaster2].map(|l| (Phase::Tamt, l.cost(1))),
            );
        }
        all.extend([(Phase::Decoder, self.decoder0.cost(1)), (Phase::Decoder, self.decoder2.cost(1))]);
        all
    }

    /// The same network with every matrix but the embeddings' rounded to bf16 (biases,
    /// LayerNorm and learned tokens stay f32): half the bytes per frame; error against f32 in
    /// BENCHMARKS.md. The embedding MLPs stay f32 because they carry most of the drift: their
    /// rounding enters all five GRUs at every frame and accumulates in the recurrent state
    /// (BENCHMARKS.md, "bf16 error": kept f32, the drift falls to a fifth or less), and they
    /// are 2,880 of 5.08 M weights (11.5 KB in f32).
    pub fn to_bf16(&self) -> Self {
        let bf = |l: &Linear| l.to_bf16();
        let mut model = Self {
            embed: self.embed.clone(),
            init_hidden: self.init_hidden.iter().map(bf).collect(),
            gru: self.gru.iter().map(GruCell::to_bf16).collect(),
            encoder: self.encoder.iter().map(EncoderLayer::to_bf16).collect(),
            tamt: self
                .tamt
                .iter()
                .map(|t| Tamt {
                    base0: bf(&t.base0),
                    base2: bf(&t.base2),
                    to_token: bf(&t.to_token),
                    forecaster0: bf(&t.forecaster0),
                    forecaster2: bf(&t.forecaster2),
                    initial_token: t.initial_token.clone(),
                })
                .collect(),
            decoder0: bf(&self.decoder0),
            decoder2: bf(&self.decoder2),
        };
        model.share_one_buffer();
        model
    }

    /// One frame of `n` streams at once: features [n][5 × 18] and each stream's observed
    /// hands → `out[n]`. Stream i's result is bit for bit what it would be alone: batching
    /// only changes how many dot products run side by side. `trace` records intermediates
    /// (one stream only).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step_batch(
        &self,
        c: &Compute,
        features: &[[f32; INPUTS * FEATURES]],
        observed: &[[bool; 2]],
        state: &mut BatchState,
        s: &mut Scratch,
        out: &mut [NetworkOutput],
        mut trace: Option<&mut Trace>,
    ) {
        phases::start();
        let n = state.streams();
        assert!(features.len() == n && observed.len() == n && out.len() == n, "step_batch: {n} streams");
        // Embedding: four Linear + LeakyReLU per input, concatenated to 128, every stream at once.
        for (i, groups) in self.embed.iter().enumerate() {
            for (g, ((lo, hi), linear)) in GROUPS.iter().zip(groups).enumerate() {
                let width = hi - lo;
                for (b, f) in features.iter().enumerate() {
                    s.group_in[b * width..][..width].copy_from_slice(&f[i * FEATURES + lo..i * FEATURES + hi]);
                }
                let y = &mut s.group_out[..n * GROUP_WIDTH];
                linear.forward_tokens(c, &s.group_in[..n * width], n, y);
                leaky_relu_in_place(y, LEAKY_RELU_SLOPE);
                for b in 0..n {
                    s.embedding[(i * n + b) * EMBED + g * GROUP_WIDTH..][..GROUP_WIDTH]
                        .copy_from_slice(&y[b * GROUP_WIDTH..][..GROUP_WIDTH]);
                }
            }
        }
        for b in 0..n {
            if state.started[b] {
                continue;
            }
            // Hidden states at t = 0 from the head embedding; learned tokens for hands missing now.
            for (i, l) in self.init_hidden.iter().enumerate() {
                let h = &mut state.hidden[(i * n + b) * HIDDEN..][..HIDDEN];
                l.forward(c, &s.embedding[b * EMBED..][..EMBED], h);
                h.iter_mut().for_each(|v| *v = tanh(*v));
            }
            for (k, t) in self.tamt.iter().enumerate() {
                state.pending[(k * n + b) * EMBED..][..EMBED].copy_from_slice(&t.initial_token);
            }
            state.started[b] = true;
            if let Some(t) = trace.as_deref_mut() {
                t.initial_hidden = state.hidden.clone();
            }
        }
        s.x.copy_from_slice(&s.embedding);
        for (b, seen) in observed.iter().enumerate() {
            for (hand, slots) in HAND_SLOTS.iter().enumerate() {
                if !seen[hand] {
                    for slot in slots {
                        s.x[(slot * n + b) * EMBED..][..EMBED]
                            .copy_from_slice(&state.pending[(hand * n + b) * EMBED..][..EMBED]);
                    }
                }
            }
        }
        phases::end(Phase::Embedding);
        if n == 1 && c.threads > 1 {
            // One stream on several threads: the ten gate products in one split, not ten.
            let (gi, gh) = s.gates.split_at_mut(INPUTS * 3 * HIDDEN);
            let jobs = self
                .gru
                .iter()
                .zip(s.x.chunks_exact(EMBED).zip(state.hidden.chunks_exact(HIDDEN)))
                .zip(gi.chunks_exact_mut(3 * HIDDEN).zip(gh.chunks_exact_mut(3 * HIDDEN)))
                .flat_map(|((cell, (x, h)), (gi, gh))| cell.gate_jobs(x, h, gi, gh));
            c.vectors(jobs);
            phases::end(Phase::GruGates);
            let (gi, gh) = s.gates.split_at(INPUTS * 3 * HIDDEN);
            for (cell, (h, (gi, gh))) in self.gru.iter().zip(
                state.hidden.chunks_exact_mut(HIDDEN).zip(gi.chunks_exact(3 * HIDDEN).zip(gh.chunks_exact(3 * HIDDEN))),
            ) {
                cell.update(c, h, gi, gh);
            }
        } else {
            for (i, cell) in self.gru.iter().enumerate() {
                let x = &s.x[i * n * EMBED..][..n * EMBED];
                cell.step(c, x, &mut state.hidden[i * n * HIDDEN..][..n * HIDDEN], n, &mut s.gru);
                phases::end(Phase::GruUpdate);
            }
        }
        // Tokens [n, 5, 256] from the input-major hidden states.
        for b in 0..n {
            for i in 0..INPUTS {
                s.tokens[(b * INPUTS + i) * HIDDEN..][..HIDDEN]
                    .copy_from_slice(&state.hidden[(i * n + b) * HIDDEN..][..HIDDEN]);
            }
        }
        phases::end(Phase::GruUpdate);
        for layer in &self.encoder {
            layer.forward_in_place(c, &mut s.tokens, n, INPUTS, &mut s.encoder);
            if let Some(t) = trace.as_deref_mut() {
                t.encoder_layers.push(s.tokens.clone());
            }
        }
        // TAMT per hand: base MLP of [head, hand] tokens → next token and forecast. The two
        // hands are independent: where products would be split over threads, the hands run
        // side by side instead (one join for all ten products, not one per product).
        let (pending0, pending1) = state.pending.split_at_mut(n * EMBED);
        let [s0, s1] = &mut s.tamt;
        let tokens = &s.tokens;
        if c.threads > 1 {
            let half = Compute::new(c.path, c.threads / 2);
            let rest = Compute::new(c.path, c.threads - c.threads / 2);
            crate::tensor::team::join(
                || self.tamt[0].step(&half, tokens, 1, n, s0, pending0),
                || self.tamt[1].step(&rest, tokens, 2, n, s1, pending1),
            );
        } else {
            self.tamt[0].step(c, tokens, 1, n, s0, pending0);
            self.tamt[1].step(c, tokens, 2, n, s1, pending1);
        }
        for (k, sk) in s.tamt.iter().enumerate() {
            for (b, o) in out.iter_mut().enumerate() {
                o.forecast[k].copy_from_slice(&sk.forecast[b * FORECAST..][..FORECAST]);
            }
        }
        phases::end(Phase::Tamt);
        let d = &mut s.wide[..n * 512];
        self.decoder0.forward_tokens(c, &s.tokens, n, d);
        leaky_relu_in_place(d, LEAKY_RELU_SLOPE);
        self.decoder2.forward_tokens(c, d, n, &mut s.pose[..n * OUTPUT]);
        for (b, o) in out.iter_mut().enumerate() {
            o.pose.copy_from_slice(&s.pose[b * OUTPUT..][..OUTPUT]);
        }
        phases::end(Phase::Decoder);
        if let Some(t) = trace {
            t.embedding = s.embedding.clone();
            t.gru_input = s.x.clone();
            t.hidden = state.hidden.clone();
            t.next_token = state.pending.clone();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A loaded model's matrices, f32 and bf16, are all read from one buffer and hold the
    /// values they were packed with.
    #[test]
    fn every_matrix_reads_from_one_buffer() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/nemo.pt");
        let store = load_weights(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut packed = HmdNemo::build(&store.root());
        for bf16 in [false, true] {
            let mut own = if bf16 { packed.to_bf16() } else { packed.clone() };
            // `to_bf16` shares its own buffer; a fresh copy of each matrix owns its words again.
            let mut moved = own.clone();
            let arena = moved.share_one_buffer();
            let before = own.matrices_mut();
            assert_eq!(before.len(), 4 * INPUTS + INPUTS + 2 * INPUTS + 4 * ENCODER_LAYERS + 10 + 2);
            for (m, want) in moved.matrices_mut().into_iter().zip(before) {
                assert!(m.is_in(&arena), "bf16 {bf16}: a matrix outside the buffer");
                assert_eq!(*m, *want, "bf16 {bf16}: a matrix changed on the move");
            }
        }
        let mut loaded = HmdNemo::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for (m, want) in loaded.matrices_mut().into_iter().zip(packed.matrices_mut()) {
            assert_eq!(*m, *want);
        }
    }

    /// `to_bf16` rounds every matrix but the embedding MLPs' (which keep their f32 bits), so
    /// the embeddings hold the same bits as in f32 and every other matrix two bytes a weight.
    #[test]
    fn bf16_keeps_the_embeddings_in_f32() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/nemo.pt");
        let mut full = HmdNemo::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut half = full.to_bf16();
        let embeddings = 4 * INPUTS;
        let (full, half) = (full.matrices_mut(), half.matrices_mut());
        for (k, (f, h)) in full.into_iter().zip(half).enumerate() {
            if k < embeddings {
                assert_eq!(*h, *f, "embedding matrix {k} changed");
            } else {
                // Two bytes a weight instead of four; the f32 bias stays.
                assert_eq!(2 * h.weight_bytes(), f.weight_bytes() + 4 * f.outputs(), "matrix {k} is not bf16");
            }
        }
    }
}
