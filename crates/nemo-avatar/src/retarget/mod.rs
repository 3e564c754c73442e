//! NeMo-22 → a glTF skin, without any UI: an engine can call it with each `BodyPose`.
//!
//! **Calibration, once per avatar.** The avatar's bind pose is brought into NeMo-22's world: a
//! rotation `nemo_from_mesh` from the avatar's up (the file's axis nearest pelvis → head) and left
//! (right thigh → left thigh) to NeMo-22's +Y and +X (so avatars facing −Z, as VRM 0.x ones do, or modelled
//! Z-up, turn round), a uniform scale to NeMo-22's standing height, and a shift that puts its
//! lowest vertex on the floor under NeMo-22's pelvis. Then, per limb bone (upper and lower arm
//! and leg), a world rotation `C` turns the bone from its bind direction (towards the next mapped
//! bone) onto NeMo-22's rest direction: A-pose arms come up into NeMo-22's T, splayed legs close,
//! and a bone's roll about its own axis is kept, whatever convention the rig uses for its joint
//! frames. Torso, collars, neck and head keep their bind rest (their placement is the rig's
//! anatomy, not a pose); hands, feet and bones with no NeMo-22 joint (fingers, twist bones) take
//! their parent's `C` and follow rigidly. A chain that skips a joint (VRM without `upperChest`)
//! swings its bone along NeMo-22's direction to the next mapped joint.
//!
//! **Posing, per frame.** A mapped bone's world rotation is `Q_j · C_b · R_b` (NeMo-22 joint j's
//! world rotation, identity at rest; the calibration; the bone's bind rotation), unmapped bones
//! keep their calibrated local rotation, and positions follow the avatar's own bone lengths from
//! the pelvis, which is put on NeMo-22's root (plus the rest-pose height difference, so feet stay
//! on the floor). With [`Reach::HandsOnTargets`] (the default) a two-bone IK then bends each arm in
//! its current plane so the hand bone lands on NeMo-22's wrist — the tracked hand in VR — while
//! the hand keeps NeMo-22's rotation. Skinning matrices are `world_from_joint · inverse_bind`.

mod presets;

use glam::{Mat4, Quat, Vec3};
use nemo_core::model::BodyPose;
use nemo_core::skeleton::{JOINT_COUNT, PARENTS, Skeleton, joint};

use crate::avatar::Avatar;
pub use presets::{BoneMap, NotHumanoid, Preset, REQUIRED, VRM_BONES, map_bones};

/// Whether the arms bend to put the hands on NeMo-22's wrists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reach {
    /// Rotations only: the avatar's arm lengths decide where its hands end up.
    Rotations,
    /// Two-bone IK on each arm onto NeMo-22's wrist positions.
    #[default]
    HandsOnTargets,
}

/// The NeMo-22 joint a bone aims at when calibrating: the next joint down the chain.
const AIM: [Option<usize>; JOINT_COUNT] = [
    None,                        // pelvis: the facing rotation alone
    Some(joint::LEFT_KNEE),      // left_hip
    Some(joint::RIGHT_KNEE),     // right_hip
    Some(joint::SPINE2),         // spine1
    Some(joint::LEFT_ANKLE),     // left_knee
    Some(joint::RIGHT_ANKLE),    // right_knee
    Some(joint::SPINE3),         // spine2
    Some(joint::LEFT_FOOT),      // left_ankle
    Some(joint::RIGHT_FOOT),     // right_ankle
    Some(joint::NECK),           // spine3
    None,                        // left_foot
    None,                        // right_foot
    Some(joint::HEAD),           // neck
    Some(joint::LEFT_SHOULDER),  // left_collar
    Some(joint::RIGHT_SHOULDER), // right_collar
    None,                        // head
    Some(joint::LEFT_ELBOW),     // left_shoulder
    Some(joint::RIGHT_ELBOW),    // right_shoulder
    Some(joint::LEFT_WRIST),     // left_elbow
    Some(joint::RIGHT_WRIST),    // right_elbow
    None,                        // left_wrist
    None,                        // right_wrist
];

/// The joints whose bone direction is calibrated onto NeMo-22's: upper and lower limbs.
const CALIBRATED: [bool; JOINT_COUNT] = {
    let mut c = [false; JOINT_COUNT];
    c[joint::LEFT_HIP] = true;
    c[joint::RIGHT_HIP] = true;
    c[joint::LEFT_KNEE] = true;
    c[joint::RIGHT_KNEE] = true;
    c[joint::LEFT_SHOULDER] = true;
    c[joint::RIGHT_SHOULDER] = true;
    c[joint::LEFT_ELBOW] = true;
    c[joint::RIGHT_ELBOW] = true;
    c
};

/// Why an avatar cannot be retargeted.
#[derive(Debug, thiserror::Error)]
pub enum RetargetError {
    #[error(transparent)]
    NotHumanoid(#[from] NotHumanoid),
    #[error("{path}: {message}")]
    Degenerate { path: String, message: String },
}

/// The skin's transforms for one frame, in NeMo-22's world. Allocated once, refilled per frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkinPose {
    /// `world_from_joint` per skin joint (includes the avatar's uniform scale).
    pub world_from_joint: Vec<Mat4>,
    /// `world_from_joint · inverse_bind`: what a vertex shader blends.
    pub skinning: Vec<Mat4>,
}

impl SkinPose {
    /// World position of skin joint `i`.
    pub fn position_m(&self, i: usize) -> Vec3 {
        self.world_from_joint.get(i).map(|m| m.w_axis.truncate()).unwrap_or(Vec3::ZERO)
    }
}

/// A calibrated mapping from NeMo-22 onto one avatar (see the module doc).
#[derive(Debug, Clone)]
pub struct Retargeter {
    pub map: BoneMap,
    pub reach: Reach,
    /// Avatar bind space → NeMo-22's world at rest: `nemo = scale · rotation · mesh + offset`.
    pub nemo_from_mesh_rotation: Quat,
    pub scale: f32,
    pub nemo_from_mesh_offset_m: Vec3,
    /// The NeMo-22 body's height this was calibrated for [m].
    pub calibrated_height_m: f32,
    /// Skin joints, parents first.
    order: Vec<usize>,
    parent: Vec<Option<usize>>,
    nemo_joint: Vec<Option<usize>>,
    /// Calibrated rest world rotation `C_b · R_b` in NeMo-22's world.
    rest_rotation: Vec<Quat>,
    /// `rest_rotation[parent]⁻¹ · rest_rotation[b]`.
    rest_local_rotation: Vec<Quat>,
    /// Bind offset from the parent, in the parent's bind frame, scaled [m].
    offset_in_parent_m: Vec<Vec3>,
    /// Bind rotation in NeMo-22's world before calibration, `R_b`.
    bind_rotation: Vec<Quat>,
    /// Calibrated rest position in NeMo-22's world [m].
    rest_position_m: Vec<Vec3>,
    joint_scale: Vec<Vec3>,
    inverse_bind: Vec<Mat4>,
    /// Avatar pelvis minus NeMo-22's pelvis, at rest [m].
    pelvis_offset_m: Vec3,
    pelvis_bone: usize,
    /// `(j, a)` for a bone whose chain skips joints the rig lacks (spine2 → neck without
    /// spine3): its swing follows NeMo-22's j → a direction, not joint j's rotation alone.
    skip_aim: Vec<Option<(usize, usize)>>,
    /// NeMo-22's rest positions [m].
    nemo_rest_m: [Vec3; JOINT_COUNT],
}

fn world_rotations(local: &[Quat; JOINT_COUNT]) -> [Quat; JOINT_COUNT] {
    let mut world = [Quat::IDENTITY; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        world[j] = match PARENTS[j] {
            Some(p) => world[p] * local[j],
            None => local[j],
        };
    }
    world
}

impl Retargeter {
    /// Map the avatar's bones by preset and calibrate its rest pose onto `skeleton` (the
    /// session's NeMo-22 body, scaled to the user).
    pub fn new(avatar: &Avatar, skeleton: &Skeleton) -> Result<Self, RetargetError> {
        let map = map_bones(avatar)?;
        let path = avatar.path.display().to_string();
        let degenerate = |message: String| RetargetError::Degenerate { path: path.clone(), message };
        let joints = &avatar.skeleton.joints;
        let n = joints.len();
        let bone = |j: usize| map.bones[j];
        let bind_position = |i: usize| joints[i].mesh_from_joint_bind.w_axis.truncate();
        let (pelvis_bone, head_bone, left_hip, right_hip) =
            match (bone(joint::PELVIS), bone(joint::HEAD), bone(joint::LEFT_HIP), bone(joint::RIGHT_HIP)) {
                (Some(p), Some(h), Some(l), Some(r)) => (p, h, l, r),
                _ => return Err(degenerate("pelvis, head or hips unmapped".into())),
            };

        // Facing: the avatar's up and left onto NeMo-22's +Y and +X.
        // Up is the file's axis nearest to pelvis → head (glTF's +Y for a conforming file; the
        // spine's own lean must not tilt the whole avatar).
        let spine_up = (bind_position(head_bone) - bind_position(pelvis_bone)).normalize_or_zero();
        let up = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z]
            .into_iter()
            .max_by(|a, b| a.dot(spine_up).total_cmp(&b.dot(spine_up)))
            .filter(|_| spine_up != Vec3::ZERO)
            .unwrap_or(Vec3::ZERO);
        let left_raw = bind_position(left_hip) - bind_position(right_hip);
        let left = (left_raw - up * left_raw.dot(up)).normalize_or_zero();
        if up == Vec3::ZERO || left == Vec3::ZERO {
            return Err(degenerate("cannot tell up (pelvis → head) or left (hips) in the bind pose".into()));
        }
        let forward = left.cross(up);
        let mesh_from_nemo_axes = glam::Mat3::from_cols(left, up, forward);
        let rotation = Quat::from_mat3(&mesh_from_nemo_axes.transpose()).normalize();

        // Scale to NeMo-22's height; floor and pelvis placement.
        let (lo, hi) = avatar.bounds_m();
        let mut heights: Vec<f32> = Vec::new();
        for x in [lo.x, hi.x] {
            for y in [lo.y, hi.y] {
                for z in [lo.z, hi.z] {
                    heights.push((rotation * Vec3::new(x, y, z)).y);
                }
            }
        }
        let (floor, top) = heights.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
        let nemo_rest = skeleton.rest_positions_m();
        // With a mesh: its full height onto NeMo-22's stature, its soles on the floor. A
        // skeleton alone: its head above its lowest joint onto NeMo-22's, lowest joints level.
        let (scale, floor_source, floor_target) = if avatar.vertices.is_empty() {
            let nemo_lowest = nemo_rest.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
            let head_above_lowest = (rotation * bind_position(head_bone)).y - floor;
            ((nemo_rest[joint::HEAD].y - nemo_lowest) / head_above_lowest, floor, nemo_lowest)
        } else {
            (skeleton.height_m() / (top - floor), floor, 0.0)
        };
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(degenerate(format!("the avatar has no height (top {top}, floor {floor} in its units)")));
        }
        let pelvis_scaled = scale * (rotation * bind_position(pelvis_bone));
        let offset = Vec3::new(
            nemo_rest[0].x - pelvis_scaled.x,
            floor_target - scale * floor_source,
            nemo_rest[0].z - pelvis_scaled.z,
        );
        let to_nemo = |p: Vec3| scale * (rotation * p) + offset;

        let mut nemo_joint = vec![None; n];
        for (j, b) in map.bones.iter().enumerate() {
            if let Some(b) = *b {
                nemo_joint[b] = Some(j);
            }
        }
        let parent: Vec<Option<usize>> = joints.iter().map(|j| j.parent).collect();
        let depth = |mut i: usize| {
            let mut d = 0usize;
            while let Some(p) = parent[i] {
                i = p;
                d += 1;
                if d > n {
                    break;
                }
            }
            d
        };
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| (depth(i), i));

        let mut bind_rotation = vec![Quat::IDENTITY; n];
        let mut bind_pos = vec![Vec3::ZERO; n];
        let mut joint_scale = vec![Vec3::ONE; n];
        for i in 0..n {
            let (s, r, t) = joints[i].mesh_from_joint_bind.to_scale_rotation_translation();
            if !s.is_finite() || s.min_element() <= 0.0 {
                return Err(degenerate(format!("joint {} has a degenerate bind scale {s}", joints[i].name)));
            }
            bind_rotation[i] = (rotation * r).normalize();
            bind_pos[i] = to_nemo(t);
            joint_scale[i] = s * scale;
        }

        // Calibration C per bone, parents first. Only the limbs are turned (T- vs A-pose lives
        // there); the torso, collars, neck, head keep their own rest, because how a rig places
        // those bones is anatomy, not pose (Quaternius's clavicles start at the sternum, and
        // turning them onto NeMo-22's would push the shoulders forward). Bones without a
        // calibration of their own (hands, feet, fingers, twist bones) take their parent's.
        let mut calibration = vec![Quat::IDENTITY; n];
        let mut skip_aim = vec![None; n];
        for &i in &order {
            let inherited = parent[i].map(|p| calibration[p]).unwrap_or(Quat::IDENTITY);
            calibration[i] = inherited;
            let Some(j) = nemo_joint[i] else { continue };
            // The next mapped joint down the chain (skipping joints the rig lacks).
            let mut aim = AIM[j];
            while let Some(a) = aim {
                if map.bones[a].is_some() {
                    break;
                }
                aim = AIM[a];
            }
            let Some((a, aim_bone)) = aim.and_then(|a| Some((a, map.bones[a]?))) else { continue };
            if Some(a) != AIM[j] {
                skip_aim[i] = Some((j, a));
            }
            if CALIBRATED[j] {
                let from = (bind_pos[aim_bone] - bind_pos[i]).normalize_or_zero();
                let to = (nemo_rest[a] - nemo_rest[j]).normalize_or_zero();
                if from != Vec3::ZERO && to != Vec3::ZERO {
                    calibration[i] = Quat::from_rotation_arc(from, to);
                }
            }
        }
        let rest_rotation: Vec<Quat> = (0..n).map(|i| (calibration[i] * bind_rotation[i]).normalize()).collect();
        let rest_local_rotation: Vec<Quat> = (0..n)
            .map(|i| match parent[i] {
                Some(p) => (rest_rotation[p].inverse() * rest_rotation[i]).normalize(),
                None => rest_rotation[i],
            })
            .collect();
        // Offsets in the parent's bind frame, without its scale (positions are already scaled).
        let offset_in_parent_m: Vec<Vec3> = (0..n)
            .map(|i| match parent[i] {
                Some(p) => bind_rotation[p].inverse() * (bind_pos[i] - bind_pos[p]),
                None => Vec3::ZERO,
            })
            .collect();
        let mut rest_position_m = vec![Vec3::ZERO; n];
        for &i in &order {
            rest_position_m[i] = match parent[i] {
                Some(p) => rest_position_m[p] + rest_rotation[p] * offset_in_parent_m[i],
                None => bind_pos[i],
            };
        }
        let pelvis_offset_m = rest_position_m[pelvis_bone] - nemo_rest[0];
        let retargeter = Self {
            map,
            reach: Reach::default(),
            nemo_from_mesh_rotation: rotation,
            scale,
            nemo_from_mesh_offset_m: offset,
            calibrated_height_m: skeleton.height_m(),
            order,
            parent,
            nemo_joint,
            rest_rotation,
            rest_local_rotation,
            offset_in_parent_m,
            bind_rotation,
            rest_position_m,
            joint_scale,
            inverse_bind: joints.iter().map(|j| j.inverse_bind).collect(),
            pelvis_offset_m,
            pelvis_bone,
            skip_aim,
            nemo_rest_m: nemo_rest,
        };
        // A calibration built from degenerate bones (zero-length, coincident, duplicated) can be
        // NaN without any single check above failing: pose the rest body once and refuse the
        // avatar if that is not finite, rather than draw garbage every frame (a fuzzer find).
        let mut probe = SkinPose::default();
        retargeter.pose(&[Quat::IDENTITY; JOINT_COUNT], nemo_rest[0], &nemo_rest, &mut probe);
        if let Some(bad) = probe.skinning.iter().position(|m| !m.is_finite()) {
            return Err(degenerate(format!(
                "bone '{}' gets a non-finite transform in the rest pose (degenerate or duplicated bones)",
                joints[bad].name
            )));
        }
        Ok(retargeter)
    }

    pub fn joint_count(&self) -> usize {
        self.order.len()
    }

    /// The skin for one body.
    pub fn pose_body(&self, body: &BodyPose, out: &mut SkinPose) {
        self.pose(&body.local_rotations, body.root_m, &body.joints_m, out);
    }

    /// The skin for NeMo-22 local rotations, the root position and world joint positions
    /// (the IK's targets; only the wrists are read).
    pub fn pose(
        &self,
        local_rotations: &[Quat; JOINT_COUNT],
        root_m: Vec3,
        joints_m: &[Vec3; JOINT_COUNT],
        out: &mut SkinPose,
    ) {
        let n = self.order.len();
        out.world_from_joint.resize(n, Mat4::IDENTITY);
        out.skinning.resize(n, Mat4::IDENTITY);
        let nemo_world = world_rotations(local_rotations);
        let mut rotation = vec![Quat::IDENTITY; n];
        let mut position = vec![Vec3::ZERO; n];
        let mut correction: [Option<(usize, Quat)>; 4] = [None; 4];
        self.solve(&nemo_world, root_m, joints_m, &correction, &mut rotation, &mut position);
        if self.reach == Reach::HandsOnTargets {
            let arms = [
                (joint::LEFT_SHOULDER, joint::LEFT_ELBOW, joint::LEFT_WRIST),
                (joint::RIGHT_SHOULDER, joint::RIGHT_ELBOW, joint::RIGHT_WRIST),
            ];
            for (side, (s, e, w)) in arms.into_iter().enumerate() {
                let (Some(a), Some(b), Some(c)) = (self.map.bones[s], self.map.bones[e], self.map.bones[w]) else {
                    continue;
                };
                let (upper, lower) = two_bone_ik(position[a], position[b], position[c], joints_m[w]);
                correction[2 * side] = Some((a, upper));
                correction[2 * side + 1] = Some((b, lower * upper));
            }
            self.solve(&nemo_world, root_m, joints_m, &correction, &mut rotation, &mut position);
        }
        for i in 0..n {
            let world = Mat4::from_scale_rotation_translation(self.joint_scale[i], rotation[i], position[i]);
            out.world_from_joint[i] = world;
            out.skinning[i] = world * self.inverse_bind[i];
        }
    }

    /// World rotations and positions, parents first; `correction` pre-multiplies given bones'
    /// rotations (the IK).
    fn solve(
        &self,
        nemo_world: &[Quat; JOINT_COUNT],
        root_m: Vec3,
        joints_m: &[Vec3; JOINT_COUNT],
        correction: &[Option<(usize, Quat)>; 4],
        rotation: &mut [Quat],
        position: &mut [Vec3],
    ) {
        let pelvis_m = root_m + self.pelvis_offset_m;
        let shift = pelvis_m - self.rest_position_m[self.pelvis_bone];
        for &i in &self.order {
            let mut r = match (self.nemo_joint[i], self.parent[i]) {
                (Some(j), _) => match self.skip_aim[i] {
                    Some((j, a)) => {
                        let rest_dir = nemo_world[j] * (self.nemo_rest_m[a] - self.nemo_rest_m[j]);
                        let now_dir = joints_m[a] - joints_m[j];
                        let swing = match (rest_dir.try_normalize(), now_dir.try_normalize()) {
                            (Some(f), Some(t)) => Quat::from_rotation_arc(f, t),
                            _ => Quat::IDENTITY,
                        };
                        swing * nemo_world[j] * self.rest_rotation[i]
                    }
                    None => nemo_world[j] * self.rest_rotation[i],
                },
                (None, Some(p)) => rotation[p] * self.rest_local_rotation[i],
                (None, None) => self.rest_rotation[i],
            };
            if let Some((_, c)) = correction.iter().flatten().find(|(b, _)| *b == i) {
                r = *c * r;
            }
            rotation[i] = r.normalize();
            position[i] = if i == self.pelvis_bone {
                pelvis_m
            } else {
                match self.parent[i] {
                    Some(p) => position[p] + rotation[p] * self.offset_in_parent_m[i],
                    None => self.rest_position_m[i] + shift,
                }
            };
        }
    }

    /// The calibrated rest pose's world position of skin joint `i` (NeMo-22's world) [m].
    pub fn rest_position_m(&self, i: usize) -> Vec3 {
        self.rest_position_m.get(i).copied().unwrap_or(Vec3::ZERO)
    }

    /// The bind rotation of skin joint `i` in NeMo-22's world, before calibration.
    pub fn bind_rotation(&self, i: usize) -> Quat {
        self.bind_rotation.get(i).copied().unwrap_or(Quat::IDENTITY)
    }
}

/// Rotations that put the end of the chain a → b → c on `target`, bending in the current
/// plane (a's pole is where b is now): `(upper, lower)` pre-multiply the world rotations of the
/// bone at a and, after `upper`, of the bone at b.
fn two_bone_ik(a: Vec3, b: Vec3, c: Vec3, target: Vec3) -> (Quat, Quat) {
    let (l1, l2) = (a.distance(b), b.distance(c));
    let to_target = target - a;
    let d = to_target.length();
    if l1 < 1e-6 || l2 < 1e-6 || d < 1e-6 {
        return (Quat::IDENTITY, Quat::IDENTITY);
    }
    // A bone shorter than the 0.1 mm margin leaves no reach to solve for (and `clamp` would
    // panic on the empty range: a fuzzer find): keep the arm as it is.
    let (shortest, longest) = ((l1 - l2).abs() + 1e-4, l1 + l2 - 1e-4);
    if !(shortest < longest) {
        return (Quat::IDENTITY, Quat::IDENTITY);
    }
    let reach = d.clamp(shortest, longest);
    let dir = to_target / d;
    // The bend plane: current elbow direction off the target line (a fallback when straight).
    let mut pole = (b - a) - dir * (b - a).dot(dir);
    if pole.length_squared() < 1e-10 {
        pole = dir.any_orthonormal_vector();
    }
    let pole = pole.normalize();
    let cos_a = ((l1 * l1 + reach * reach - l2 * l2) / (2.0 * l1 * reach)).clamp(-1.0, 1.0);
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    let elbow = a + l1 * (dir * cos_a + pole * sin_a);
    let upper = Quat::from_rotation_arc((b - a) / l1, (elbow - a) / l1);
    let forearm_now = upper * (c - b);
    let forearm_want = a + dir * reach - elbow;
    let lower = match (forearm_now.try_normalize(), forearm_want.try_normalize()) {
        (Some(f), Some(w)) => Quat::from_rotation_arc(f, w),
        _ => Quat::IDENTITY,
    };
    (upper, lower)
}

#[cfg(test)]
mod tests;
