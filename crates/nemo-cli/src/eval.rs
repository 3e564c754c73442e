//! `nemo eval`: the shipped weights on a split, on the Rust path, with the Python
//! evaluation's metrics, table and JSON keys.

use std::path::PathBuf;

use anyhow::{Context, Result};
use glam::{Quat, Vec3};
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use nemo_core::dataset::{PreparedClip, prepare_clip, split_clips};
use nemo_core::headset::{FEATURE_COUNT, HmdFrame, Pose6, hmd_frame_from_body};
use nemo_core::metrics::{
    Metrics, ReentryJumps, SETTLED_FRAMES, TrackedHandErrors, markdown_table, mean_over_sequences, sequence_metrics,
};
use nemo_core::model::{
    FaultCounts, HmdNemo, OutputSmoothing, ReentryEasing, Session, ShownBody, body_pose_from_output, is_usable,
};
use nemo_core::skeleton::{JOINT_COUNT, Skeleton};
use nemo_core::visibility::{Frustum, Scenario};
use nemo_fit::refine::{FitMode, FitSettings, Refiner};
use rayon::prelude::*;

/// Which clips of the split to evaluate.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Subset {
    All,
    /// The clips training holds out for validation (1 in 20 by a CRC-32 of the clip's path,
    /// as `nemo_torch.data.validation_clips`): tune anything on these, never on `test`.
    Validation,
}

#[derive(clap::Args)]
pub struct Args {
    /// HMD-NeMo weights: weights/nemo.pt or .safetensors.
    #[arg(long)]
    weights: PathBuf,
    /// Folder laid out like ../shared/data/motion, with its splits.json.
    #[arg(long)]
    data: PathBuf,
    #[arg(long)]
    split: String,
    #[arg(long)]
    scenario: Scenario,
    /// Write the metrics here as JSON (the Python evaluation's keys).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Worker threads (clips run in parallel; each clip is one stream).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Run with the weight matrices rounded to bf16 (what `nemo bench --bf16` times).
    #[arg(long)]
    bf16: bool,
    /// Refine each frame's body onto the observed head and hands (nemo-fit). `none` keeps the
    /// network's metrics comparable with the Python evaluation.
    #[arg(long, default_value = "none")]
    fit: FitMode,
    #[arg(long, value_enum, default_value = "all")]
    subset: Subset,
    /// Without a fit, ease a returning hand's arm onto the network's output over this many
    /// frames, as a `Session` does (0: the network's body as it is). A fit eases the arm
    /// itself and gets the network's body as it is.
    #[arg(long, default_value_t = nemo_core::model::REENTRY_EASING_FRAMES)]
    reentry_easing: u32,
    /// Without a fit, smooth the network's body frame to frame at this strength, as a
    /// `Session` does (0: the network's body as it is; 1: the strongest). A fit gets the
    /// network's body as it is.
    #[arg(long, default_value_t = nemo_core::model::OUTPUT_SMOOTHING_STRENGTH)]
    smoothing: f32,
}

/// What the headset observed at frame `f` of a prepared clip: the true head and wrists, each
/// hand only while it is tracked (`[left, right]`).
fn observed_frame(clip: &PreparedClip, f: usize, tracked: [bool; 2], skeleton: &Skeleton) -> HmdFrame {
    let frame = hmd_frame_from_body(&clip.motion.poses[f].world(skeleton));
    let [left, right] = tracked;
    HmdFrame { left_hand: frame.left_hand.filter(|_| left), right_hand: frame.right_hand.filter(|_| right), ..frame }
}

/// Whether each hand is tracked at each frame of a clip under `scenario`.
pub fn tracked(clip: &PreparedClip, scenario: Scenario) -> Vec<[bool; 2]> {
    match scenario {
        Scenario::Mc => vec![[true, true]; clip.motion.len()],
        Scenario::Ht => clip.visible_ht.clone(),
    }
}

/// Predicted local rotations and world joints of one prepared clip, streamed frame by frame,
/// and the frames whose network output was not usable (`is_usable`) (the previous body stands in, as a
/// `Session` does; `nemo eval` reports the count). A returning arm is eased by `easing`, as a
/// `Session` does, after smoothing the network's body as a `Session` does (`shown`; the caller
/// passes `ShownBody::NETWORK` with a fit, as `RefinedSession` does).
pub fn predict(
    model: &HmdNemo,
    clip: &PreparedClip,
    scenario: Scenario,
    skeleton: &Skeleton,
    fit: FitMode,
    mut shown: ShownBody,
) -> (Vec<[Quat; JOINT_COUNT]>, Vec<[Vec3; JOINT_COUNT]>, FaultCounts) {
    let mut faults = FaultCounts::default();
    let mut last = nemo_core::model::rest_pose(skeleton);
    let mut session = Session::new(model);
    let mut refiner = Refiner::new(FitSettings { mode: fit, ..FitSettings::default() });
    let mut rotations = Vec::with_capacity(clip.motion.len());
    let mut joints = Vec::with_capacity(clip.motion.len());
    for (f, &observed) in tracked(clip, scenario).iter().enumerate() {
        let features: &[f32; FEATURE_COUNT] = match scenario {
            Scenario::Mc => &clip.features_mc[f],
            Scenario::Ht => &clip.features_ht[f],
        };
        let out = session.step_features(features, observed, None);
        let heading =
            Pose6 { rotation: Quat::from_rotation_y(clip.heading_yaw_rad[f]), position_m: clip.heading_origin_m[f] };
        let network = body_pose_from_output(out, &heading, skeleton, 1.0);
        let network = if is_usable(&network) {
            shown.apply(observed, &last, network, skeleton)
        } else {
            faults.bad_outputs += 1;
            shown.reset();
            last
        };
        let body = if fit == FitMode::None {
            network
        } else {
            *refiner.refine(&network, &observed_frame(clip, f, observed, skeleton), skeleton, 1.0)
        };
        last = body;
        rotations.push(body.local_rotations);
        joints.push(body.joints_m);
    }
    (rotations, joints, faults)
}

pub fn run(args: &Args) -> Result<()> {
    rayon::ThreadPoolBuilder::new().num_threads(args.threads).build_global().ok();
    // The settings' ranges are checked (by `ReentryEasing::new`, `OutputSmoothing::new`) before
    // the weights are read.
    let shown = if args.fit == FitMode::None {
        ShownBody { easing: ReentryEasing::new(args.reentry_easing)?, smoothing: OutputSmoothing::new(args.smoothing)? }
    } else {
        ShownBody::NETWORK
    };
    let loaded = HmdNemo::load(&args.weights)?;
    let model = if args.bf16 { loaded.to_bf16() } else { loaded };
    let skeleton = Skeleton::neutral();
    let mut clips = split_clips(&args.data, &args.split)?;
    if args.subset == Subset::Validation {
        clips.retain(|path| crc32fast::hash(crate::prepare::clip_name(&args.data, path).as_bytes()) % 20 == 0);
    }
    let bar = ProgressBar::new(clips.len() as u64).with_style(
        ProgressStyle::with_template("eval [{bar:40}] {pos}/{len} clips, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let per_clip: Vec<(Metrics, usize, ReentryJumps, TrackedHandErrors, FaultCounts)> = clips
        .par_iter()
        .progress_with(bar)
        .map(|path| {
            let clip = prepare_clip(path, "clip", &skeleton, &Frustum::default())?;
            let (rot, joints, faults) = predict(&model, &clip, args.scenario, &skeleton, args.fit, shown);
            let gt_rot: Vec<[Quat; JOINT_COUNT]> = clip.motion.poses.iter().map(|p| p.local_rotations).collect();
            let tracked = tracked(&clip, args.scenario);
            Ok((
                sequence_metrics(&rot, &gt_rot, &joints, &clip.joints_world_m, f64::from(clip.motion.fps)),
                clip.motion.len(),
                ReentryJumps::of_sequence(&joints, &clip.joints_world_m, &tracked),
                TrackedHandErrors::of_sequence(&joints, &clip.joints_world_m, &tracked),
                faults,
            ))
        })
        .collect::<Result<_>>()?;
    let frames = per_clip.iter().map(|(_, n, _, _, _)| n).sum();
    let mut jumps = ReentryJumps::default();
    let mut hands = TrackedHandErrors::default();
    let mut faults = FaultCounts::default();
    for (_, _, j, h, f) in &per_clip {
        jumps.extend(j);
        hands.extend(h);
        faults.bad_outputs += f.bad_outputs;
    }
    let metrics: Vec<Metrics> = per_clip.into_iter().map(|(m, _, _, _, _)| m).collect();
    let summary = mean_over_sequences(&metrics, frames);
    let label = format!(
        "{} ({}, Rust{})",
        args.weights.display(),
        match args.scenario {
            Scenario::Mc => "MC",
            Scenario::Ht => "HT",
        },
        if args.bf16 { ", bf16 weights" } else { "" }
    );
    let label = match args.fit {
        FitMode::None => {
            let (easing, smoothing) = (shown.easing.frames(), shown.smoothing.strength());
            let mut label = label;
            if smoothing > 0.0 {
                label = format!("{label}, smoothing {smoothing}");
            }
            if easing > 0 {
                label = format!("{label}, re-entry easing {easing} frames");
            }
            label
        }
        fit => format!("{label}, fit {fit}"),
    };
    print!("{}", markdown_table(&[(label, summary)]));
    println!("\n{} clips, {} frames", summary.clips, summary.frames);
    let mut json = serde_json::to_value(summary)?;
    json["fit"] = serde_json::Value::from(args.fit.to_string());
    json["reentry_easing_frames"] = shown.easing.frames().into();
    json["output_smoothing"] = shown.smoothing.strength().into();
    // Prepared clips carry encoded features, so the headset's fault policy (held heads,
    // restarts) has nothing to do here: only the network's own unusable outputs can occur.
    println!("faults: {faults}");
    json["faults"] = crate::faults::to_json(&faults);
    if let Some((pred_cm, gt_cm)) = jumps.mean_cm() {
        println!("re-entry jump: {pred_cm:.2} cm (ground truth {gt_cm:.2} cm) over {} re-entries", jumps.events());
        json["reentry_jump_cm"] = pred_cm.into();
        json["reentry_jump_gt_cm"] = gt_cm.into();
        json["reentry_events"] = jumps.events().into();
        if let Some((pred_cm, gt_cm)) = jumps.window_mean_cm() {
            println!(
                "largest per-frame arm displacement over the {} frames from a re-entry: {pred_cm:.2} cm (ground truth {gt_cm:.2} cm)",
                nemo_core::metrics::REENTRY_WINDOW_FRAMES
            );
            json["reentry_window_jump_cm"] = pred_cm.into();
            json["reentry_window_jump_gt_cm"] = gt_cm.into();
        }
        if let Some((pred_cm, gt_cm, events)) = jumps.settle_mean_cm() {
            println!(
                "largest per-frame arm displacement over frames {}–{} after a re-entry: {pred_cm:.2} cm (ground truth {gt_cm:.2} cm) over {events} re-entries",
                nemo_core::metrics::REENTRY_WINDOW_FRAMES,
                nemo_core::metrics::SETTLE_WINDOW_FRAMES - 1
            );
            json["reentry_settle_jump_cm"] = pred_cm.into();
            json["reentry_settle_jump_gt_cm"] = gt_cm.into();
        }
    }
    if let Some(settled_cm) = hands.settled_median_cm() {
        println!(
            "tracked hands, after {SETTLED_FRAMES} tracked frames: median wrist error {settled_cm:.2} cm over {} hand-frames",
            hands.settled_m.len()
        );
        json["tracked_hand_settled_cm"] = settled_cm.into();
        json["tracked_hand_error_since_reentry_cm"] = hands.curve_cm().into();
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
