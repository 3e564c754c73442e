//! Per-frame `step` latency of one avatar on each kernel path, and the memory-bandwidth floor
//! (reading a weights-sized buffer once), in the same run. Needs `weights/nemo.pt`.
//!
//!     cargo bench -p nemo-core --bench step

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nemo_core::model::{HmdNemo, Session};
use nemo_core::tensor::kernels::Path as KernelPath;

fn bench(c: &mut Criterion) {
    let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/nemo.pt");
    let model = match HmdNemo::load(&weights) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let features: Vec<[f32; 90]> = (0..64).map(|k| std::array::from_fn(|i| ((i * 7 + k * 13) % 17) as f32 / 17.0 - 0.5)).collect();
    for path in KernelPath::available() {
        let mut session = Session::with_path(&model, path);
        let mut f = 0usize;
        c.bench_function(&format!("step 1 avatar {path:?}"), |b| {
            b.iter(|| {
                f += 1;
                black_box(session.step_features(&features[f % 64], [f % 3 != 0, f % 5 != 0], None).pose[0])
            })
        });
    }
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
