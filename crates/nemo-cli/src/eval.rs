//! `nemo eval`: the shipped weights on a split, on the Rust path, with the Python
//! evaluation's metrics, table and JSON keys.

use std::path::PathBuf;

use anyhow::{Context, Result};
use glam::{Quat, Vec3};
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use nemo_core::dataset::{PreparedClip, prepare_clip, split_clips};
use nemo_core::headset::{FEATURE_COUNT, Pose6};
use nemo_core::metrics::{Metrics, markdown_table, mean_over_sequences, sequence_metrics};
use nemo_core::model::{HmdNemo, Session, body_pose_from_output};
use nemo_core::skeleton::{JOINT_COUNT, Skeleton};
use nemo_core::visibility::{Frustum, Scenario};
use rayon::prelude::*;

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
}

/// Predicted local rotations and world joints of one prepared clip, streamed frame by frame.
pub fn predict(
    model: &HmdNemo,
    clip: &PreparedClip,
    scenario: Scenario,
    skeleton: &Skeleton,
) -> (Vec<[Quat; JOINT_COUNT]>, Vec<[Vec3; JOINT_COUNT]>) {
    let mut session = Session::new(model);
    let mut rotations = Vec::with_capacity(clip.motion.len());
    let mut joints = Vec::with_capacity(clip.motion.len());
    for f in 0..clip.motion.len() {
        let (features, observed): (&[f32; FEATURE_COUNT], [bool; 2]) = match scenario {
            Scenario::Mc => (&clip.features_mc[f], [true, true]),
            Scenario::Ht => (&clip.features_ht[f], clip.visible_ht[f]),
        };
        let out = session.step_features(features, observed, None);
        let heading =
            Pose6 { rotation: Quat::from_rotation_y(clip.heading_yaw_rad[f]), position_m: clip.heading_origin_m[f] };
        let body = body_pose_from_output(out, &heading, skeleton, 1.0);
        rotations.push(body.local_rotations);
        joints.push(body.joints_m);
    }
    (rotations, joints)
}

pub fn run(args: &Args) -> Result<()> {
    rayon::ThreadPoolBuilder::new().num_threads(args.threads).build_global().ok();
    let loaded = HmdNemo::load(&args.weights)?;
    let model = if args.bf16 { loaded.to_bf16() } else { loaded };
    let skeleton = Skeleton::neutral();
    let clips = split_clips(&args.data, &args.split)?;
    let bar = ProgressBar::new(clips.len() as u64).with_style(
        ProgressStyle::with_template("eval [{bar:40}] {pos}/{len} clips, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let per_clip: Vec<(Metrics, usize)> = clips
        .par_iter()
        .progress_with(bar)
        .map(|path| {
            let clip = prepare_clip(path, "clip", &skeleton, &Frustum::default())?;
            let (rot, joints) = predict(&model, &clip, args.scenario, &skeleton);
            let gt_rot: Vec<[Quat; JOINT_COUNT]> = clip.motion.poses.iter().map(|p| p.local_rotations).collect();
            Ok((
                sequence_metrics(&rot, &gt_rot, &joints, &clip.joints_world_m, f64::from(clip.motion.fps)),
                clip.motion.len(),
            ))
        })
        .collect::<Result<_>>()?;
    let frames = per_clip.iter().map(|(_, n)| n).sum();
    let metrics: Vec<Metrics> = per_clip.into_iter().map(|(m, _)| m).collect();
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
    print!("{}", markdown_table(&[(label, summary)]));
    println!("\n{} clips, {} frames", summary.clips, summary.frames);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
