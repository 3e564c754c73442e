//! `nemo log from-bvh` and `nemo log info`.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Subcommand;
use nemo_core::bvh::read_bvh;
use nemo_core::dataset::CANONICAL_FPS;
use nemo_core::log::{TrackingLog, log_from_motion, read_log, write_log};
use nemo_core::motion::{Motion, chained};
use nemo_core::retarget::retarget;
use nemo_core::skeleton::Skeleton;
use nemo_core::visibility::{Frustum, Scenario};

#[derive(Subcommand)]
pub enum LogCommand {
    /// Make a tracking log from BVH clips: what a headset would have recorded, with the
    /// retargeted NeMo-22 motion as ground truth. Several clips play one after another, each
    /// continuing where the previous one ended (a cut between takes, not a blend).
    FromBvh {
        #[arg(required = true)]
        clips: Vec<PathBuf>,
        /// mc: motion controllers, hands always tracked; ht: hand tracking, hands outside the
        /// headset's frustum are null.
        #[arg(long)]
        scenario: Scenario,
        #[arg(long)]
        out: PathBuf,
        /// Start this many seconds into the clip.
        #[arg(long, default_value_t = 0.0)]
        start_s: f32,
        /// Keep at most this many seconds.
        #[arg(long)]
        duration_s: Option<f32>,
    },
    /// Frames, duration, rate, tracked fraction per hand, ground truth.
    Info { file: PathBuf },
}

pub fn run(command: &LogCommand) -> Result<()> {
    match command {
        LogCommand::FromBvh { clips, scenario, out, start_s, duration_s } => {
            from_bvh(clips, *scenario, out, *start_s, *duration_s)
        }
        LogCommand::Info { file } => info(file),
    }
}

fn from_bvh(clips: &[PathBuf], scenario: Scenario, out: &Path, start_s: f32, duration_s: Option<f32>) -> Result<()> {
    let skeleton = Skeleton::neutral();
    let parts = clips
        .iter()
        .map(|clip| {
            Ok(retarget(&read_bvh(clip)?, &skeleton, &clip.display().to_string())?.motion.resampled(CANONICAL_FPS))
        })
        .collect::<Result<Vec<_>>>()?;
    let motion = chained(&parts);
    let clip = &clips[0];
    let first = (start_s * CANONICAL_FPS).round() as usize;
    let count = duration_s.map_or(usize::MAX, |d| (d * CANONICAL_FPS).round() as usize + 1);
    let poses: Vec<_> = motion.poses.iter().skip(first).take(count).copied().collect();
    if poses.is_empty() {
        bail!("{}: --start-s {start_s} is past the clip's end ({:.2} s)", clip.display(), motion.duration_s());
    }
    let source = clips.iter().map(|c| c.display().to_string()).collect::<Vec<_>>().join(" + ");
    let log = log_from_motion(&Motion { fps: CANONICAL_FPS, poses }, &skeleton, &Frustum::default(), scenario, &source);
    write_log(&log, out).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", out.display()))?;
    println!("wrote {}: {}", out.display(), summary(&log));
    Ok(())
}

fn summary(log: &TrackingLog) -> String {
    let [l, r] = log.tracked_fraction();
    format!(
        "{} frames, {:.2} s, {:.2} Hz, left hand tracked {:.1} %, right hand tracked {:.1} %, ground truth: {}",
        log.frames.len(),
        log.duration_s(),
        log.mean_rate_hz(),
        100.0 * l,
        100.0 * r,
        if log.has_ground_truth() { "yes" } else { "no" }
    )
}

fn info(file: &Path) -> Result<()> {
    let log = read_log(file)?;
    println!("{}", file.display());
    println!("  source: {}", log.header.source);
    if let Some(s) = &log.header.scenario {
        println!("  scenario: {s}");
    }
    let [l, r] = log.tracked_fraction();
    println!("  frames: {}", log.frames.len());
    println!("  duration: {:.3} s", log.duration_s());
    println!(
        "  rate: {:.3} Hz (mean of the timestamps){}",
        log.mean_rate_hz(),
        log.header.fps.map(|f| format!(", nominal {f} Hz")).unwrap_or_default()
    );
    println!("  left hand tracked: {:.1} % of frames", 100.0 * l);
    println!("  right hand tracked: {:.1} % of frames", 100.0 * r);
    println!("  ground truth: {}", if log.has_ground_truth() { "yes (NeMo-22)" } else { "no" });
    Ok(())
}
