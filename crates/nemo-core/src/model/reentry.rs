//! Easing an arm onto the network's output when its hand comes back into view.
//!
//! While a hand is hidden the network drives its arm from the mask token's forecast; on the
//! frame the hand is seen again it corrects the arm in one step (validation clips: the
//! shoulder, elbow or wrist moves 11.1 cm on that frame where the truth moves 3.7 cm). The
//! correction is right, only sudden. Over the first [`REENTRY_EASING_FRAMES`] frames back, the
//! arm's local rotations are slerped from the previous frame's body towards the network's,
//! a fraction k / (frames + 1) on frame k, so the correction is spread over those frames; from
//! then on the body is the network's exactly. The network's state is not touched (the GRUs saw
//! the real hand from the first frame), so nothing after the easing depends on it.
//!
//! Chosen on the validation clips under hand tracking (DESIGN.md, "Re-entry easing in the
//! session"): the arm's jump on the re-entry frame 11.1 → 4.2 cm at 5 frames (3 frames: 4.8;
//! 8: 3.8), MPJPE +0.008 cm. Crossfading the hand's input token from the mask token instead
//! cost +0.05 cm: the GRUs carry the blend on after it ends.

use glam::Quat;

use super::session::{BodyPose, SettingError};
use crate::fk::forward_kinematics;
use crate::skeleton::{Skeleton, joint};

/// Frames over which a returning hand's arm is eased onto the network's output by default.
pub const REENTRY_EASING_FRAMES: u32 = 5;

/// The longest easing a session accepts (2 s at 60 Hz): longer holds the arm away from a
/// tracked hand for a noticeable time.
pub const MAX_REENTRY_EASING_FRAMES: u32 = 120;

/// Each hand's arm from the collar out: the joints the network moves when that hand returns.
const ARMS: [[usize; 4]; 2] = [
    [joint::LEFT_COLLAR, joint::LEFT_SHOULDER, joint::LEFT_ELBOW, joint::LEFT_WRIST],
    [joint::RIGHT_COLLAR, joint::RIGHT_SHOULDER, joint::RIGHT_ELBOW, joint::RIGHT_WRIST],
];

/// One stream's easing: how long each hand has been seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReentryEasing {
    frames: u32,
    /// Frames each hand has been seen since it was last hidden (`u32::MAX`: seen since the
    /// stream started, or long enough that nothing is eased).
    seen_for: [u32; 2],
}

impl Default for ReentryEasing {
    /// Over [`REENTRY_EASING_FRAMES`] frames.
    fn default() -> Self {
        Self { frames: REENTRY_EASING_FRAMES, seen_for: [u32::MAX; 2] }
    }
}

impl ReentryEasing {
    /// No easing: the network's body as it is.
    pub const OFF: Self = Self { frames: 0, seen_for: [u32::MAX; 2] };

    /// Easing over `frames` frames (0: off); more than [`MAX_REENTRY_EASING_FRAMES`] is an
    /// error.
    pub fn new(frames: u32) -> Result<Self, SettingError> {
        if frames > MAX_REENTRY_EASING_FRAMES {
            return Err(SettingError::ReentryEasing(frames));
        }
        Ok(Self { frames, seen_for: [u32::MAX; 2] })
    }

    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Forget the stream's past: a hand seen on the next frame is not a return.
    pub fn reset(&mut self) {
        self.seen_for = [u32::MAX; 2];
    }

    /// The body to show for this frame: `network` (this frame's output), with each arm whose
    /// hand came back within the last `frames` frames moved part of the way from `previous`
    /// (the body shown last frame). `observed`: whether each hand is tracked this frame.
    pub fn apply(
        &mut self,
        observed: [bool; 2],
        previous: &BodyPose,
        network: BodyPose,
        skeleton: &Skeleton,
    ) -> BodyPose {
        let mut eased = network;
        let mut changed = false;
        for (hand, arm) in ARMS.iter().enumerate() {
            let age = &mut self.seen_for[hand];
            *age = if observed[hand] { age.saturating_add(1) } else { 0 };
            if (1..=self.frames).contains(age) {
                let along = *age as f32 / (self.frames + 1) as f32;
                for &j in arm {
                    eased.local_rotations[j] = slerp(previous.local_rotations[j], network.local_rotations[j], along);
                }
                changed = true;
            }
        }
        if changed {
            let world = forward_kinematics(skeleton, &eased.local_rotations, eased.root_m);
            eased.joints_m = world.map(|j| j.position_m);
        }
        eased
    }
}

/// Along the shorter arc from `a` to `b` (q and −q are one rotation).
fn slerp(a: Quat, b: Quat, t: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, t).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::session::rest_pose;

    fn body_with_left_shoulder(angle_rad: f32, skeleton: &Skeleton) -> BodyPose {
        let mut pose = rest_pose(skeleton);
        pose.local_rotations[joint::LEFT_SHOULDER] = Quat::from_rotation_z(angle_rad);
        let world = forward_kinematics(skeleton, &pose.local_rotations, pose.root_m);
        pose.joints_m = world.map(|j| j.position_m);
        pose
    }

    /// A hand hidden then seen: its arm goes k/(N+1) of the way on frame k of the return, the
    /// network's own from frame N+1; a hand seen all along and the other arm are never eased.
    #[test]
    fn a_returning_arm_is_spread_over_the_easing_then_released() {
        let skeleton = Skeleton::neutral();
        let mut easing = ReentryEasing::new(3).unwrap_or_else(|e| panic!("{e}"));
        let start = body_with_left_shoulder(0.0, &skeleton);
        let target = body_with_left_shoulder(0.8, &skeleton);
        // Seen from the start: not a return.
        assert_eq!(easing.apply([true, true], &start, target, &skeleton), target);
        // Hidden: the network's body as it is.
        assert_eq!(easing.apply([false, true], &start, start, &skeleton), start);
        let mut shown = start;
        let mut angles = Vec::new();
        for _ in 0..5 {
            shown = easing.apply([true, true], &shown, target, &skeleton);
            let (axis, angle) = shown.local_rotations[joint::LEFT_SHOULDER].to_axis_angle();
            angles.push(angle * axis.z.signum());
            assert_eq!(shown.local_rotations[joint::RIGHT_SHOULDER], target.local_rotations[joint::RIGHT_SHOULDER]);
        }
        // Frame k moves k/4 of what is left: 0.2, then 0.2 + 0.6·0.5, then that + 0.75 of the rest.
        let want = [0.2, 0.5, 0.725, 0.8, 0.8];
        for (got, want) in angles.iter().zip(want) {
            assert!((got - want).abs() < 1e-5, "{angles:?}");
        }
        assert_eq!(shown, target, "released after the easing");
    }

    /// The joints follow the eased rotations (FK again), and 0 frames is the network's body.
    #[test]
    fn eased_joints_are_the_eased_rotations_posed_and_zero_frames_is_off() {
        let skeleton = Skeleton::neutral();
        let start = body_with_left_shoulder(0.0, &skeleton);
        let target = body_with_left_shoulder(1.0, &skeleton);
        let mut easing = ReentryEasing::new(4).unwrap_or_else(|e| panic!("{e}"));
        easing.apply([false, false], &start, start, &skeleton);
        let eased = easing.apply([true, false], &start, target, &skeleton);
        let posed = forward_kinematics(&skeleton, &eased.local_rotations, eased.root_m);
        for (j, (eased, posed)) in eased.joints_m.iter().zip(&posed).enumerate() {
            assert_eq!(*eased, posed.position_m, "joint {j}");
        }
        assert_ne!(eased.joints_m[joint::LEFT_WRIST], target.joints_m[joint::LEFT_WRIST]);
        assert!(ReentryEasing::new(MAX_REENTRY_EASING_FRAMES + 1).is_err());
        let mut off = ReentryEasing::OFF;
        off.apply([false, false], &start, start, &skeleton);
        assert_eq!(off.apply([true, true], &start, target, &skeleton), target);
    }

    /// After `reset` a hand seen on the first frame is not a return.
    #[test]
    fn reset_forgets_a_hidden_hand() {
        let skeleton = Skeleton::neutral();
        let start = body_with_left_shoulder(0.0, &skeleton);
        let target = body_with_left_shoulder(0.5, &skeleton);
        let mut easing = ReentryEasing::default();
        easing.apply([false, false], &start, start, &skeleton);
        easing.reset();
        assert_eq!(easing.apply([true, true], &start, target, &skeleton), target);
    }
}
