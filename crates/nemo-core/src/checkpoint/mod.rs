//! Checkpoint import: `.safetensors`, and `torch.save` files read directly (the zip of
//! `data.pkl` + storages) with a small unpickler that never imports or executes anything.

mod decode;
mod pickle;
mod safetensors_file;
mod torch_zip;

use std::path::Path;

use crate::nn::WeightStore;

pub use pickle::PickleError;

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
}

/// Read a state_dict from a `.pt`/`.pth` (`torch.save` zip) or `.safetensors` file, chosen by
/// its first bytes (a zip starts with `PK\x03\x04`).
pub fn load_weights(path: &Path) -> Result<WeightStore, CheckpointError> {
    let bytes = std::fs::read(path)
        .map_err(|e| CheckpointError::Io { path: path.display().to_string(), why: e.to_string() })?;
    let origin = path.display().to_string();
    let tensors = if bytes.starts_with(b"PK\x03\x04") {
        torch_zip::read(&bytes, &origin)?
    } else {
        safetensors_file::read(&bytes, &origin)?
    };
    Ok(WeightStore::new(origin, tensors))
}
