//! The streaming session's signal side fed arbitrary frames: each 24-float record of the
//! input (time, then head, left and right as position + quaternion, then two "tracked"
//! flags) is one `SessionSignal::step_at` — the time and fault policies and the encoder,
//! everything a frame goes through before the network. Whatever the numbers (NaN,
//! infinities, zero or huge quaternions, times out of order or hours apart), every feature
//! the network would be given and every heading its output would be posed in must be finite.
//! The network itself is left out: it ran at 17 inputs a second here, and what it does with
//! finite features is the property tests' (`tests/faults.rs`) and the parity tests'.
#![no_main]

use glam::{Quat, Vec3};
use libfuzzer_sys::fuzz_target;
use nemo_core::headset::{HmdFrame, Pose6};
use nemo_core::model::SessionSignal;

const RECORD: usize = 1 + 3 * 7 + 2;

fuzz_target!(|data: &[u8]| {
    let values: Vec<f32> = data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let mut signal = SessionSignal::new();
    for r in values.chunks_exact(RECORD) {
        let pose = |o: usize| Pose6 {
            position_m: Vec3::new(r[o], r[o + 1], r[o + 2]),
            rotation: Quat::from_xyzw(r[o + 3], r[o + 4], r[o + 5], r[o + 6]),
        };
        let frame = HmdFrame {
            head: pose(1),
            left_hand: (r[22] > 0.0).then(|| pose(8)),
            right_hand: (r[23] > 0.0).then(|| pose(15)),
        };
        if let Some(s) = signal.step_at(f64::from(r[0]), &frame) {
            assert!(s.features.iter().all(|f| f.is_finite()), "non-finite features from {frame:?}: {:?}", s.features);
            assert!(s.heading.position_m.is_finite() && s.heading.rotation.is_finite(), "heading {:?}", s.heading);
        }
    }
});
