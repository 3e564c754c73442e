//! UDP live input: the bytes split into datagrams at newlines, each parsed as one frame line
//! (`parse_frame_line`, what the viewer's UDP receiver calls) and pushed through the online
//! resampler; whatever arrives — cut datagrams, times out of order or days apart — every
//! frame it emits must be finite and the resampler's queue bounded.
#![no_main]

use libfuzzer_sys::fuzz_target;
use nemo_core::log::{OnlineResampler, parse_frame_line};

fuzz_target!(|data: &[u8]| {
    let mut resampler = OnlineResampler::default();
    for datagram in data.split(|b| *b == b'\n').take(256) {
        let Ok(text) = std::str::from_utf8(datagram) else {
            continue;
        };
        let Ok(frame) = parse_frame_line(text, "fuzz udp") else {
            continue;
        };
        if let Ok(n) = resampler.push(frame.time_s, frame.hmd) {
            assert!(n <= 64, "{n} frames from one datagram");
        }
        while let Some(out) = resampler.pop() {
            assert!(out.hmd.head.rotation.is_finite() && out.hmd.head.position_m.is_finite());
        }
    }
});
