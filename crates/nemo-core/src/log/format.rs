//! The records of a `.nemolog` file as they appear on disk.

use serde::{Deserialize, Serialize};

pub const FORMAT_NAME: &str = "nemolog";
pub const FORMAT_VERSION: u32 = 1;

/// The first line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogHeader {
    /// Always `"nemolog"`.
    pub format: String,
    pub version: u32,
    /// Always `"m"`: positions in metres.
    pub units: String,
    /// Always `"openxr-stage"`: right-handed, +Y up, poses as OpenXR reports them (see the spec).
    pub frame: String,
    /// Device or source, free text (e.g. `"Quest 3"`, `"cmu/walk-run-jump/14_08.bvh"`).
    pub source: String,
    /// The nominal frame rate when it is fixed; timestamps rule either way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    /// `"mc"` or `"ht"` when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<String>,
}

impl LogHeader {
    pub fn new(source: impl Into<String>, fps: Option<f64>, scenario: Option<&str>) -> Self {
        Self {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            units: "m".into(),
            frame: "openxr-stage".into(),
            source: source.into(),
            fps,
            scenario: scenario.map(str::to_string),
        }
    }
}

/// A pose: position [m] and unit quaternion [x, y, z, w].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRecord {
    pub p: [f64; 3],
    pub q: [f64; 4],
}

/// NeMo-22 ground truth: root (pelvis) position [m] in stage space and the 22 local rotations
/// [x, y, z, w] (the pelvis's is its stage-space orientation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundTruthRecord {
    pub root: [f64; 3],
    pub rotations: Vec<[f64; 4]>,
}

/// One frame line. `left`/`right` are `null` while the hand is not tracked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    pub t: f64,
    pub head: PoseRecord,
    pub left: Option<PoseRecord>,
    pub right: Option<PoseRecord>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gt: Option<GroundTruthRecord>,
}
