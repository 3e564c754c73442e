//! What loading a checkpoint costs, and the share of it the finiteness check takes (one pass
//! over every decoded value, the predicate `checkpoint::check_finite` uses):
//! `cargo run --release -p nemo-core --example load_time -- weights/nemo.safetensors`.

use std::path::PathBuf;
use std::time::Instant;

use nemo_core::checkpoint::{BF16_MAX, weights_from_bytes};
use nemo_core::model::HmdNemo;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "weights/nemo.safetensors".into()));
    let (mut load, mut scan) = (Vec::new(), Vec::new());
    let mut values = 0usize;
    for _ in 0..15 {
        let t = Instant::now();
        let model = HmdNemo::load(&path)?;
        load.push(t.elapsed().as_secs_f64());
        drop(model);
        let tensors = weights_from_bytes(&std::fs::read(&path)?, "")?;
        let t = Instant::now();
        let bad = tensors.values().flat_map(|t| t.data()).filter(|v| !(v.abs() <= BF16_MAX)).count();
        scan.push(t.elapsed().as_secs_f64());
        values = tensors.values().map(|t| t.len()).sum();
        assert_eq!(bad, 0);
    }
    println!(
        "{}: HmdNemo::load median {:.2} ms; the finiteness pass over {values} values median {:.3} ms ({:.1} %)",
        path.display(),
        median(load.clone()) * 1e3,
        median(scan.clone()) * 1e3,
        100.0 * median(scan) / median(load)
    );
    Ok(())
}
