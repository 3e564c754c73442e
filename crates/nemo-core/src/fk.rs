//! Forward kinematics on NeMo-22: local rotations + root translation → world transforms.

use glam::{Quat, Vec3};

use crate::skeleton::{JOINT_COUNT, PARENTS, Skeleton};

/// One joint's world transform: `world_from_joint` as rotation and position [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointWorld {
    pub rotation: Quat,
    pub position_m: Vec3,
}

/// World transforms of all joints for one pose.
///
/// `local_rotations[j]` is `parent_from_joint` (identity at rest); `root_m` is the pelvis's
/// world position. Joint j sits at `parent.position + parent.rotation * offset[j]`.
pub fn forward_kinematics(
    skeleton: &Skeleton,
    local_rotations: &[Quat; JOINT_COUNT],
    root_m: Vec3,
) -> [JointWorld; JOINT_COUNT] {
    let mut out = [JointWorld { rotation: Quat::IDENTITY, position_m: Vec3::ZERO }; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        out[j] = match PARENTS[j] {
            None => JointWorld { rotation: local_rotations[j], position_m: root_m },
            Some(p) => {
                let parent = out[p];
                JointWorld {
                    rotation: parent.rotation * local_rotations[j],
                    position_m: parent.position_m + parent.rotation * skeleton.offsets_m[j],
                }
            }
        };
    }
    out
}

/// Joint world positions only [m].
pub fn joint_positions_m(
    skeleton: &Skeleton,
    local_rotations: &[Quat; JOINT_COUNT],
    root_m: Vec3,
) -> [Vec3; JOINT_COUNT] {
    forward_kinematics(skeleton, local_rotations, root_m).map(|j| j.position_m)
}

/// Local rotations from world rotations: `local[j] = world[parent]⁻¹ · world[j]`.
pub fn local_from_world_rotations(world: &[Quat; JOINT_COUNT]) -> [Quat; JOINT_COUNT] {
    let mut out = [Quat::IDENTITY; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        out[j] = match PARENTS[j] {
            None => world[j],
            Some(p) => (world[p].conjugate() * world[j]).normalize(),
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::joint;

    #[test]
    fn rest_pose_fk_equals_summed_offsets() {
        let s = Skeleton::neutral();
        let rest = s.rest_positions_m();
        let fk = joint_positions_m(&s, &[Quat::IDENTITY; JOINT_COUNT], s.offsets_m[0]);
        for j in 0..JOINT_COUNT {
            assert!(fk[j].abs_diff_eq(rest[j], 1e-6), "joint {j}");
        }
    }

    #[test]
    fn bending_the_left_elbow_moves_only_the_forearm_chain() {
        let s = Skeleton::neutral();
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        // Elbow flexes forward: rotate the forearm (+X) toward +Z about −Y by 90°.
        local[joint::LEFT_ELBOW] = Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2);
        let rest = joint_positions_m(&s, &[Quat::IDENTITY; JOINT_COUNT], Vec3::ZERO);
        let bent = joint_positions_m(&s, &local, Vec3::ZERO);
        for j in 0..JOINT_COUNT {
            if j != joint::LEFT_WRIST {
                assert!(bent[j].abs_diff_eq(rest[j], 1e-6), "joint {j} moved");
            }
        }
        let forearm = bent[joint::LEFT_WRIST] - bent[joint::LEFT_ELBOW];
        assert!(forearm.abs_diff_eq(Vec3::new(0.0, 0.0, 0.25), 1e-6), "{forearm}");
    }

    #[test]
    fn world_to_local_round_trip() {
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        for (j, q) in local.iter_mut().enumerate() {
            *q = Quat::from_euler(glam::EulerRot::ZXY, 0.1 * j as f32, -0.05 * j as f32, 0.3);
        }
        let world = forward_kinematics(&Skeleton::neutral(), &local, Vec3::ONE).map(|j| j.rotation);
        let back = local_from_world_rotations(&world);
        for j in 0..JOINT_COUNT {
            assert!(back[j].dot(local[j]).abs() > 1.0 - 1e-6, "joint {j}");
        }
    }
}
