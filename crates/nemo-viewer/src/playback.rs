//! Playback of a tracking log through a [`BodyEngine`], online: the engine steps frame by frame
//! as time advances, nothing is precomputed. Every [`SNAPSHOT_EVERY`] frames the engine's state
//! is cloned, so seeking backwards re-runs at most that many frames from the nearest snapshot
//! (≈ 60 network steps, tens of milliseconds) instead of the whole log.

use glam::Vec3;
use nemo_core::headset::HmdFrame;
use nemo_core::log::{LogFrame, TrackingLog, resample};
use nemo_core::model::{BodyPose, UserHeight};
use nemo_core::skeleton::{JOINT_COUNT, Skeleton, parts};
use nemo_core::visibility::{Frustum, Scenario};

use crate::engine::{BodyEngine, FitChoice, StepOutput};

/// Frames between snapshots of the engine's state.
pub const SNAPSHOT_EVERY: usize = 60;
pub const FPS: f64 = 60.0;

/// What the plots show per frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameStats {
    /// Mean joint position error against the ground truth [cm], when there is one.
    pub mpjpe_cm: Option<f64>,
    /// Mean of head and both wrists [cm].
    pub head_hands_cm: Option<f64>,
    /// Which hands the network saw.
    pub visible: [bool; 2],
    pub network_ms: f64,
    pub fit_ms: f64,
}

/// The current frame's everything.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Current {
    pub index: usize,
    pub output: StepOutput,
    /// The frame as the network saw it (after the HT field of view).
    pub seen: HmdFrame,
    /// The log's frame (hands as recorded).
    pub recorded: HmdFrame,
    /// Ground-truth world joints [m], when the log has them.
    pub ground_truth_m: Option<[glam::Vec3; JOINT_COUNT]>,
}

/// Settings that change what the engine computes (changing one re-runs from the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub scenario: Scenario,
    pub height: UserHeight,
    pub fit: FitChoice,
}

/// A log, an engine and a position.
#[derive(Debug, Clone)]
pub struct Player<E: BodyEngine> {
    pub log_name: String,
    frames: Vec<LogFrame>,
    fresh: E,
    engine: E,
    /// `(k, state)`: the engine after frames `0..k`.
    snapshots: Vec<(usize, E)>,
    /// Frames the engine has consumed.
    consumed: usize,
    current: Option<Current>,
    pub stats: Vec<FrameStats>,
    settings: Settings,
    pub frustum: Frustum,
    has_ground_truth: bool,
}

fn mean_distance_cm(a: &[Vec3; JOINT_COUNT], b: &[Vec3; JOINT_COUNT], joints: &[usize]) -> f64 {
    joints.iter().map(|&j| f64::from(a[j].distance(b[j]))).sum::<f64>() / joints.len() as f64 * 100.0
}

impl<E: BodyEngine> Player<E> {
    /// A log at any rate (resampled to 60 Hz here) and a fresh engine.
    pub fn new(log: &TrackingLog, log_name: &str, engine: E) -> anyhow::Result<Self> {
        let resampled = resample(log, FPS)?;
        anyhow::ensure!(!resampled.frames.is_empty(), "{log_name}: no frames");
        let scenario = match log.header.scenario.as_deref() {
            Some("ht") => Scenario::Ht,
            _ => Scenario::Mc,
        };
        let has_ground_truth = resampled.has_ground_truth();
        let default_fit = if engine.has_fit() { FitChoice::Auto } else { FitChoice::None };
        let mut player = Self {
            log_name: log_name.to_string(),
            frames: resampled.frames,
            fresh: engine.clone(),
            engine,
            snapshots: Vec::new(),
            consumed: 0,
            current: None,
            stats: Vec::new(),
            // The paper's fit when the engine has one (HMD-NeMo's results include it).
            settings: Settings { scenario, height: UserHeight::Estimate, fit: default_fit },
            frustum: Frustum::default(),
            has_ground_truth,
        };
        player.apply_settings()?;
        player.seek(0);
        Ok(player)
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    pub fn has_ground_truth(&self) -> bool {
        self.has_ground_truth
    }

    pub fn settings(&self) -> Settings {
        self.settings
    }

    pub fn engine(&self) -> &E {
        &self.engine
    }

    pub fn skeleton(&self) -> Skeleton {
        self.engine.skeleton()
    }

    pub fn current(&self) -> Option<&Current> {
        self.current.as_ref()
    }

    pub fn index(&self) -> usize {
        self.current.map(|c| c.index).unwrap_or(0)
    }

    pub fn time_s(&self) -> f64 {
        self.index() as f64 / FPS
    }

    fn apply_settings(&mut self) -> anyhow::Result<()> {
        let mut fresh = self.fresh.clone();
        fresh.set_user_height(self.settings.height).map_err(anyhow::Error::msg)?;
        fresh.set_fit(self.settings.fit);
        fresh.reset();
        self.engine = fresh.clone();
        self.fresh = fresh;
        self.snapshots.clear();
        self.consumed = 0;
        self.stats.clear();
        Ok(())
    }

    /// Change what the engine computes and re-run up to the current frame.
    pub fn set_settings(&mut self, settings: Settings) -> anyhow::Result<()> {
        if settings == self.settings {
            return Ok(());
        }
        let previous = self.settings;
        self.settings = settings;
        if let Err(e) = self.apply_settings() {
            self.settings = previous;
            self.apply_settings()?;
            return Err(e);
        }
        let at = self.index();
        self.current = None;
        self.seek(at);
        Ok(())
    }

    /// Show frame `index` (clamped): steps forward, or restores the nearest snapshot at or
    /// before it and steps from there.
    pub fn seek(&mut self, index: usize) {
        let index = index.min(self.frames.len() - 1);
        if self.current.is_some_and(|c| c.index == index) {
            return;
        }
        if index < self.consumed {
            let snapshot = self.snapshots.iter().rev().find(|(k, _)| *k <= index).cloned();
            match snapshot {
                Some((k, state)) => {
                    self.engine = state;
                    self.consumed = k;
                }
                None => {
                    self.engine = self.fresh.clone();
                    self.consumed = 0;
                }
            }
        }
        while self.consumed <= index {
            self.step_engine();
        }
    }

    /// One frame forward (stays on the last frame at the end).
    pub fn step_forward(&mut self) {
        let next = (self.index() + 1).min(self.frames.len() - 1);
        self.seek(next);
    }

    fn step_engine(&mut self) {
        let k = self.consumed;
        if k % SNAPSHOT_EVERY == 0 && !self.snapshots.iter().any(|(s, _)| *s == k) {
            self.snapshots.push((k, self.engine.clone()));
            self.snapshots.sort_by_key(|(s, _)| *s);
        }
        let frame = self.frames[k];
        let seen = self.frustum.apply(&frame.hmd, self.settings.scenario);
        let output = self.engine.step(&seen);
        // Logs carry ground truth on the canonical body (DESIGN.md), whatever the user's height.
        let ground_truth_m = frame.ground_truth.map(|g| g.world(&Skeleton::neutral()).map(|j| j.position_m));
        let stats = FrameStats {
            mpjpe_cm: ground_truth_m
                .map(|g| mean_distance_cm(&output.body.joints_m, &g, &(0..JOINT_COUNT).collect::<Vec<_>>())),
            head_hands_cm: ground_truth_m.map(|g| mean_distance_cm(&output.body.joints_m, &g, &parts::HEAD_AND_HANDS)),
            visible: [seen.left_hand.is_some(), seen.right_hand.is_some()],
            network_ms: output.network_s * 1e3,
            fit_ms: output.fit_s * 1e3,
        };
        if k < self.stats.len() {
            self.stats[k] = stats;
        } else {
            self.stats.resize(k, FrameStats::default());
            self.stats.push(stats);
        }
        self.current = Some(Current { index: k, output, seen, recorded: frame.hmd, ground_truth_m });
        self.consumed = k + 1;
    }

    /// The body shown now.
    pub fn body(&self) -> Option<&BodyPose> {
        self.current.as_ref().map(|c| &c.output.body)
    }
}
