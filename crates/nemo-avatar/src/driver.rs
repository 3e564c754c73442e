//! [`AvatarDriver`]: the one type an engine holds per character. Headset frames go in — at any
//! rate through [`AvatarDriver::push`] (an `OnlineResampler` makes them 60 Hz), or already at
//! 60 Hz through [`AvatarDriver::step`] — and each 60 Hz frame runs HMD-NeMo and its
//! refinement (`RefinedSession`), retargets the body onto the character's skin (`Retargeter`)
//! and leaves the character's own bone transforms in [`AvatarDriver::pose`]: per skin joint,
//! its local translation, rotation and scale in its glTF parent node's space — what an engine
//! writes into the node hierarchy it spawned from the same file.
//! How the locals are taken: [`crate::rig`].

use glam::Mat4;
use nemo_core::headset::HmdFrame;
use nemo_core::log::{OnlineResampler, Rejected};
use nemo_core::model::{BodyPose, FaultCounts, HmdNemo, SettingError, UserHeight};
use nemo_fit::refine::{FitMode, RefinedSession};

use crate::avatar::Avatar;
use crate::retarget::{Reach, RetargetError, Retargeter, SkinPose};
use crate::rig::CharacterRig;
pub use crate::rig::{AvatarPose, BoneTransform};

/// Why a driver cannot be built or set.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    #[error(transparent)]
    Retarget(#[from] RetargetError),
    #[error(transparent)]
    Setting(#[from] SettingError),
}

/// HMD-NeMo, its refinement and a retargeted character, one per avatar (see the module doc).
#[derive(Debug, Clone)]
pub struct AvatarDriver<'m> {
    session: RefinedSession<'m>,
    resampler: OnlineResampler,
    rig: CharacterRig,
    skin: SkinPose,
    pose: AvatarPose,
    frames: u64,
}

/// The rate the network runs at [Hz].
pub const DRIVER_RATE_HZ: f64 = 60.0;

impl<'m> AvatarDriver<'m> {
    /// A driver for `avatar` (anything the retargeter accepts), refining with `fit`.
    pub fn new(model: &'m HmdNemo, avatar: &Avatar, fit: FitMode) -> Result<Self, DriverError> {
        let session = RefinedSession::new(model, fit);
        let rig = CharacterRig::new(avatar, session.session().skeleton())?;
        let mut driver = Self {
            session,
            resampler: OnlineResampler::new(DRIVER_RATE_HZ),
            rig,
            skin: SkinPose::default(),
            pose: AvatarPose::default(),
            frames: 0,
        };
        let rest = *driver.session.pose();
        driver.retarget(&rest, 0.0);
        Ok(driver)
    }

    /// The user's height (or `Estimate` from the headset): the body and the character's
    /// calibration follow it. Out of range is an error and changes nothing.
    pub fn set_user_height(&mut self, height: UserHeight) -> Result<(), DriverError> {
        self.session.session_mut().set_user_height(height)?;
        self.recalibrate()?;
        Ok(())
    }

    /// How the body is refined onto the observed head and hands.
    pub fn set_fit(&mut self, mode: FitMode) {
        self.session.set_mode(mode);
    }

    /// Whether the arms bend so the hands land on the tracked hands (default) or keep the
    /// character's own arm lengths.
    pub fn set_reach(&mut self, reach: Reach) {
        self.rig.retargeter.reach = reach;
    }

    /// Split each frame's products over `threads` (same bits at any count).
    pub fn set_threads(&mut self, threads: usize) -> Result<(), DriverError> {
        Ok(self.session.session_mut().set_threads(threads)?)
    }

    /// A headset frame recorded at `time_s` (any clock, any rate): resampled to 60 Hz, and every
    /// 60 Hz frame it completes is stepped. Returns how many were (0 until the next 60 Hz
    /// instant is passed). Out-of-order and non-finite times are refused and change nothing.
    pub fn push(&mut self, time_s: f64, frame: HmdFrame) -> Result<usize, Rejected> {
        self.resampler.push(time_s, frame)?;
        let mut stepped = 0;
        while let Some(f) = self.resampler.pop() {
            if f.restarted {
                // A gap the resampler would not bridge: the motion before it is not this motion.
                self.session.reset();
            }
            self.advance(&f.hmd, f.time_s);
            stepped += 1;
        }
        Ok(stepped)
    }

    /// One frame already at 60 Hz: the character's pose for it.
    pub fn step(&mut self, frame: &HmdFrame) -> &AvatarPose {
        let time_s = self.frames as f64 / DRIVER_RATE_HZ;
        self.advance(frame, time_s);
        &self.pose
    }

    /// The latest pose (the calibrated rest pose before the first frame).
    pub fn pose(&self) -> &AvatarPose {
        &self.pose
    }

    /// The latest body in NeMo-22 (refined when a fit runs): joints, rotations, forecasts.
    pub fn body(&self) -> &BodyPose {
        self.session.pose()
    }

    /// The network's own body before the refinement.
    pub fn network_body(&self) -> &BodyPose {
        self.session.network_pose()
    }

    /// The skin in NeMo-22's world (world matrices and skinning matrices per skin joint): for
    /// an engine that skins on its own rather than through its node hierarchy.
    pub fn skin(&self) -> &SkinPose {
        &self.skin
    }

    /// The NeMo-22 body the session poses (scaled to the user's height).
    pub fn skeleton(&self) -> &nemo_core::skeleton::Skeleton {
        self.session.session().skeleton()
    }

    /// The character's rig (what an exporter of this driver's poses needs).
    pub fn rig(&self) -> &CharacterRig {
        &self.rig
    }

    pub fn retargeter(&self) -> &Retargeter {
        &self.rig.retargeter
    }

    pub fn avatar(&self) -> &Avatar {
        &self.rig.avatar
    }

    pub fn faults(&self) -> FaultCounts {
        self.session.session().faults()
    }

    /// Forget the motion (a new user, a teleport); the height setting stays.
    pub fn reset(&mut self) {
        self.session.reset();
        self.resampler.reset();
    }

    /// The scene transform of the calibration: `nemo = scale · rotation · scene + offset`.
    pub fn nemo_from_scene(&self) -> Mat4 {
        self.rig.nemo_from_scene()
    }

    fn advance(&mut self, frame: &HmdFrame, time_s: f64) {
        let body = *self.session.step(frame);
        self.frames += 1;
        self.retarget(&body, time_s);
    }

    fn recalibrate(&mut self) -> Result<(), RetargetError> {
        self.rig.recalibrate(self.session.session().skeleton())?;
        let body = *self.session.pose();
        let time_s = self.pose.time_s;
        self.retarget(&body, time_s);
        Ok(())
    }

    fn retarget(&mut self, body: &BodyPose, time_s: f64) {
        self.rig.pose(body, &mut self.skin, &mut self.pose);
        self.pose.time_s = time_s;
    }
}
