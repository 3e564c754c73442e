//! `.safetensors` state_dicts (F32; BF16 and F16 are widened to F32).

use std::collections::BTreeMap;

use safetensors::{Dtype, SafeTensors};

use super::{CheckpointError, decode};
use crate::tensor::Tensor;

pub(super) fn read(bytes: &[u8], origin: &str) -> Result<BTreeMap<String, Tensor>, CheckpointError> {
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| CheckpointError::Safetensors { path: origin.to_string(), why: e.to_string() })?;
    let mut out = BTreeMap::new();
    for (name, view) in st.tensors() {
        let err = |why: String| CheckpointError::Tensor { path: origin.to_string(), name: name.clone(), why };
        let data = view.data();
        let values: Vec<f32> = match view.dtype() {
            Dtype::F32 => decode::f32_le(data),
            Dtype::BF16 => decode::bf16_le(data),
            Dtype::F16 => decode::f16_le(data),
            other => {
                return Err(err(format!("dtype {other:?}; weights must be F32, BF16 or F16")));
            }
        };
        let tensor = Tensor::new(view.shape().to_vec(), values).map_err(|e| err(e.to_string()))?;
        out.insert(name, tensor);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::decode::f16_to_f32;

    #[test]
    fn half_to_single() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x7bff), 65504.0);
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
