//! Each matrix product of one HMD-NeMo frame alone, at the network's shapes, weights warm:
//! µs per product, multiply-adds per second and weight bytes per second, f32 and bf16, on the
//! detected kernel path and one thread. Where a frame's time goes, product by product.
//!
//!     cargo run --release -p nemo-core --example products

use std::hint::black_box;
use std::time::Instant;

use nemo_core::tensor::compute::Compute;
use nemo_core::tensor::kernels::Path;
use nemo_core::tensor::packed::PackedMatrix;

fn main() {
    let path = Path::detect();
    let c = Compute::serial(path);
    // (what, inputs, outputs, tokens, products per frame)
    let shapes = [
        ("gru ih", 128, 768, 1, 5),
        ("gru hh", 256, 768, 1, 5),
        ("attn in", 256, 768, 5, 4),
        ("attn out", 256, 256, 5, 4),
        ("ff1", 256, 512, 5, 4),
        ("ff2", 512, 256, 5, 4),
        ("tamt base0", 512, 256, 1, 2),
        ("tamt 256x256", 256, 256, 1, 4),
        ("tamt token", 256, 128, 1, 2),
        ("decoder0", 1280, 512, 1, 1),
        ("decoder2", 512, 135, 1, 1),
    ];
    println!("{path:?}, 1 thread");
    for bf16 in [false, true] {
        let mut frame_us = 0.0;
        for (what, inputs, outputs, tokens, count) in shapes {
            let w: Vec<f32> = (0..inputs * outputs).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect();
            let m = PackedMatrix::from_rows(&w, &vec![0.1; outputs], outputs, inputs);
            let m = if bf16 { m.to_bf16() } else { m };
            let x: Vec<f32> = (0..tokens * inputs).map(|i| (i % 13) as f32 * 0.1).collect();
            let mut y = vec![0.0; tokens * outputs];
            let reps = 2000;
            let mut times = Vec::with_capacity(reps);
            for _ in 0..reps {
                let t = Instant::now();
                c.linear(&m.view(), black_box(&x), tokens, &mut y);
                times.push(t.elapsed().as_secs_f64());
                black_box(&y);
            }
            times.sort_by(f64::total_cmp);
            let s = times[reps / 2];
            frame_us += s * 1e6 * count as f64;
            let macs = (inputs * outputs * tokens) as f64;
            println!(
                "{} {what:13} [{tokens}x{inputs}]x[{inputs}x{outputs}]: {:7.2} µs  {:5.1} G MAC/s  {:5.1} GB/s  (x{count} per frame)",
                if bf16 { "bf16" } else { "f32 " },
                s * 1e6,
                macs / s / 1e9,
                m.weight_bytes() as f64 / s / 1e9
            );
        }
        println!("  products of one frame, each warm: {frame_us:.0} µs");
    }
}
