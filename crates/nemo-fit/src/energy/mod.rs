//! The fitting energy of HMD-NeMo's refinement: one frame's upper-body rotation increments and
//! root offset, pulled onto the observed head and hands, held near the network's prediction
//! and near the previous frame's correction.
//!
//! `E(x) = Σ_e ψ_e(‖p_e(x) − t_e‖²) + λ_pose Σ‖ω_j‖² + λ_root ‖δ‖²
//!        + λ_smooth_pose Σ‖ω_j − ω_j⁻‖² + λ_smooth_root ‖δ − δ⁻‖²`
//!
//! over x = (ω_spine1 … ω_right_elbow, δ_root) ([`kinematics::FIT_JOINTS`]); e runs over the
//! head joint (always observed: L2) and each tracked wrist (L2 or the paper's scaled Barron
//! loss); ⁻ is the previous frame's solution. The gradient is analytic through FK
//! (`DESIGN.md`, "The fit"): a residual's gradient g at end effector e reaches the root offset as
//! g and each ancestor joint j's rotation as `W_jᵀ((p_e − p_j) × g)`, mapped through the
//! increment's parametrisation.

pub mod kinematics;

use glam::DVec3;

use crate::Objective;
use crate::robust::ScaledBarron;
use kinematics::{FIT_JOINTS, PARAMETER_COUNT, PosedBody, Prediction, ROOT_PARAMETER, increment_gradient, is_ancestor};
use nemo_core::skeleton::{joint, parts};

/// How a tracked hand's residual is penalised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandLoss {
    /// `weight · ‖r‖²`.
    L2,
    /// The paper's scaled Barron loss of ‖r‖: quadratic within a few millimetres, flat far
    /// away, so a hand that comes back far from the predicted one does not snap the arm.
    Robust(ScaledBarron<f64>),
}

/// The energy's weights (units: per m² for positions, per rad² for increments).
///
/// The head and an L2 hand weigh 25 m⁻², the curvature of the paper's robust loss at zero
/// (b / 2c² with b = 2e−4, c = 2e−3 m), so L2 and robust agree on a hand near its observation and
/// differ only where the paper means them to: far from it. `scale` multiplies the whole energy
/// (400: an L2 residual of 1 cm then costs 1) because L-BFGS's tolerances are absolute — torch's
/// `tolerance_change` of 1e−9 on an energy of 1e−4 would stop it after a few iterations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyWeights {
    pub scale: f64,
    pub head: f64,
    pub hand_l2: f64,
    pub pose: f64,
    pub root: f64,
    pub smooth_pose: f64,
    pub smooth_root: f64,
}

impl Default for EnergyWeights {
    fn default() -> Self {
        Self { scale: 400.0, head: 25.0, hand_l2: 25.0, pose: 0.05, root: 5.0, smooth_pose: 0.2, smooth_root: 5.0 }
    }
}

/// What the headset observed this frame, as NeMo-22 joint positions [m, world].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    /// The head joint (the headset's eye pose minus the eye offset).
    pub head_m: DVec3,
    /// Each wrist while its hand is tracked, with its loss.
    pub hands: [Option<(DVec3, HandLoss)>; 2],
    /// Per arm, while a hand has just come back into view: where its shoulder, elbow and wrist
    /// would be if they kept the refined body's last velocity, and the weight [m⁻²] holding them
    /// there (`refine.rs` eases it from full to zero over the frames after the re-entry).
    pub arm_anchors: [Option<([DVec3; 3], f64)>; 2],
}

/// Shoulder, elbow and wrist of each arm (left, right): what an arm anchor holds.
pub const ARM_JOINTS: [[usize; 3]; 2] = nemo_core::metrics::ARM_JOINTS;

/// One frame's energy as an [`Objective`] over [`PARAMETER_COUNT`] parameters.
#[derive(Debug, Clone)]
pub struct FittingEnergy<'a> {
    prediction: &'a Prediction,
    targets: &'a Targets,
    previous: Option<&'a [f64; PARAMETER_COUNT]>,
    weights: EnergyWeights,
    body: PosedBody,
}

impl<'a> FittingEnergy<'a> {
    pub fn new(
        prediction: &'a Prediction,
        targets: &'a Targets,
        previous: Option<&'a [f64; PARAMETER_COUNT]>,
        weights: EnergyWeights,
    ) -> Self {
        Self { prediction, targets, previous, weights, body: PosedBody::default() }
    }

    /// The body at the last evaluated point.
    pub fn body(&self) -> &PosedBody {
        &self.body
    }

    /// The body at `x` (FK only).
    pub fn pose(&mut self, x: &[f64]) -> &PosedBody {
        self.prediction.pose(x, &mut self.body);
        &self.body
    }

    /// The residual term of one end effector: its cost, and the gradient of the cost with
    /// respect to the effector's world position.
    fn residual(&self, effector: usize, target_m: DVec3, loss: HandLoss, weight: f64) -> (f64, DVec3) {
        let r = self.body.positions_m[effector] - target_m;
        let s = r.dot(r);
        let (cost, dcost_ds) = match loss {
            HandLoss::L2 => (weight * s, weight),
            HandLoss::Robust(barron) => barron.value_and_derivative_sq(s),
        };
        (cost, r * (2.0 * dcost_ds))
    }

    /// Adds an effector's gradient `g` (world) to the root offset and to every fit joint above it.
    fn backpropagate(&self, effector: usize, g: DVec3, gradient: &mut [f64]) {
        for (k, &j) in FIT_JOINTS.iter().enumerate() {
            if !is_ancestor(j, effector) {
                continue;
            }
            let lever = self.body.positions_m[effector] - self.body.positions_m[j];
            let dphi = self.body.world_rotations[j].conjugate() * lever.cross(g);
            let (q, norm) = self.body.increments[k];
            let d = increment_gradient(q, norm, dphi);
            gradient[3 * k] += d.x;
            gradient[3 * k + 1] += d.y;
            gradient[3 * k + 2] += d.z;
        }
        gradient[ROOT_PARAMETER] += g.x;
        gradient[ROOT_PARAMETER + 1] += g.y;
        gradient[ROOT_PARAMETER + 2] += g.z;
    }
}

impl Objective<f64> for FittingEnergy<'_> {
    fn dimension(&self) -> usize {
        PARAMETER_COUNT
    }

    fn cost_and_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> f64 {
        self.prediction.pose(x, &mut self.body);
        gradient.fill(0.0);
        let w = self.weights;
        let (mut cost, g) = self.residual(joint::HEAD, self.targets.head_m, HandLoss::L2, w.head);
        self.backpropagate(joint::HEAD, g, gradient);
        for (hand, &wrist) in self.targets.hands.iter().zip(&parts::HANDS) {
            if let Some((target_m, loss)) = *hand {
                let (c, g) = self.residual(wrist, target_m, loss, w.hand_l2);
                cost += c;
                self.backpropagate(wrist, g, gradient);
            }
        }
        for (anchor, arm) in self.targets.arm_anchors.iter().zip(&ARM_JOINTS) {
            if let Some((positions_m, weight)) = *anchor {
                for (&j, &target_m) in arm.iter().zip(&positions_m) {
                    let (c, g) = self.residual(j, target_m, HandLoss::L2, weight);
                    cost += c;
                    self.backpropagate(j, g, gradient);
                }
            }
        }
        for (i, (&xi, gi)) in x.iter().zip(gradient.iter_mut()).enumerate() {
            let (lambda, lambda_smooth) =
                if i < ROOT_PARAMETER { (w.pose, w.smooth_pose) } else { (w.root, w.smooth_root) };
            cost += lambda * xi * xi;
            *gi += 2.0 * lambda * xi;
            if let Some(previous) = self.previous {
                let d = xi - previous[i];
                cost += lambda_smooth * d * d;
                *gi += 2.0 * lambda_smooth * d;
            }
        }
        for gi in gradient.iter_mut() {
            *gi *= w.scale;
        }
        cost * w.scale
    }
}

#[cfg(test)]
mod tests;
