//! The reconstructed motion out, in files animation tools open: a glTF 2.0 animation on the
//! character itself ([`gltf`]) and NeMo-22 as BVH ([`bvh`]). Both stream — frames go to disk
//! as they come, so an hour-long log exports in bounded memory — and both write to a
//! `NAME.partial` beside the target and rename it into place only when complete, so a failed
//! or interrupted export never leaves a half file under the final name.

pub mod bvh;
pub mod gltf;

use std::io::Write;
use std::path::{Path, PathBuf};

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
