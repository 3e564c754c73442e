//! Writing `.nemolog` files.

use std::io::Write;
use std::path::Path;

use glam::{Quat, Vec3};

use super::format::{FrameRecord, GroundTruthRecord, LogHeader, PoseRecord};
use super::openxr::{Tracked, to_openxr};
use super::{LogFrame, TrackingLog};
use crate::headset::Pose6;

/// Seven decimals: 0.1 µm and 1e-7 of a quaternion component, far below f32's own noise at
/// stage scale, and a third of the file that f32's shortest decimal in f64 would write.
fn decimal(x: f32) -> f64 {
    (f64::from(x) * 1e7).round() / 1e7
}

fn q(v: Quat) -> [f64; 4] {
    [v.x, v.y, v.z, v.w].map(decimal)
}

fn p(v: Vec3) -> [f64; 3] {
    v.to_array().map(decimal)
}

fn pose(pose: &Pose6, which: Tracked) -> PoseRecord {
    PoseRecord { p: p(pose.position_m), q: q(to_openxr(which, pose.rotation)) }
}

fn record(f: &LogFrame) -> FrameRecord {
    FrameRecord {
        t: (f.time_s * 1e9).round() / 1e9,
        head: pose(&f.hmd.head, Tracked::Head),
        left: f.hmd.left_hand.as_ref().map(|h| pose(h, Tracked::LeftWrist)),
        right: f.hmd.right_hand.as_ref().map(|h| pose(h, Tracked::RightWrist)),
        gt: f.ground_truth.as_ref().map(|g| GroundTruthRecord {
            root: p(g.root_m),
            rotations: g.local_rotations.iter().map(|r| q(*r)).collect(),
        }),
    }
}

fn lines(header: &LogHeader, frames: &[LogFrame]) -> impl Iterator<Item = String> {
    std::iter::once(serde_json::to_string(header).unwrap_or_default())
        .chain(frames.iter().map(|f| serde_json::to_string(&record(f)).unwrap_or_default()))
}

/// The log as `.nemolog` text (one JSON object per line, newline-terminated).
pub fn log_to_string(log: &TrackingLog) -> String {
    lines(&log.header, &log.frames).map(|l| l + "\n").collect()
}

/// Write a log to `path`.
pub fn write_log(log: &TrackingLog, path: &Path) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    for line in lines(&log.header, &log.frames) {
        out.write_all(line.as_bytes())?;
        out.write_all(b"\n")?;
    }
    out.flush()
}
