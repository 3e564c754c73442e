//! Criterion bench of the online refinement's per-frame cost at the default budget
//! (`FitSettings::default()`: 8 L-BFGS iterations per frame, history 10, strong Wolfe) on real
//! network bodies: `weights/nemo.pt` stepped through the first `FRAMES` frames of
//! `demo/walk-ht.nemolog` (resampled to 60 Hz), each frame's body, headset frame, skeleton
//! and user scale collected once outside the timing; then one timed iteration refines the
//! whole sequence in order with a fresh `Refiner` (its warm start and temporal terms chain
//! frame to frame, as in a live stream), for `FitMode::L2` and `FitMode::Robust`.
//! The time per frame is the reported time divided by `FRAMES` (criterion's throughput line
//! gives frames per second). The network's own step is not timed.
//!
//! `cargo bench -p nemo-fit --bench refine`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use nemo_core::headset::HmdFrame;
use nemo_core::log::{read_log, resample};
use nemo_core::model::{BodyPose, HmdNemo, Session};
use nemo_core::skeleton::Skeleton;
use nemo_fit::refine::{FitMode, FitSettings, Refiner};

const FRAMES: usize = 300;

/// One frame as the refiner takes it: the network's body, the headset frame, the skeleton
/// the body is posed on and the user scale.
type Frame = (BodyPose, HmdFrame, Skeleton, f32);

fn frames() -> Vec<Frame> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let weights = root.join("weights/nemo.pt");
    let model = HmdNemo::load(&weights).unwrap_or_else(|e| panic!("{}: {e}", weights.display()));
    let path = root.join("demo/walk-ht.nemolog");
    let log = read_log(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let log = resample(&log, 60.0).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(log.frames.len() >= FRAMES, "{}: {} frames, want {FRAMES}", path.display(), log.frames.len());
    let mut session = Session::new(&model);
    log.frames[..FRAMES]
        .iter()
        .map(|f| {
            let body = *session.step(&f.hmd);
            (body, f.hmd, session.skeleton().clone(), session.user_scale())
        })
        .collect()
}

fn refine_all(refiner: &mut Refiner, frames: &[Frame]) -> (usize, usize) {
    let (mut iterations, mut evaluations) = (0, 0);
    for (body, frame, skeleton, scale) in frames {
        black_box(refiner.refine(body, frame, skeleton, *scale).joints_m[0]);
        if let Some(r) = refiner.last_report() {
            iterations += r.iterations;
            evaluations += r.evaluations;
        }
    }
    (iterations, evaluations)
}

fn bench(c: &mut Criterion) {
    let frames = frames();
    let mut group = c.benchmark_group("refine");
    group.throughput(Throughput::Elements(FRAMES as u64));
    group.sample_size(30);
    for mode in [FitMode::L2, FitMode::Robust] {
        let settings = FitSettings { mode, ..Default::default() };
        let (iterations, evaluations) = refine_all(&mut Refiner::new(settings), &frames);
        eprintln!(
            "refine {mode}: {:.2} iterations, {:.2} evaluations per frame on average over {FRAMES} frames",
            iterations as f64 / FRAMES as f64,
            evaluations as f64 / FRAMES as f64
        );
        group.bench_function(format!("{mode}_{FRAMES}_frames"), |b| {
            b.iter_batched_ref(|| Refiner::new(settings), |r| refine_all(r, &frames), BatchSize::SmallInput)
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
