//! Barron's loss and HMD-NeMo's scaled form against 50-digit references written by
//! `python/nemo_torch/fit_golden.py` (`tests/golden/fit/barron_reference.json`, mpmath on the
//! paper's formula without clamps, and the exact limits at α = 0, 2, ±∞).

use std::path::PathBuf;

use nemo_fit::{ScaledBarron, barron};
use serde_json::Value;

const REGENERATE: &str = "cd /work/main && PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_golden";

fn reference() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden/fit/barron_reference.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|error| panic!("{}: {error}; regenerate with `{REGENERATE}`", path.display()));
    let document: Value = serde_json::from_str(&text).unwrap_or_else(|error| panic!("{}: {error}", path.display()));
    assert_eq!(document["format_version"].as_u64(), Some(1), "regenerate with `{REGENERATE}`");
    document
}

fn alpha(value: &Value) -> f64 {
    match value.as_str() {
        Some("inf") => f64::INFINITY,
        Some("-inf") => f64::NEG_INFINITY,
        _ => value.as_f64().unwrap_or(f64::NAN),
    }
}

fn relative(a: f64, b: f64) -> f64 {
    if a == b { 0.0 } else { (a - b).abs() / b.abs() }
}

/// A few ulps of the f64 inputs' own rounding (x/c, its square) times the loss's condition.
const TOLERANCE: f64 = 1e-13;

#[test]
fn rho_and_its_derivative_match_the_50_digit_reference() {
    let document = reference();
    let scale = document["scale"].as_f64().unwrap_or(f64::NAN);
    let rows = document["rho"].as_array().cloned().unwrap_or_default();
    assert!(rows.len() > 100, "reference has {} rows", rows.len());
    let (mut worst_value, mut worst_derivative) = (0.0_f64, 0.0_f64);
    for row in &rows {
        let (a, x) = (alpha(&row["alpha"]), row["x"].as_f64().unwrap_or(f64::NAN));
        let (value, derivative) = barron(x, a, scale);
        let expected_value = row["value"].as_f64().unwrap_or(f64::NAN);
        let expected_derivative = row["derivative"].as_f64().unwrap_or(f64::NAN);
        let (value_error, derivative_error) =
            (relative(value, expected_value), relative(derivative, expected_derivative));
        assert!(value_error <= TOLERANCE, "α {a} x {x}: ρ {value} vs {expected_value} ({value_error:e})");
        assert!(
            derivative_error <= TOLERANCE,
            "α {a} x {x}: dρ/dx {derivative} vs {expected_derivative} ({derivative_error:e})"
        );
        worst_value = worst_value.max(value_error);
        worst_derivative = worst_derivative.max(derivative_error);
    }
    eprintln!(
        "ρ: {} points, worst relative error {worst_value:e} (value), {worst_derivative:e} (derivative)",
        rows.len()
    );
}

#[test]
fn hmd_nemo_scaled_form_matches_the_50_digit_reference() {
    let document = reference();
    let energy = ScaledBarron::HMD_NEMO_HT;
    let rows = document["hmd_nemo_ht"]["values"].as_array().cloned().unwrap_or_default();
    assert!(!rows.is_empty());
    for row in &rows {
        let r = row["r"].as_f64().unwrap_or(f64::NAN);
        let (value, derivative_sq) = energy.value_and_derivative_sq(r * r);
        let expected_value = row["value"].as_f64().unwrap_or(f64::NAN);
        let expected_derivative = row["derivative_sq"].as_f64().unwrap_or(f64::NAN);
        assert!(relative(value, expected_value) <= TOLERANCE, "R {r}: E {value} vs {expected_value}");
        assert!(
            relative(derivative_sq, expected_derivative) <= TOLERANCE,
            "R {r}: dE/dR² {derivative_sq} vs {expected_derivative}"
        );
        let (value_r, derivative_r) = energy.value_and_derivative(r);
        assert!(relative(value_r, expected_value) <= TOLERANCE, "R {r}: E(R) {value_r} vs {expected_value}");
        let expected_r = expected_derivative * 2.0 * r;
        assert!(relative(derivative_r, expected_r) <= TOLERANCE, "R {r}: dE/dR {derivative_r} vs {expected_r}");
    }
}
