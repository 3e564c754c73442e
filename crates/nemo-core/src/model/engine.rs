//! The two halves every stream has: its signal side (`Stream`: user height, the headset
//! signal's encoder, the skeleton it is posed on) and its network side (`Engine`: weights,
//! kernels, threads, state, buffers), shared by [`super::Session`] and [`super::SessionBatch`].

use std::sync::Arc;

use super::network::{BatchState, Scratch};
use super::session::{HEIGHT_ESTIMATE_FRAMES, MAX_THREADS, SettingError, UserHeight};
use super::shown::ShownBody;
use super::signal::SignalFrame;
use super::{HmdNemo, NetworkOutput, Trace};
use crate::headset::{EncodedFrame, HmdFrame, Pose6, SignalEncoder, checked_frame};
use crate::skeleton::Skeleton;
use crate::tensor::compute::Compute;
use crate::tensor::kernels::Path;
use crate::tensor::team::Team;

/// One stream's signal side: its user's height, the encoder of the headset signal, the
/// skeleton the body is posed on, and what happens to the network's body before it is shown
/// (smoothing, the easing of a returning arm: forgotten with the rest of the stream's past at
/// every restart and reset).
#[derive(Debug, Clone)]
pub(crate) struct Stream {
    pub(crate) height: UserHeight,
    /// User height / neutral height, and the frames seen for the estimate.
    pub(crate) scale: f32,
    pub(crate) estimate_frames: usize,
    pub(crate) neutral: Skeleton,
    pub(crate) skeleton: Skeleton,
    pub(crate) encoder: SignalEncoder,
    /// The last frame whose head could be used, and how many frames since it was held.
    pub(crate) last_good: Option<HmdFrame>,
    pub(crate) held: usize,
    pub(crate) faults: FaultCounts,
    /// Set when `admit` restarted the signal side inside a batch: its network state must follow.
    pub(crate) restart_pending: bool,
    pub(crate) shown: ShownBody,
}

/// Frames a stream holds its last good frame for before it restarts at the next good one
/// (0.5 s at 60 Hz: past that the state describes a body that has moved on).
pub const MAX_HELD_FRAMES: usize = 30;

/// How far the headset may move between two frames before the stream restarts [m]: 1 m in
/// a 60 Hz frame is 60 m/s, no person's head; it is a teleport or a re-centred stage.
pub const MAX_HEAD_STEP_M: f32 = 1.0;

/// What the fault policy has done to a stream so far (`Session::faults`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Frames whose head could not be used: the last good frame was fed instead.
    pub held_frames: u64,
    /// Hand poses that could not be used and counted as untracked.
    pub dropped_hands: u64,
    /// Frames skipped by `Session::step_at` for time not moving forward.
    pub skipped_frames: u64,
    /// Restarts: after a teleport, a long hold, a time gap or a non-finite output.
    pub restarts: u64,
    /// Frames whose network output was not usable (not finite, or beyond 10 km: `is_usable`):
    /// the previous body was kept.
    pub bad_outputs: u64,
}

impl FaultCounts {
    /// Frames whose body is not the network's answer to that frame's own headset data: held
    /// heads, skipped times and unusable outputs.
    pub fn fault_frames(&self) -> u64 {
        self.held_frames + self.skipped_frames + self.bad_outputs
    }

    /// Whether the fault policy has done anything at all.
    pub fn any(&self) -> bool {
        self.fault_frames() + self.dropped_hands + self.restarts > 0
    }
}

impl std::fmt::Display for FaultCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} held frames, {} skipped frames, {} non-finite or out-of-range outputs, {} restarts, {} hands untracked by fault",
            self.held_frames, self.skipped_frames, self.bad_outputs, self.restarts, self.dropped_hands
        )
    }
}

/// What [`Stream::admit`] decided for a frame.
struct Admitted {
    frame: HmdFrame,
    /// Forget the stream's past before encoding it.
    restart: bool,
}

impl Stream {
    pub(crate) fn new() -> Self {
        let skeleton = Skeleton::neutral();
        Self {
            height: UserHeight::Neutral,
            scale: 1.0,
            estimate_frames: 0,
            neutral: skeleton.clone(),
            encoder: SignalEncoder::new(crate::dataset::CANONICAL_FPS),
            skeleton,
            last_good: None,
            held: 0,
            faults: FaultCounts::default(),
            restart_pending: false,
            shown: ShownBody::default(),
        }
    }

    /// The fault policy for one incoming frame (DESIGN.md, "Bad input and faults"): unusable
    /// hands count as untracked; an unusable head holds the last good frame (or, before any,
    /// a neutral standing headset); after more than MAX_HELD_FRAMES held frames, or a head
    /// step over MAX_HEAD_STEP_M, the stream restarts. Good frames pass bit for bit.
    fn admit(&mut self, frame: &HmdFrame) -> Admitted {
        match checked_frame(frame) {
            Ok(good) => {
                let dropped = u64::from(frame.left_hand.is_some() && good.left_hand.is_none())
                    + u64::from(frame.right_hand.is_some() && good.right_hand.is_none());
                self.faults.dropped_hands += dropped;
                let jumped = self
                    .last_good
                    .is_some_and(|p| p.head.position_m.distance(good.head.position_m) > MAX_HEAD_STEP_M * self.scale);
                let restart = jumped || self.held > MAX_HELD_FRAMES;
                self.faults.restarts += u64::from(restart);
                self.held = 0;
                self.last_good = Some(good);
                Admitted { frame: good, restart }
            }
            Err(_) => {
                self.held += 1;
                self.faults.held_frames += 1;
                let standing = || HmdFrame {
                    head: Pose6 {
                        rotation: glam::Quat::IDENTITY,
                        position_m: glam::Vec3::new(0.0, 1.62 * self.scale, 0.0),
                    },
                    left_hand: None,
                    right_hand: None,
                };
                Admitted { frame: self.last_good.unwrap_or_else(standing), restart: false }
            }
        }
    }

    /// One frame through the fault policy and the encoder, as `Session` and `SessionBatch`
    /// both run it: what the network is given, and whether its state must restart first (this
    /// side has restarted already).
    pub(crate) fn signal(&mut self, frame: &HmdFrame) -> SignalFrame {
        let admitted = self.admit(frame);
        if admitted.restart {
            self.restart();
        }
        let (encoded, heading) = self.encode(&admitted.frame);
        SignalFrame { features: encoded.features, observed: encoded.observed, heading, restart: admitted.restart }
    }

    pub(crate) fn set_user_height(&mut self, height: UserHeight) {
        self.height = height;
        self.estimate_frames = 0;
        self.set_scale(match height {
            UserHeight::Given(h) if h.is_finite() && h > 0.5 && h < 2.6 => h / self.neutral.height_m(),
            _ => 1.0,
        });
    }

    pub(crate) fn set_scale(&mut self, scale: f32) {
        self.scale = scale;
        self.skeleton = self.neutral.scaled(scale);
    }

    /// Forget the motion (velocities) but not the user: what a fault restart does.
    pub(crate) fn restart(&mut self) {
        self.encoder.reset();
        self.shown.reset();
    }

    pub(crate) fn reset(&mut self) {
        self.encoder.reset();
        self.shown.reset();
        self.last_good = None;
        self.held = 0;
        if self.height == UserHeight::Estimate {
            self.estimate_frames = 0;
            self.set_scale(1.0);
        }
    }

    /// The frame onto the canonical body, encoded; and the heading frame (scaled back to
    /// the user) to pose the output in.
    fn encode(&mut self, frame: &HmdFrame) -> (EncodedFrame, Pose6) {
        if self.height == UserHeight::Estimate && self.estimate_frames < HEIGHT_ESTIMATE_FRAMES {
            let eyes = self.neutral.rest_positions_m()[crate::skeleton::joint::HEAD].y
                + crate::headset::EYES_FROM_HEAD_JOINT_M.y;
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
        let canonical = HmdFrame {
            head: scaled(frame.head),
            left_hand: frame.left_hand.map(scaled),
            right_hand: frame.right_hand.map(scaled),
        };
        let encoded = self.encoder.encode(&canonical);
        // Back onto the user: positions scale with the body.
        let heading = Pose6 { rotation: encoded.heading.rotation, position_m: encoded.heading.position_m * self.scale };
        (encoded, heading)
    }
}

/// A pool of `threads` threads to run frames in; none for one thread (frames then run on the
/// caller's thread).
pub(crate) fn thread_pool(threads: usize) -> Result<Option<Arc<rayon::ThreadPool>>, rayon::ThreadPoolBuildError> {
    Ok(if threads > 1 { Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build()?)) } else { None })
}

/// The network side of one or many streams: weights, kernels, threads, state, buffers.
#[derive(Debug, Clone)]
pub(crate) struct Engine<'m> {
    pub(crate) model: &'m HmdNemo,
    pub(crate) compute: Compute,
    pub(crate) pool: Option<Arc<rayon::ThreadPool>>,
    /// One stream on several threads: helpers that spin while a frame runs (`team.rs`), in
    /// place of the pool.
    pub(crate) team: Option<Arc<Team>>,
    pub(crate) state: BatchState,
    pub(crate) scratch: Scratch,
    pub(crate) outputs: Vec<NetworkOutput>,
}

impl<'m> Engine<'m> {
    pub(crate) fn new(model: &'m HmdNemo, path: Path, streams: usize) -> Self {
        Self {
            model,
            compute: Compute::serial(path),
            pool: None,
            team: None,
            state: BatchState::new(streams),
            scratch: Scratch::new(streams),
            outputs: vec![NetworkOutput::default(); streams],
        }
    }

    pub(crate) fn set_threads(&mut self, threads: usize) -> Result<(), SettingError> {
        if !(1..=MAX_THREADS).contains(&threads) {
            return Err(SettingError::Threads(threads));
        }
        if self.outputs.len() == 1 && threads > 1 {
            // Helpers beyond the cores this process may use would spin where the frame's own
            // threads need to run (3 threads on 2 cores: 84 ms a frame). The cuts still follow
            // `threads`, so the bits do not depend on the cores; halves no helper is free for
            // run on the thread that made them.
            let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
            let helpers = threads.min(cores) - 1;
            self.team = Some(Arc::new(Team::new(helpers).map_err(|source| SettingError::Team { threads, source })?));
            self.pool = None;
        } else {
            self.pool = thread_pool(threads).map_err(|source| SettingError::Pool { threads, source })?;
            self.team = None;
        }
        self.compute = Compute::new(self.compute.path, threads);
        Ok(())
    }

    pub(crate) fn run(&mut self, features: &[[f32; 90]], observed: &[[bool; 2]], trace: Option<&mut Trace>) {
        let Self { model, compute, pool, team, state, scratch, outputs } = self;
        let go = || model.step_batch(compute, features, observed, state, scratch, outputs, trace);
        match (team, pool) {
            (Some(t), _) => t.run(go),
            (None, Some(p)) => crate::phases::install(p, go),
            (None, None) => go(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// More threads than cores gives a team of one helper fewer than the cores (more would
    /// spin where the frame's own threads must run: 3 threads on 2 cores took 84 ms a frame),
    /// while the products are still cut for the threads asked for (the same bits).
    #[test]
    fn a_stream_never_has_more_helpers_than_cores() {
        let model = HmdNemo::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/nemo.pt"))
            .unwrap_or_else(|e| panic!("{e}"));
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
        for threads in [2, 3, 8, MAX_THREADS] {
            let mut engine = Engine::new(&model, Path::detect(), 1);
            engine.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
            let helpers = engine.team.as_ref().map(|t| t.helpers());
            assert_eq!(helpers, Some(threads.min(cores) - 1), "{threads} threads on {cores} cores");
            assert_eq!(engine.compute.threads, threads);
            assert!(engine.pool.is_none());
        }
    }
}
