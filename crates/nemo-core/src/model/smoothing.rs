//! Smoothing the network's body frame to frame, without lag.
//!
//! The network's body shimmers: its jitter (the joints' mean jerk) is 1.15× the truth's on the
//! test clips, from a frame-to-frame wobble of a fraction of a millimetre that the jerk, a third
//! difference, multiplies by up to 8. A plain average would remove it and make the body late
//! (two frames averaged: MPJPE +0.05 cm on validation). This filter instead subtracts a part
//! of each joint's last second difference, in the rotation's tangent space:
//!
//! x'ₜ = xₜ − s · (xₜ − 2 xₜ₋₁ + xₜ₋₂),  s = strength · 2/9,
//!
//! for every local rotation and the pelvis position, on the network's own bodies (the
//! filter never sees its own output, so it is three taps and nothing longer). A body moving at
//! constant velocity passes through exactly, so nothing lags; at strength 1 the taps are the
//! three-tap filter with zero lag and the least jerk noise (7/9, 4/9, −2/9), which cuts the
//! highest frequency to a ninth but lifts mid frequencies by up to 13 % and so the joints' velocity
//! error with them. The default takes a quarter of it (taps 17/18, 1/9, −1/18).
//!
//! Chosen on the validation clips (DESIGN.md, "Output smoothing"): jitter −16 % (MC) and
//! −13 % (HT) at strength 0.25 with MPJPE and MPJVE unchanged to 0.01; stronger filters
//! traded MPJVE for jitter. The network's state is not touched.

use glam::{Quat, Vec3};

use super::session::{BodyPose, SettingError};
use crate::fk::forward_kinematics;
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// The strength a session smooths with by default.
pub const OUTPUT_SMOOTHING_STRENGTH: f32 = 0.25;

/// The second-difference gain at strength 1: the least-jerk-noise zero-lag three-tap filter.
const FULL_GAIN: f32 = 2.0 / 9.0;

/// The network's body on one frame, as the filter remembers it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Remembered {
    local_rotations: [Quat; JOINT_COUNT],
    root_m: Vec3,
}

/// One stream's smoothing: its strength and the network's last two bodies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputSmoothing {
    strength: f32,
    /// The network's bodies one and two frames back (`None` until seen since the last reset).
    previous: [Option<Remembered>; 2],
}

impl Default for OutputSmoothing {
    /// At [`OUTPUT_SMOOTHING_STRENGTH`].
    fn default() -> Self {
        Self { strength: OUTPUT_SMOOTHING_STRENGTH, previous: [None; 2] }
    }
}

impl OutputSmoothing {
    /// No smoothing: the network's body as it is.
    pub const OFF: Self = Self { strength: 0.0, previous: [None; 2] };

    /// Smoothing at `strength`, from 0 (off) to 1 (the least jerk noise); anything else
    /// (NaN included) is an error.
    pub fn new(strength: f32) -> Result<Self, SettingError> {
        if !(0.0..=1.0).contains(&strength) {
            return Err(SettingError::OutputSmoothing(strength));
        }
        Ok(Self { strength, previous: [None; 2] })
    }

    pub fn strength(&self) -> f32 {
        self.strength
    }

    /// Forget the stream's past: the next two bodies pass as they are.
    pub fn reset(&mut self) {
        self.previous = [None; 2];
    }

    /// The body to show for `network`, this frame's output (which the filter remembers).
    pub fn apply(&mut self, network: BodyPose, skeleton: &Skeleton) -> BodyPose {
        let [one_back, two_back] = self.previous;
        self.previous =
            [Some(Remembered { local_rotations: network.local_rotations, root_m: network.root_m }), one_back];
        let (Some(one_back), Some(two_back)) = (one_back, two_back) else { return network };
        if self.strength == 0.0 {
            return network;
        }
        let gain = self.strength * FULL_GAIN;
        let mut smoothed = network;
        for (j, q) in smoothed.local_rotations.iter_mut().enumerate() {
            // In the tangent space at this frame's rotation: −s·(0 − 2·d₁ + d₂), dₖ the
            // rotation k frames back relative to this one (the vector part of a unit
            // quaternion on the near hemisphere: half the angle times the axis, to first order).
            let d1 = relative(*q, one_back.local_rotations[j]);
            let d2 = relative(*q, two_back.local_rotations[j]);
            let step = (2.0 * d1 - d2) * gain;
            *q = (*q * Quat::from_xyzw(step.x, step.y, step.z, 1.0)).normalize();
        }
        let root = network.root_m;
        smoothed.root_m = root + ((one_back.root_m - root) * 2.0 - (two_back.root_m - root)) * gain;
        let world = forward_kinematics(skeleton, &smoothed.local_rotations, smoothed.root_m);
        smoothed.joints_m = world.map(|j| j.position_m);
        smoothed
    }
}

/// The vector part of `from⁻¹ · to` on the hemisphere nearest the identity.
fn relative(from: Quat, to: Quat) -> Vec3 {
    let d = from.conjugate() * to;
    let v = Vec3::new(d.x, d.y, d.z);
    if d.w < 0.0 { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::session::rest_pose;
    use crate::skeleton::joint;

    fn body(elbow_rad: f32, root_x_m: f32, skeleton: &Skeleton) -> BodyPose {
        let mut pose = rest_pose(skeleton);
        pose.local_rotations[joint::LEFT_ELBOW] = Quat::from_rotation_x(elbow_rad);
        pose.root_m.x = root_x_m;
        let world = forward_kinematics(skeleton, &pose.local_rotations, pose.root_m);
        pose.joints_m = world.map(|j| j.position_m);
        pose
    }

    fn elbow_angle(pose: &BodyPose) -> f32 {
        let (axis, angle) = pose.local_rotations[joint::LEFT_ELBOW].to_axis_angle();
        angle * axis.x.signum()
    }

    /// Constant velocity passes without lag; a wobble on top of it is damped; the first two
    /// frames after a reset pass as they are.
    #[test]
    fn constant_velocity_passes_and_a_wobble_is_damped() {
        let skeleton = Skeleton::neutral();
        let mut smoothing = OutputSmoothing::new(1.0).unwrap_or_else(|e| panic!("{e}"));
        for t in 0..6 {
            let (angle, x) = (0.01 * t as f32, 0.02 * t as f32);
            let shown = smoothing.apply(body(angle, x, &skeleton), &skeleton);
            assert!((elbow_angle(&shown) - angle).abs() < 1e-6, "frame {t}: {}", elbow_angle(&shown));
            assert!((shown.root_m.x - x).abs() < 1e-6, "frame {t}: {}", shown.root_m.x);
        }
        // A wobble of ±1 mrad alternating frame by frame: at strength 1 the highest frequency
        // is cut to a ninth (7/9 − 4/9 − 2/9) from frame 2 on.
        smoothing.reset();
        let mut shown = Vec::new();
        for t in 0..8 {
            let wobble = if t % 2 == 0 { 1e-3 } else { -1e-3 };
            let raw = body(0.01 * t as f32 + wobble, 0.0, &skeleton);
            shown.push(elbow_angle(&smoothing.apply(raw, &skeleton)) - 0.01 * t as f32);
        }
        assert!((shown[0] - 1e-3).abs() < 1e-6 && (shown[1] + 1e-3).abs() < 1e-6, "not yet smoothed: {shown:?}");
        for (t, left) in shown.iter().enumerate().skip(2) {
            assert!((left.abs() - 1e-3 / 9.0).abs() < 2e-6, "frame {t}: {shown:?}");
        }
    }

    #[test]
    fn strength_zero_is_the_network_and_out_of_range_is_refused() {
        let skeleton = Skeleton::neutral();
        let mut off = OutputSmoothing::new(0.0).unwrap_or_else(|e| panic!("{e}"));
        for t in 0..5 {
            let raw = body(0.1 * (t * t) as f32, 0.0, &skeleton);
            assert_eq!(off.apply(raw, &skeleton), raw);
        }
        for bad in [-0.1, 1.5, f32::NAN] {
            assert!(OutputSmoothing::new(bad).is_err(), "{bad}");
        }
    }
}
