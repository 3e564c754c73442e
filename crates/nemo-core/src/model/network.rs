//! The network's weights and one frame of its forward pass, with PyTorch's state_dict names
//! (`embed.{i}.{rot,pos,rot_vel,pos_vel}`, `init_hidden.{i}`, `gru.{i}`,
//! `encoder.layers.{l}.*`, `tamt.{k}.{base.0,base.2,to_token.0,forecaster.0,forecaster.2,initial_token}`,
//! `decoder.{0,2}`).

use std::path::Path;

use super::{EMBED, ENCODER_LAYERS, FEATURES, FEED_FORWARD, FORECAST, HEADS, HIDDEN, INPUTS, OUTPUT};
use crate::checkpoint::{CheckpointError, load_weights};
use crate::nn::{EncoderLayer, EncoderScratch, GruCell, GruScratch, LEAKY_RELU_SLOPE, Linear, Scope, WeightError, WeightStore, leaky_relu_in_place};
use crate::tensor::kernels::Path as KernelPath;
use crate::tensor::math::tanh;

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

/// The network's state between frames.
#[derive(Debug, Clone)]
pub struct NetworkState {
    pub(crate) started: bool,
    /// [5 × 256]
    pub(crate) hidden: Vec<f32>,
    /// [2 × 128]: each hand's token for the next frame.
    pub(crate) pending: Vec<f32>,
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

/// Working buffers, allocated once per session.
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    embedding: Vec<f32>,
    x: Vec<f32>,
    tokens: Vec<f32>,
    gru: GruScratch,
    encoder: EncoderScratch,
    wide: Vec<f32>,
    wide2: Vec<f32>,
}

impl Scratch {
    pub(crate) fn new() -> Self {
        Self {
            embedding: vec![0.0; INPUTS * EMBED],
            x: vec![0.0; INPUTS * EMBED],
            tokens: vec![0.0; INPUTS * HIDDEN],
            gru: GruScratch::new(HIDDEN),
            encoder: EncoderScratch::new(INPUTS, HIDDEN, FEED_FORWARD),
            wide: vec![0.0; 512],
            wide2: vec![0.0; 512],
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
        let model = Self::build(&root);
        store.finish()?;
        Ok(model)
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
            encoder: (0..ENCODER_LAYERS).map(|l| EncoderLayer::load(&root.pp("encoder.layers").pp(l), HIDDEN, HEADS, FEED_FORWARD)).collect(),
            tamt,
            decoder0: Linear::load(&root.pp("decoder.0"), INPUTS * HIDDEN, 512),
            decoder2: Linear::load(&root.pp("decoder.2"), 512, OUTPUT),
        }
    }

    pub(crate) fn initial_state() -> NetworkState {
        NetworkState { started: false, hidden: vec![0.0; INPUTS * HIDDEN], pending: vec![0.0; 2 * EMBED] }
    }

    /// Bytes of weights one frame reads.
    pub fn weight_bytes(&self) -> usize {
        self.embed.iter().flatten().map(Linear::weight_bytes).sum::<usize>()
            + self.gru.iter().map(GruCell::weight_bytes).sum::<usize>()
            + self.encoder.iter().map(EncoderLayer::weight_bytes).sum::<usize>()
            + self.tamt.iter().map(|t| t.base0.weight_bytes() + t.base2.weight_bytes() + t.to_token.weight_bytes() + t.forecaster0.weight_bytes() + t.forecaster2.weight_bytes()).sum::<usize>()
            + self.decoder0.weight_bytes()
            + self.decoder2.weight_bytes()
    }

    /// One frame: features [5 × 18] and the hands' observed flags → outputs; `trace` records
    /// intermediates when given.
    pub(crate) fn step(
        &self,
        path: KernelPath,
        features: &[f32; INPUTS * FEATURES],
        observed: [bool; 2],
        state: &mut NetworkState,
        s: &mut Scratch,
        out: &mut NetworkOutput,
        mut trace: Option<&mut Trace>,
    ) {
        // Embedding: four Linear + LeakyReLU per input, concatenated to 128.
        for (i, groups) in self.embed.iter().enumerate() {
            let f = &features[i * FEATURES..(i + 1) * FEATURES];
            for (g, ((lo, hi), linear)) in GROUPS.iter().zip(groups).enumerate() {
                let y = &mut s.embedding[i * EMBED + g * GROUP_WIDTH..][..GROUP_WIDTH];
                linear.forward(path, &f[*lo..*hi], y);
                leaky_relu_in_place(y, LEAKY_RELU_SLOPE);
            }
        }
        if !state.started {
            // Hidden states at t = 0 from the head embedding; learned tokens for hands missing now.
            for (i, l) in self.init_hidden.iter().enumerate() {
                let h = &mut state.hidden[i * HIDDEN..(i + 1) * HIDDEN];
                l.forward(path, &s.embedding[..EMBED], h);
                h.iter_mut().for_each(|v| *v = tanh(*v));
            }
            for (k, t) in self.tamt.iter().enumerate() {
                state.pending[k * EMBED..(k + 1) * EMBED].copy_from_slice(&t.initial_token);
            }
            state.started = true;
            if let Some(t) = trace.as_deref_mut() {
                t.initial_hidden = state.hidden.clone();
            }
        }
        s.x.copy_from_slice(&s.embedding);
        for (hand, slots) in HAND_SLOTS.iter().enumerate() {
            if !observed[hand] {
                for slot in slots {
                    s.x[slot * EMBED..(slot + 1) * EMBED].copy_from_slice(&state.pending[hand * EMBED..(hand + 1) * EMBED]);
                }
            }
        }
        for (i, cell) in self.gru.iter().enumerate() {
            cell.step(path, &s.x[i * EMBED..(i + 1) * EMBED], &mut state.hidden[i * HIDDEN..(i + 1) * HIDDEN], &mut s.gru);
        }
        s.tokens.copy_from_slice(&state.hidden);
        for layer in &self.encoder {
            layer.forward_in_place(path, &mut s.tokens, INPUTS, &mut s.encoder);
            if let Some(t) = trace.as_deref_mut() {
                t.encoder_layers.push(s.tokens.clone());
            }
        }
        // TAMT per hand: base MLP of [head, hand] tokens → next token and forecast.
        for (k, t) in self.tamt.iter().enumerate() {
            let hand = k + 1;
            s.wide2[..HIDDEN].copy_from_slice(&s.tokens[..HIDDEN]);
            s.wide2[HIDDEN..2 * HIDDEN].copy_from_slice(&s.tokens[hand * HIDDEN..(hand + 1) * HIDDEN]);
            let base = &mut s.wide[..256];
            t.base0.forward(path, &s.wide2[..2 * HIDDEN], base);
            leaky_relu_in_place(base, LEAKY_RELU_SLOPE);
            let mut b2 = [0.0f32; 256];
            t.base2.forward(path, base, &mut b2);
            leaky_relu_in_place(&mut b2, LEAKY_RELU_SLOPE);
            let pending = &mut state.pending[k * EMBED..(k + 1) * EMBED];
            t.to_token.forward(path, &b2, pending);
            leaky_relu_in_place(pending, LEAKY_RELU_SLOPE);
            let f = &mut s.wide[..256];
            t.forecaster0.forward(path, &b2, f);
            leaky_relu_in_place(f, LEAKY_RELU_SLOPE);
            t.forecaster2.forward(path, f, &mut out.forecast[k]);
        }
        let d = &mut s.wide[..512];
        self.decoder0.forward(path, &s.tokens, d);
        leaky_relu_in_place(d, LEAKY_RELU_SLOPE);
        self.decoder2.forward(path, d, &mut out.pose);
        if let Some(t) = trace {
            t.embedding = s.embedding.clone();
            t.gru_input = s.x.clone();
            t.hidden = state.hidden.clone();
            t.next_token = state.pending.clone();
        }
    }
}
