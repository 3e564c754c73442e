//! Checkpoint import on the small torch.save files in `tests/golden/checkpoints/` (written by
//! `python -m nemo_torch.golden`): what must be read, and what must be refused.

use std::path::{Path, PathBuf};

use nemo_core::checkpoint::load_weights;
use nemo_core::model::HmdNemo;

fn file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/checkpoints").join(name)
}

fn tensors(name: &str) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    let store = load_weights(&file(name)).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = store.names().map(str::to_string).collect();
    let root = store.root();
    let mut out = Vec::new();
    for n in names {
        let shape = if n == "weight" { vec![2, 3] } else { vec![2] };
        let t = root.get(&n, &shape);
        out.push((n, t.shape().to_vec(), t.data().to_vec()));
    }
    store.finish().unwrap_or_else(|e| panic!("{e}"));
    out
}

#[test]
fn a_torch_save_state_dict_reads_like_its_safetensors_twin() {
    let pt = tensors("linear_state_dict.pt");
    let st = tensors("linear_state_dict.safetensors");
    assert_eq!(pt.len(), 2);
    assert_eq!(pt, st);
}

#[test]
fn bfloat16_weights_widen_exactly() {
    let f32s = tensors("linear_state_dict.pt");
    let bf16 = tensors("linear_bf16.pt");
    for ((_, _, a), (_, _, b)) in f32s.iter().zip(&bf16) {
        for (x, y) in a.iter().zip(b) {
            // Widening is exact (the low half is zero) and the value is the f32 rounded to 8 bits.
            assert_eq!(y.to_bits() & 0xffff, 0);
            assert!((x - y).abs() <= x.abs() * 2f32.powi(-8), "{x} vs {y}");
        }
    }
}

fn refused(name: &str) -> String {
    match load_weights(&file(name)) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_pickle_that_would_run_code_is_refused_without_running_it() {
    let e = refused("exploit.pt");
    assert!(e.contains("exploit.pt") && e.contains("refusing global 'posix.system'"), "{e}");
}

#[test]
fn a_whole_pickled_module_is_refused() {
    let e = refused("whole_module.pt");
    assert!(e.contains("refusing global 'torch.nn.modules.linear.Linear'"), "{e}");
}

#[test]
fn a_non_contiguous_tensor_is_refused() {
    let e = refused("transposed.pt");
    assert!(e.contains("'weight'") && e.contains("only contiguous tensors"), "{e}");
}

#[test]
fn a_truncated_checkpoint_is_refused() {
    let bytes = std::fs::read(file("linear_state_dict.pt")).unwrap_or_else(|e| panic!("{e}"));
    let cut = std::env::temp_dir().join(format!("nemo-truncated-{}.pt", std::process::id()));
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap_or_else(|e| panic!("{e}"));
    let e = load_weights(&cut).map(|_| ()).expect_err("truncated");
    assert!(e.to_string().contains("nemo-truncated"), "{e}");
    let _ = std::fs::remove_file(cut);
}

#[test]
fn weights_of_another_model_list_every_missing_and_unexpected_tensor() {
    let e = HmdNemo::load(&file("linear_state_dict.pt")).map(|_| ()).expect_err("not HMD-NeMo");
    let text = e.to_string();
    assert!(text.contains("missing (") && text.contains("gru.0.weight_ih [768, 128]"), "{text}");
    assert!(text.contains("unexpected (2): bias, weight"), "{text}");
}

#[test]
fn a_misshaped_tensor_is_named_with_both_shapes() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights/nemo.safetensors");
    let bytes = std::fs::read(&model).unwrap_or_else(|e| panic!("{e}"));
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap_or_else(|e| panic!("{e}"));
    // Rewrite one tensor with a wrong shape, keep the rest.
    let mut views: Vec<(String, safetensors::tensor::TensorView)> = st.tensors();
    let small = vec![0u8; 4 * 256];
    for (name, v) in views.iter_mut() {
        if name == "decoder.2.bias" {
            *v = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![256], &small)
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    let out = std::env::temp_dir().join(format!("nemo-misshaped-{}.safetensors", std::process::id()));
    safetensors::serialize_to_file(views, None, &out).unwrap_or_else(|e| panic!("{e}"));
    let e = HmdNemo::load(&out).map(|_| ()).expect_err("mis-shaped");
    assert!(e.to_string().contains("mis-shaped (1): decoder.2.bias expected [135] found [256]"), "{e}");
    let _ = std::fs::remove_file(out);
}

/// The shipped safetensors with one element of `tensor` replaced by `value`, written to a
/// temporary file: what a bad training step or a bit flip leaves behind.
fn shipped_with(tensor: &str, element: usize, value: f32) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights/nemo.safetensors");
    let mut bytes = std::fs::read(&src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap_or_default()) as usize;
    let header: serde_json::Value =
        serde_json::from_slice(&bytes[8..8 + header_len]).unwrap_or_else(|e| panic!("header: {e}"));
    let start = header[tensor]["data_offsets"][0].as_u64().unwrap_or_else(|| panic!("no {tensor}")) as usize;
    assert_eq!(header[tensor]["dtype"], "F32");
    let at = 8 + header_len + start + 4 * element;
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
    let out = std::env::temp_dir().join(format!("nemo-{}-{tensor}-{element}-{value}.safetensors", std::process::id()));
    std::fs::write(&out, bytes).unwrap_or_else(|e| panic!("{e}"));
    out
}

#[test]
fn the_shipped_weights_with_one_nan_or_infinity_are_refused_by_name_and_index() {
    for (tensor, element, value, index, shown) in [
        ("decoder.0.weight", 1283, f32::NAN, "[1, 3]", "is NaN"),
        ("decoder.0.weight", 0, f32::INFINITY, "[0, 0]", "is inf"),
        ("encoder.layers.3.norm2.bias", 255, f32::NEG_INFINITY, "[255]", "is -inf"),
    ] {
        let path = shipped_with(tensor, element, value);
        let err = HmdNemo::load(&path).map(|_| ()).expect_err("a non-finite weight must be refused").to_string();
        let _ = std::fs::remove_file(&path);
        for want in [path.display().to_string(), format!("tensor '{tensor}'"), format!("element {index}"), shown.into()]
        {
            assert!(err.contains(&want), "error lacks {want:?}: {err}");
        }
    }
    // And one finite change loads: the check is about finiteness, not about the bytes.
    let path = shipped_with("decoder.0.weight", 1283, 0.25);
    let loaded = HmdNemo::load(&path);
    let _ = std::fs::remove_file(&path);
    loaded.unwrap_or_else(|e| panic!("{e}"));
}
