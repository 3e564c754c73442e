//! Tracking logs: the `.nemolog` format (JSON Lines; spec in `docs/log-format.md`).
//!
//! A log holds what a headset recorded — the headset (view) pose and each hand's wrist pose,
//! `null` while untracked — in an OpenXR-style stage space, and, when it was made from motion
//! capture, the NeMo-22 ground truth. Reading converts the OpenXR frames to nemo's canonical
//! head and wrist frames (`openxr.rs`) and resamples any rate or irregular timestamps to 60 Hz
//! (`resample.rs`).

mod format;
mod from_motion;
mod online;
pub mod openxr;
mod read;
mod resample;
mod write;

pub use format::{FORMAT_NAME, FORMAT_VERSION, GroundTruthRecord, LogHeader, PoseRecord};
pub use from_motion::log_from_motion;
pub use online::{
    DEFAULT_MAX_GAP_S, OnlineResampler, Rejected, ResampledFrame, ResamplerStats, SESSION_RATE_HZ, parse_frame_line,
};
pub use read::{LogError, MAX_LOG_BYTES, MAX_TIME_S, UNIT_TOLERANCE, parse_log, read_log};
pub use resample::{MAX_INTERPOLATED_GAP_S, MAX_RESAMPLE_RATE_HZ, ResampleError, resample};
pub use write::{log_to_string, write_log};

use crate::headset::HmdFrame;
use crate::motion::Pose;

/// One frame of a log, in nemo's canonical frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogFrame {
    pub time_s: f64,
    pub hmd: HmdFrame,
    pub ground_truth: Option<Pose>,
}

/// A tracking log in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingLog {
    pub header: LogHeader,
    pub frames: Vec<LogFrame>,
}

impl TrackingLog {
    pub fn duration_s(&self) -> f64 {
        match (self.frames.first(), self.frames.last()) {
            (Some(a), Some(b)) => b.time_s - a.time_s,
            _ => 0.0,
        }
    }

    /// Mean frame rate from the timestamps.
    pub fn mean_rate_hz(&self) -> f64 {
        let d = self.duration_s();
        if d > 0.0 { (self.frames.len() - 1) as f64 / d } else { 0.0 }
    }

    /// Fraction of frames with the left and right hand tracked.
    pub fn tracked_fraction(&self) -> [f64; 2] {
        let n = self.frames.len().max(1) as f64;
        [
            self.frames.iter().filter(|f| f.hmd.left_hand.is_some()).count() as f64 / n,
            self.frames.iter().filter(|f| f.hmd.right_hand.is_some()).count() as f64 / n,
        ]
    }

    pub fn has_ground_truth(&self) -> bool {
        !self.frames.is_empty() && self.frames.iter().all(|f| f.ground_truth.is_some())
    }
}

#[cfg(test)]
mod tests;
