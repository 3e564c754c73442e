//! `nemo bench`: per-frame `step` latency of one avatar against the memory-bandwidth floor
//! (one frame reads every weight once), measured in the same run.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use nemo_core::model::{HmdNemo, Session};

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    weights: PathBuf,
    /// Threads per avatar (only 1 today: a frame's work is not yet split across cores).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Refinement after the network (`none` until nemo-fit lands).
    #[arg(long, default_value = "none")]
    fit: String,
    /// Frames to time (after 200 of warm-up).
    #[arg(long, default_value_t = 2000)]
    frames: usize,
    #[arg(long)]
    json: Option<PathBuf>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn run(args: &Args) -> Result<()> {
    if args.threads != 1 {
        bail!("--threads {}: one avatar runs on one thread for now (batched sessions use more)", args.threads);
    }
    if args.fit != "none" {
        bail!("--fit {}: the refinement (nemo-fit) is not built yet; use --fit none", args.fit);
    }
    let model = HmdNemo::load(&args.weights)?;
    // Inputs: a deterministic HT-like stream, hands hidden a third of the time.
    let mut session = Session::new(&model);
    let features: Vec<[f32; 90]> = (0..64).map(|k| std::array::from_fn(|i| ((i * 7 + k * 13) % 17) as f32 / 17.0 - 0.5)).collect();
    let step = |session: &mut Session, f: usize| {
        let observed = [f % 3 != 0, f % 5 != 0];
        black_box(session.step_features(&features[f % 64], observed, None).pose[0]);
    };
    for f in 0..200 {
        step(&mut session, f);
    }
    let mut times = Vec::with_capacity(args.frames);
    for f in 0..args.frames {
        let t = Instant::now();
        step(&mut session, f);
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let step_us = median(times);
    // The floor: read a buffer of the weights' size, sum it (as one frame must read them).
    let bytes = model.weight_bytes();
    let buffer = vec![1.0f32; bytes / 4];
    let mut reads = Vec::with_capacity(200);
    for _ in 0..200 {
        let t = Instant::now();
        // Sixteen independent lanes: the loop vectorises and is bound by memory, not adds.
        let mut acc = [0.0f32; 16];
        for c in buffer.chunks_exact(16) {
            for l in 0..16 {
                acc[l] += c[l];
            }
        }
        black_box(acc);
        reads.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let floor_us = median(reads);
    println!("step (1 avatar, 1 thread): median {step_us:.1} µs over {} frames", args.frames);
    println!("floor (read {:.1} MB once): median {floor_us:.1} µs", bytes as f64 / 1e6);
    println!("step / floor = {:.2}", step_us / floor_us);
    if let Some(path) = &args.json {
        let json = serde_json::json!({"step_us_median": step_us, "floor_us": floor_us, "frames": args.frames});
        std::fs::write(path, serde_json::to_string_pretty(&json)?).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
