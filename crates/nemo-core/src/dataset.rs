//! Dataset preparation: every clip of a split retargeted to NeMo-22 at 60 Hz, with the
//! five-input features (MC and HT), HT visibility, targets in the heading frame and clip
//! boundaries, written as one safetensors file — everything the PyTorch side needs, so it
//! has no feature code of its own.
//!
//! Tensors (N frames over all clips, C clips), all little-endian:
//! | name | dtype | shape | meaning |
//! |---|---|---|---|
//! | `clip_offsets` | I64 | [C+1] | clip c spans frames `clip_offsets[c]..clip_offsets[c+1]` |
//! | `features_mc` | F32 | [N, 5, 18] | inputs with both hands tracked (see `headset`) |
//! | `features_ht` | F32 | [N, 5, 18] | inputs under hand tracking: hidden hands zero |
//! | `visible_ht` | U8 | [N, 2] | left, right hand tracked under HT |
//! | `local_rot6d` | F32 | [N, 22, 6] | NeMo-22 local rotations (pelvis: world orientation) |
//! | `root_world_m` | F32 | [N, 3] | pelvis world position |
//! | `joints_world_m` | F32 | [N, 22, 3] | FK joint positions, world |
//! | `heading_yaw_rad` | F32 | [N] | heading frame yaw (world_from_heading about +Y) |
//! | `heading_origin_m` | F32 | [N, 3] | heading frame origin (on the floor below the headset) |
//! | `target_root_rot6d` | F32 | [N, 6] | pelvis orientation in the heading frame |
//! | `target_root_m` | F32 | [N, 3] | pelvis position in the heading frame |
//! | `skeleton_offsets_m` | F32 | [22, 3] | NeMo-22 rest offsets |
//! | `skeleton_parents` | I64 | [22] | parent index, −1 for the root |
//!
//! Metadata: `format` = `nemo-prepared`, `version`, `fps`, `split`, `clips` (JSON list of
//! `{name, source, frames}`), `frustum` (JSON), `eyes_from_head_joint_m`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};
use safetensors::Dtype;
use safetensors::tensor::TensorView;
use serde::{Deserialize, Serialize};

use crate::bvh::{BvhError, read_bvh};
use crate::headset::{EYES_FROM_HEAD_JOINT_M, FEATURE_COUNT, SignalEncoder, hmd_frame_from_body};
use crate::motion::Motion;
use crate::retarget::{RetargetError, retarget};
use crate::rotation::quat_to_6d;
use crate::skeleton::{JOINT_COUNT, PARENTS, Skeleton, joint};
use crate::visibility::{Frustum, Scenario};

/// Version of the prepared-file layout; bump on any change to the table above.
pub const PREPARED_FORMAT_VERSION: u32 = 1;

/// Frame rate of everything nemo trains and runs on.
pub const CANONICAL_FPS: f32 = 60.0;

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: cannot read splits: {why}")]
    Splits { path: String, why: String },
    #[error(transparent)]
    Bvh(#[from] BvhError),
    #[error(transparent)]
    Retarget(#[from] RetargetError),
    #[error("{path}: cannot write: {why}")]
    Write { path: String, why: String },
    #[error("{path}: no clip of split '{split}'")]
    EmptySplit { path: String, split: String },
}

/// The clips of `split` listed in `DIR/splits.json` (`{"relative/path.bvh": "train", …}`),
/// sorted by path.
pub fn split_clips(data_dir: &Path, split: &str) -> Result<Vec<PathBuf>, DatasetError> {
    let path = data_dir.join("splits.json");
    let err = |why: String| DatasetError::Splits { path: path.display().to_string(), why };
    let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
    let map: HashMap<String, String> = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    let mut clips: Vec<PathBuf> = map.into_iter().filter(|(_, s)| s == split).map(|(p, _)| data_dir.join(p)).collect();
    clips.sort();
    if clips.is_empty() {
        return Err(DatasetError::EmptySplit { path: path.display().to_string(), split: split.to_string() });
    }
    Ok(clips)
}

/// One clip, prepared.
#[derive(Debug, Clone)]
pub struct PreparedClip {
    pub name: String,
    pub source: &'static str,
    pub motion: Motion,
    pub features_mc: Vec<[f32; FEATURE_COUNT]>,
    pub features_ht: Vec<[f32; FEATURE_COUNT]>,
    pub visible_ht: Vec<[bool; 2]>,
    pub joints_world_m: Vec<[Vec3; JOINT_COUNT]>,
    pub heading_yaw_rad: Vec<f32>,
    pub heading_origin_m: Vec<Vec3>,
    pub target_root: Vec<(Quat, Vec3)>,
    /// Mean distance [m] between retargeted and (scaled) source positions at the source
    /// rate: head, left wrist, right wrist.
    pub retarget_error_m: [f32; 3],
}

/// The features of a canonical motion as a headset would report it under `scenario`.
pub fn encode_motion(
    motion: &Motion,
    skeleton: &Skeleton,
    frustum: &Frustum,
    scenario: Scenario,
) -> Vec<crate::headset::EncodedFrame> {
    let mut encoder = SignalEncoder::new(motion.fps);
    motion
        .poses
        .iter()
        .map(|pose| {
            let frame = frustum.apply(&hmd_frame_from_body(&pose.world(skeleton)), scenario);
            encoder.encode(&frame)
        })
        .collect()
}

/// Read, retarget, resample and encode one clip.
pub fn prepare_clip(
    path: &Path,
    name: &str,
    skeleton: &Skeleton,
    frustum: &Frustum,
) -> Result<PreparedClip, DatasetError> {
    let bvh = read_bvh(path)?;
    let origin = path.display().to_string();
    let retargeted = retarget(&bvh, skeleton, &origin)?;
    let retarget_error_m = retarget_error_m(&retargeted, &bvh, skeleton);
    let calibration = &retargeted.calibration;
    let motion = retargeted.motion.resampled(CANONICAL_FPS);
    let mc = encode_motion(&motion, skeleton, frustum, Scenario::Mc);
    let ht = encode_motion(&motion, skeleton, frustum, Scenario::Ht);
    let joints_world_m = motion.poses.iter().map(|p| p.world(skeleton).map(|j| j.position_m)).collect();
    let target_root = motion
        .poses
        .iter()
        .zip(&mc)
        .map(|(p, e)| {
            let heading_from_world = e.heading.rotation.conjugate();
            (heading_from_world * p.local_rotations[joint::PELVIS], e.heading.inverse_transform_point(p.root_m))
        })
        .collect();
    Ok(PreparedClip {
        name: name.to_string(),
        source: calibration.rig.name,
        features_mc: mc.iter().map(|e| e.features).collect(),
        features_ht: ht.iter().map(|e| e.features).collect(),
        visible_ht: ht.iter().map(|e| e.observed).collect(),
        heading_yaw_rad: mc
            .iter()
            .map(|e| crate::rotation::heading_yaw_rad(e.heading.rotation).unwrap_or(0.0))
            .collect(),
        heading_origin_m: mc.iter().map(|e| e.heading.position_m).collect(),
        joints_world_m,
        target_root,
        retarget_error_m,
        motion,
    })
}

/// Mean distance [m] between the retargeted head, left and right wrist and the source's
/// (scaled and floor-shifted like the root), over the source frames.
pub fn retarget_error_m(
    retargeted: &crate::retarget::Retargeted,
    bvh: &crate::bvh::Bvh,
    skeleton: &Skeleton,
) -> [f32; 3] {
    let mut sum = [0.0f64; 3];
    for (f, pose) in retargeted.motion.poses.iter().enumerate() {
        let canonical = pose.world(skeleton);
        let source = retargeted.source_world(bvh, f);
        for (k, j) in [joint::HEAD, joint::LEFT_WRIST, joint::RIGHT_WRIST].into_iter().enumerate() {
            if let Some(p) = retargeted.source_position_m(&source, j) {
                sum[k] += f64::from((canonical[j].position_m - p).length());
            }
        }
    }
    let n = retargeted.motion.len().max(1) as f64;
    sum.map(|e| (e / n) as f32)
}

#[derive(Debug, Serialize, Deserialize)]
struct ClipEntry {
    name: String,
    source: String,
    frames: usize,
}

fn f32_bytes(values: impl IntoIterator<Item = f32>) -> Vec<u8> {
    values.into_iter().flat_map(f32::to_le_bytes).collect()
}

fn i64_bytes(values: impl IntoIterator<Item = i64>) -> Vec<u8> {
    values.into_iter().flat_map(i64::to_le_bytes).collect()
}

/// Write prepared clips as one safetensors file (layout in the module doc).
pub fn write_prepared(
    clips: &[PreparedClip],
    split: &str,
    skeleton: &Skeleton,
    frustum: &Frustum,
    out: &Path,
) -> Result<(), DatasetError> {
    let err = |why: String| DatasetError::Write { path: out.display().to_string(), why };
    let n: usize = clips.iter().map(|c| c.motion.len()).sum();
    let mut offsets = vec![0i64];
    for c in clips {
        offsets.push(offsets[offsets.len() - 1] + c.motion.len() as i64);
    }
    let all = || clips.iter();
    let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = vec![
        ("clip_offsets".into(), Dtype::I64, vec![clips.len() + 1], i64_bytes(offsets)),
        (
            "features_mc".into(),
            Dtype::F32,
            vec![n, 5, 18],
            f32_bytes(all().flat_map(|c| c.features_mc.iter().flatten().copied())),
        ),
        (
            "features_ht".into(),
            Dtype::F32,
            vec![n, 5, 18],
            f32_bytes(all().flat_map(|c| c.features_ht.iter().flatten().copied())),
        ),
        (
            "visible_ht".into(),
            Dtype::U8,
            vec![n, 2],
            all().flat_map(|c| c.visible_ht.iter().flat_map(|v| v.map(u8::from))).collect(),
        ),
        (
            "local_rot6d".into(),
            Dtype::F32,
            vec![n, JOINT_COUNT, 6],
            f32_bytes(all().flat_map(|c| {
                c.motion.poses.iter().flat_map(|p| p.local_rotations.iter().flat_map(|q| quat_to_6d(*q)))
            })),
        ),
        (
            "root_world_m".into(),
            Dtype::F32,
            vec![n, 3],
            f32_bytes(all().flat_map(|c| c.motion.poses.iter().flat_map(|p| p.root_m.to_array()))),
        ),
        (
            "joints_world_m".into(),
            Dtype::F32,
            vec![n, JOINT_COUNT, 3],
            f32_bytes(all().flat_map(|c| c.joints_world_m.iter().flat_map(|js| js.iter().flat_map(|p| p.to_array())))),
        ),
        (
            "heading_yaw_rad".into(),
            Dtype::F32,
            vec![n],
            f32_bytes(all().flat_map(|c| c.heading_yaw_rad.iter().copied())),
        ),
        (
            "heading_origin_m".into(),
            Dtype::F32,
            vec![n, 3],
            f32_bytes(all().flat_map(|c| c.heading_origin_m.iter().flat_map(|p| p.to_array()))),
        ),
        (
            "target_root_rot6d".into(),
            Dtype::F32,
            vec![n, 6],
            f32_bytes(all().flat_map(|c| c.target_root.iter().flat_map(|(q, _)| quat_to_6d(*q)))),
        ),
        (
            "target_root_m".into(),
            Dtype::F32,
            vec![n, 3],
            f32_bytes(all().flat_map(|c| c.target_root.iter().flat_map(|(_, p)| p.to_array()))),
        ),
        (
            "skeleton_offsets_m".into(),
            Dtype::F32,
            vec![JOINT_COUNT, 3],
            f32_bytes(skeleton.offsets_m.iter().flat_map(|o| o.to_array())),
        ),
        (
            "skeleton_parents".into(),
            Dtype::I64,
            vec![JOINT_COUNT],
            i64_bytes(PARENTS.iter().map(|p| p.map_or(-1, |p| p as i64))),
        ),
    ];
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let views = tensors
        .iter()
        .map(|(name, dtype, shape, bytes)| {
            TensorView::new(*dtype, shape.clone(), bytes).map(|v| (name.clone(), v)).map_err(|e| err(e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let entries: Vec<ClipEntry> = clips
        .iter()
        .map(|c| ClipEntry { name: c.name.clone(), source: c.source.to_string(), frames: c.motion.len() })
        .collect();
    let metadata: HashMap<String, String> = [
        ("format", "nemo-prepared".to_string()),
        ("version", PREPARED_FORMAT_VERSION.to_string()),
        ("fps", CANONICAL_FPS.to_string()),
        ("split", split.to_string()),
        ("clips", to_json(&entries)),
        ("frustum", to_json(frustum)),
        ("eyes_from_head_joint_m", to_json(&EYES_FROM_HEAD_JOINT_M.to_array())),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    safetensors::serialize_to_file(views, Some(metadata), out).map_err(|e| err(e.to_string()))
}

/// JSON text of a plain value; serialising these structs cannot fail.
fn to_json<T: Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_default()
}
