//! Checkpoint import: `.safetensors`, and `torch.save` files read directly (the zip of
//! `data.pkl` + storages) with a small unpickler that never imports or executes anything.

mod decode;
mod pickle;
mod safetensors_file;
mod torch_zip;

use std::path::Path;

use crate::nn::WeightStore;

pub use pickle::{
    MAX_PICKLE_COPIED, MAX_PICKLE_DEPTH, MAX_STATE_DICT_TEXT, MAX_TENSOR_DIMS, PickleError, TensorRef, read_state_dict,
};

/// A checkpoint that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: cannot read: {why}")]
    Io { path: String, why: String },
    #[error("{path}: not a safetensors file: {why}")]
    Safetensors { path: String, why: String },
    #[error("{path}: not a torch.save checkpoint this reader supports: {why}")]
    Torch { path: String, why: String },
    #[error("{path}: tensor '{name}': {why}")]
    Tensor { path: String, name: String, why: String },
    #[error(
        "{path}: tensor '{name}' {shape:?}: element {index:?} (flat {flat}) is {value}: weights must be finite and within bfloat16's range (|w| <= {BF16_MAX:e})"
    )]
    NotFinite { path: String, name: String, shape: Vec<usize>, index: Vec<usize>, flat: usize, value: f32 },
}

/// bfloat16's largest finite value. A weight above it would turn into infinity in the bf16
/// conversion (`HmdNemo::to_bf16`), and one that large overflows any product anyway, so the
/// loader refuses it with the NaNs and infinities.
pub const BF16_MAX: f32 = 3.389_531_4e38;

/// The largest checkpoint `load_weights` reads (2 GiB; HMD-NeMo's f32 weights are ~10 MB).
/// Everything a checkpoint declares — tensor shapes, storage lengths, the pickle's structures
/// — is then bounded by the bytes actually present (see `pickle.rs` for its own limits).
pub const MAX_CHECKPOINT_BYTES: u64 = 2 << 30;

/// Read a state_dict from a `.pt`/`.pth` (`torch.save` zip) or `.safetensors` file, chosen by
/// its first bytes (a zip starts with `PK\x03\x04`).
pub fn load_weights(path: &Path) -> Result<WeightStore, CheckpointError> {
    let bytes = crate::read_bounded(path, MAX_CHECKPOINT_BYTES).map_err(|why| CheckpointError::Io {
        path: path.display().to_string(),
        why: why.trim_start_matches("cannot read file: ").to_string(),
    })?;
    let origin = path.display().to_string();
    let tensors = weights_from_bytes(&bytes, &origin)?;
    Ok(WeightStore::new(origin, tensors))
}

/// The tensors of a checkpoint held in memory (`origin` names it in errors): what
/// `load_weights` reads, and the fuzz targets' entry point.
pub fn weights_from_bytes(
    bytes: &[u8],
    origin: &str,
) -> Result<std::collections::BTreeMap<String, crate::tensor::Tensor>, CheckpointError> {
    let tensors = if bytes.starts_with(b"PK\x03\x04") {
        torch_zip::read(bytes, origin)?
    } else {
        safetensors_file::read(bytes, origin)?
    };
    check_finite(&tensors, origin)?;
    Ok(tensors)
}

/// The first weight that is NaN, infinite or beyond bf16's range, named by tensor and index:
/// one pass over the decoded values (f16 and bf16 storages widen exactly, their NaNs and
/// infinities included, so one check covers every dtype).
fn check_finite(
    tensors: &std::collections::BTreeMap<String, crate::tensor::Tensor>,
    origin: &str,
) -> Result<(), CheckpointError> {
    for (name, t) in tensors {
        if let Some(flat) = t.data().iter().position(|v| !(v.abs() <= BF16_MAX)) {
            let mut index = vec![0; t.shape().len()];
            let mut rest = flat;
            for (i, &d) in t.shape().iter().enumerate().rev() {
                index[i] = rest % d.max(1);
                rest /= d.max(1);
            }
            return Err(CheckpointError::NotFinite {
                path: origin.to_string(),
                name: name.clone(),
                shape: t.shape().to_vec(),
                index,
                flat,
                value: t.data()[flat],
            });
        }
    }
    Ok(())
}
