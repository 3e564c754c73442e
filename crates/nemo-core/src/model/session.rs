//! The streaming API for engines: `HmdNemo::load(path)`, `Session::new(&model)`,
//! `session.step(&HmdFrame) -> &BodyPose`, `reset()`. A session owns its state and buffers
//! (allocated once), borrows the weights, and is `Send`.

use glam::{Quat, Vec3};

use super::engine::{Engine, FaultCounts};
use super::reentry::{MAX_REENTRY_EASING_FRAMES, ReentryEasing};
use super::shown::ShownBody;
use super::signal::{SessionSignal, SignalFrame};
use super::smoothing::OutputSmoothing;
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

/// The user heights `UserHeight::Given` accepts [m], exclusive: a small child to beyond the
/// tallest person measured. Outside it the number is a unit or input error.
pub const USER_HEIGHT_RANGE_M: (f32, f32) = (0.5, 2.6);

/// The most threads a session or batch accepts (its own helpers or pool per session).
pub const MAX_THREADS: usize = 256;

/// The longest time between two frames `Session::step_at` carries the stream across [s];
/// after a longer gap it restarts (the same bound as resampling's, `log::MAX_INTERPOLATED_GAP_S`).
pub const MAX_STREAM_GAP_S: f64 = crate::log::MAX_INTERPOLATED_GAP_S;

/// A setting out of its range: refused, never replaced by a default.
#[derive(Debug, thiserror::Error)]
pub enum SettingError {
    #[error("user height {0} m: must be between {lo} and {hi} m", lo = USER_HEIGHT_RANGE_M.0, hi = USER_HEIGHT_RANGE_M.1)]
    UserHeight(f32),
    #[error("{0} threads: must be from 1 to {MAX_THREADS}")]
    Threads(usize),
    #[error("cannot start a pool of {threads} threads: {source}")]
    Pool { threads: usize, source: rayon::ThreadPoolBuildError },
    #[error("cannot start {threads} threads for one stream: {source}")]
    Team { threads: usize, source: std::io::Error },
    #[error("re-entry easing over {0} frames: must be from 0 (off) to {MAX_REENTRY_EASING_FRAMES}")]
    ReentryEasing(u32),
    #[error("output smoothing at strength {0}: must be from 0 (off) to 1")]
    OutputSmoothing(f32),
    #[error("stream {index} of a batch of {streams}")]
    Stream { index: usize, streams: usize },
    #[error(transparent)]
    Resample(#[from] crate::log::ResampleError),
}

impl UserHeight {
    /// The height if it is in range (`Estimate` and `Neutral` always are).
    pub fn checked(self) -> Result<Self, SettingError> {
        match self {
            Self::Given(h) if !(h > USER_HEIGHT_RANGE_M.0 && h < USER_HEIGHT_RANGE_M.1) => {
                Err(SettingError::UserHeight(h))
            }
            other => Ok(other),
        }
    }
}

/// One avatar's stream: its signal side ([`SessionSignal`]: the fault and time policies,
/// the encoder, the easing of an arm whose hand comes back into view) and the network.
#[derive(Debug, Clone)]
pub struct Session<'m> {
    engine: Engine<'m>,
    signal: SessionSignal,
    pose: BodyPose,
}

impl<'m> Session<'m> {
    pub fn new(model: &'m HmdNemo) -> Self {
        Self::with_path(model, Path::detect())
    }

    /// A session on a given kernel path (tests compare paths; engines use `new`).
    pub fn with_path(model: &'m HmdNemo, path: Path) -> Self {
        let signal = SessionSignal::new();
        Self { engine: Engine::new(model, path, 1), pose: rest_pose(signal.skeleton()), signal }
    }

    /// How an arm is eased onto the network's output after its hand comes back into view
    /// (`ReentryEasing::default()`, over [`super::REENTRY_EASING_FRAMES`] frames, unless set;
    /// `ReentryEasing::OFF`: the network's body as it is, what a refinement that eases the arm
    /// itself wants). A return under way is forgotten.
    pub fn set_reentry_easing(&mut self, easing: ReentryEasing) {
        self.signal.stream.shown.easing = easing;
    }

    /// How the network's body is smoothed frame to frame before it is shown
    /// (`OutputSmoothing::default()`, at [`super::OUTPUT_SMOOTHING_STRENGTH`], unless set;
    /// `OutputSmoothing::OFF`: the network's body as it is, what a refinement wants). The
    /// bodies it remembers are forgotten.
    pub fn set_output_smoothing(&mut self, smoothing: OutputSmoothing) {
        self.signal.stream.shown.smoothing = smoothing;
    }

    /// Both at once: [`ShownBody::NETWORK`] shows the network's body as it is.
    pub fn set_shown_body(&mut self, shown: ShownBody) {
        self.signal.stream.shown = shown;
    }

    /// Split each frame's products over `threads` threads: the caller's and `threads − 1`
    /// helpers of the session's own, which spin while a frame runs and sleep between frames
    /// ([`Team`](crate::tensor::team::Team)); 1, the default, runs on the caller's thread
    /// alone. Results are the same bits at any count. 0 or more than [`MAX_THREADS`] is an
    /// error.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), SettingError> {
        self.engine.set_threads(threads)
    }

    /// Set the user's height (takes effect at once; `reset` keeps it). A given height outside
    /// [`USER_HEIGHT_RANGE_M`] is an error and changes nothing.
    pub fn set_user_height(&mut self, height: UserHeight) -> Result<(), SettingError> {
        self.signal.set_user_height(height)
    }

    /// What the fault policy has done so far (held frames, dropped hands, skips, restarts).
    pub fn faults(&self) -> FaultCounts {
        self.signal.faults()
    }

    /// The scale in use: user height / 1.745 m.
    pub fn user_scale(&self) -> f32 {
        self.signal.user_scale()
    }

    /// The skeleton the body is posed on (NeMo-22 scaled to the user): what a refinement of
    /// the body onto the headset must run its forward kinematics on.
    pub fn skeleton(&self) -> &Skeleton {
        self.signal.skeleton()
    }

    /// The body of the last step (the rest pose before the first).
    pub fn pose(&self) -> &BodyPose {
        &self.pose
    }

    /// Start a new stream (a new user, a teleport): forget the past.
    pub fn reset(&mut self) {
        self.signal.reset();
        self.engine.state.reset(0);
    }

    /// One 60 Hz frame of headset data → the body. Faults follow a fixed policy (DESIGN.md,
    /// "Bad input and faults"), and the body is never NaN: a hand with NaN, infinity, a
    /// far-from-unit quaternion or a position beyond 10 km counts as untracked; such a head
    /// holds the last good frame (restarting after 0.5 s of them); a head step over 1 m
    /// restarts the stream; an output that is not finite or lies beyond 10 km keeps the previous body and
    /// restarts.
    /// Good frames give exactly the bits they always did.
    pub fn step(&mut self, frame: &HmdFrame) -> &BodyPose {
        let signal = self.signal.step(frame);
        self.run(&signal)
    }

    /// One frame recorded at `time_s` (any clock, seconds): `step` with the time faults
    /// handled too. A time that is not finite or not after the previous frame's (an
    /// out-of-order or repeated packet) is skipped — the body stays as it was; a gap longer
    /// than [`MAX_STREAM_GAP_S`] restarts the stream first. Frames should still come at about
    /// 60 Hz (the network's rate; resample slower or faster sources).
    pub fn step_at(&mut self, time_s: f64, frame: &HmdFrame) -> &BodyPose {
        match self.signal.step_at(time_s, frame) {
            Some(signal) => self.run(&signal),
            None => &self.pose,
        }
    }

    /// The network on one admitted frame.
    fn run(&mut self, signal: &SignalFrame) -> &BodyPose {
        if signal.restart {
            self.engine.state.reset(0);
        }
        self.engine.run(&[signal.features], &[signal.observed], None);
        let stream = &mut self.signal.stream;
        let pose = body_pose_from_output(&self.engine.outputs[0], &signal.heading, &stream.skeleton, stream.scale);
        if is_usable(&pose) {
            self.pose = stream.shown.apply(signal.observed, &self.pose, pose, &stream.skeleton);
        } else {
            self.signal.restart_after_bad_output();
            self.engine.state.reset(0);
        }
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

/// Whether a body is one a session may return: every number finite and every joint and hand
/// forecast within [`crate::headset::MAX_POSE_DISTANCE_M`] of the stage origin, the bound the
/// headset's own poses are held to (weights that overflow give finite nonsense first).
pub fn is_usable(pose: &BodyPose) -> bool {
    let near = |p: Vec3| p.abs().max_element() <= crate::headset::MAX_POSE_DISTANCE_M;
    is_finite(pose)
        && near(pose.root_m)
        && pose.joints_m.iter().all(|&p| near(p))
        && pose.hand_forecasts.iter().all(|h| near(h.position_m))
}

/// Whether every number of a body is finite (what `step` guarantees it returns).
pub fn is_finite(pose: &BodyPose) -> bool {
    pose.root_m.is_finite()
        && pose.local_rotations.iter().all(|q| q.is_finite())
        && pose.joints_m.iter().all(|p| p.is_finite())
        && pose.hand_forecasts.iter().all(|h| h.rotation.is_finite() && h.position_m.is_finite())
}

/// The body standing at rest on `skeleton` (what a stream shows before its first frame).
pub fn rest_pose(skeleton: &Skeleton) -> BodyPose {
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
/// 60 Hz first; each frame stepped at its time, so a gap the resampling left restarts).
pub fn run_log(
    model: &HmdNemo,
    log: &crate::log::TrackingLog,
    height: UserHeight,
) -> Result<Vec<BodyPose>, SettingError> {
    let log = crate::log::resample(log, f64::from(crate::dataset::CANONICAL_FPS))?;
    let mut session = Session::new(model);
    session.set_user_height(height)?;
    Ok(log.frames.iter().map(|f| *session.step_at(f.time_s, &f.hmd)).collect())
}
