//! Layers with PyTorch semantics and PyTorch's tensor names: each holds its weights, is built
//! from a [`Scope`] of named tensors, and runs on caller-provided buffers (no allocation).

mod activation;
mod attention;
mod encoder_layer;
mod gru;
mod layer_norm;
mod linear;
mod weights;

pub use activation::{LEAKY_RELU_SLOPE, leaky_relu_in_place, relu_in_place};
pub use attention::{AttentionScratch, MultiheadAttention};
pub use encoder_layer::{EncoderLayer, EncoderScratch};
pub use gru::{GruCell, GruScratch};
pub use layer_norm::LayerNorm;
pub use linear::Linear;
pub use weights::{Scope, WeightError, WeightStore};

/// What one product of a frame costs: the bytes of weights it reads and its multiply-adds
/// (one FMA on one f32 lane is one). The roofline holds a frame's products against the
/// memory bandwidth and the FMA peak one by one (`nemo bench`, DESIGN.md "Performance model").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProductCost {
    pub weight_bytes: usize,
    pub multiply_adds: usize,
}
