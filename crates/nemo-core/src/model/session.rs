//! The streaming API for engines: `HmdNemo::load(path)`, `Session::new(&model)`,
//! `session.step(&HmdFrame) -> &BodyPose`, `reset()`. A session owns its state and buffers
//! (allocated once), borrows the weights, and is `Send`.

use glam::{Quat, Vec3};

use super::engine::{Engine, Stream};
use super::{HmdNemo, NetworkOutput, OUTPUT, Trace};
use crate::fk::forward_kinematics;
use crate::headset::{HmdFrame, Pose6};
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

/// How tall the user is: the signal is scaled onto NeMo-22's 1.745 m body and the body back
/// onto the user, so short and tall users both get a body that reaches their hands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UserHeight {
    /// The user's standing height [m].
    Given(f32),
    /// From the highest headset position over the stream's first second (people start
    /// standing): height = headset height / (NeMo-22's eye height / stature).
    Estimate,
    /// The canonical body as it is (1.745 m).
    Neutral,
}

/// Frames over which `UserHeight::Estimate` looks for the standing headset height.
pub const HEIGHT_ESTIMATE_FRAMES: usize = 60;

/// One avatar's stream.
#[derive(Debug, Clone)]
pub struct Session<'m> {
    engine: Engine<'m>,
    stream: Stream,
    pose: BodyPose,
}

impl<'m> Session<'m> {
    pub fn new(model: &'m HmdNemo) -> Self {
        Self::with_path(model, Path::detect())
    }

    /// A session on a given kernel path (tests compare paths; engines use `new`).
    pub fn with_path(model: &'m HmdNemo, path: Path) -> Self {
        let stream = Stream::new();
        Self { engine: Engine::new(model, path, 1), pose: rest_pose(&stream.skeleton), stream }
    }

    /// Split each frame's products over `threads` threads (a pool of its own; 1, the
    /// default, runs on the caller's thread). Results are the same bits at any count.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), rayon::ThreadPoolBuildError> {
        self.engine.set_threads(threads)
    }

    /// Set the user's height (takes effect at once; `reset` keeps it).
    pub fn set_user_height(&mut self, height: UserHeight) {
        self.stream.set_user_height(height);
    }

    /// The scale in use: user height / 1.745 m.
    pub fn user_scale(&self) -> f32 {
        self.stream.scale
    }

    /// Start a new stream (a new user, a teleport): forget the past.
    pub fn reset(&mut self) {
        self.stream.reset();
        self.engine.state.reset(0);
    }

    /// One 60 Hz frame of headset data → the body.
    pub fn step(&mut self, frame: &HmdFrame) -> &BodyPose {
        let (encoded, heading) = self.stream.encode(frame);
        self.engine.run(&[encoded.features], &[encoded.observed], None);
        self.pose = body_pose_from_output(&self.engine.outputs[0], &heading, &self.stream.skeleton, self.stream.scale);
        &self.pose
    }

    /// One frame from already-encoded features (what `nemo prepare` writes), with its
    /// intermediates when `trace` is given: the parity tests' entry point.
    pub fn step_features(
        &mut self,
        features: &[f32; 90],
        observed: [bool; 2],
        trace: Option<&mut Trace>,
    ) -> &NetworkOutput {
        self.engine.run(std::slice::from_ref(features), &[observed], trace);
        &self.engine.outputs[0]
    }
}

/// The body standing at rest on `skeleton` (what a stream shows before its first frame).
pub(crate) fn rest_pose(skeleton: &Skeleton) -> BodyPose {
    let rest = crate::motion::Pose::rest(skeleton);
    BodyPose {
        local_rotations: rest.local_rotations,
        root_m: rest.root_m,
        joints_m: skeleton.rest_positions_m(),
        hand_forecasts: [Pose6 { rotation: Quat::IDENTITY, position_m: Vec3::ZERO }; 2],
    }
}

/// Network outputs (in the frame's heading frame, on the canonical body) → the body in the
/// world, with the network's positions scaled by `scale` onto `skeleton` (1 for the
/// canonical body).
pub fn body_pose_from_output(out: &NetworkOutput, heading: &Pose6, skeleton: &Skeleton, scale: f32) -> BodyPose {
    let e = heading;
    let mut local_rotations = [Quat::IDENTITY; JOINT_COUNT];
    for (j, q) in local_rotations.iter_mut().enumerate() {
        let r: Rot6d = std::array::from_fn(|k| out.pose[j * 6 + k]);
        *q = rot6d_to_quat(&r);
    }
    local_rotations[0] = (e.rotation * local_rotations[0]).normalize();
    let root_h = Vec3::new(out.pose[OUTPUT - 3], out.pose[OUTPUT - 2], out.pose[OUTPUT - 1]) * scale;
    let root_m = e.rotation * root_h + e.position_m;
    let world = forward_kinematics(skeleton, &local_rotations, root_m);
    let hand_forecasts = std::array::from_fn(|k| {
        let f = &out.forecast[k];
        let r: Rot6d = std::array::from_fn(|i| f[i]);
        Pose6 {
            rotation: (e.rotation * rot6d_to_quat(&r)).normalize(),
            position_m: e.rotation * (Vec3::new(f[6], f[7], f[8]) * scale) + e.position_m,
        }
    });
    BodyPose { local_rotations, root_m, joints_m: world.map(|j| j.position_m), hand_forecasts }
}

/// A whole log through one session, offline: the body at every frame (the log resampled to
/// 60 Hz first).
pub fn run_log(model: &HmdNemo, log: &crate::log::TrackingLog, height: UserHeight) -> Vec<BodyPose> {
    let log = crate::log::resample(log, f64::from(crate::dataset::CANONICAL_FPS));
    let mut session = Session::new(model);
    session.set_user_height(height);
    log.frames.iter().map(|f| *session.step(&f.hmd)).collect()
}
