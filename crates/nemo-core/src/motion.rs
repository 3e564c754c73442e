//! A canonical motion: NeMo-22 local rotations and root translation per frame, at a fixed rate.

use glam::{Quat, Vec3};

use crate::fk::{JointWorld, forward_kinematics};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// One frame of canonical motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// `parent_from_joint` per joint; the pelvis's is its world orientation.
    pub local_rotations: [Quat; JOINT_COUNT],
    /// Pelvis world position [m].
    pub root_m: Vec3,
}

impl Pose {
    pub fn rest(skeleton: &Skeleton) -> Self {
        Self { local_rotations: [Quat::IDENTITY; JOINT_COUNT], root_m: skeleton.offsets_m[0] }
    }

    pub fn world(&self, skeleton: &Skeleton) -> [JointWorld; JOINT_COUNT] {
        forward_kinematics(skeleton, &self.local_rotations, self.root_m)
    }
}

/// A clip on the canonical skeleton at `fps` frames per second.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    pub fps: f32,
    pub poses: Vec<Pose>,
}

impl Motion {
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    pub fn duration_s(&self) -> f32 {
        if self.poses.is_empty() { 0.0 } else { (self.poses.len() - 1) as f32 / self.fps }
    }

    /// Resample to `target_fps`: slerp of every local rotation, lerp of the root, at the
    /// times `k / target_fps` that lie within the clip.
    pub fn resampled(&self, target_fps: f32) -> Motion {
        if self.poses.len() < 2 || (self.fps - target_fps).abs() < 1e-6 {
            return Motion { fps: target_fps, poses: self.poses.clone() };
        }
        let count = (self.duration_s() * target_fps + 1e-4).floor() as usize + 1;
        let poses = (0..count)
            .map(|k| {
                let src = k as f32 * self.fps / target_fps;
                let i = (src.floor() as usize).min(self.poses.len() - 2);
                let t = (src - i as f32).clamp(0.0, 1.0);
                interpolate(&self.poses[i], &self.poses[i + 1], t)
            })
            .collect();
        Motion { fps: target_fps, poses }
    }
}

/// Clips played one after another as one motion (all at `parts[0].fps`): each clip is turned
/// about +Y and moved on the floor so that its first frame's pelvis stands where, and faces
/// where, the previous clip's last frame left it. Poses themselves are not blended: a join
/// is a cut, as between two takes.
pub fn chained(parts: &[Motion]) -> Motion {
    let fps = parts.first().map_or(60.0, |m| m.fps);
    let mut poses: Vec<Pose> = Vec::with_capacity(parts.iter().map(Motion::len).sum());
    for part in parts {
        let (Some(first), Some(last)) = (part.poses.first(), poses.last()) else {
            poses.extend_from_slice(&part.poses);
            continue;
        };
        let yaw = |p: &Pose| crate::rotation::heading_yaw_rad(p.local_rotations[0]).unwrap_or(0.0);
        let turn = Quat::from_rotation_y(yaw(last) - yaw(first));
        let floor = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
        let shift = floor(last.root_m) - floor(turn * first.root_m);
        poses.extend(part.poses.iter().map(|p| {
            let mut q = *p;
            q.local_rotations[0] = (turn * p.local_rotations[0]).normalize();
            q.root_m = turn * p.root_m + shift;
            q
        }));
    }
    Motion { fps, poses }
}

/// Pose between `a` and `b` at fraction `t`: slerp on the shorter arc, lerp of the root.
pub fn interpolate(a: &Pose, b: &Pose, t: f32) -> Pose {
    let mut local_rotations = a.local_rotations;
    for (q, qb) in local_rotations.iter_mut().zip(&b.local_rotations) {
        *q = q.slerp(*qb, t).normalize();
    }
    Pose { local_rotations, root_m: a.root_m.lerp(b.root_m, t) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(fps: f32, frames: usize) -> Motion {
        let poses = (0..frames)
            .map(|i| {
                let t = i as f32 / fps;
                let mut p = Pose::rest(&Skeleton::neutral());
                p.local_rotations[0] = Quat::from_rotation_y(t);
                p.root_m = Vec3::new(t, 0.9, 0.0);
                p
            })
            .collect();
        Motion { fps, poses }
    }

    #[test]
    fn chained_clips_continue_where_the_last_one_ended() {
        let a = ramp(60.0, 61);
        let b = ramp(60.0, 31);
        let c = chained(&[a.clone(), b]);
        assert_eq!(c.len(), 92);
        let (end, start) = (c.poses[60], c.poses[61]);
        assert!((end.root_m - start.root_m).length() < 1e-5, "{} vs {}", end.root_m, start.root_m);
        let heading = |p: &Pose| crate::rotation::heading_yaw_rad(p.local_rotations[0]).unwrap_or(f32::NAN);
        assert!((heading(&end) - heading(&start)).abs() < 1e-5);
        assert_eq!(c.poses[..61], a.poses[..]);
    }

    #[test]
    fn resampling_keeps_time_and_interpolates_linearly_in_angle() {
        for src_fps in [30.0, 120.0, 72.0] {
            let m = ramp(src_fps, (src_fps * 2.0) as usize + 1);
            let r = m.resampled(60.0);
            assert_eq!(r.len(), 121, "from {src_fps}");
            for (k, p) in r.poses.iter().enumerate() {
                let t = k as f32 / 60.0;
                assert!((p.root_m.x - t).abs() < 1e-5);
                let want = Quat::from_rotation_y(t);
                assert!(p.local_rotations[0].dot(want).abs() > 1.0 - 1e-6, "frame {k} from {src_fps}");
            }
        }
    }
}
