//! Per-frame `step` latency of one avatar on each kernel path, at 1 and 2 threads, with f32
//! and bf16 weights; batched throughput of 64 avatars; and the memory-bandwidth floor (reading
//! a weights-sized buffer once), in the same run. Needs `weights/nemo.pt`.
//!
//!     cargo bench -p nemo-core --bench step

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nemo_core::model::{HmdNemo, Session, SessionBatch};
use nemo_core::tensor::kernels::Path as KernelPath;

fn features(k: usize) -> [f32; 90] {
    std::array::from_fn(|i| ((i * 7 + (k % 64) * 13) % 17) as f32 / 17.0 - 0.5)
}

fn observed(k: usize) -> [bool; 2] {
    [k % 3 != 0, k % 5 != 0]
}

fn bench(c: &mut Criterion) {
    let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/nemo.pt");
    let model = match HmdNemo::load(&weights) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let bf16 = model.to_bf16();
    let mut single = c.benchmark_group("step 1 avatar");
    for path in KernelPath::available() {
        for (name, m) in [("f32", &model), ("bf16", &bf16)] {
            for threads in [1, 2] {
                let mut session = Session::with_path(m, path);
                if let Err(e) = session.set_threads(threads) {
                    panic!("{e}");
                }
                let mut f = 0usize;
                single.bench_function(format!("{path:?} {name} {threads} thread(s)"), |b| {
                    b.iter(|| {
                        f += 1;
                        black_box(session.step_features(&features(f), observed(f), None).pose[0])
                    })
                });
            }
        }
    }
    single.finish();

    let mut batched = c.benchmark_group("step 64 avatars");
    batched.throughput(Throughput::Elements(64)).sample_size(20).measurement_time(Duration::from_secs(8));
    for threads in [1, 2] {
        let mut batch = SessionBatch::new(&model, 64);
        if let Err(e) = batch.set_threads(threads) {
            panic!("{e}");
        }
        let mut f = 0usize;
        batched.bench_function(format!("f32 {threads} thread(s)"), |b| {
            b.iter(|| {
                f += 1;
                let feats: Vec<[f32; 90]> = (0..64).map(|k| features(f + 7 * k)).collect();
                let obs: Vec<[bool; 2]> = (0..64).map(|k| observed(f + 7 * k)).collect();
                match batch.step_features(&feats, &obs) {
                    Ok(out) => black_box(out[0].pose[0]),
                    Err(e) => panic!("{e}"),
                }
            })
        });
    }
    batched.finish();

    let buffer = vec![1.0f32; model.weight_bytes() / 4];
    c.bench_function("floor: read the weights' bytes once", |b| {
        b.iter(|| {
            let mut acc = [0.0f32; 16];
            for chunk in buffer.chunks_exact(16) {
                for l in 0..16 {
                    acc[l] += chunk[l];
                }
            }
            black_box(acc)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
