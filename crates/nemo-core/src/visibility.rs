//! Hand visibility for the hand-tracking (HT) scenario: a hand is tracked while its wrist
//! lies inside the headset's tracking frustum. Motion controllers (MC) are always tracked.
//!
//! The test is EgoPoser's (ECCV 2024): with the wrist at (x, y, z) in the headset frame
//! (+Z forward, +Y up), it is visible when `atan2(|x|, z) ≤ fov_h/2`, `atan2(|y|, z) ≤ fov_v/2`
//! and the depth `z` lies in `[near, far]`.

use serde::{Deserialize, Serialize};

use crate::headset::{HmdFrame, Pose6};

/// Which tracking the headset uses for the hands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// Motion controllers: always tracked.
    Mc,
    /// Hand tracking by the headset's cameras: tracked inside the frustum only.
    Ht,
}

impl std::str::FromStr for Scenario {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mc" => Ok(Self::Mc),
            "ht" => Ok(Self::Ht),
            other => Err(format!("unknown scenario '{other}', expected 'mc' or 'ht'")),
        }
    }
}

/// The headset's hand-tracking frustum.
///
/// Defaults: 120° × 120°, EgoPoser's, which matches the union of the tracking cameras of
/// current inside-out headsets (Quest 2/3 track hands across roughly that cone); depth
/// 0.10 m (closer, a hand hides the cameras) to 1.20 m (beyond arm's reach, so any wrist
/// in front is in range).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Frustum {
    pub fov_horizontal_deg: f32,
    pub fov_vertical_deg: f32,
    pub near_m: f32,
    pub far_m: f32,
}

impl Default for Frustum {
    fn default() -> Self {
        Self { fov_horizontal_deg: 120.0, fov_vertical_deg: 120.0, near_m: 0.10, far_m: 1.20 }
    }
}

impl Frustum {
    /// Whether a point at `point_m` (world) is inside the frustum of a headset at `head`.
    pub fn contains(&self, head: &Pose6, point_m: glam::Vec3) -> bool {
        let p = head.inverse_transform_point(point_m);
        if !(p.z >= self.near_m && p.z <= self.far_m) {
            return false;
        }
        p.x.abs().atan2(p.z).to_degrees() <= 0.5 * self.fov_horizontal_deg
            && p.y.abs().atan2(p.z).to_degrees() <= 0.5 * self.fov_vertical_deg
    }

    /// The frame as the headset reports it under `scenario`: in HT, hands outside the
    /// frustum become `None`.
    pub fn apply(&self, frame: &HmdFrame, scenario: Scenario) -> HmdFrame {
        match scenario {
            Scenario::Mc => *frame,
            Scenario::Ht => {
                let seen = |hand: Option<Pose6>| hand.filter(|h| self.contains(&frame.head, h.position_m));
                HmdFrame { head: frame.head, left_hand: seen(frame.left_hand), right_hand: seen(frame.right_hand) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    #[test]
    fn frustum_edges() {
        let f = Frustum::default();
        let head = Pose6 { rotation: Quat::IDENTITY, position_m: Vec3::new(0.0, 1.6, 0.0) };
        let at = |x: f32, y: f32, z: f32| f.contains(&head, head.position_m + Vec3::new(x, y, z));
        assert!(at(0.0, 0.0, 0.5), "straight ahead");
        assert!(at(0.5 * 59f32.to_radians().tan(), 0.0, 0.5), "just inside 60° to the side");
        assert!(!at(0.5 * 61f32.to_radians().tan(), 0.0, 0.5), "just outside 60° to the side");
        assert!(!at(0.0, -0.5 * 61f32.to_radians().tan(), 0.5), "below the cone");
        assert!(!at(0.0, 0.0, -0.3), "behind");
        assert!(!at(0.0, 0.0, 0.05), "too close");
        assert!(!at(0.0, 0.0, 1.5), "too far");
        assert!(!at(0.0, -0.7, 0.1), "hanging at the side while walking");
        // Turning the head turns the frustum.
        let turned = Pose6 { rotation: Quat::from_rotation_y(std::f32::consts::PI), ..head };
        assert!(!f.contains(&turned, head.position_m + Vec3::new(0.0, 0.0, 0.5)));
        assert!(f.contains(&turned, head.position_m + Vec3::new(0.0, 0.0, -0.5)));
    }
}
