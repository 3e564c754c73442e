//! Any bytes as a glTF avatar: `Avatar::from_bytes` (GLB container, JSON, accessors, skin,
//! textures), then — when it loads — the bone mapping, the rest-pose calibration and one posed
//! frame. A file either fails with an error or yields finite skinning matrices.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use nemo_core::skeleton::{JOINT_COUNT, Skeleton};
use nemo_viewer::avatar::Avatar;
use nemo_viewer::retarget::{Retargeter, SkinPose};

fuzz_target!(|data: &[u8]| {
    let Ok(avatar) = Avatar::from_bytes(data, Path::new("fuzz.glb")) else { return };
    let skeleton = Skeleton::neutral();
    let Ok(retargeter) = Retargeter::new(&avatar, &skeleton) else { return };
    let rest = skeleton.rest_positions_m();
    let mut out = SkinPose::default();
    retargeter.pose(&[glam::Quat::IDENTITY; JOINT_COUNT], rest[0], &rest, &mut out);
    for m in &out.skinning {
        assert!(m.is_finite(), "a non-finite skinning matrix from an avatar that loaded");
    }
});
