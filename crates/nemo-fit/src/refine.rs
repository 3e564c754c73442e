//! Online refinement: after the network, each frame's upper body and root are fitted onto what
//! the headset observed with L-BFGS (history 10, learning rate 1, strong-Wolfe line search:
//! the paper's settings), warm-started from the previous frame's correction, on a small fixed
//! iteration budget.
//!
//! [`Refiner`] is the per-stream state an engine can drive itself (any source of bodies);
//! [`RefinedSession`] wraps a [`Session`] and refines every step. Everything here is serial
//! per stream and uses no thread pool, so results are the same bits at any thread count.

use std::time::Instant;

use glam::DVec3;
use nemo_core::headset::{EYES_FROM_HEAD_JOINT_M, HmdFrame, Pose6, checked_pose};
use nemo_core::model::{
    BodyPose, HmdNemo, OutputSmoothing, ReentryEasing, Session, SessionBatch, ShownBody, is_finite, rest_pose,
};
use nemo_core::skeleton::{JOINT_COUNT, Skeleton};

use crate::energy::kinematics::{PARAMETER_COUNT, PosedBody, Prediction};
use crate::energy::{ARM_JOINTS, EnergyWeights, FittingEnergy, HandLoss, Targets};
use crate::lbfgs::{Lbfgs, LbfgsConfig};
use crate::robust::ScaledBarron;
use crate::termination::Termination;

/// Which data term a tracked hand gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitMode {
    /// No refinement: the network's body as it is.
    None,
    /// L2 on every tracked hand (the paper's choice with motion controllers).
    L2,
    /// The paper's robust energy on every tracked hand (its choice with hand tracking).
    Robust,
    /// L2 while the stream looks like motion controllers; once a hand has dropped out (hand
    /// tracking: controllers are always tracked), a hand that comes back is pulled onto a target
    /// that glides from the wrist's course onto the observation (`FitSettings::settle_frames`),
    /// with the paper's robust shape at `settled_scale_m` (DESIGN.md, "Settling"). The head is
    /// always observed and always gets L2.
    #[default]
    Auto,
}

impl std::str::FromStr for FitMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Self::None),
            "l2" => Ok(Self::L2),
            "robust" => Ok(Self::Robust),
            "auto" => Ok(Self::Auto),
            other => Err(format!("unknown fit mode {other:?}: expected none, l2, robust or auto")),
        }
    }
}

impl std::fmt::Display for FitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::None => "none",
            Self::L2 => "l2",
            Self::Robust => "robust",
            Self::Auto => "auto",
        })
    }
}

/// The refinement's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    pub mode: FitMode,
    pub weights: EnergyWeights,
    pub robust: ScaledBarron<f64>,
    /// L-BFGS iterations per frame (the per-frame budget).
    pub iterations_per_frame: usize,
    /// Frames over which a hand that comes back into view eases its arm from where it was
    /// heading onto the new observation (0: no easing).
    pub reentry_frames: usize,
    /// The arm anchor's weight on the re-entry frame [m⁻²]; it falls linearly to zero.
    pub reentry_weight: f64,
    /// `Auto` with hand tracking: the time constant [frames] with which a returned hand's
    /// target glides from where the refined wrist was heading onto the observation (the gap
    /// shrinks by e^(−1/τ) a frame; 0: onto the observation at once).
    pub settle_frames: usize,
    /// `Auto` with hand tracking: the robust scale [m] of the hand's loss, its weight set so
    /// the pull near the target is the paper's (b / 2c² = 25 m⁻²): within a few centimetres
    /// the loss is L2's, and only a target further off than that (a tracking glitch) is let go.
    pub settled_scale_m: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            mode: FitMode::Auto,
            weights: EnergyWeights::default(),
            robust: ScaledBarron::HMD_NEMO_HT,
            iterations_per_frame: 8,
            reentry_frames: 10,
            reentry_weight: 25.0,
            settle_frames: 8,
            settled_scale_m: 0.05,
        }
    }
}

/// What one frame's refinement did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    pub cost_before: f64,
    pub cost_after: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub termination: Termination,
    pub seconds: f64,
}

/// One stream's refinement state.
#[derive(Debug, Clone)]
pub struct Refiner {
    settings: FitSettings,
    solver: Lbfgs<f64>,
    x: [f64; PARAMETER_COUNT],
    previous: Option<[f64; PARAMETER_COUNT]>,
    hand_dropout_seen: bool,
    /// Whether each hand was tracked on the last frame, and frames since it came back.
    tracked: [bool; 2],
    since_reentry: [Option<usize>; 2],
    /// `Auto` with hand tracking: per hand, the offset [m] of its target from its observation
    /// while it glides on after a return (`FitSettings::settle_frames`).
    glide_m: [Option<DVec3>; 2],
    /// The refined arm joints (shoulder, elbow, wrist) of the last two frames, newest first.
    arms_m: [Option<[[DVec3; 3]; 2]>; 2],
    pose: BodyPose,
    report: Option<FitReport>,
}

impl Refiner {
    pub fn new(settings: FitSettings) -> Self {
        let config = LbfgsConfig::default()
            .with_history_size(10)
            .with_learning_rate(1.0)
            .with_max_iterations(settings.iterations_per_frame.max(1));
        Self {
            settings,
            solver: Lbfgs::new(PARAMETER_COUNT, config),
            x: [0.0; PARAMETER_COUNT],
            previous: None,
            hand_dropout_seen: false,
            tracked: [true; 2],
            since_reentry: [None; 2],
            glide_m: [None; 2],
            arms_m: [None; 2],
            pose: rest_pose(&Skeleton::neutral()),
            report: None,
        }
    }

    pub fn settings(&self) -> &FitSettings {
        &self.settings
    }

    pub fn set_mode(&mut self, mode: FitMode) {
        self.settings.mode = mode;
    }

    /// Forget the past (a new stream).
    pub fn reset(&mut self) {
        self.x = [0.0; PARAMETER_COUNT];
        self.previous = None;
        self.hand_dropout_seen = false;
        self.tracked = [true; 2];
        self.since_reentry = [None; 2];
        self.glide_m = [None; 2];
        self.arms_m = [None; 2];
        self.report = None;
    }

    /// Per arm (`now`: whether each hand is tracked this frame), the anchor of a hand that came
    /// back into view within `reentry_frames`: the refined arm's last positions moved on by its
    /// last velocity, with a weight falling linearly from `reentry_weight` to zero.
    fn arm_anchors(&mut self, now: [bool; 2]) -> [Option<([DVec3; 3], f64)>; 2] {
        let mut anchors = [None; 2];
        for hand in 0..2 {
            self.since_reentry[hand] = match (now[hand], self.tracked[hand], self.since_reentry[hand]) {
                (false, _, _) => None,
                (true, false, _) => Some(0),
                (true, true, Some(k)) => Some(k + 1),
                (true, true, None) => None,
            };
            let frames = self.settings.reentry_frames;
            if let (Some(k), Some([last, before])) = (self.since_reentry[hand], self.arms_m[hand])
                && k < frames
            {
                let weight = self.settings.reentry_weight * (1.0 - k as f64 / frames as f64);
                anchors[hand] = Some((std::array::from_fn(|i| last[i] * 2.0 - before[i]), weight));
            }
        }
        self.tracked = now;
        anchors
    }

    /// Remember the refined arms for the next frame's anchors.
    fn remember_arms(&mut self, joints_m: &[DVec3; JOINT_COUNT]) {
        for (hand, arm) in ARM_JOINTS.iter().enumerate() {
            let now = arm.map(|j| joints_m[j]);
            let before = self.arms_m[hand].map_or(now, |[last, _]| last);
            self.arms_m[hand] = Some([now, before]);
        }
    }

    /// The last frame's report (`None` before the first fitted frame or with `FitMode::None`).
    pub fn last_report(&self) -> Option<&FitReport> {
        self.report.as_ref()
    }

    /// The refined body of the last call.
    pub fn pose(&self) -> &BodyPose {
        &self.pose
    }

    /// The loss a tracked hand gets this frame (`None`: no fit).
    fn hand_loss(&self) -> Option<HandLoss> {
        let robust = HandLoss::Robust(self.settings.robust);
        match self.settings.mode {
            FitMode::None => None,
            FitMode::L2 => Some(HandLoss::L2),
            FitMode::Robust => Some(robust),
            FitMode::Auto if !self.hand_dropout_seen => Some(HandLoss::L2),
            FitMode::Auto => Some(HandLoss::Robust(self.settling_loss())),
        }
    }

    /// The settling loss (`FitMode::Auto` with hand tracking): the paper's robust shape at
    /// `settled_scale_m`, weighted to keep its pull near the target (b / 2c²).
    fn settling_loss(&self) -> ScaledBarron<f64> {
        let FitSettings { robust, settled_scale_m, .. } = self.settings;
        let c = settled_scale_m.max(robust.c);
        ScaledBarron { a: robust.a, b: robust.b * (c / robust.c).powi(2), c }
    }

    /// Where each tracked hand is pulled: its observation, or while it glides on after a return
    /// (`Auto` with hand tracking), the observation plus an offset that starts where the
    /// refined wrist was heading and shrinks by e^(−1/τ) each frame.
    fn hand_targets(&mut self, observed_m: [Option<DVec3>; 2]) -> [Option<DVec3>; 2] {
        let gliding = self.settings.mode == FitMode::Auto && self.hand_dropout_seen && self.settings.settle_frames > 0;
        let decay = (-1.0 / self.settings.settle_frames.max(1) as f64).exp();
        std::array::from_fn(|hand| {
            let Some(target) = observed_m[hand] else {
                // A hidden hand glides no more: its next return starts a glide of its own.
                self.glide_m[hand] = None;
                return None;
            };
            self.glide_m[hand] = match (gliding, self.since_reentry[hand], self.glide_m[hand], self.arms_m[hand]) {
                (false, _, _, _) | (_, None, _, _) => None,
                // The return: from the wrist's constant-velocity path onto the observation.
                (true, Some(0), _, Some([last, before])) => Some(last[2] * 2.0 - before[2] - target),
                (true, Some(_), Some(offset), _) if offset.length() > 1e-4 => Some(offset * decay),
                _ => None,
            };
            Some(target + self.glide_m[hand].unwrap_or(DVec3::ZERO))
        })
    }

    /// Refine `network` (the network's body for `frame`, posed on `skeleton`; `user_scale` =
    /// user height / 1.745 m scales the headset's eye offset) onto the frame's observations.
    pub fn refine(&mut self, network: &BodyPose, frame: &HmdFrame, skeleton: &Skeleton, user_scale: f32) -> &BodyPose {
        self.hand_dropout_seen |= frame.left_hand.is_none() || frame.right_hand.is_none();
        // What the session could not use is not fitted either (`headset::checked_pose`, the
        // session's own rule): an unusable hand counts as untracked, an unusable head or a
        // non-finite body leaves the network's body as it is.
        let usable = |pose: Option<Pose6>| pose.and_then(|p| checked_pose(&p).ok());
        let hands = [usable(frame.left_hand), usable(frame.right_hand)];
        let arm_anchors = self.arm_anchors(hands.map(|h| h.is_some()));
        let targets_m = self.hand_targets(hands.map(|h| h.map(|p| p.position_m.as_dvec3())));
        let (Some(head), true, Some(hand_loss)) = (usable(Some(frame.head)), is_finite(network), self.hand_loss())
        else {
            self.pose = *network;
            self.report = None;
            return &self.pose;
        };
        let started = Instant::now();
        let eyes_from_head_m = (EYES_FROM_HEAD_JOINT_M * user_scale).as_dvec3();
        let targets = Targets {
            head_m: head.position_m.as_dvec3() - head.rotation.as_dquat() * eyes_from_head_m,
            hands: targets_m.map(|t| t.map(|t| (t, hand_loss))),
            arm_anchors,
        };
        let prediction = Prediction::new(&network.local_rotations, network.root_m, skeleton);
        let mut energy = FittingEnergy::new(&prediction, &targets, self.previous.as_ref(), self.settings.weights);
        // Each frame is a new problem: the curvature pairs of the last one describe another
        // function, so the history starts empty; the point starts at the last correction.
        self.solver.reset();
        let report = self.solver.step(&mut energy, &mut self.x);
        let body = energy.pose(&self.x).clone();
        self.remember_arms(&body.positions_m);
        self.previous = Some(self.x);
        self.pose = body_pose(&body, network);
        self.report = Some(FitReport {
            cost_before: report.initial_cost,
            cost_after: report.cost,
            iterations: report.iterations,
            evaluations: report.evaluations,
            termination: report.termination,
            seconds: started.elapsed().as_secs_f64(),
        });
        &self.pose
    }
}

fn body_pose(body: &PosedBody, network: &BodyPose) -> BodyPose {
    BodyPose {
        local_rotations: body.local_rotations.map(|q| q.as_quat().normalize()),
        root_m: body.positions_m[0].as_vec3(),
        joints_m: body.positions_m.map(DVec3::as_vec3),
        hand_forecasts: network.hand_forecasts,
    }
}

/// What the session does to its body under a fit mode: the default smoothing and re-entry
/// easing without a fit, nothing with one (the fit smooths and eases a returning arm itself,
/// onto the observation, from the network's body as it is: its settings were chosen on that).
/// (`RefinedSession`, `RefinedBatch`, and anything else that puts a `Refiner` after a
/// `Session` or `SessionBatch`.)
pub fn session_shown_body(mode: FitMode) -> ShownBody {
    shown_under(mode, ShownBody::default())
}

/// `without_fit` under `FitMode::None`, the network's body under a fit.
fn shown_under(mode: FitMode, without_fit: ShownBody) -> ShownBody {
    if mode == FitMode::None { without_fit } else { ShownBody::NETWORK }
}

/// A [`Session`] whose every step is refined.
#[derive(Debug, Clone)]
pub struct RefinedSession<'m> {
    session: Session<'m>,
    refiner: Refiner,
    /// The session's smoothing and re-entry easing while the mode is `FitMode::None`.
    shown_without_fit: ShownBody,
}

impl<'m> RefinedSession<'m> {
    pub fn new(model: &'m HmdNemo, mode: FitMode) -> Self {
        Self::with_settings(model, FitSettings { mode, ..FitSettings::default() })
    }

    pub fn with_settings(model: &'m HmdNemo, settings: FitSettings) -> Self {
        let mut session = Session::new(model);
        session.set_shown_body(session_shown_body(settings.mode));
        Self { session, refiner: Refiner::new(settings), shown_without_fit: ShownBody::default() }
    }

    /// The re-entry easing the session uses while the mode is `FitMode::None` (the default's
    /// unless set; a fit eases the arm itself, so with one the session never eases).
    pub fn set_reentry_easing(&mut self, easing: ReentryEasing) {
        self.shown_without_fit.easing = easing;
        self.session.set_reentry_easing(shown_under(self.mode(), self.shown_without_fit).easing);
    }

    /// The output smoothing the session uses while the mode is `FitMode::None` (the default's
    /// unless set; with a fit the session never smooths).
    pub fn set_output_smoothing(&mut self, smoothing: OutputSmoothing) {
        self.shown_without_fit.smoothing = smoothing;
        self.session.set_output_smoothing(shown_under(self.mode(), self.shown_without_fit).smoothing);
    }

    /// One 60 Hz frame → the refined body.
    pub fn step(&mut self, frame: &HmdFrame) -> &BodyPose {
        let network = *self.session.step(frame);
        let scale = self.session.user_scale();
        self.refiner.refine(&network, frame, self.session.skeleton(), scale)
    }

    /// One frame recorded at `time_s` (any clock): `Session::step_at`'s time policy — a frame
    /// whose time does not move forward is skipped (the body stays), a gap over
    /// `MAX_STREAM_GAP_S` restarts — then the refinement. Frames 1/60 s apart give `step`'s bits.
    pub fn step_at(&mut self, time_s: f64, frame: &HmdFrame) -> &BodyPose {
        let skipped = self.session.faults().skipped_frames;
        let network = *self.session.step_at(time_s, frame);
        if self.session.faults().skipped_frames > skipped {
            return self.refiner.pose();
        }
        let scale = self.session.user_scale();
        self.refiner.refine(&network, frame, self.session.skeleton(), scale)
    }

    /// The network's own body of the last step.
    pub fn network_pose(&self) -> &BodyPose {
        self.session.pose()
    }

    /// The refined body of the last step.
    pub fn pose(&self) -> &BodyPose {
        self.refiner.pose()
    }

    pub fn set_mode(&mut self, mode: FitMode) {
        if (mode == FitMode::None) != (self.mode() == FitMode::None) {
            self.session.set_shown_body(shown_under(mode, self.shown_without_fit));
        }
        self.refiner.set_mode(mode);
    }

    pub fn mode(&self) -> FitMode {
        self.refiner.settings().mode
    }

    pub fn reset(&mut self) {
        self.session.reset();
        self.refiner.reset();
    }

    pub fn session(&self) -> &Session<'m> {
        &self.session
    }

    pub fn session_mut(&mut self) -> &mut Session<'m> {
        &mut self.session
    }

    pub fn last_report(&self) -> Option<&FitReport> {
        self.refiner.last_report()
    }

    /// Seconds the last frame's fit took (0 without a fit).
    pub fn last_fit_seconds(&self) -> f64 {
        self.refiner.last_report().map_or(0.0, |r| r.seconds)
    }
}

/// A [`SessionBatch`] whose every stream is refined (each stream its own [`Refiner`]; the
/// same bits as each stream's own [`RefinedSession`]).
#[derive(Debug, Clone)]
pub struct RefinedBatch<'m> {
    batch: SessionBatch<'m>,
    refiners: Vec<Refiner>,
    poses: Vec<BodyPose>,
}

impl<'m> RefinedBatch<'m> {
    pub fn new(model: &'m HmdNemo, streams: usize, settings: FitSettings) -> Self {
        let refiner = Refiner::new(settings);
        let mut batch = SessionBatch::new(model, streams);
        batch.set_shown_body(session_shown_body(settings.mode));
        Self { batch, poses: vec![*refiner.pose(); streams], refiners: vec![refiner; streams] }
    }

    pub fn batch_mut(&mut self) -> &mut SessionBatch<'m> {
        &mut self.batch
    }

    /// Start stream `i` over (out of range: nothing happens).
    pub fn reset(&mut self, i: usize) {
        self.batch.reset(i);
        if let Some(r) = self.refiners.get_mut(i) {
            r.reset();
        }
    }

    /// One frame of every stream → every refined body.
    pub fn step(&mut self, frames: &[HmdFrame]) -> Result<&[BodyPose], nemo_core::model::BatchSizeError> {
        self.batch.step(frames)?;
        let bodies = self.batch.poses();
        for (i, ((refiner, pose), (network, frame))) in
            self.refiners.iter_mut().zip(self.poses.iter_mut()).zip(bodies.iter().zip(frames)).enumerate()
        {
            let (Some(skeleton), Some(scale)) = (self.batch.skeleton(i), self.batch.user_scale(i)) else { continue };
            *pose = *refiner.refine(network, frame, skeleton, scale);
        }
        Ok(&self.poses)
    }
}
