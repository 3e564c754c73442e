use glam::{DVec3, EulerRot, Quat, Vec3};
use nemo_core::skeleton::{JOINT_COUNT, Skeleton};
use proptest::prelude::*;

use super::kinematics::{PARAMETER_COUNT, Prediction};
use super::*;

/// A bent, turned body on a 1.6 m user, with targets a few centimetres off its head and hands.
fn problem(seed: f32) -> (Prediction, Targets) {
    let skeleton = Skeleton::neutral().scaled(1.6 / 1.745);
    let local: [Quat; JOINT_COUNT] = std::array::from_fn(|j| {
        let a = seed + j as f32;
        Quat::from_euler(EulerRot::ZXY, 0.3 * a.sin(), 0.2 * (1.3 * a).cos(), 0.25 * (0.7 * a).sin())
    });
    let prediction = Prediction::new(&local, Vec3::new(0.4, 0.85, -1.2), &skeleton);
    let mut body = PosedBody::default();
    prediction.pose(&[0.0; PARAMETER_COUNT], &mut body);
    let off = |k: f64| DVec3::new(0.02 * (k + seed as f64).sin(), -0.015, 0.03 * (2.0 * k).cos());
    let targets = Targets {
        head_m: body.positions_m[joint::HEAD] + off(1.0),
        hands: [
            Some((body.positions_m[joint::LEFT_WRIST] + off(2.0), HandLoss::L2)),
            Some((body.positions_m[joint::RIGHT_WRIST] + off(3.0) * 0.1, HandLoss::Robust(ScaledBarron::HMD_NEMO_HT))),
        ],
        arm_anchors: [None, Some((ARM_JOINTS[1].map(|j| body.positions_m[j] + off(4.0)), 12.0))],
    };
    (prediction, targets)
}

fn check_gradient(energy: &mut FittingEnergy, x: &[f64; PARAMETER_COUNT]) {
    let mut g = [0.0; PARAMETER_COUNT];
    let cost = energy.cost_and_gradient(x, &mut g);
    assert!(cost.is_finite());
    let mut scratch = [0.0; PARAMETER_COUNT];
    let scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
    for i in 0..PARAMETER_COUNT {
        // Central differences: error O(h²) ≈ 1e-12 relative, far below what a wrong term gives.
        let h = 1e-6;
        let (mut plus, mut minus) = (*x, *x);
        plus[i] += h;
        minus[i] -= h;
        let fd = (energy.cost_and_gradient(&plus, &mut scratch) - energy.cost_and_gradient(&minus, &mut scratch))
            / (2.0 * h);
        assert!((fd - g[i]).abs() <= 1e-6 * scale + 1e-10, "parameter {i}: analytic {} finite difference {fd}", g[i]);
    }
}

#[test]
fn gradient_at_the_prediction_matches_finite_differences() {
    let (prediction, targets) = problem(0.3);
    let previous = [0.01; PARAMETER_COUNT];
    let mut energy = FittingEnergy::new(&prediction, &targets, Some(&previous), EnergyWeights::default());
    check_gradient(&mut energy, &[0.0; PARAMETER_COUNT]);
}

#[test]
fn an_untracked_hand_adds_nothing() {
    let (prediction, mut targets) = problem(0.7);
    let x = [0.02; PARAMETER_COUNT];
    let mut g = [0.0; PARAMETER_COUNT];
    let with = FittingEnergy::new(&prediction, &targets, None, EnergyWeights::default()).cost_and_gradient(&x, &mut g);
    targets.hands[0] = None;
    let without =
        FittingEnergy::new(&prediction, &targets, None, EnergyWeights::default()).cost_and_gradient(&x, &mut g);
    assert!(without < with);
    // The left arm's increments (left collar, shoulder, elbow: parameters 4, 6, 8 × 3) now only
    // feel the regulariser.
    for k in [4usize, 6, 8] {
        for i in 3 * k..3 * k + 3 {
            let w = EnergyWeights::default();
            assert!((g[i] - 2.0 * w.pose * x[i] * w.scale).abs() < 1e-12, "parameter {i}: {}", g[i]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn gradient_matches_finite_differences_anywhere(seed in 0.0f32..10.0, x in prop::array::uniform32(-0.6f64..0.6)) {
        let (prediction, targets) = problem(seed);
        let mut p = [0.0; PARAMETER_COUNT];
        p[..32].copy_from_slice(&x);
        p[32] = -0.05;
        let previous = [0.03; PARAMETER_COUNT];
        let mut energy = FittingEnergy::new(&prediction, &targets, Some(&previous), EnergyWeights::default());
        check_gradient(&mut energy, &p);
    }
}
