//! Forward kinematics of NeMo-22 with rotation increments on the upper body, in f64, and the
//! parametrisation of an increment.
//!
//! An increment is a 3-vector ω mapped to the unit quaternion `normalize(1, ω/2)` (a Gibbs
//! vector): smooth everywhere, a rotation by `2·atan(|ω|/2) ≈ |ω|` about ω for the small
//! corrections the fit makes, and — unlike the exponential map — without the 0/0 at ω = 0
//! where every fit starts, so the torch twin's autograd is exact there too.

use glam::{DQuat, DVec3};
use nemo_core::skeleton::{JOINT_COUNT, PARENTS, Skeleton};

/// The joints whose local rotation the fit adjusts: spine to elbows. The head and the wrists
/// are leaves of NeMo-22 — their own rotation moves no joint — so they carry no position
/// residual and stay as predicted.
pub const FIT_JOINTS: [usize; 10] = [3, 6, 9, 12, 13, 14, 16, 17, 18, 19];

/// Parameters per frame: three per fit joint, then the root translation offset [m].
pub const PARAMETER_COUNT: usize = FIT_JOINTS.len() * 3 + 3;

/// Index of the root offset's first parameter.
pub const ROOT_PARAMETER: usize = FIT_JOINTS.len() * 3;

/// `parent_from_increment` of ω: the unit quaternion `normalize(1, ω/2)`, and the norm of
/// `(1, ω/2)` the gradient needs.
pub fn increment(omega: DVec3) -> (DQuat, f64) {
    let half = omega * 0.5;
    let norm = (1.0 + half.length_squared()).sqrt();
    (DQuat::from_xyzw(half.x / norm, half.y / norm, half.z / norm, 1.0 / norm), norm)
}

/// ∂cost/∂ω from ∂cost/∂φ, where φ is a rotation about the joint's own (post-increment) axes:
/// `Mᵀ·c` with `M = (w·I − [u]×)/|q|` for the increment `q̂ = (w, u)` (derived in DESIGN.md).
pub fn increment_gradient(rotation: DQuat, norm: f64, dcost_dphi: DVec3) -> DVec3 {
    let w = rotation.w;
    let u = DVec3::new(rotation.x, rotation.y, rotation.z);
    (dcost_dphi * w + u.cross(dcost_dphi)) / norm
}

/// The body at one parameter vector: every joint's `world_from_joint` rotation and position.
#[derive(Debug, Clone)]
pub struct PosedBody {
    pub world_rotations: [DQuat; JOINT_COUNT],
    pub positions_m: [DVec3; JOINT_COUNT],
    pub local_rotations: [DQuat; JOINT_COUNT],
    /// Each fit joint's increment and its `|(1, ω/2)|`.
    pub increments: [(DQuat, f64); FIT_JOINTS.len()],
}

impl Default for PosedBody {
    fn default() -> Self {
        Self {
            world_rotations: [DQuat::IDENTITY; JOINT_COUNT],
            positions_m: [DVec3::ZERO; JOINT_COUNT],
            local_rotations: [DQuat::IDENTITY; JOINT_COUNT],
            increments: [(DQuat::IDENTITY, 1.0); FIT_JOINTS.len()],
        }
    }
}

/// The predicted body a fit starts from, in f64.
#[derive(Debug, Clone)]
pub struct Prediction {
    pub local_rotations: [DQuat; JOINT_COUNT],
    pub root_m: DVec3,
    pub offsets_m: [DVec3; JOINT_COUNT],
}

impl Prediction {
    /// From a network body (f32) on `skeleton`.
    pub fn new(local_rotations: &[glam::Quat; JOINT_COUNT], root_m: glam::Vec3, skeleton: &Skeleton) -> Self {
        Self {
            local_rotations: local_rotations.map(|q| q.as_dquat().normalize()),
            root_m: root_m.as_dvec3(),
            offsets_m: skeleton.offsets_m.map(|o| o.as_dvec3()),
        }
    }

    /// FK with the increments and root offset of `x` (length [`PARAMETER_COUNT`]) into `body`.
    pub fn pose(&self, x: &[f64], body: &mut PosedBody) {
        body.local_rotations = self.local_rotations;
        for (k, &j) in FIT_JOINTS.iter().enumerate() {
            let (q, norm) = increment(DVec3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]));
            body.increments[k] = (q, norm);
            body.local_rotations[j] = self.local_rotations[j] * q;
        }
        let root = self.root_m + DVec3::new(x[ROOT_PARAMETER], x[ROOT_PARAMETER + 1], x[ROOT_PARAMETER + 2]);
        for j in 0..JOINT_COUNT {
            match PARENTS[j] {
                None => {
                    body.world_rotations[j] = body.local_rotations[j];
                    body.positions_m[j] = root;
                }
                Some(p) => {
                    body.world_rotations[j] = body.world_rotations[p] * body.local_rotations[j];
                    body.positions_m[j] = body.positions_m[p] + body.world_rotations[p] * self.offsets_m[j];
                }
            }
        }
    }
}

/// Whether joint `ancestor` lies on the chain from the pelvis to `joint` (or is `joint`).
pub fn is_ancestor(ancestor: usize, joint: usize) -> bool {
    let mut j = Some(joint);
    while let Some(k) = j {
        if k == ancestor {
            return true;
        }
        j = PARENTS[k];
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_increment_is_the_identity_and_small_ones_rotate_by_their_length() {
        let (q, norm) = increment(DVec3::ZERO);
        assert_eq!(q, DQuat::IDENTITY);
        assert_eq!(norm, 1.0);
        let omega = DVec3::new(0.01, -0.02, 0.005);
        let (q, _) = increment(omega);
        let (axis, angle) = q.to_axis_angle();
        assert!((angle - 2.0 * (omega.length() / 2.0).atan()).abs() < 1e-12, "{angle}");
        assert!((angle - omega.length()).abs() < omega.length().powi(3) / 10.0, "{angle}");
        assert!(axis.dot(omega.normalize()) > 1.0 - 1e-9);
    }

    #[test]
    fn fk_at_zero_is_the_prediction() {
        let skeleton = Skeleton::neutral();
        let local: [glam::Quat; JOINT_COUNT] = std::array::from_fn(|j| {
            glam::Quat::from_euler(glam::EulerRot::ZXY, 0.1 * j as f32, 0.05, -0.02 * j as f32)
        });
        let root = glam::Vec3::new(0.3, 0.9, -1.0);
        let prediction = Prediction::new(&local, root, &skeleton);
        let mut body = PosedBody::default();
        prediction.pose(&[0.0; PARAMETER_COUNT], &mut body);
        let fk = nemo_core::fk::joint_positions_m(&skeleton, &local, root);
        for j in 0..JOINT_COUNT {
            assert!((body.positions_m[j] - fk[j].as_dvec3()).length() < 1e-5, "joint {j}");
        }
    }

    #[test]
    fn ancestors() {
        use nemo_core::skeleton::joint;
        assert!(is_ancestor(joint::SPINE1, joint::LEFT_WRIST));
        assert!(is_ancestor(joint::LEFT_ELBOW, joint::LEFT_WRIST));
        assert!(!is_ancestor(joint::RIGHT_ELBOW, joint::LEFT_WRIST));
        assert!(!is_ancestor(joint::NECK, joint::LEFT_WRIST));
        assert!(is_ancestor(joint::NECK, joint::HEAD));
    }
}
