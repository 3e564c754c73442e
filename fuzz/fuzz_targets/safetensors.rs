//! A `.safetensors` file of any bytes (never the zip branch: those bytes go to `checkpoint`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if !data.starts_with(b"PK\x03\x04") {
        let _ = nemo_core::checkpoint::weights_from_bytes(data, "fuzz.safetensors");
    }
});
