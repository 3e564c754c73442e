//! A session's signal side on its own: the time and fault policies and the encoder, all a
//! frame goes through before the network sees it. [`super::Session`] is this plus the
//! network; an engine that runs the network itself, or a fuzzer that wants millions of
//! frames a minute, drives it alone.

use super::engine::{FaultCounts, Stream};
use super::session::{MAX_STREAM_GAP_S, SettingError, UserHeight};
use crate::headset::{HmdFrame, Pose6};
use crate::skeleton::Skeleton;

/// What the network is given for one admitted frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalFrame {
    /// The network's input features (canonical body, heading frame).
    pub features: [f32; 90],
    /// Whether the left and right hands count as observed.
    pub observed: [bool; 2],
    /// `world_from_heading`, scaled back to the user: where the network's outputs are posed.
    pub heading: Pose6,
    /// The network's state must be forgotten before this frame (a teleport, a long hold, a
    /// time gap).
    pub restart: bool,
}

/// One stream's signal side: the fault policy (DESIGN.md, "Bad input and faults"), the
/// time policy of `step_at`, the user's height and the encoder.
#[derive(Debug, Clone)]
pub struct SessionSignal {
    pub(crate) stream: Stream,
    /// The time of the last frame `step_at` took.
    last_time_s: Option<f64>,
}

impl Default for SessionSignal {
    fn default() -> Self {
        Self::new()
    }
}

impl SessionSignal {
    pub fn new() -> Self {
        Self { stream: Stream::new(), last_time_s: None }
    }

    /// See [`super::Session::set_user_height`].
    pub fn set_user_height(&mut self, height: UserHeight) -> Result<(), SettingError> {
        self.stream.set_user_height(height.checked()?);
        Ok(())
    }

    /// What the fault policy has done so far.
    pub fn faults(&self) -> FaultCounts {
        self.stream.faults
    }

    /// The scale in use: user height / 1.745 m.
    pub fn user_scale(&self) -> f32 {
        self.stream.scale
    }

    /// The skeleton the body is posed on (NeMo-22 scaled to the user).
    pub fn skeleton(&self) -> &Skeleton {
        &self.stream.skeleton
    }

    /// Start a new stream: forget the past, keep a given height.
    pub fn reset(&mut self) {
        self.stream.reset();
        self.last_time_s = None;
    }

    /// A fault restart after the network gave a body that is not usable (`is_usable`): the motion is
    /// forgotten, the user and the clock are not.
    pub fn restart_after_bad_output(&mut self) {
        self.stream.faults.restarts += 1;
        self.stream.faults.bad_outputs += 1;
        self.stream.restart();
    }

    /// One 60 Hz frame: unusable hands count as untracked, an unusable head holds the last
    /// good frame (restarting after [`super::MAX_HELD_FRAMES`] of them), a head step over
    /// [`super::MAX_HEAD_STEP_M`] restarts. Good frames are encoded bit for bit as always.
    pub fn step(&mut self, frame: &HmdFrame) -> SignalFrame {
        self.stream.signal(frame)
    }

    /// One frame recorded at `time_s` (any clock, seconds): `None` for a frame skipped
    /// because its time is not finite or not after the previous frame's (out of order or
    /// repeated); a gap longer than [`MAX_STREAM_GAP_S`] restarts the stream first.
    pub fn step_at(&mut self, time_s: f64, frame: &HmdFrame) -> Option<SignalFrame> {
        let mut restart = false;
        match self.last_time_s {
            _ if !time_s.is_finite() => {
                self.stream.faults.skipped_frames += 1;
                return None;
            }
            Some(last) if time_s <= last => {
                self.stream.faults.skipped_frames += 1;
                return None;
            }
            Some(last) if time_s - last > MAX_STREAM_GAP_S => {
                self.stream.faults.restarts += 1;
                self.stream.restart();
                restart = true;
            }
            _ => {}
        }
        self.last_time_s = Some(time_s);
        let mut signal = self.stream.signal(frame);
        signal.restart |= restart;
        Some(signal)
    }
}
