//! `nemo run`: a tracking log through HMD-NeMo, one frame at a time, as an engine would; the
//! body per frame as JSON Lines, and the metrics when the log carries ground truth.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use glam::{Quat, Vec3};
use nemo_core::dataset::CANONICAL_FPS;
use nemo_core::log::{read_log, resample};
use nemo_core::metrics::{markdown_table, mean_over_sequences, sequence_metrics};
use nemo_core::model::HmdNemo;
use nemo_core::skeleton::{JOINT_COUNT, Skeleton};
use nemo_fit::refine::{FitMode, RefinedSession};

#[derive(clap::Args)]
pub struct Args {
    /// HMD-NeMo weights: weights/nemo.pt or .safetensors.
    #[arg(long)]
    weights: PathBuf,
    /// The tracking log (.nemolog), any rate: resampled to 60 Hz.
    #[arg(long)]
    log: PathBuf,
    /// The body per frame: JSON Lines `{t, root, rotations[22] (x, y, z, w), joints[22]}`.
    #[arg(long)]
    out: PathBuf,
    /// Threads for each frame's products (the same bits at any count).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Print a digest of every output frame's bits (FNV-1a 64 over each body's rotations,
    /// root and joints, in order): equal digests mean bit-identical runs.
    #[arg(long)]
    digest: bool,
    /// Refine each frame onto the observed head and hands: none, l2, robust, or auto (L2 with
    /// motion controllers, robust once hand tracking loses a hand, as the paper).
    #[arg(long, default_value = "auto")]
    fit: FitMode,
    /// Write the summary here as JSON: frames, fault counts, and the metrics when the log has
    /// ground truth (`nemo eval`'s keys).
    #[arg(long)]
    json: Option<PathBuf>,
}

fn q(v: Quat) -> [f32; 4] {
    [v.x, v.y, v.z, v.w]
}

/// FNV-1a 64 over the bits of every output frame, folded one body at a time.
#[derive(Debug, Clone, Copy)]
pub struct Digest(u64);

impl Default for Digest {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    fn floats(&mut self, values: impl IntoIterator<Item = f32>) {
        for v in values {
            for b in v.to_bits().to_le_bytes() {
                self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }

    pub fn body(&mut self, body: &nemo_core::model::BodyPose) {
        self.floats(body.local_rotations.iter().flat_map(|r| q(*r)));
        self.floats(body.root_m.to_array());
        self.floats(body.joints_m.iter().flat_map(|p| p.to_array()));
    }

    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

pub fn run(args: &Args) -> Result<()> {
    let model = HmdNemo::load(&args.weights)?;
    let log = resample(&read_log(&args.log)?, f64::from(CANONICAL_FPS))?;
    let skeleton = Skeleton::neutral();
    let mut session = RefinedSession::new(&model, args.fit);
    session.session_mut().set_threads(args.threads)?;
    let mut digest = Digest::default();
    let mut fit_seconds = Vec::with_capacity(log.frames.len());
    let mut out = std::io::BufWriter::new(
        std::fs::File::create(&args.out).with_context(|| format!("cannot write {}", args.out.display()))?,
    );
    let (mut rotations, mut joints): (Vec<[Quat; JOINT_COUNT]>, Vec<[Vec3; JOINT_COUNT]>) = (Vec::new(), Vec::new());
    let started = Instant::now();
    for frame in &log.frames {
        let body = *session.step(&frame.hmd);
        digest.body(&body);
        fit_seconds.push(session.last_fit_seconds());
        rotations.push(body.local_rotations);
        joints.push(body.joints_m);
        let line = serde_json::json!({
            "t": frame.time_s,
            "root": body.root_m.to_array(),
            "rotations": body.local_rotations.iter().map(|r| q(*r)).collect::<Vec<_>>(),
            "joints": body.joints_m.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
        });
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    if args.digest {
        println!("digest: {} over {} frames", digest.hex(), log.frames.len());
    }
    let seconds = started.elapsed().as_secs_f64();
    let [l, r] = log.tracked_fraction();
    println!(
        "{}: {} frames ({:.1} s at 60 Hz; left hand tracked {:.1} %, right {:.1} %) in {:.2} s ({:.0} frames/s) -> {}",
        args.log.display(),
        log.frames.len(),
        log.duration_s(),
        100.0 * l,
        100.0 * r,
        seconds,
        log.frames.len() as f64 / seconds,
        args.out.display()
    );
    if args.fit != FitMode::None {
        fit_seconds.sort_by(f64::total_cmp);
        let median_us = fit_seconds.get(fit_seconds.len() / 2).copied().unwrap_or(0.0) * 1e6;
        println!("fit {}: median {median_us:.0} µs per frame", args.fit);
    }
    let faults = session.session().faults();
    println!("faults: {faults}");
    let mut json = serde_json::json!({
        "log": args.log.display().to_string(),
        "frames": log.frames.len(),
        "fit": args.fit.to_string(),
        "faults": crate::faults::to_json(&faults),
    });
    if log.has_ground_truth() {
        let gt: Vec<_> = log.frames.iter().filter_map(|f| f.ground_truth).collect();
        let gt_rot: Vec<[Quat; JOINT_COUNT]> = gt.iter().map(|p| p.local_rotations).collect();
        let gt_p: Vec<[Vec3; JOINT_COUNT]> = gt.iter().map(|p| p.world(&skeleton).map(|j| j.position_m)).collect();
        let m = sequence_metrics(&rotations, &gt_rot, &joints, &gt_p, f64::from(CANONICAL_FPS));
        let summary = mean_over_sequences(&[m], log.frames.len());
        let label = format!("{} on {} (fit {})", args.weights.display(), args.log.display(), args.fit);
        print!("\n{}", markdown_table(&[(label, summary)]));
        json["metrics"] = serde_json::to_value(summary)?;
    } else {
        println!("(the log has no ground truth: no metrics)");
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let frames = log.frames.len() as u64;
    if frames > 0 && faults.fault_frames() >= frames {
        anyhow::bail!(
            "{}: every one of the {frames} output frames was a fault ({faults}): no body came from the headset data",
            args.log.display()
        );
    }
    Ok(())
}
