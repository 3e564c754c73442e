//! The streaming API for engines: `HmdNemo::load(path)`, `Session::new(&model)`,
//! `session.step(&HmdFrame) -> &BodyPose`, `reset()`. A session owns its state and buffers
//! (allocated once), borrows the weights, and is `Send`.

use glam::{Quat, Vec3};

use std::sync::Arc;

use super::network::{BatchState, Scratch};
use super::{HmdNemo, NetworkOutput, OUTPUT, Trace};
use crate::fk::forward_kinematics;
use crate::headset::{HmdFrame, Pose6, SignalEncoder};
use crate::rotation::{Rot6d, rot6d_to_quat};
use crate::skeleton::{JOINT_COUNT, Skeleton};
use crate::headset::EncodedFrame;
use crate::tensor::compute::Compute;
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

/// One stream's signal side: its user's height, the encoder of the headset signal, and the
/// skeleton the body is posed on.
#[derive(Debug, Clone)]
struct Stream {
    height: UserHeight,
    /// User height / neutral height, and the frames seen for the estimate.
    scale: f32,
    estimate_frames: usize,
    neutral: Skeleton,
    skeleton: Skeleton,
    encoder: SignalEncoder,
    pose: BodyPose,
}

impl Stream {
    fn new() -> Self {
        let skeleton = Skeleton::neutral();
        let rest = crate::motion::Pose::rest(&skeleton);
        Self {
            height: UserHeight::Neutral,
            scale: 1.0,
            estimate_frames: 0,
            neutral: skeleton.clone(),
            encoder: SignalEncoder::new(crate::dataset::CANONICAL_FPS),
            pose: BodyPose {
                local_rotations: rest.local_rotations,
                root_m: rest.root_m,
                joints_m: skeleton.rest_positions_m(),
                hand_forecasts: [Pose6 { rotation: Quat::IDENTITY, position_m: Vec3::ZERO }; 2],
            },
            skeleton,
        }
    }

    fn set_user_height(&mut self, height: UserHeight) {
        self.height = height;
        self.estimate_frames = 0;
        self.set_scale(match height {
            UserHeight::Given(h) if h.is_finite() && h > 0.5 && h < 2.6 => h / self.neutral.height_m(),
            _ => 1.0,
        });
    }

    fn set_scale(&mut self, scale: f32) {
        self.scale = scale;
        self.skeleton = self.neutral.scaled(scale);
    }

    fn reset(&mut self) {
        self.encoder.reset();
        if self.height == UserHeight::Estimate {
            self.estimate_frames = 0;
            self.set_scale(1.0);
        }
    }

    /// The frame onto the canonical body, encoded; and the heading frame (scaled back to
    /// the user) to pose the output in.
    fn encode(&mut self, frame: &HmdFrame) -> (EncodedFrame, Pose6) {
        if self.height == UserHeight::Estimate && self.estimate_frames < HEIGHT_ESTIMATE_FRAMES {
            let eyes = self.neutral.rest_positions_m()[crate::skeleton::joint::HEAD].y + crate::headset::EYES_FROM_HEAD_JOINT_M.y;
            let height = frame.head.position_m.y / (eyes / self.neutral.height_m());
            let scale = (height / self.neutral.height_m()).clamp(0.6, 1.4);
            if self.estimate_frames == 0 || scale > self.scale {
                self.set_scale(scale);
            }
            self.estimate_frames += 1;
        }
        // The signal onto the canonical body: positions scale about the stage origin (the
        // heading frame removes where on the floor the user stands; height is from the floor).
        let inv = 1.0 / self.scale;
        let scaled = |p: Pose6| Pose6 { rotation: p.rotation, position_m: p.position_m * inv };
        let canonical = HmdFrame { head: scaled(frame.head), left_hand: frame.left_hand.map(scaled), right_hand: frame.right_hand.map(scaled) };
        let encoded = self.encoder.encode(&canonical);
        // Back onto the user: positions scale with the body.
        let heading = Pose6 { rotation: encoded.heading.rotation, position_m: encoded.heading.position_m * self.scale };
        (encoded, heading)
    }
}

/// The network side of one or many streams: weights, kernels, threads, state, buffers.
#[derive(Debug, Clone)]
struct Engine<'m> {
    model: &'m HmdNemo,
    compute: Compute,
    pool: Option<Arc<rayon::ThreadPool>>,
    state: BatchState,
    scratch: Scratch,
    outputs: Vec<NetworkOutput>,
}

impl<'m> Engine<'m> {
    fn new(model: &'m HmdNemo, path: Path, streams: usize) -> Self {
        Self {
            model,
            compute: Compute::serial(path),
            pool: None,
            state: BatchState::new(streams),
            scratch: Scratch::new(streams),
            outputs: vec![NetworkOutput::default(); streams],
        }
    }

    fn set_threads(&mut self, threads: usize) -> Result<(), rayon::ThreadPoolBuildError> {
        let threads = threads.max(1);
        self.pool = if threads == 1 { None } else { Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build()?)) };
        self.compute = Compute::new(self.compute.path, threads);
        Ok(())
    }

    fn run(&mut self, features: &[[f32; 90]], observed: &[[bool; 2]], trace: Option<&mut Trace>) {
        let Self { model, compute, pool, state, scratch, outputs } = self;
        let go = || model.step_batch(compute, features, observed, state, scratch, outputs, trace);
        match pool {
            Some(p) => p.install(go),
            None => go(),
        }
    }
}

/// One avatar's stream.
#[derive(Debug, Clone)]
pub struct Session<'m> {
    engine: Engine<'m>,
    stream: Stream,
}

impl<'m> Session<'m> {
    pub fn new(model: &'m HmdNemo) -> Self {
        Self::with_path(model, Path::detect())
    }

    /// A session on a given kernel path (tests compare paths; engines use `new`).
    pub fn with_path(model: &'m HmdNemo, path: Path) -> Self {
        Self { engine: Engine::new(model, path, 1), stream: Stream::new() }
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
        self.stream.pose = body_pose_from_output(&self.engine.outputs[0], &heading, &self.stream.skeleton, self.stream.scale);
        &self.stream.pose
    }

    /// One frame from already-encoded features (what `nemo prepare` writes), with its
    /// intermediates when `trace` is given: the parity tests' entry point.
    pub fn step_features(&mut self, features: &[f32; 90], observed: [bool; 2], trace: Option<&mut Trace>) -> &NetworkOutput {
        self.engine.run(std::slice::from_ref(features), &[observed], trace);
        &self.engine.outputs[0]
    }
}

/// A frame count that does not match the batch.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("a batch of {streams} streams was given {given} frames")]
pub struct BatchSizeError {
    pub streams: usize,
    pub given: usize,
}

/// Streams per thread from which a batch splits by streams (each thread steps its own
/// contiguous share, with no synchronisation inside the frame) rather than per product.
const STREAMS_PER_THREAD_TO_SPLIT: usize = 4;

/// Many avatars stepped together (a crowd in a game): one frame of every stream per call.
/// Each weight row is read once for all of them, so throughput grows with the batch; each
/// stream's result is bit for bit what its own [`Session`] would give.
#[derive(Debug, Clone)]
pub struct SessionBatch<'m> {
    model: &'m HmdNemo,
    path: Path,
    /// Contiguous shares of the streams, one per thread when the batch is split by streams
    /// (`pool` runs them side by side), else one engine that splits each product.
    parts: Vec<Engine<'m>>,
    pool: Option<Arc<rayon::ThreadPool>>,
    streams: Vec<Stream>,
    encoded: Vec<[f32; 90]>,
    observed: Vec<[bool; 2]>,
    headings: Vec<Pose6>,
    outputs: Vec<NetworkOutput>,
    poses: Vec<BodyPose>,
}

impl<'m> SessionBatch<'m> {
    pub fn new(model: &'m HmdNemo, streams: usize) -> Self {
        Self::with_path(model, Path::detect(), streams)
    }

    pub fn with_path(model: &'m HmdNemo, path: Path, streams: usize) -> Self {
        let stream = Stream::new();
        Self {
            model,
            path,
            parts: vec![Engine::new(model, path, streams)],
            pool: None,
            poses: vec![stream.pose; streams],
            streams: vec![stream; streams],
            encoded: vec![[0.0; 90]; streams],
            observed: vec![[false; 2]; streams],
            headings: vec![Pose6 { rotation: Quat::IDENTITY, position_m: Vec3::ZERO }; streams],
            outputs: vec![NetworkOutput::default(); streams],
        }
    }

    pub fn len(&self) -> usize {
        self.streams.len()
    }

    pub fn is_empty(&self) -> bool {
        self.streams.is_empty()
    }

    /// Use `threads` threads: with at least 4 streams per thread each thread steps its own
    /// share of the streams; otherwise each product is split. Either way the same bits.
    /// Streams keep their state across the change only when the split stays the same, so call
    /// this before the first frame.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), rayon::ThreadPoolBuildError> {
        let threads = threads.max(1);
        let n = self.streams.len();
        if threads > 1 && n >= STREAMS_PER_THREAD_TO_SPLIT * threads {
            let chunk = n.div_ceil(threads);
            self.parts = (0..n).step_by(chunk).map(|start| Engine::new(self.model, self.path, chunk.min(n - start))).collect();
            self.pool = Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build()?));
        } else {
            let mut engine = Engine::new(self.model, self.path, n);
            engine.set_threads(threads)?;
            self.parts = vec![engine];
            self.pool = None;
        }
        Ok(())
    }

    /// Stream `i`'s user height (`i` out of range: nothing happens).
    pub fn set_user_height(&mut self, i: usize, height: UserHeight) {
        if let Some(s) = self.streams.get_mut(i) {
            s.set_user_height(height);
        }
    }

    /// Start stream `i` over (`i` out of range: nothing happens).
    pub fn reset(&mut self, i: usize) {
        if let Some(s) = self.streams.get_mut(i) {
            s.reset();
            let mut first = 0;
            for part in &mut self.parts {
                let len = part.state.streams();
                if i < first + len {
                    part.state.reset(i - first);
                    break;
                }
                first += len;
            }
        }
    }

    /// One 60 Hz frame of every stream, `frames[i]` for stream i → every body.
    pub fn step(&mut self, frames: &[HmdFrame]) -> Result<&[BodyPose], BatchSizeError> {
        self.check(frames.len())?;
        for (i, (stream, frame)) in self.streams.iter_mut().zip(frames).enumerate() {
            let (encoded, heading) = stream.encode(frame);
            self.encoded[i] = encoded.features;
            self.observed[i] = encoded.observed;
            self.headings[i] = heading;
        }
        let (encoded, observed) = (std::mem::take(&mut self.encoded), std::mem::take(&mut self.observed));
        self.run(&encoded, &observed);
        (self.encoded, self.observed) = (encoded, observed);
        for (i, stream) in self.streams.iter_mut().enumerate() {
            stream.pose = body_pose_from_output(&self.outputs[i], &self.headings[i], &stream.skeleton, stream.scale);
            self.poses[i] = stream.pose;
        }
        Ok(&self.poses)
    }

    /// Already-encoded features of every stream → the network's outputs.
    pub fn step_features(&mut self, features: &[[f32; 90]], observed: &[[bool; 2]]) -> Result<&[NetworkOutput], BatchSizeError> {
        self.check(features.len())?;
        self.check(observed.len())?;
        self.run(features, observed);
        Ok(&self.outputs)
    }

    fn run(&mut self, features: &[[f32; 90]], observed: &[[bool; 2]]) {
        let chunk = self.parts.first().map_or(1, |p| p.state.streams().max(1));
        match &self.pool {
            Some(pool) => {
                use rayon::prelude::*;
                let parts = &mut self.parts;
                pool.install(|| parts.par_iter_mut().zip(features.par_chunks(chunk).zip(observed.par_chunks(chunk))).for_each(|(p, (f, o))| p.run(f, o, None)));
            }
            None => {
                for (p, (f, o)) in self.parts.iter_mut().zip(features.chunks(chunk).zip(observed.chunks(chunk))) {
                    p.run(f, o, None);
                }
            }
        }
        for (out, part) in self.outputs.chunks_mut(chunk).zip(&self.parts) {
            out.clone_from_slice(&part.outputs);
        }
    }

    fn check(&self, given: usize) -> Result<(), BatchSizeError> {
        if given == self.streams.len() { Ok(()) } else { Err(BatchSizeError { streams: self.streams.len(), given }) }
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
        Pose6 { rotation: (e.rotation * rot6d_to_quat(&r)).normalize(), position_m: e.rotation * (Vec3::new(f[6], f[7], f[8]) * scale) + e.position_m }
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
