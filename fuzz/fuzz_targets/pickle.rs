//! `data.pkl` of any bytes through the state_dict unpickler: errors only, never a panic, a
//! stack overflow or unbounded memory (libFuzzer's -rss_limit_mb catches the last).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = nemo_core::checkpoint::read_state_dict(data);
});
