//! `nemo run`: a tracking log through HMD-NeMo, one frame at a time, as an engine would; the
//! body per frame as JSON Lines, as a glTF animation on a character or as BVH (`--out`'s
//! extension picks), and the metrics when the log carries ground truth.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use glam::{Quat, Vec3};
use nemo_avatar::avatar::Avatar;
use nemo_avatar::export::MotionFile;
use nemo_avatar::mannequin::mannequin_glb;
use nemo_core::dataset::CANONICAL_FPS;
use nemo_core::log::{TrackingLog, read_log, resample};
use nemo_core::metrics::{markdown_table, mean_over_sequences, sequence_metrics};
use nemo_core::model::{HmdNemo, OutputSmoothing, ReentryEasing};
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
    /// Where the motion goes, by extension: `.jsonl` (JSON Lines `{t, root, rotations[22]
    /// (x, y, z, w), joints[22]}`), `.glb` / `.gltf` (the avatar with the motion as a glTF
    /// animation, 60 Hz LINEAR), `.bvh` (NeMo-22 on the user's scaled bones, centimetres, ZXY).
    #[arg(long)]
    out: PathBuf,
    /// The character a `.glb`/`.gltf` export animates (any humanoid .glb or .vrm); default the
    /// generated mannequin.
    #[arg(long)]
    avatar: Option<PathBuf>,
    /// With a glTF export: the log's motion capture as a second animation (needs ground truth).
    #[arg(long)]
    with_ground_truth: bool,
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
    /// With `--fit none`: frames over which a returning hand's arm is eased onto the network's
    /// output (default 5; 0: the network's body as it is). A fit eases the arm itself.
    #[arg(long)]
    reentry_easing: Option<u32>,
    /// With `--fit none`: the strength the network's body is smoothed with frame to frame
    /// (default 0.25; 0: the network's body as it is; 1: the strongest).
    #[arg(long)]
    smoothing: Option<f32>,
    /// Write the summary here as JSON: frames, fault counts, and the metrics when the log has
    /// ground truth (`nemo eval`'s keys).
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Where `nemo run` writes the motion (by `--out`'s extension): bodies as JSON Lines, or a
/// motion file (glTF or BVH, `nemo_avatar::export::MotionFile`).
enum Output {
    Jsonl(std::io::BufWriter<std::fs::File>, PathBuf),
    Motion { file: MotionFile, ground_truth: bool },
}

impl Output {
    fn create(args: &Args, log: &TrackingLog, name: &str, skeleton: &Skeleton) -> Result<Self> {
        let ext = args.out.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        let gltf = matches!(ext.as_str(), "glb" | "gltf");
        if args.with_ground_truth && !gltf {
            anyhow::bail!(
                "--with-ground-truth adds an animation to a .glb or .gltf export, not to {}",
                args.out.display()
            );
        }
        if args.avatar.is_some() && !gltf {
            anyhow::bail!("--avatar is for a .glb or .gltf export, not {}", args.out.display());
        }
        if matches!(ext.as_str(), "jsonl" | "json" | "ndjson") {
            let file =
                std::fs::File::create(&args.out).with_context(|| format!("cannot write {}", args.out.display()))?;
            return Ok(Self::Jsonl(std::io::BufWriter::new(file), args.out.clone()));
        }
        if !gltf && ext != "bvh" {
            anyhow::bail!(
                "{}: unknown output format '.{ext}': use .jsonl (bodies), .glb or .gltf (animation), .bvh",
                args.out.display()
            );
        }
        let (bytes, avatar) = match &args.avatar {
            Some(path) => {
                let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
                let avatar = Avatar::from_bytes(&bytes, path)?;
                (bytes, avatar)
            }
            None => (mannequin_glb(&Skeleton::neutral()), Avatar::mannequin()?),
        };
        let ground_truth = args.with_ground_truth;
        if ground_truth && !log.has_ground_truth() {
            anyhow::bail!("{}: --with-ground-truth, but the log has no ground truth", args.log.display());
        }
        let mut names = vec![name.to_string()];
        if ground_truth {
            names.push(format!("{name} (motion capture)"));
        }
        let file = MotionFile::create(&args.out, &avatar, &bytes, skeleton, log.frames.len(), &names)?;
        Ok(Self::Motion { file, ground_truth })
    }

    fn frame(
        &mut self,
        k: usize,
        time_s: f64,
        body: &nemo_core::model::BodyPose,
        ground_truth: Option<&nemo_core::motion::Pose>,
        neutral: &Skeleton,
    ) -> Result<()> {
        match self {
            Self::Jsonl(out, path) => {
                let line = serde_json::json!({
                    "t": time_s,
                    "root": body.root_m.to_array(),
                    "rotations": body.local_rotations.iter().map(|r| q(*r)).collect::<Vec<_>>(),
                    "joints": body.joints_m.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
                });
                writeln!(out, "{line}").with_context(|| format!("cannot write {}", path.display()))?;
            }
            Self::Motion { file, ground_truth: with_gt } => {
                file.push(0, k, body)?;
                if *with_gt {
                    let gt = ground_truth.with_context(|| format!("frame {k} has no ground truth"))?;
                    let mut truth = nemo_core::model::rest_pose(neutral);
                    truth.local_rotations = gt.local_rotations;
                    truth.root_m = gt.root_m;
                    truth.joints_m = gt.world(neutral).map(|j| j.position_m);
                    file.push(1, k, &truth)?;
                }
            }
        }
        Ok(())
    }

    fn finish(self) -> Result<()> {
        match self {
            Self::Jsonl(mut out, path) => out.flush().with_context(|| format!("cannot write {}", path.display()))?,
            Self::Motion { file, .. } => {
                for line in file.finish()? {
                    println!("{line}");
                }
            }
        }
        Ok(())
    }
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
    anyhow::ensure!(!log.frames.is_empty(), "{}: the log has no frames", args.log.display());
    let skeleton = Skeleton::neutral();
    let mut session = RefinedSession::new(&model, args.fit);
    session.session_mut().set_threads(args.threads)?;
    if let Some(frames) = args.reentry_easing {
        anyhow::ensure!(
            args.fit == FitMode::None,
            "--reentry-easing is the session's easing without a fit; --fit {} eases a returning arm itself",
            args.fit
        );
        session.set_reentry_easing(ReentryEasing::new(frames)?);
    }
    if let Some(strength) = args.smoothing {
        anyhow::ensure!(
            args.fit == FitMode::None,
            "--smoothing is the session's smoothing without a fit; --fit {} gets the network's body as it is",
            args.fit
        );
        session.set_output_smoothing(OutputSmoothing::new(strength)?);
    }
    let mut digest = Digest::default();
    let mut fit_seconds = Vec::with_capacity(log.frames.len());
    let name = args.log.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "nemo".into());
    let mut out = Output::create(args, &log, &name, session.session().skeleton())?;
    let (mut rotations, mut joints): (Vec<[Quat; JOINT_COUNT]>, Vec<[Vec3; JOINT_COUNT]>) = (Vec::new(), Vec::new());
    let bar = crate::progress::frames_bar(log.frames.len(), "run");
    let started = Instant::now();
    for (k, frame) in log.frames.iter().enumerate() {
        let body = *session.step(&frame.hmd);
        digest.body(&body);
        fit_seconds.push(session.last_fit_seconds());
        if log.has_ground_truth() {
            // Kept only for the metrics: a log without ground truth streams in bounded memory.
            rotations.push(body.local_rotations);
            joints.push(body.joints_m);
        }
        out.frame(k, frame.time_s, &body, frame.ground_truth.as_ref(), &skeleton)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    out.finish()?;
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
