//! Layers with PyTorch semantics and PyTorch's tensor names: each holds its weights, is built
//! from a [`Scope`] of named tensors, and runs on caller-provided buffers (no allocation).

mod activation;
mod attention;
mod encoder_layer;
mod gru;
mod layer_norm;
mod linear;
mod weights;

pub use activation::{leaky_relu_in_place, relu_in_place, LEAKY_RELU_SLOPE};
pub use attention::{MultiheadAttention, AttentionScratch};
pub use encoder_layer::{EncoderLayer, EncoderScratch};
pub use gru::{GruCell, GruScratch};
pub use layer_norm::LayerNorm;
pub use linear::Linear;
pub use weights::{Scope, WeightError, WeightStore};
