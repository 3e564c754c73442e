//! `nemo bench`: per-frame `step` latency of one avatar (or of a batch of avatars) against its
//! roofline (`roofline.rs`: the larger of reading every weight once and the frame's
//! multiply-adds at the FMA peak), measured in the same run on the same threads, with the CPU
//! that ran it (`machine.rs`).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use nemo_core::dataset::CANONICAL_FPS;
use nemo_core::log::{read_log, resample};
use nemo_core::model::{HmdNemo, Session, SessionBatch};
use nemo_core::phases;
use nemo_fit::refine::{FitMode, RefinedSession};

use crate::machine::Machine;
use crate::phase_table;
use crate::roofline::{Evictor, Roofline};

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    weights: PathBuf,
    /// Threads per frame (the products split over them; the floor reads on as many).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Avatars stepped together (1: one `Session`; more: one `SessionBatch`).
    #[arg(long, default_value_t = 1)]
    batch: usize,
    /// Keep the weight matrices as bf16 (f32 arithmetic).
    #[arg(long)]
    bf16: bool,
    /// Evict the weights from every cache before each frame (read a buffer twice the
    /// last-level cache), as an engine that renders between frames does; the floor is then
    /// the DRAM floor.
    #[arg(long)]
    cold: bool,
    /// Refinement after the network: none, l2, robust or auto. With a fit, one avatar steps
    /// through `--log` (a real motion: the fit's cost depends on it) and the fit is timed alone.
    #[arg(long, default_value = "none")]
    fit: FitMode,
    /// The tracking log the fit benchmark replays (looped), resampled to 60 Hz.
    #[arg(long, default_value = "demo/walk-ht.nemolog")]
    log: PathBuf,
    /// Frames to time (after 200 of warm-up).
    #[arg(long, default_value_t = 2000)]
    frames: usize,
    /// Then time the same number of frames again phase by phase (`nemo_core::phases`: the
    /// embedding, the GRUs, the encoder's parts, TAMT, the decoder), each against its own
    /// products' floor. A separate pass, so the step's median is not timed with the marks.
    #[arg(long)]
    phases: bool,
    #[arg(long)]
    json: Option<PathBuf>,
}

/// One avatar's `Session` or a batch's `SessionBatch`, and the next frame's inputs.
struct Stepper<'m> {
    streams: Streams<'m>,
    features: Vec<[f32; 90]>,
    observed: Vec<[bool; 2]>,
}

// One per run: the size of the larger variant costs nothing.
#[allow(clippy::large_enum_variant)]
enum Streams<'m> {
    One(Session<'m>),
    Many(SessionBatch<'m>),
}

impl<'m> Stepper<'m> {
    fn new(model: &'m HmdNemo, batch: usize, threads: usize) -> Result<Self> {
        let streams = if batch == 1 {
            let mut session = Session::new(model);
            session.set_threads(threads)?;
            Streams::One(session)
        } else {
            let mut many = SessionBatch::new(model, batch);
            many.set_threads(threads)?;
            Streams::Many(many)
        };
        Ok(Self { streams, features: vec![[0.0; 90]; batch], observed: vec![[false; 2]; batch] })
    }

    /// Frame `f`'s inputs, made before the clock starts.
    fn prepare(&mut self, f: usize) {
        for (k, (x, o)) in self.features.iter_mut().zip(self.observed.iter_mut()).enumerate() {
            (*x, *o) = inputs(f, k);
        }
    }

    fn step(&mut self) -> Result<()> {
        match &mut self.streams {
            Streams::One(session) => {
                black_box(session.step_features(&self.features[0], self.observed[0], None).pose[0]);
            }
            Streams::Many(batch) => {
                black_box(batch.step_features(&self.features, &self.observed)?[0].pose[0]);
            }
        }
        Ok(())
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Deterministic HT-like inputs, hands hidden a third / a fifth of the time.
fn inputs(f: usize, k: usize) -> ([f32; 90], [bool; 2]) {
    let g = f + 7 * k;
    (std::array::from_fn(|i| ((i * 7 + (g % 64) * 13) % 17) as f32 / 17.0 - 0.5), [g % 3 != 0, g % 5 != 0])
}

/// One avatar through a real log: the network step and the fit timed apart, per frame.
fn bench_fit(args: &Args, model: &HmdNemo) -> Result<()> {
    if args.batch != 1 {
        bail!("--fit times one avatar: use --batch 1");
    }
    let log = resample(&read_log(&args.log)?, f64::from(CANONICAL_FPS))?;
    if log.frames.is_empty() {
        bail!("{}: no frames", args.log.display());
    }
    let mut session = RefinedSession::new(model, args.fit);
    session.session_mut().set_threads(args.threads)?;
    let (mut step_us, mut fit_us, mut iterations, mut evaluations) = (Vec::new(), Vec::new(), 0usize, 0usize);
    for f in 0..200 + args.frames {
        if f % log.frames.len() == 0 {
            session.reset();
        }
        let t = Instant::now();
        black_box(session.step(&log.frames[f % log.frames.len()].hmd).joints_m[0]);
        let total_us = t.elapsed().as_secs_f64() * 1e6;
        if f >= 200 {
            let fit = session.last_fit_seconds() * 1e6;
            step_us.push(total_us);
            fit_us.push(fit);
            if let Some(r) = session.last_report() {
                iterations += r.iterations;
                evaluations += r.evaluations;
            }
        }
    }
    let n = args.frames as f64;
    let (step, fit) = (median(step_us), median(fit_us));
    println!(
        "step + fit {} ({} thread(s), {}): median {step:.1} µs per frame, of which the fit {fit:.1} µs \
         ({:.1} iterations, {:.1} evaluations per frame on average) over {} frames",
        args.fit,
        args.threads,
        args.log.display(),
        iterations as f64 / n,
        evaluations as f64 / n,
        args.frames
    );
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "fit": args.fit.to_string(), "step_us_median": step, "fit_us_median": fit, "frames": args.frames,
            "threads": args.threads, "iterations_per_frame": iterations as f64 / n,
            "evaluations_per_frame": evaluations as f64 / n, "log": args.log.display().to_string(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

pub fn run(args: &Args) -> Result<()> {
    if args.threads == 0 || args.batch == 0 {
        bail!("--threads and --batch must be at least 1");
    }
    let loaded = HmdNemo::load(&args.weights)?;
    let model = if args.bf16 { loaded.to_bf16() } else { loaded };
    if args.fit != FitMode::None {
        return bench_fit(args, &model);
    }
    let machine = Machine::detect();
    let pool =
        (args.threads > 1).then(|| rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()).transpose()?;
    let evictor = args.cold.then(|| Evictor::new(machine.path, machine.last_level_bytes()));
    let evict = || {
        if let Some(e) = &evictor {
            e.evict(pool.as_ref());
        }
    };
    let mut stepper = Stepper::new(&model, args.batch, args.threads)?;
    let mut times = Vec::with_capacity(args.frames);
    for f in 0..200 + args.frames {
        stepper.prepare(f);
        evict();
        let t = Instant::now();
        stepper.step()?;
        if f >= 200 {
            times.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let mut phase_times = Vec::new();
    if args.phases {
        for f in 0..args.frames {
            stepper.prepare(200 + args.frames + f);
            evict();
            let (stepped, times) = phases::record(|| stepper.step());
            stepped?;
            phase_times.push(times);
        }
    }
    drop(evictor);
    let step_us = median(times);
    let roof = Roofline::measure(
        machine.path,
        pool.as_ref(),
        &model.products_per_frame(),
        args.batch,
        machine.last_level_bytes(),
        args.cold,
    );
    let (floor, bound) = roof.floor_us();
    let precision = if args.bf16 { "bf16 weights" } else { "f32" };
    let threads = args.threads;
    let cache = if args.cold { ", weights evicted before each frame" } else { "" };
    println!("machine: {machine}");
    println!(
        "step ({} avatar(s), {threads} thread(s), {precision}{cache}): median {step_us:.1} µs over {} frames",
        args.batch, args.frames
    );
    let per_s = args.batch as f64 * 1e6 / step_us;
    if args.batch > 1 {
        println!("throughput: {per_s:.0} avatar-frames/s");
    }
    println!(
        "memory floor (read {:.1} MB on {threads} thread(s)): {:.1} µs warm, {:.1} µs from DRAM ({:.1} GB/s)",
        roof.weight_bytes as f64 / 1e6,
        roof.memory_floor_us,
        roof.dram_floor_us,
        roof.dram_bytes_per_s / 1e9
    );
    println!(
        "compute floor ({:.1} MFLOP = {:.2} M multiply-adds at {:.1} G/s on {threads} thread(s)): {:.1} µs",
        2.0 * roof.multiply_adds as f64 / 1e6,
        roof.multiply_adds as f64 / 1e6,
        roof.fma_per_s / 1e9,
        roof.compute_floor_us
    );
    println!("floor {floor:.1} µs ({bound}-bound); step / floor = {:.2}", step_us / floor);
    println!(
        "products in sequence (each at its own bound, one after another): {:.1} µs = {:.2} × the floor; step / that = {:.2}",
        roof.sequential_floor_us,
        roof.sequential_floor_us / floor,
        step_us / roof.sequential_floor_us
    );
    let phase_rows = args.phases.then(|| phase_table::rows(&phase_times, &model.products_by_phase(), &roof));
    if let Some(rows) = &phase_rows {
        phase_table::print(rows, step_us);
    }
    if let Some(path) = &args.json {
        let mut json = serde_json::json!({
            "step_us_median": step_us, "frames": args.frames,
            "threads": threads, "batch": args.batch, "bf16": args.bf16, "avatar_frames_per_s": per_s,
            "cpu": machine.to_json(),
        });
        if let (Some(obj), serde_json::Value::Object(roof)) = (json.as_object_mut(), roof.to_json()) {
            obj.extend(roof);
            if let Some(rows) = &phase_rows {
                obj.insert("phases".into(), phase_table::to_json(rows));
            }
        }
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
