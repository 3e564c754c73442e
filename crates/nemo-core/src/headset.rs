//! The headset signal: what a VR/MR headset reports, and the five 6-DoF inputs HMD-NeMo
//! consumes, canonicalised so that they do not change when the whole motion is moved on the
//! floor or turned about the vertical axis.
//!
//! Per input (head; left hand; right hand; left hand in head space; right hand in head
//! space) 18 features, in this order:
//! `[rotation 6D (6), position m (3), rotational velocity 6D of R_{t−1}ᵀR_t (6), positional velocity m/s (3)]`.
//!
//! Canonical frame per frame t (the "heading frame"): origin at the headset's position on
//! the floor, yaw of the headset's forward axis, Y up. Head and hand rotations and positions
//! are expressed in it; velocities are world differences rotated into it; head-space inputs
//! are relative to the full headset pose and need no heading. A hand that is not observed
//! at t has all 18 (and its head-space 18) features zero; a velocity needs the same signal
//! observed at t − 1, otherwise it is zero (identity rotation 6D `[1,0,0,0,1,0]`).

use glam::{Quat, Vec3};

use crate::fk::JointWorld;
use crate::rotation::{Rot6d, heading_yaw_rad, quat_to_6d};
use crate::skeleton::{JOINT_COUNT, joint};

/// The headset's eye point relative to the head joint, in the head joint's frame [m]:
/// 7.5 cm up and 9 cm forward, where the eyes of the 1.745 m neutral body lie (eye height
/// ≈ 0.93 × stature).
pub const EYES_FROM_HEAD_JOINT_M: Vec3 = Vec3::new(0.0, 0.075, 0.09);

/// Number of 6-DoF inputs and features per input.
pub const INPUT_COUNT: usize = 5;
pub const FEATURES_PER_INPUT: usize = 18;
pub const FEATURE_COUNT: usize = INPUT_COUNT * FEATURES_PER_INPUT;

/// Input slots.
pub mod input {
    pub const HEAD: usize = 0;
    pub const LEFT_HAND: usize = 1;
    pub const RIGHT_HAND: usize = 2;
    pub const LEFT_HAND_IN_HEAD: usize = 3;
    pub const RIGHT_HAND_IN_HEAD: usize = 4;
}

/// A rigid pose: `world_from_local` as rotation and position [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose6 {
    pub rotation: Quat,
    pub position_m: Vec3,
}

impl Pose6 {
    pub fn inverse_transform_point(&self, p: Vec3) -> Vec3 {
        self.rotation.conjugate() * (p - self.position_m)
    }
}

/// One frame of what the headset reports: the headset (eyes) pose and each hand's wrist
/// pose, `None` while the hand is not tracked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HmdFrame {
    pub head: Pose6,
    pub left_hand: Option<Pose6>,
    pub right_hand: Option<Pose6>,
}

/// The farthest a tracked pose may be from the stage origin [m]: beyond it the position is
/// a runtime's garbage (an uninitialised pose, a unit error), not a room.
pub const MAX_POSE_DISTANCE_M: f32 = 1e4;

/// Quaternions whose norm is this close to 1 are used exactly as given (what every runtime
/// and nemo's own readers deliver), so good input keeps its bits.
pub const UNIT_AS_IS: f32 = 1e-3;

/// Quaternions whose norm is off 1 by more than [`UNIT_AS_IS`] but at most this much are
/// renormalised (rounding by a recorder or network layer); beyond it the pose is refused.
pub const UNIT_RENORMALISE: f32 = 1e-2;

/// Why a pose from the headset cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PoseFault {
    #[error("the pose holds NaN or infinity")]
    NotFinite,
    #[error("the rotation is not a unit quaternion (norm {0})")]
    NotUnit(f32),
    #[error("the position is {0} m from the stage origin")]
    TooFar(f32),
}

/// The pose if it can be used as it is or after renormalising its quaternion.
pub fn checked_pose(pose: &Pose6) -> Result<Pose6, PoseFault> {
    if !pose.rotation.is_finite() || !pose.position_m.is_finite() {
        return Err(PoseFault::NotFinite);
    }
    let distance = pose.position_m.length();
    if !(distance <= MAX_POSE_DISTANCE_M) {
        return Err(PoseFault::TooFar(distance));
    }
    let norm = pose.rotation.length();
    let off = (norm - 1.0).abs();
    if off <= UNIT_AS_IS {
        Ok(*pose)
    } else if off <= UNIT_RENORMALISE {
        Ok(Pose6 { rotation: pose.rotation / norm, position_m: pose.position_m })
    } else {
        Err(PoseFault::NotUnit(norm))
    }
}

/// A frame made usable: a hand whose pose cannot be used counts as not tracked (the model
/// has mask tokens for exactly that); a head that cannot be used makes the frame unusable
/// (`Err`: the session then holds, see `Session::step`).
pub fn checked_frame(frame: &HmdFrame) -> Result<HmdFrame, PoseFault> {
    Ok(HmdFrame {
        head: checked_pose(&frame.head)?,
        left_hand: frame.left_hand.and_then(|h| checked_pose(&h).ok()),
        right_hand: frame.right_hand.and_then(|h| checked_pose(&h).ok()),
    })
}

/// What a headset would report for a body whose joints are at `world` with both hands
/// tracked.
pub fn hmd_frame_from_body(world: &[JointWorld; JOINT_COUNT]) -> HmdFrame {
    let h = world[joint::HEAD];
    let pose = |j: JointWorld| Pose6 { rotation: j.rotation, position_m: j.position_m };
    HmdFrame {
        head: Pose6 { rotation: h.rotation, position_m: h.position_m + h.rotation * EYES_FROM_HEAD_JOINT_M },
        left_hand: Some(pose(world[joint::LEFT_WRIST])),
        right_hand: Some(pose(world[joint::RIGHT_WRIST])),
    }
}

/// The heading frame of a headset pose: `world_from_heading` (yaw about +Y, origin on the
/// floor below the headset).
pub fn heading_frame(head: &Pose6) -> Pose6 {
    // Looking straight up or down has no forward heading; the top of the head then points
    // the way the body faces (looking down) or away from it (looking up).
    let yaw = heading_yaw_rad(head.rotation).unwrap_or_else(|| {
        let up = head.rotation * Vec3::Y;
        let facing = if (head.rotation * Vec3::Z).y < 0.0 { up } else { -up };
        facing.x.atan2(facing.z)
    });
    Pose6 { rotation: Quat::from_rotation_y(yaw), position_m: Vec3::new(head.position_m.x, 0.0, head.position_m.z) }
}

const IDENTITY_6D: Rot6d = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

/// One input's 18 features. `velocity` is `(R_{t−1}ᵀR_t, Δp per second in the input's frame)`,
/// `None` when the signal was not observed at t − 1.
fn write_input(out: &mut [f32], rotation: Quat, position_m: Vec3, velocity: Option<(Quat, Vec3)>) {
    out[0..6].copy_from_slice(&quat_to_6d(rotation));
    out[6..9].copy_from_slice(&position_m.to_array());
    match velocity {
        Some((delta, velocity_m_s)) => {
            out[9..15].copy_from_slice(&quat_to_6d(delta));
            out[15..18].copy_from_slice(&velocity_m_s.to_array());
        }
        None => {
            out[9..15].copy_from_slice(&IDENTITY_6D);
            out[15..18].fill(0.0);
        }
    }
}

/// Streaming encoder: headset frames in, the network's 90 features and the two hands'
/// observed flags out. Keeps the previous observed poses for the velocities.
#[derive(Debug, Clone)]
pub struct SignalEncoder {
    fps: f32,
    /// Previous frame's signals in world (head, left, right) and head space (left, right).
    previous_world: [Option<(Quat, Vec3)>; 3],
    previous_head_space: [Option<(Quat, Vec3)>; 2],
}

/// The encoded features of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncodedFrame {
    pub features: [f32; FEATURE_COUNT],
    /// Whether the left and right hands were observed.
    pub observed: [bool; 2],
    /// `world_from_heading` of this frame, to map the network's outputs back to the world.
    pub heading: Pose6,
}

impl SignalEncoder {
    pub fn new(fps: f32) -> Self {
        Self { fps, previous_world: [None; 3], previous_head_space: [None; 2] }
    }

    pub fn reset(&mut self) {
        self.previous_world = [None; 3];
        self.previous_head_space = [None; 2];
    }

    pub fn encode(&mut self, frame: &HmdFrame) -> EncodedFrame {
        let heading = heading_frame(&frame.head);
        let heading_from_world = heading.rotation.conjugate();
        let mut features = [0.0f32; FEATURE_COUNT];
        let slot = |index: usize| index * FEATURES_PER_INPUT..(index + 1) * FEATURES_PER_INPUT;
        let world = [Some(frame.head), frame.left_hand, frame.right_hand];
        let mut current_world = [None; 3];
        for (i, signal) in world.iter().enumerate() {
            let Some(pose) = signal else { continue };
            let now = (pose.rotation, pose.position_m);
            let velocity = self.previous_world[i]
                .map(|(r0, p0)| ((r0.conjugate() * now.0).normalize(), heading_from_world * (now.1 - p0) * self.fps));
            let rotation = heading_from_world * pose.rotation;
            let position = heading.inverse_transform_point(pose.position_m);
            write_input(&mut features[slot(i)], rotation, position, velocity);
            current_world[i] = Some(now);
        }
        let mut current_head_space = [None; 2];
        for (k, hand) in [frame.left_hand, frame.right_hand].iter().enumerate() {
            let Some(hand) = hand else { continue };
            let now =
                (frame.head.rotation.conjugate() * hand.rotation, frame.head.inverse_transform_point(hand.position_m));
            let velocity = self.previous_head_space[k]
                .map(|(r0, p0)| ((r0.conjugate() * now.0).normalize(), (now.1 - p0) * self.fps));
            write_input(&mut features[slot(input::LEFT_HAND_IN_HEAD + k)], now.0, now.1, velocity);
            current_head_space[k] = Some(now);
        }
        self.previous_world = current_world;
        self.previous_head_space = current_head_space;
        EncodedFrame { features, observed: [frame.left_hand.is_some(), frame.right_hand.is_some()], heading }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Motion, Pose};
    use crate::skeleton::Skeleton;
    use proptest::prelude::*;

    /// A short wiggling motion from a seed: every joint turns a little each frame.
    fn motion(seed: f32) -> Motion {
        let skeleton = Skeleton::neutral();
        let poses = (0..6)
            .map(|f| {
                let t = f as f32 / 60.0;
                let mut p = Pose::rest(&skeleton);
                for (j, q) in p.local_rotations.iter_mut().enumerate() {
                    let a = seed + j as f32 * 0.37 + t * (1.0 + j as f32 * 0.1);
                    *q = Quat::from_euler(
                        glam::EulerRot::ZXY,
                        0.3 * a.sin(),
                        0.2 * (1.3 * a).cos(),
                        0.4 * (0.7 * a).sin(),
                    );
                }
                p.root_m = Vec3::new(seed.sin(), 0.9, t);
                p
            })
            .collect();
        Motion { fps: 60.0, poses }
    }

    fn features(m: &Motion) -> Vec<[f32; FEATURE_COUNT]> {
        let skeleton = Skeleton::neutral();
        let mut enc = SignalEncoder::new(m.fps);
        m.poses.iter().map(|p| enc.encode(&hmd_frame_from_body(&p.world(&skeleton))).features).collect()
    }

    proptest! {
        #[test]
        fn features_do_not_change_when_the_motion_is_moved_on_the_floor_or_turned(
            seed in -3.0f32..3.0, yaw in -3.1f32..3.1, dx in -5.0f32..5.0, dz in -5.0f32..5.0,
        ) {
            // Moves stay within a stage (±5 m): further out, f32 positions themselves lose
            // the precision that velocities × 60 fps expose.
            let m = motion(seed);
            let moved = Motion {
                fps: m.fps,
                poses: m.poses.iter().map(|p| {
                    let mut q = *p;
                    let turn = Quat::from_rotation_y(yaw);
                    q.local_rotations[0] = turn * p.local_rotations[0];
                    q.root_m = turn * p.root_m + Vec3::new(dx, 0.0, dz);
                    q
                }).collect(),
            };
            for (a, b) in features(&m).iter().zip(features(&moved).iter()) {
                for (k, (x, y)) in a.iter().zip(b.iter()).enumerate() {
                    prop_assert!((x - y).abs() < 2e-4, "feature {k}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn features_do_change_when_the_motion_is_tilted() {
        // The invariance is only about the floor: tilting the world must show.
        let m = motion(0.5);
        let mut tilted = m.clone();
        for p in &mut tilted.poses {
            p.local_rotations[0] = Quat::from_rotation_x(0.3) * p.local_rotations[0];
        }
        let (a, b) = (features(&m), features(&tilted));
        assert!(a[3].iter().zip(b[3].iter()).any(|(x, y)| (x - y).abs() > 1e-2));
    }

    #[test]
    fn hidden_hands_are_zero_and_velocities_restart_after_a_gap() {
        let skeleton = Skeleton::neutral();
        let m = motion(1.0);
        let mut enc = SignalEncoder::new(60.0);
        let frames: Vec<HmdFrame> = m.poses.iter().map(|p| hmd_frame_from_body(&p.world(&skeleton))).collect();
        let first = enc.encode(&frames[0]);
        // First frame: velocities are the identity / zero.
        assert_eq!(&first.features[9..15], &IDENTITY_6D);
        assert_eq!(&first.features[15..18], &[0.0; 3]);
        let second = enc.encode(&frames[1]);
        assert!(second.features[15..18].iter().any(|v| v.abs() > 1e-4), "head moves");
        let hidden = enc.encode(&HmdFrame { left_hand: None, ..frames[2] });
        assert_eq!(hidden.observed, [false, true]);
        for slot in [input::LEFT_HAND, input::LEFT_HAND_IN_HEAD] {
            assert!(
                hidden.features[slot * FEATURES_PER_INPUT..(slot + 1) * FEATURES_PER_INPUT].iter().all(|v| *v == 0.0)
            );
        }
        let back = enc.encode(&frames[3]);
        let left = &back.features[input::LEFT_HAND * FEATURES_PER_INPUT..][..FEATURES_PER_INPUT];
        assert_eq!(&left[9..15], &IDENTITY_6D, "no velocity across a gap");
        assert_eq!(&left[15..18], &[0.0; 3]);
        let right = &back.features[input::RIGHT_HAND * FEATURES_PER_INPUT..][..FEATURES_PER_INPUT];
        assert!(right[15..18].iter().any(|v| v.abs() > 1e-5), "the tracked hand keeps its velocity");
    }

    #[test]
    fn headset_sits_at_the_eyes_and_head_position_is_above_the_heading_origin() {
        let skeleton = Skeleton::neutral();
        let frame = hmd_frame_from_body(&Pose::rest(&skeleton).world(&skeleton));
        let head = skeleton.rest_positions_m()[joint::HEAD];
        assert!(frame.head.position_m.abs_diff_eq(head + EYES_FROM_HEAD_JOINT_M, 1e-6));
        let e = SignalEncoder::new(60.0).encode(&frame);
        assert!((e.features[6] - 0.0).abs() < 1e-6 && (e.features[8] - 0.0).abs() < 1e-6, "head at the heading origin");
        assert!((e.features[7] - frame.head.position_m.y).abs() < 1e-6);
    }

    #[test]
    fn heading_survives_looking_straight_down() {
        let down = Pose6 {
            rotation: Quat::from_rotation_y(0.7) * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
            position_m: Vec3::ZERO,
        };
        let h = heading_frame(&down);
        assert!(h.rotation.dot(Quat::from_rotation_y(0.7)).abs() > 1.0 - 1e-5, "{:?}", h.rotation);
    }
}
