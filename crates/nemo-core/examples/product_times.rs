//! Times single products of the network's shapes, f32 against bf16 weights, with the weights
//! either resident in cache (one matrix again and again) or streamed (a ring of copies larger
//! than the caches), and the GRU update: where a frame's time goes.
//! `cargo run --release -p nemo-core --example product_times`.

use std::time::Instant;

use nemo_core::tensor::compute::Compute;
use nemo_core::tensor::kernels::Path;
use nemo_core::tensor::packed::PackedMatrix;

fn median_us(mut run: impl FnMut(), reps: usize) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            run();
            start.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn main() {
    let c = Compute::serial(Path::detect());
    println!("path {:?}", c.path);
    println!(
        "{:>14} {:>6} {:>10} {:>10} {:>10} {:>10} {:>8}",
        "shape", "tokens", "f32 L2 µs", "bf16 L2", "f32 mem", "bf16 mem", "GFMA/s"
    );
    let shapes: Vec<(usize, usize, usize)> = match std::env::args().nth(1).as_deref() {
        // The products of a 32-avatar share of a batch (one thread's half of 64 avatars).
        Some("batch") => vec![
            (768, 128, 32),
            (768, 256, 32),
            (768, 256, 160),
            (256, 256, 160),
            (512, 256, 160),
            (256, 512, 160),
            (256, 512, 32),
            (512, 1280, 32),
            (135, 512, 32),
        ],
        _ => vec![
            (768, 128, 1),
            (768, 256, 1),
            (768, 256, 5),
            (256, 256, 5),
            (512, 256, 5),
            (256, 512, 5),
            (512, 1280, 1),
            (768, 256, 320),
        ],
    };
    for (outputs, inputs, tokens) in shapes {
        let w: Vec<f32> = (0..outputs * inputs).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect();
        let f32m = PackedMatrix::from_rows(&w, &vec![0.1; outputs], outputs, inputs);
        let bf16m = f32m.to_bf16();
        // Enough copies that a ring of them is ~64 MB: every pass comes from memory.
        let copies = (64 << 20) / (4 * outputs * inputs) + 1;
        let ring32: Vec<_> = (0..copies).map(|_| f32m.clone()).collect();
        let ring16: Vec<_> = (0..copies).map(|_| bf16m.clone()).collect();
        let x = vec![0.25f32; tokens * inputs];
        let mut y = vec![0.0f32; tokens * outputs];
        let reps = if tokens > 100 {
            50
        } else if tokens > 10 {
            100
        } else {
            400
        };
        let l2_32 = median_us(|| c.linear(&f32m.view(), &x, tokens, &mut y), reps);
        let l2_16 = median_us(|| c.linear(&bf16m.view(), &x, tokens, &mut y), reps);
        let mut i = 0;
        let mem_32 = median_us(
            || {
                i = (i + 1) % copies;
                c.linear(&ring32[i].view(), &x, tokens, &mut y)
            },
            reps,
        );
        let mem_16 = median_us(
            || {
                i = (i + 1) % copies;
                c.linear(&ring16[i].view(), &x, tokens, &mut y)
            },
            reps,
        );
        let gfma = (outputs * inputs * tokens) as f64 / l2_32 / 1e3;
        println!(
            "{:>14} {:>6} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>8.1}",
            format!("{outputs}x{inputs}"),
            tokens,
            l2_32,
            l2_16,
            mem_32,
            mem_16,
            gfma
        );
    }
    gru_update_time();
}

fn gru_update_time() {
    use nemo_core::tensor::elementwise::gru_update_on;
    let path = Path::detect();
    let hidden = 256;
    let rows = 64;
    let gi: Vec<f32> = (0..rows * 3 * hidden).map(|i| ((i * 7919) % 1000) as f32 * 4e-3 - 2.0).collect();
    let gh = gi.clone();
    let mut h = vec![0.1f32; rows * hidden];
    let t = median_us(
        || {
            for r in 0..rows {
                gru_update_on(
                    path,
                    &mut h[r * hidden..][..hidden],
                    &gi[r * 3 * hidden..][..3 * hidden],
                    &gh[r * 3 * hidden..][..3 * hidden],
                );
            }
        },
        200,
    );
    println!("GRU update {rows} x {hidden}: {t:.2} µs = {:.2} ns/element", t * 1e3 / (rows * hidden) as f64);
}
