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
            let now = (frame.head.rotation.conjugate() * hand.rotation, frame.head.inverse_transform_point(hand.position_m));
            let velocity = self.previous_head_space[k].map(|(r0, p0)| ((r0.conjugate() * now.0).normalize(), (now.1 - p0) * self.fps));
            write_input(&mut features[slot(input::LEFT_HAND_IN_HEAD + k)], now.0, now.1, velocity);
            current_head_space[k] = Some(now);
        }
        self.previous_world = current_world;
        self.previous_head_space = current_head_space;
        EncodedFrame { features, observed: [frame.left_hand.is_some(), frame.right_hand.is_some()], heading }
    }
}
