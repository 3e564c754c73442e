//! Resampling a log to a fixed rate (60 Hz for the network), from any rate or irregular
//! timestamps: slerp/lerp between the two recorded frames around each output time. A hand is
//! tracked at an output time only when it was tracked in both neighbouring frames, so no pose
//! is invented across a gap.

use super::{LogFrame, TrackingLog};
use crate::headset::{HmdFrame, Pose6};
use crate::motion::interpolate;

fn lerp_pose(a: &Pose6, b: &Pose6, t: f32) -> Pose6 {
    Pose6 { rotation: a.rotation.slerp(b.rotation, t).normalize(), position_m: a.position_m.lerp(b.position_m, t) }
}

fn both(a: Option<Pose6>, b: Option<Pose6>, t: f32) -> Option<Pose6> {
    match (a, b) {
        (Some(a), Some(b)) => Some(lerp_pose(&a, &b, t)),
        _ => None,
    }
}

/// The log at `rate_hz`, times `t0 + k / rate_hz` within the recorded span (t0: first frame).
pub fn resample(log: &TrackingLog, rate_hz: f64) -> TrackingLog {
    let Some(first) = log.frames.first() else {
        return log.clone();
    };
    let t0 = first.time_s;
    let count = (log.duration_s() * rate_hz + 1e-6).floor() as usize + 1;
    let mut frames = Vec::with_capacity(count);
    let mut i = 0;
    for k in 0..count {
        let t = t0 + k as f64 / rate_hz;
        while i + 2 < log.frames.len() && log.frames[i + 1].time_s <= t {
            i += 1;
        }
        let a = &log.frames[i];
        let Some(b) = log.frames.get(i + 1) else {
            frames.push(LogFrame { time_s: t, ..*a });
            break;
        };
        let w = (((t - a.time_s) / (b.time_s - a.time_s)).clamp(0.0, 1.0)) as f32;
        let hmd = HmdFrame {
            head: lerp_pose(&a.hmd.head, &b.hmd.head, w),
            left_hand: both(a.hmd.left_hand, b.hmd.left_hand, w),
            right_hand: both(a.hmd.right_hand, b.hmd.right_hand, w),
        };
        let ground_truth = match (&a.ground_truth, &b.ground_truth) {
            (Some(ga), Some(gb)) => Some(interpolate(ga, gb, w)),
            _ => None,
        };
        frames.push(LogFrame { time_s: t, hmd, ground_truth });
    }
    let mut header = log.header.clone();
    header.fps = Some(rate_hz);
    TrackingLog { header, frames }
}
