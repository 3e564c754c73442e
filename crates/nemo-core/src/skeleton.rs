//! The canonical skeleton "NeMo-22": SMPL's 22 body joints, in SMPL's order and parent tree.
//!
//! Rest pose: a T-pose with identity local rotations; Y-up, right-handed, metres, facing +Z
//! (glTF's convention), the body's left at +X. One neutral adult body about 1.75 m tall;
//! the offsets are tabled in DESIGN.md and tested for symmetry and height below.

use glam::Vec3;

/// Number of joints in NeMo-22.
pub const JOINT_COUNT: usize = 22;

/// Joint names, index = SMPL joint index.
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
];

/// Parent of each joint (SMPL's kinematic tree); the pelvis is the root.
pub const PARENTS: [Option<usize>; JOINT_COUNT] = [
    None,
    Some(0),
    Some(0),
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(7),
    Some(8),
    Some(9),
    Some(9),
    Some(9),
    Some(12),
    Some(13),
    Some(14),
    Some(16),
    Some(17),
    Some(18),
    Some(19),
];

/// Named joint indices, for code that needs a particular joint.
pub mod joint {
    pub const PELVIS: usize = 0;
    pub const LEFT_HIP: usize = 1;
    pub const RIGHT_HIP: usize = 2;
    pub const SPINE1: usize = 3;
    pub const LEFT_KNEE: usize = 4;
    pub const RIGHT_KNEE: usize = 5;
    pub const SPINE2: usize = 6;
    pub const LEFT_ANKLE: usize = 7;
    pub const RIGHT_ANKLE: usize = 8;
    pub const SPINE3: usize = 9;
    pub const LEFT_FOOT: usize = 10;
    pub const RIGHT_FOOT: usize = 11;
    pub const NECK: usize = 12;
    pub const LEFT_COLLAR: usize = 13;
    pub const RIGHT_COLLAR: usize = 14;
    pub const HEAD: usize = 15;
    pub const LEFT_SHOULDER: usize = 16;
    pub const RIGHT_SHOULDER: usize = 17;
    pub const LEFT_ELBOW: usize = 18;
    pub const RIGHT_ELBOW: usize = 19;
    pub const LEFT_WRIST: usize = 20;
    pub const RIGHT_WRIST: usize = 21;
}

/// Body parts as the paper's Table 1 (and AGRoL's code) group them.
pub mod parts {
    pub const HANDS: [usize; 2] = [20, 21];
    pub const HEAD_AND_HANDS: [usize; 3] = [15, 20, 21];
    pub const UPPER: [usize; 13] = [3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21];
    pub const LOWER: [usize; 9] = [0, 1, 2, 4, 5, 7, 8, 10, 11];
}

/// Offset of each joint from its parent in the rest T-pose, in metres, parent frame
/// (= world frame at rest, since rest local rotations are identity). The pelvis entry is
/// its standing height above the floor: the root translation of the rest pose.
///
/// Proportions follow SMPL's neutral template, symmetrised (left = right mirrored in X),
/// with the arms straightened into a T.
pub const REST_OFFSETS_M: [[f32; 3]; JOINT_COUNT] = [
    [0.0, 0.95, 0.0],        // pelvis (root translation at rest)
    [0.07, -0.09, 0.0],      // left_hip
    [-0.07, -0.09, 0.0],     // right_hip
    [0.0, 0.11, -0.02],      // spine1
    [0.035, -0.385, 0.0],    // left_knee
    [-0.035, -0.385, 0.0],   // right_knee
    [0.0, 0.135, 0.015],     // spine2
    [-0.01, -0.40, -0.04],   // left_ankle
    [0.01, -0.40, -0.04],    // right_ankle
    [0.0, 0.055, 0.0],       // spine3
    [0.025, -0.055, 0.125],  // left_foot
    [-0.025, -0.055, 0.125], // right_foot
    [0.0, 0.215, -0.035],    // neck
    [0.075, 0.12, -0.035],   // left_collar
    [-0.075, 0.12, -0.035],  // right_collar
    [0.0, 0.08, 0.045],      // head
    [0.095, 0.03, -0.01],    // left_shoulder
    [-0.095, 0.03, -0.01],   // right_shoulder
    [0.26, 0.0, -0.02],      // left_elbow
    [-0.26, 0.0, -0.02],     // right_elbow
    [0.25, 0.0, 0.0],        // left_wrist
    [-0.25, 0.0, 0.0],       // right_wrist
];

/// Height of the top of the head above the head joint in the rest pose [m]; with it the
/// neutral body stands 1.745 m tall.
pub const HEAD_TOP_ABOVE_HEAD_JOINT_M: f32 = 0.20;

/// The canonical body: joint offsets in metres. `Skeleton::neutral()` is NeMo-22's body;
/// other sizes come from [`Skeleton::scaled`].
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    pub offsets_m: [Vec3; JOINT_COUNT],
}

impl Skeleton {
    pub fn neutral() -> Self {
        Self { offsets_m: REST_OFFSETS_M.map(Vec3::from_array) }
    }

    /// The same body uniformly scaled by `factor` (e.g. user height / neutral height).
    pub fn scaled(&self, factor: f32) -> Self {
        Self { offsets_m: self.offsets_m.map(|o| o * factor) }
    }

    /// Joint positions in the rest pose, world frame [m].
    pub fn rest_positions_m(&self) -> [Vec3; JOINT_COUNT] {
        let mut out = [Vec3::ZERO; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            out[j] = match PARENTS[j] {
                Some(p) => out[p] + self.offsets_m[j],
                None => self.offsets_m[j],
            };
        }
        out
    }

    /// Standing height: top of the head above the floor in the rest pose [m].
    pub fn height_m(&self) -> f32 {
        let head = self.rest_positions_m()[joint::HEAD].y;
        let scale = self.leg_length_m() / Skeleton::neutral().leg_length_m();
        head + HEAD_TOP_ABOVE_HEAD_JOINT_M * scale
    }

    /// Length of one leg, hip to ankle [m]: the measure used to scale root translation
    /// from a source rig onto this body.
    pub fn leg_length_m(&self) -> f32 {
        self.offsets_m[joint::LEFT_KNEE].length() + self.offsets_m[joint::LEFT_ANKLE].length()
    }
}

/// Index of the joint with this name, if any.
pub fn joint_index(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|n| *n == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_come_before_children() {
        for (j, p) in PARENTS.iter().enumerate() {
            if let Some(p) = p {
                assert!(*p < j, "joint {j} has parent {p}");
            }
        }
    }

    #[test]
    fn neutral_body_is_symmetric_and_about_1_75_m() {
        let s = Skeleton::neutral();
        let pairs = [(1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21)];
        let rest = s.rest_positions_m();
        for (l, r) in pairs {
            let (a, b) = (s.offsets_m[l], s.offsets_m[r]);
            assert_eq!(a, Vec3::new(-b.x, b.y, b.z), "{} vs {}", JOINT_NAMES[l], JOINT_NAMES[r]);
            assert!(rest[l].x > 0.05, "left joints lie at +X: {}", JOINT_NAMES[l]);
        }
        assert!((s.height_m() - 1.745).abs() < 1e-4, "height {}", s.height_m());
        assert!(rest[joint::LEFT_FOOT].y > 0.0 && rest[joint::LEFT_FOOT].y < 0.05);
        assert!(rest[joint::LEFT_WRIST].x > 0.6, "T-pose arms along X");
        assert!((s.scaled(2.0).height_m() - 3.49).abs() < 1e-3);
    }
}
