//! A checkpoint file of any bytes: torch.save zip (zip directory, data.pkl, storages) or
//! safetensors, chosen by the first bytes as `load_weights` does. Must return, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = nemo_core::checkpoint::weights_from_bytes(data, "fuzz.pt");
});
