//! A character's rig: the retargeter and the file's own joint hierarchy, turning a NeMo-22
//! body into the character's bone locals (what [`crate::driver::AvatarDriver`] returns each
//! frame and what [`crate::export`] writes as animation channels).
//!
//! Locals are taken against the file's own hierarchy: a posed joint's scene transform is
//! `nemo_from_mesh⁻¹ · world_from_joint` (the retargeter's calibration undone), and its local
//! is `(G_parent · above)⁻¹ · G` with `above` the rest transform of any non-joint nodes between
//! (`AvatarJoint::above`), so an `Armature` node's axis change and centimetre scale stay where
//! the file put them. Bones keep their lengths (the retargeter poses by rotations), so each
//! non-root local translation equals the file's rest translation to float precision.

use glam::{Mat4, Quat, Vec3};
use nemo_core::model::BodyPose;
use nemo_core::skeleton::Skeleton;

use crate::avatar::Avatar;
use crate::retarget::{RetargetError, Retargeter, SkinPose};

/// One bone's local transform in its glTF parent node's space (glTF: Y up, metres of the file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoneTransform {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl BoneTransform {
    fn from_matrix(m: &Mat4) -> Self {
        let (scale, rotation, translation) = m.to_scale_rotation_translation();
        Self { translation, rotation: rotation.normalize(), scale }
    }

    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// The character's pose for one 60 Hz frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AvatarPose {
    /// Per skin joint (the skin's order, `Avatar::skeleton.joints`): its local transform.
    /// Unmapped bones (fingers, twist bones) come out at their calibrated rest.
    pub bones: Vec<BoneTransform>,
    /// Per skin joint: its transform in the glTF scene (what `bones` compose to).
    pub scene_from_joint: Vec<Mat4>,
    /// The 60 Hz frame's time [s] (the input's clock through `push`; frames counted at 60 Hz
    /// from 0 through `step`).
    pub time_s: f64,
}

/// The retargeter and the avatar it was calibrated on.
#[derive(Debug, Clone)]
pub struct CharacterRig {
    pub retargeter: Retargeter,
    pub avatar: Avatar,
}

impl CharacterRig {
    pub fn new(avatar: &Avatar, skeleton: &Skeleton) -> Result<Self, RetargetError> {
        Ok(Self { retargeter: Retargeter::new(avatar, skeleton)?, avatar: avatar.clone() })
    }

    /// Calibrate again onto another body (a new user height), keeping the reach setting.
    pub fn recalibrate(&mut self, skeleton: &Skeleton) -> Result<(), RetargetError> {
        let reach = self.retargeter.reach;
        self.retargeter = Retargeter::new(&self.avatar, skeleton)?;
        self.retargeter.reach = reach;
        Ok(())
    }

    /// The scene transform of the calibration: `nemo = scale · rotation · scene + offset`.
    pub fn nemo_from_scene(&self) -> Mat4 {
        let r = &self.retargeter;
        Mat4::from_scale_rotation_translation(
            Vec3::splat(r.scale),
            r.nemo_from_mesh_rotation,
            r.nemo_from_mesh_offset_m,
        )
    }

    /// The character for one body: the skin in NeMo-22's world (`skin`) and the bones'
    /// locals and scene transforms (`out`; its `time_s` is left as it was).
    pub fn pose(&self, body: &BodyPose, skin: &mut SkinPose, out: &mut AvatarPose) {
        self.retargeter.pose_body(body, skin);
        let scene_from_nemo = self.nemo_from_scene().inverse();
        let joints = &self.avatar.skeleton.joints;
        let n = joints.len();
        out.scene_from_joint.resize(n, Mat4::IDENTITY);
        out.bones.resize(n, BoneTransform { translation: Vec3::ZERO, rotation: Quat::IDENTITY, scale: Vec3::ONE });
        for (i, world) in skin.world_from_joint.iter().enumerate().take(n) {
            out.scene_from_joint[i] = scene_from_nemo * *world;
        }
        for (i, joint) in joints.iter().enumerate() {
            let parent_frame = match joint.parent {
                Some(p) => out.scene_from_joint[p] * joint.above,
                None => joint.above,
            };
            out.bones[i] = BoneTransform::from_matrix(&(parent_frame.inverse() * out.scene_from_joint[i]));
        }
    }
}
