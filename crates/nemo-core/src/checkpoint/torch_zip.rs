//! `torch.save` files: a zip holding `<name>/data.pkl` (the pickled state_dict) and one entry
//! `<name>/data/<key>` per storage (raw little-endian values), plus `<name>/byteorder` on
//! recent versions. Storages are read as stored; only contiguous tensors are accepted.

use std::collections::BTreeMap;
use std::io::Read;

use super::pickle::{StorageDtype, read_state_dict};
use super::{CheckpointError, decode};
use crate::tensor::Tensor;

pub(super) fn read(bytes: &[u8], origin: &str) -> Result<BTreeMap<String, Tensor>, CheckpointError> {
    let torch = |why: String| CheckpointError::Torch { path: origin.to_string(), why };
    let mut zip =
        zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| torch(format!("not a zip archive: {e}")))?;
    let names: Vec<String> = zip
        .file_names()
        .map(|n| n.map(|n| n.to_string()))
        .collect::<Result<_, _>>()
        .map_err(|e| torch(format!("unreadable zip directory: {e}")))?;
    let pkl = names
        .iter()
        .find(|n| n.ends_with("/data.pkl") || *n == "data.pkl")
        .ok_or_else(|| torch("no data.pkl in the archive".into()))?
        .clone();
    let prefix = pkl.trim_end_matches("data.pkl").to_string();
    let mut entry = |name: &str| -> Result<Vec<u8>, CheckpointError> {
        let mut f = zip.by_name(name).map_err(|e| torch(format!("entry '{name}': {e}")))?;
        let mut out = Vec::new();
        f.read_to_end(&mut out).map_err(|e| torch(format!("entry '{name}': {e}")))?;
        Ok(out)
    };
    if names.contains(&format!("{prefix}byteorder")) {
        let order = entry(&format!("{prefix}byteorder"))?;
        if order != b"little" {
            return Err(torch(format!(
                "byte order '{}' (only little-endian is supported)",
                String::from_utf8_lossy(&order)
            )));
        }
    }
    let pickle = entry(&pkl)?;
    let refs = read_state_dict(&pickle).map_err(|e| torch(e.to_string()))?;
    let mut storages: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    let mut out = BTreeMap::new();
    // Tensors may share a storage (tied weights), so their sum is not bounded by the file:
    // a small file could name one big storage a hundred thousand times. Decoded to f32, they
    // may take at most 4× the file (half-precision weights, each used twice).
    let budget = bytes.len().saturating_mul(4);
    let mut decoded = 0usize;
    for (name, r) in refs {
        let err = |why: String| CheckpointError::Tensor { path: origin.to_string(), name: name.clone(), why };
        if !storages.contains_key(&r.storage_key) {
            let data = entry(&format!("{prefix}data/{}", r.storage_key))?;
            storages.insert(r.storage_key.clone(), data);
        }
        let storage = storages.get(&r.storage_key).map_or(&[][..], Vec::as_slice);
        // Checked arithmetic: the sizes, strides and offset come from the file, and a product
        // that wraps would pass the bounds check below with a wrong length.
        let overflow = || err(format!("size {:?} with offset {} overflows", r.size, r.offset));
        let numel = r.size.iter().try_fold(1usize, |n, d| n.checked_mul(*d)).ok_or_else(overflow)?;
        let mut expected = vec![1usize; r.size.len()];
        for d in (0..r.size.len().saturating_sub(1)).rev() {
            // Cannot overflow where numel did not, unless a later dimension is 0 (numel 0).
            expected[d] = expected[d + 1].saturating_mul(r.size[d + 1]);
        }
        if numel > 1 && r.stride != expected {
            return Err(err(format!(
                "strides {:?} for size {:?}: only contiguous tensors are supported",
                r.stride, r.size
            )));
        }
        let size = r.dtype.size();
        let start = r.offset.checked_mul(size).ok_or_else(overflow)?;
        let end = numel.checked_mul(size).and_then(|n| n.checked_add(start)).ok_or_else(overflow)?;
        let bytes = storage.get(start..end).ok_or_else(|| {
            err(format!("storage '{}' holds {} bytes, the tensor needs {start}..{end}", r.storage_key, storage.len()))
        })?;
        decoded = decoded.saturating_add(numel.saturating_mul(4));
        if decoded > budget {
            return Err(err(format!(
                "the tensors so far take {decoded} bytes as f32, more than 4× the checkpoint's {} bytes: \
                 they alias their storages more than any model does",
                bytes.len()
            )));
        }
        let values: Vec<f32> = match r.dtype {
            StorageDtype::F32 => decode::f32_le(bytes),
            StorageDtype::Bf16 => decode::bf16_le(bytes),
            StorageDtype::F16 => decode::f16_le(bytes),
            StorageDtype::F64 | StorageDtype::I64 => {
                return Err(err(format!("dtype {:?}: weights must be float32, bfloat16 or float16", r.dtype)));
            }
        };
        out.insert(name.clone(), Tensor::new(r.size.clone(), values).map_err(|e| err(e.to_string()))?);
    }
    Ok(out)
}
