//! `nemo bench --phases`: a frame's time phase by phase (`nemo_core::phases`), each phase held
//! against its own products' floor (`Roofline::product_floor_us`, added up over the phase), so
//! the table says which part of the frame is far from what the machine allows.

use nemo_core::nn::ProductCost;
use nemo_core::phases::{Phase, PhaseTimes};
use serde_json::json;

use crate::roofline::Roofline;

/// One phase's row.
pub struct PhaseRow {
    pub phase: Phase,
    /// Median over the frames of the time in the phase [µs].
    pub us: f64,
    /// Its products, each alone at its own bound, one after another [µs].
    pub floor_us: f64,
    pub weight_bytes: usize,
    pub multiply_adds: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// The rows, in frame order, from each frame's phase times and the products of each phase.
pub fn rows(frames: &[PhaseTimes], products: &[(Phase, ProductCost)], roof: &Roofline) -> Vec<PhaseRow> {
    Phase::ALL
        .iter()
        .map(|&phase| {
            let mine = products.iter().filter(|(p, _)| *p == phase).map(|(_, c)| c);
            PhaseRow {
                phase,
                us: median(frames.iter().map(|t| t.seconds(phase) * 1e6).collect()),
                // + 0.0: an empty sum of floats is −0.0.
                floor_us: mine.clone().map(|c| roof.product_floor_us(c)).sum::<f64>() + 0.0,
                weight_bytes: mine.clone().map(|c| c.weight_bytes).sum(),
                multiply_adds: roof.batch * mine.map(|c| c.multiply_adds).sum::<usize>(),
            }
        })
        .collect()
}

/// The table as `nemo bench` prints it; `step_us` is the step's median from the timed pass.
pub fn print(rows: &[PhaseRow], step_us: f64) {
    println!("phases (a second pass, marks on; medians per frame):");
    println!(
        "  {:<15} {:>9} {:>7} {:>9} {:>8} {:>10} {:>9}",
        "phase", "µs", "share", "floor µs", "/ floor", "weights MB", "M mul-add"
    );
    let total: f64 = rows.iter().map(|r| r.us).sum();
    for r in rows {
        let ratio = if r.floor_us > 0.0 { format!("{:.2}", r.us / r.floor_us) } else { "—".into() };
        println!(
            "  {:<15} {:>9.1} {:>6.1}% {:>9.1} {:>8} {:>10.2} {:>9.2}",
            r.phase.name(),
            r.us,
            100.0 * r.us / total.max(1e-9),
            r.floor_us,
            ratio,
            r.weight_bytes as f64 / 1e6,
            r.multiply_adds as f64 / 1e6
        );
    }
    let floor: f64 = rows.iter().map(|r| r.floor_us).sum();
    println!("  {:<15} {:>9.1} {:>7} {:>9.1} {:>8.2}", "all phases", total, "", floor, total / floor.max(1e-9));
    println!("  (the timed pass's step: {step_us:.1} µs; outside the phases: the session's own work and the clock)");
}

pub fn to_json(rows: &[PhaseRow]) -> serde_json::Value {
    rows.iter()
        .map(|r| {
            json!({
                "phase": r.phase.name(), "us_median": r.us, "floor_us": r.floor_us,
                "weight_bytes": r.weight_bytes, "multiply_adds": r.multiply_adds,
            })
        })
        .collect()
}
