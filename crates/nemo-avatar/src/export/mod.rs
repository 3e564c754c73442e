//! The reconstructed motion out, in files animation tools open: a glTF 2.0 animation on the
//! character itself ([`gltf`]) and NeMo-22 as BVH ([`bvh`]). Both stream — frames go to disk
//! as they come, so an hour-long log exports in bounded memory — and both write to a
//! `NAME.partial` beside the target and rename it into place only when complete, so a failed
//! or interrupted export never leaves a half file under the final name.

pub mod bvh;
pub mod gltf;

use std::io::Write;
use std::path::{Path, PathBuf};

use nemo_core::model::BodyPose;
use nemo_core::skeleton::Skeleton;

use crate::avatar::Avatar;
use crate::retarget::{RetargetError, SkinPose};
use crate::rig::{AvatarPose, CharacterRig};

/// The rate both exports sample at [Hz]: the network's.
pub const EXPORT_RATE_HZ: f64 = 60.0;

/// Why an export failed; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{}: cannot write: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{}: nothing to export: the log has no frames", path.display())]
    NoFrames { path: PathBuf },
    #[error("{}: {expected} frames were announced, {written} written", path.display())]
    FrameCount { path: PathBuf, expected: usize, written: usize },
    #[error("{}: the avatar's file cannot be carried into the export: {message}", path.display())]
    Source { path: PathBuf, message: String },
    #[error("{}: animation {index} does not exist ({count} were declared)", path.display())]
    NoSuchAnimation { path: PathBuf, index: usize, count: usize },
    #[error("{}: the export is over glTF's 4 GiB buffer limit", path.display())]
    TooLarge { path: PathBuf },
    #[error("{}: cannot export as '.{extension}': use .glb, .gltf or .bvh", path.display())]
    Format { path: PathBuf, extension: String },
    #[error(transparent)]
    Retarget(#[from] RetargetError),
}

/// A motion file chosen by its extension — `.glb`/`.gltf` (the character with the motion as
/// glTF animations) or `.bvh` (NeMo-22) — fed one NeMo-22 body per 60 Hz frame: what
/// `nemo run --out` and the viewer's Export… write.
#[derive(Debug)]
pub enum MotionFile {
    Gltf { writer: gltf::GltfWriter, rig: CharacterRig, skin: SkinPose, pose: AvatarPose },
    Bvh(bvh::BvhWriter),
}

impl MotionFile {
    /// Start writing `frames` frames to `out` on `skeleton` (the session's body): a glTF of
    /// `avatar` (whose file is `avatar_source`) with one animation per name, or a BVH (one
    /// animation only).
    pub fn create(
        out: &Path,
        avatar: &Avatar,
        avatar_source: &[u8],
        skeleton: &Skeleton,
        frames: usize,
        names: &[String],
    ) -> Result<Self, ExportError> {
        match extension(out).as_str() {
            "glb" | "gltf" => {
                let rig = CharacterRig::new(avatar, skeleton)?;
                let writer = gltf::GltfWriter::create(out, avatar_source, &rig, names)?;
                Ok(Self::Gltf { writer, rig, skin: SkinPose::default(), pose: AvatarPose::default() })
            }
            "bvh" => Ok(Self::Bvh(bvh::BvhWriter::create(out, skeleton, frames, EXPORT_RATE_HZ)?)),
            other => Err(ExportError::Format { path: out.to_path_buf(), extension: other.to_string() }),
        }
    }

    /// Frame `frame` (counted from 0 at 60 Hz) of animation `animation`.
    pub fn push(&mut self, animation: usize, frame: usize, body: &BodyPose) -> Result<(), ExportError> {
        match self {
            Self::Gltf { writer, rig, skin, pose } => {
                rig.pose(body, skin, pose);
                pose.time_s = frame as f64 / EXPORT_RATE_HZ;
                writer.push(animation, pose)
            }
            Self::Bvh(w) if animation == 0 => w.frame(&body.local_rotations, body.root_m),
            Self::Bvh(w) => {
                Err(ExportError::NoSuchAnimation { path: w.target().to_path_buf(), index: animation, count: 1 })
            }
        }
    }

    /// Finish the file and move it into place; a line per animation saying what it holds.
    pub fn finish(self) -> Result<Vec<String>, ExportError> {
        Ok(match self {
            Self::Gltf { writer, .. } => writer
                .finish()?
                .animations
                .into_iter()
                .map(|(name, frames, channels)| {
                    format!("animation '{name}': {frames} frames at 60 Hz, {channels} channels")
                })
                .collect(),
            Self::Bvh(w) => {
                let frames = w.finish()?;
                vec![format!("BVH: {frames} frames of NeMo-22, centimetres, Y up, ZXY rotation channels")]
            }
        })
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

/// A file written under `TARGET.partial` and renamed to `TARGET` by [`PartialFile::commit`];
/// dropped without a commit, the partial file is removed.
#[derive(Debug)]
pub struct PartialFile {
    target: PathBuf,
    partial: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
}

impl PartialFile {
    pub fn create(target: &Path) -> Result<Self, ExportError> {
        let partial = partial_path(target);
        let file = std::fs::File::create(&partial)
            .map_err(|source| ExportError::Write { path: target.to_path_buf(), source })?;
        Ok(Self { target: target.to_path_buf(), partial, out: Some(std::io::BufWriter::with_capacity(1 << 16, file)) })
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), ExportError> {
        let err = |source| ExportError::Write { path: self.target.clone(), source };
        match &mut self.out {
            Some(out) => out.write_all(bytes).map_err(err),
            None => Ok(()),
        }
    }

    /// Append another file's bytes.
    pub fn append_file(&mut self, path: &Path) -> Result<u64, ExportError> {
        let err = |source| ExportError::Write { path: self.target.clone(), source };
        let mut src = std::fs::File::open(path).map_err(err)?;
        match &mut self.out {
            Some(out) => std::io::copy(&mut src, out).map_err(err),
            None => Ok(0),
        }
    }

    /// Flush, sync and rename into place.
    pub fn commit(mut self) -> Result<(), ExportError> {
        let err = |source| ExportError::Write { path: self.target.clone(), source };
        if let Some(out) = self.out.take() {
            let file = out.into_inner().map_err(|e| err(e.into_error()))?;
            file.sync_all().map_err(err)?;
        }
        std::fs::rename(&self.partial, &self.target).map_err(err)?;
        Ok(())
    }
}

impl Drop for PartialFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

fn partial_path(target: &Path) -> PathBuf {
    let mut name = target.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    target.with_file_name(name)
}
