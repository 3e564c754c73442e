//! nemo's glam (0.34) ↔ Bevy's (0.32): two versions of the same types, so values cross the
//! boundary as plain arrays (same memory layout, no arithmetic, so no bits change).

use bevy::math::{Mat4 as BevyMat4, Quat as BevyQuat, Vec3 as BevyVec3};
use bevy::transform::components::Transform;
use nemo_avatar::rig::BoneTransform;
use nemo_core::headset::Pose6;

pub fn vec3_to_bevy(v: glam::Vec3) -> BevyVec3 {
    BevyVec3::from_array(v.to_array())
}

pub fn quat_to_bevy(q: glam::Quat) -> BevyQuat {
    BevyQuat::from_array(q.to_array())
}

pub fn mat4_to_bevy(m: glam::Mat4) -> BevyMat4 {
    BevyMat4::from_cols_array(&m.to_cols_array())
}

pub fn vec3_from_bevy(v: BevyVec3) -> glam::Vec3 {
    glam::Vec3::from_array(v.to_array())
}

pub fn quat_from_bevy(q: BevyQuat) -> glam::Quat {
    glam::Quat::from_array(q.to_array())
}

/// A bone's local transform as Bevy's `Transform` (the same translation, rotation and scale).
pub fn transform_from_bone(bone: &BoneTransform) -> Transform {
    Transform {
        translation: vec3_to_bevy(bone.translation),
        rotation: quat_to_bevy(bone.rotation),
        scale: vec3_to_bevy(bone.scale),
    }
}

/// A `Transform` as a rigid pose (its scale is not part of a tracked pose and is dropped).
pub fn pose_from_transform(t: &Transform) -> Pose6 {
    Pose6 { rotation: quat_from_bevy(t.rotation), position_m: vec3_from_bevy(t.translation) }
}

/// `nemo_from_scene` (uniform scale · rotation, then offset) as the avatar root's `Transform`.
pub fn transform_from_matrix(m: glam::Mat4) -> Transform {
    Transform::from_matrix(mat4_to_bevy(m))
}
