//! `nemo prepare`: the training tensors of one split.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use nemo_core::dataset::{PreparedClip, prepare_clip, split_clips, write_prepared};
use nemo_core::skeleton::Skeleton;
use nemo_core::visibility::Frustum;
use rayon::prelude::*;

#[derive(clap::Args)]
pub struct Args {
    /// Folder laid out like ../shared/data/motion, with its splits.json.
    #[arg(long)]
    data: PathBuf,
    /// Split to prepare (as named in splits.json).
    #[arg(long)]
    split: String,
    /// Output .safetensors file.
    #[arg(long)]
    out: PathBuf,
    /// Prepare only the first N clips of the split (sorted by path), for smoke tests.
    #[arg(long)]
    limit: Option<usize>,
    /// Hand-tracking frustum: horizontal field of view [deg].
    #[arg(long, default_value_t = Frustum::default().fov_horizontal_deg)]
    fov_h_deg: f32,
    /// Hand-tracking frustum: vertical field of view [deg].
    #[arg(long, default_value_t = Frustum::default().fov_vertical_deg)]
    fov_v_deg: f32,
}

pub fn run(args: &Args) -> Result<()> {
    let started = Instant::now();
    let mut clips = split_clips(&args.data, &args.split)?;
    if let Some(limit) = args.limit {
        clips.truncate(limit);
    }
    let skeleton = Skeleton::neutral();
    let frustum =
        Frustum { fov_horizontal_deg: args.fov_h_deg, fov_vertical_deg: args.fov_v_deg, ..Frustum::default() };
    let bar = ProgressBar::new(clips.len() as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} clips, {elapsed} elapsed, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(format!("prepare {}", args.split));
    let prepared: Vec<PreparedClip> = clips
        .par_iter()
        .progress_with(bar.clone())
        .map(|path| prepare_clip(path, &clip_name(&args.data, path), &skeleton, &frustum).map_err(anyhow::Error::from))
        .collect::<Result<_>>()?;
    bar.finish();
    write_prepared(&prepared, &args.split, &skeleton, &frustum, &args.out)?;
    report(&prepared, &args.out, started.elapsed().as_secs_f32());
    Ok(())
}

/// A clip's name: its path inside the data folder with `/` separators (what training's
/// validation split hashes).
pub(crate) fn clip_name(data: &Path, path: &Path) -> String {
    path.strip_prefix(data).unwrap_or(path).to_string_lossy().replace('\\', "/")
}

/// Per-source summary: frames, HT visibility and retargeting error.
fn report(clips: &[PreparedClip], out: &Path, seconds: f32) {
    let frames: usize = clips.iter().map(|c| c.motion.len()).sum();
    println!("wrote {} ({} clips, {frames} frames at 60 Hz) in {seconds:.1} s", out.display(), clips.len());
    println!();
    println!(
        "| source | clips | frames | HT left tracked | HT right tracked | head err cm | left wrist err cm | right wrist err cm |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut sources: Vec<&str> = clips.iter().map(|c| c.source).collect();
    sources.sort();
    sources.dedup();
    let rows = sources.into_iter().map(Some).chain(std::iter::once(None));
    for source in rows {
        let group: Vec<&PreparedClip> = clips.iter().filter(|c| source.is_none_or(|s| c.source == s)).collect();
        let n: usize = group.iter().map(|c| c.motion.len()).sum();
        let tracked =
            |k: usize| group.iter().flat_map(|c| &c.visible_ht).filter(|v| v[k]).count() as f32 / n.max(1) as f32;
        // Retargeting error: frame-weighted mean over clips.
        let err = |k: usize| {
            group.iter().map(|c| c.retarget_error_m[k] * c.motion.len() as f32).sum::<f32>() / n.max(1) as f32 * 100.0
        };
        println!(
            "| {} | {} | {n} | {:.1} % | {:.1} % | {:.2} | {:.2} | {:.2} |",
            source.unwrap_or("all"),
            group.len(),
            100.0 * tracked(0),
            100.0 * tracked(1),
            err(0),
            err(1),
            err(2)
        );
    }
}
