//! How fast this machine reads buffers of growing size and how many FMAs per second it
//! retires, on each kernel path, 1 and 2 threads: where the caches end, what the roofline in
//! `nemo bench` is built from.
//!
//!     cargo run --release -p nemo-core --example bandwidth

use nemo_core::tensor::kernels::Path;
use nemo_core::tensor::probe::{fma_per_second, read_seconds};

fn main() -> Result<(), rayon::ThreadPoolBuildError> {
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build()?;
    for path in Path::available() {
        for (threads, pool) in [(1, None), (2, Some(&two))] {
            let peak = fma_per_second(path, pool, 0.05, 5);
            println!("{path:?}, {threads} thread(s): FMA peak {:.1} G multiply-adds/s", peak / 1e9);
            for mb in [1usize, 4, 10, 20, 40, 80, 160, 320] {
                let data = vec![1.0f32; mb * 1_000_000 / 4];
                let repeats = (2000 / mb).clamp(5, 200);
                let s = read_seconds(path, &data, pool, repeats);
                println!("  read {mb:4} MB: {:9.1} µs, {:6.1} GB/s", s * 1e6, mb as f64 * 1e6 / s / 1e9);
            }
        }
    }
    Ok(())
}
