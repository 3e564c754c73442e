//! Resampling a log to a fixed rate (60 Hz for the network), from any rate or irregular
//! timestamps: slerp/lerp between the two recorded frames around each output time. A hand is
//! tracked at an output time only when it was tracked in both neighbouring frames, so no pose
//! is invented across a gap.
//!
//! Bounded: recorded frames further apart than [`MAX_INTERPOLATED_GAP_S`] are not bridged —
//! the output has no frames between them (its times jump, and a session stepping it with
//! `Session::step_at` starts afresh there). So the output holds at most
//! `MAX_INTERPOLATED_GAP_S · rate + 1` frames per recorded frame, whatever the timestamps
//! span: a log whose two frames lie a day apart gives two frames, not five million.

use super::{LogFrame, TrackingLog};
use crate::headset::{HmdFrame, Pose6};
use crate::motion::interpolate;

/// The longest time between two recorded frames that resampling interpolates across [s].
/// Recorders drop a few frames under load (tens of ms); a longer hole is lost tracking,
/// a paused app or a restarted recorder, and a head gliding through it would be invented.
pub const MAX_INTERPOLATED_GAP_S: f64 = 0.5;

/// The highest output rate `resample` makes [Hz] (the network runs at 60).
pub const MAX_RESAMPLE_RATE_HZ: f64 = 1000.0;

/// A rate `resample` cannot produce.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("resampling rate {rate_hz} Hz: must be a positive rate up to {MAX_RESAMPLE_RATE_HZ} Hz")]
pub struct ResampleError {
    pub rate_hz: f64,
}

fn lerp_pose(a: &Pose6, b: &Pose6, t: f32) -> Pose6 {
    Pose6 { rotation: a.rotation.slerp(b.rotation, t).normalize(), position_m: a.position_m.lerp(b.position_m, t) }
}

fn both(a: Option<Pose6>, b: Option<Pose6>, t: f32) -> Option<Pose6> {
    match (a, b) {
        (Some(a), Some(b)) => Some(lerp_pose(&a, &b, t)),
        _ => None,
    }
}

/// The log at `rate_hz`, times `t0 + k / rate_hz` within the recorded spans (t0: first
/// frame), none across a gap longer than [`MAX_INTERPOLATED_GAP_S`]. Frames whose time is
/// not finite or does not increase (possible in a log built in memory; `read_log` refuses
/// them) are skipped.
pub fn resample(log: &TrackingLog, rate_hz: f64) -> Result<TrackingLog, ResampleError> {
    if !(rate_hz > 0.0 && rate_hz <= MAX_RESAMPLE_RATE_HZ) {
        return Err(ResampleError { rate_hz });
    }
    let mut header = log.header.clone();
    header.fps = Some(rate_hz);
    // The recorded frames in strictly increasing time (all of them for a log that was read).
    let mut recorded: Vec<&LogFrame> = Vec::with_capacity(log.frames.len());
    for f in &log.frames {
        if f.time_s.is_finite() && recorded.last().is_none_or(|p| f.time_s > p.time_s) {
            recorded.push(f);
        }
    }
    let Some(first) = recorded.first() else {
        return Ok(TrackingLog { header, frames: Vec::new() });
    };
    let t0 = first.time_s;
    let mut frames = Vec::new();
    // Spans of frames no more than the gap apart, each resampled on the one grid t0 + k / rate.
    let mut start = 0;
    while start < recorded.len() {
        let mut end = start + 1;
        while end < recorded.len() && recorded[end].time_s - recorded[end - 1].time_s <= MAX_INTERPOLATED_GAP_S {
            end += 1;
        }
        resample_span(&recorded[start..end], t0, rate_hz, start == 0, &mut frames);
        start = end;
    }
    Ok(TrackingLog { header, frames })
}

/// One span's frames on the grid `t0 + k / rate_hz`. The first span starts at k = 0 (its
/// first frame is t0); a later one at the first grid time not before its first frame, and a
/// later span too short to hold a grid time gives nothing.
fn resample_span(span: &[&LogFrame], t0: f64, rate_hz: f64, first_span: bool, frames: &mut Vec<LogFrame>) {
    let (Some(a), Some(b)) = (span.first(), span.last()) else {
        return;
    };
    let k_first = if first_span { 0.0 } else { ((a.time_s - t0) * rate_hz - 1e-6).ceil().max(0.0) };
    let k_last = ((b.time_s - t0) * rate_hz + 1e-6).floor();
    if k_last < k_first {
        return;
    }
    // Within a span of at most MAX_INTERPOLATED_GAP_S per frame the count is bounded by the
    // span's frames; k itself is an exact integer in f64 up to 2^53 (MAX_TIME_S · 1 kHz is 1e13).
    let count = (k_last - k_first) as usize + 1;
    frames.reserve(count);
    let mut i = 0;
    for step in 0..count {
        let k = k_first + step as f64;
        let t = t0 + k / rate_hz;
        while i + 2 < span.len() && span[i + 1].time_s <= t {
            i += 1;
        }
        let a = span[i];
        let Some(b) = span.get(i + 1) else {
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
}
