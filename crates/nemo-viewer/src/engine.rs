//! What turns headset frames into bodies, behind one small trait so the viewer does not care
//! whether it runs the network alone or the network and the fit.
//!
//! [`NetworkEngine`] runs `Session` alone; [`FitEngine`] runs `nemo_fit::refine::RefinedSession`
//! (the network plus its online refinement onto the headset signal): its refined body is shown,
//! its `network_pose()` is the raw one, `set_mode` is the fit toggle and `last_fit_seconds()`
//! the fit-time plot. `pub type ViewerEngine = …` below is the one line that picks.

use std::time::Instant;

use nemo_core::headset::HmdFrame;
use nemo_core::model::{BodyPose, FaultCounts, HmdNemo, Session, UserHeight};
use nemo_core::skeleton::Skeleton;

/// How the body is refined after the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitChoice {
    /// The network's body as it is.
    #[default]
    None,
    L2,
    Robust,
    Auto,
}

impl FitChoice {
    pub const ALL: [FitChoice; 4] = [FitChoice::None, FitChoice::L2, FitChoice::Robust, FitChoice::Auto];

    pub fn label(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::L2 => "L2",
            Self::Robust => "robust",
            Self::Auto => "auto",
        }
    }
}

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// The body shown (refined when a fit runs).
    pub body: BodyPose,
    /// The network's own body.
    pub network: BodyPose,
    pub network_s: f64,
    /// 0 when no fit ran.
    pub fit_s: f64,
}

/// Headset frames in, bodies out, one 60 Hz frame at a time. `Clone` snapshots the state (the
/// viewer scrubs backwards by re-running from a snapshot).
pub trait BodyEngine: Clone {
    fn step(&mut self, frame: &HmdFrame) -> StepOutput;
    fn reset(&mut self);
    /// A height out of range is an error naming it (the setting is unchanged).
    fn set_user_height(&mut self, height: UserHeight) -> Result<(), String>;
    fn skeleton(&self) -> Skeleton;
    /// Whether this engine can refine; `set_fit` is ignored when it cannot.
    fn has_fit(&self) -> bool;
    fn set_fit(&mut self, choice: FitChoice);
    /// What the fault policy has done so far (the viewer shows it when it is not nothing).
    fn faults(&self) -> FaultCounts;
}

/// The network alone.
#[derive(Debug, Clone)]
pub struct NetworkEngine {
    session: Session<'static>,
}

impl NetworkEngine {
    pub fn new(model: &'static HmdNemo) -> Self {
        Self { session: Session::new(model) }
    }
}

impl BodyEngine for NetworkEngine {
    fn step(&mut self, frame: &HmdFrame) -> StepOutput {
        let started = Instant::now();
        let body = *self.session.step(frame);
        let network_s = started.elapsed().as_secs_f64();
        StepOutput { body, network: body, network_s, fit_s: 0.0 }
    }

    fn reset(&mut self) {
        self.session.reset();
    }

    fn set_user_height(&mut self, height: UserHeight) -> Result<(), String> {
        self.session.set_user_height(height).map_err(|e| e.to_string())
    }

    fn skeleton(&self) -> Skeleton {
        self.session.skeleton().clone()
    }

    fn has_fit(&self) -> bool {
        false
    }

    fn set_fit(&mut self, _choice: FitChoice) {}

    fn faults(&self) -> FaultCounts {
        self.session.faults()
    }
}

/// The network and nemo-fit's online refinement.
#[derive(Debug, Clone)]
pub struct FitEngine {
    session: nemo_fit::refine::RefinedSession<'static>,
}

impl FitEngine {
    /// Starts with the paper's choice (`Auto`: L2 with controllers, robust once a hand drops out).
    pub fn new(model: &'static HmdNemo) -> Self {
        Self { session: nemo_fit::refine::RefinedSession::new(model, nemo_fit::refine::FitMode::Auto) }
    }
}

impl BodyEngine for FitEngine {
    fn step(&mut self, frame: &HmdFrame) -> StepOutput {
        let started = Instant::now();
        let body = *self.session.step(frame);
        let total_s = started.elapsed().as_secs_f64();
        let fit_s = self.session.last_fit_seconds().min(total_s);
        StepOutput { body, network: *self.session.network_pose(), network_s: total_s - fit_s, fit_s }
    }

    fn reset(&mut self) {
        self.session.reset();
    }

    fn set_user_height(&mut self, height: UserHeight) -> Result<(), String> {
        self.session.session_mut().set_user_height(height).map_err(|e| e.to_string())
    }

    fn skeleton(&self) -> Skeleton {
        self.session.session().skeleton().clone()
    }

    fn has_fit(&self) -> bool {
        true
    }

    fn set_fit(&mut self, choice: FitChoice) {
        use nemo_fit::refine::FitMode;
        self.session.set_mode(match choice {
            FitChoice::None => FitMode::None,
            FitChoice::L2 => FitMode::L2,
            FitChoice::Robust => FitMode::Robust,
            FitChoice::Auto => FitMode::Auto,
        });
    }

    fn faults(&self) -> FaultCounts {
        self.session.session().faults()
    }
}

/// The engine the viewer runs (the one line that picks; `NetworkEngine` runs without the fit).
pub type ViewerEngine = FitEngine;

/// Build the viewer's engine on a model that lives for the whole process.
pub fn viewer_engine(model: &'static HmdNemo) -> ViewerEngine {
    FitEngine::new(model)
}

/// Load weights for the rest of the process: the viewer's sessions borrow the model, and the
/// app, its snapshots and its callbacks all outlive any one scope, so the model is leaked once.
pub fn load_model(path: &std::path::Path) -> anyhow::Result<&'static HmdNemo> {
    let model = HmdNemo::load(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(Box::leak(Box::new(model)))
}
