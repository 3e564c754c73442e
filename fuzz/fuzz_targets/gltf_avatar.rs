//! Any bytes as a glTF avatar: `Avatar::from_bytes` (GLB container, JSON, accessors, skin,
//! textures), then — when it loads — the bone mapping and the calibration (which itself refuses
//! an avatar whose rest pose is not finite) and one bent pose with the hands pulled onto targets
//! by the IK. A file either fails with an error or yields finite skinning matrices.
#![no_main]

use std::path::Path;

use glam::{Quat, Vec3};
use libfuzzer_sys::fuzz_target;
use nemo_core::fk::forward_kinematics;
use nemo_core::skeleton::{JOINT_COUNT, Skeleton, joint};
use nemo_avatar::avatar::Avatar;
use nemo_avatar::retarget::{Retargeter, SkinPose};

fuzz_target!(|data: &[u8]| {
    let Ok(avatar) = Avatar::from_bytes(data, Path::new("fuzz.glb")) else { return };
    let skeleton = Skeleton::neutral();
    let Ok(retargeter) = Retargeter::new(&avatar, &skeleton) else { return };
    let mut local = [Quat::IDENTITY; JOINT_COUNT];
    local[joint::LEFT_SHOULDER] = Quat::from_rotation_z(-0.9);
    local[joint::RIGHT_ELBOW] = Quat::from_rotation_y(1.2);
    local[joint::SPINE2] = Quat::from_rotation_x(0.3);
    local[joint::LEFT_KNEE] = Quat::from_rotation_x(0.8);
    let root = Vec3::new(0.2, 0.9, -0.1);
    let joints_m = forward_kinematics(&skeleton, &local, root).map(|w| w.position_m);
    let mut out = SkinPose::default();
    retargeter.pose(&local, root, &joints_m, &mut out);
    for m in &out.skinning {
        assert!(m.is_finite(), "a non-finite skinning matrix from an avatar that loaded");
    }
});
