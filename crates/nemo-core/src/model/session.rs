//! The streaming API for engines: `HmdNemo::load(path)`, `Session::new(&model)`,
//! `session.step(&HmdFrame) -> &BodyPose`, `reset()`. A session owns its state and buffers
//! (allocated once), borrows the weights, and is `Send`.

use glam::{Quat, Vec3};

use super::network::{NetworkState, Scratch};
use super::{HmdNemo, NetworkOutput, Trace, FORECAST, OUTPUT};
use crate::fk::forward_kinematics;
use crate::headset::{HmdFrame, Pose6, SignalEncoder};
use crate::rotation::{Rot6d, rot6d_to_quat};
use crate::skeleton::{JOINT_COUNT, Skeleton};
use crate::tensor::kernels::Path;

/// The body for one frame, in the stage (world) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPose {
    /// NeMo-22 local rotations; the pelvis's is its world orientation.
    pub local_rotations: [Quat; JOINT_COUNT],
    /// Pelvis world position [m].
    pub root_m: Vec3,
    /// World joint positions [m] (FK on the session's skeleton).
    pub joints_m: [Vec3; JOINT_COUNT],
    /// Each hand's wrist forecast for the next frame (world), what stands in while it is hidden.
    pub hand_forecasts: [Pose6; 2],
}

/// One avatar's stream.
#[derive(Debug, Clone)]
pub struct Session<'m> {
    model: &'m HmdNemo,
    path: Path,
    skeleton: Skeleton,
    encoder: SignalEncoder,
    state: NetworkState,
    scratch: Scratch,
    output: NetworkOutput,
    pose: BodyPose,
}

impl<'m> Session<'m> {
    pub fn new(model: &'m HmdNemo) -> Self {
        Self::with_path(model, Path::detect())
    }

    /// A session on a given kernel path (tests compare paths; engines use `new`).
    pub fn with_path(model: &'m HmdNemo, path: Path) -> Self {
        let skeleton = Skeleton::neutral();
        let rest = crate::motion::Pose::rest(&skeleton);
        Self {
            model,
            path,
            encoder: SignalEncoder::new(crate::dataset::CANONICAL_FPS),
            state: HmdNemo::initial_state(),
            scratch: Scratch::new(),
            output: NetworkOutput { pose: [0.0; OUTPUT], forecast: [[0.0; FORECAST]; 2] },
            pose: BodyPose {
                local_rotations: rest.local_rotations,
                root_m: rest.root_m,
                joints_m: skeleton.rest_positions_m(),
                hand_forecasts: [Pose6 { rotation: Quat::IDENTITY, position_m: Vec3::ZERO }; 2],
            },
            skeleton,
        }
    }

    /// Start a new stream (a new user, a teleport): forget the past.
    pub fn reset(&mut self) {
        self.encoder.reset();
        self.state = HmdNemo::initial_state();
    }

    /// One 60 Hz frame of headset data → the body.
    pub fn step(&mut self, frame: &HmdFrame) -> &BodyPose {
        let encoded = self.encoder.encode(frame);
        self.model.step(self.path, &encoded.features, encoded.observed, &mut self.state, &mut self.scratch, &mut self.output, None);
        self.pose = body_pose_from_output(&self.output, &encoded.heading, &self.skeleton);
        &self.pose
    }

    /// One frame from already-encoded features (what `nemo prepare` writes), with its
    /// intermediates when `trace` is given: the parity tests' entry point.
    pub fn step_features(&mut self, features: &[f32; 90], observed: [bool; 2], trace: Option<&mut Trace>) -> &NetworkOutput {
        self.model.step(self.path, features, observed, &mut self.state, &mut self.scratch, &mut self.output, trace);
        &self.output
    }
}

/// Network outputs (in the frame's heading frame) → the body in the world.
pub fn body_pose_from_output(out: &NetworkOutput, heading: &Pose6, skeleton: &Skeleton) -> BodyPose {
    let e = heading;
    let mut local_rotations = [Quat::IDENTITY; JOINT_COUNT];
    for (j, q) in local_rotations.iter_mut().enumerate() {
        let r: Rot6d = std::array::from_fn(|k| out.pose[j * 6 + k]);
        *q = rot6d_to_quat(&r);
    }
    local_rotations[0] = (e.rotation * local_rotations[0]).normalize();
    let root_h = Vec3::new(out.pose[OUTPUT - 3], out.pose[OUTPUT - 2], out.pose[OUTPUT - 1]);
    let root_m = e.rotation * root_h + e.position_m;
    let world = forward_kinematics(skeleton, &local_rotations, root_m);
    let hand_forecasts = std::array::from_fn(|k| {
        let f = &out.forecast[k];
        let r: Rot6d = std::array::from_fn(|i| f[i]);
        Pose6 { rotation: (e.rotation * rot6d_to_quat(&r)).normalize(), position_m: e.rotation * Vec3::new(f[6], f[7], f[8]) + e.position_m }
    });
    BodyPose { local_rotations, root_m, joints_m: world.map(|j| j.position_m), hand_forecasts }
}
