//! The streaming session fed arbitrary frames: each 29-float record of the input (time, then
//! head, left and right as position + quaternion, then two "tracked" flags) is one
//! `step_at`. Whatever the numbers — NaN, infinities, zero or huge quaternions, times out of
//! order or hours apart — every body must be finite.
#![no_main]

use std::sync::OnceLock;

use glam::{Quat, Vec3};
use libfuzzer_sys::fuzz_target;
use nemo_core::headset::{HmdFrame, Pose6};
use nemo_core::model::{HmdNemo, Session, is_finite};

fn model() -> &'static HmdNemo {
    static MODEL: OnceLock<HmdNemo> = OnceLock::new();
    MODEL.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights/nemo.pt");
        HmdNemo::load(&path).unwrap_or_else(|e| panic!("the fuzz target needs the shipped weights: {e}"))
    })
}

const RECORD: usize = 1 + 3 * 7 + 2;

fuzz_target!(|data: &[u8]| {
    let values: Vec<f32> = data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let mut session = Session::new(model());
    // A bounded number of frames per input keeps executions fast.
    for r in values.chunks_exact(RECORD).take(64) {
        let pose = |o: usize| Pose6 {
            position_m: Vec3::new(r[o], r[o + 1], r[o + 2]),
            rotation: Quat::from_xyzw(r[o + 3], r[o + 4], r[o + 5], r[o + 6]),
        };
        let frame = HmdFrame {
            head: pose(1),
            left_hand: (r[22] > 0.0).then(|| pose(8)),
            right_hand: (r[23] > 0.0).then(|| pose(15)),
        };
        let body = session.step_at(f64::from(r[0]), &frame);
        assert!(is_finite(body), "a non-finite body from {frame:?}");
    }
});
