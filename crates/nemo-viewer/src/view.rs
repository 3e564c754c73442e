//! One frame of the scene from the player's state and the viewer's toggles: skinning matrices,
//! overlays, contact points, camera. Shared by the window and the headless paths, so what a
//! screenshot shows is what the window shows.

use glam::{Vec3, Vec4};
use nemo_core::headset::Pose6;
use nemo_core::skeleton::joint;
use nemo_core::visibility::Frustum;

use crate::playback::Current;
use crate::render::{FrameData, OrbitCamera, Overlay};
use nemo_avatar::retarget::{Retargeter, SkinPose};

/// What is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Toggles {
    pub avatar: bool,
    /// The ground truth as a stick figure, when the log has it.
    pub ground_truth: bool,
    /// The network's raw body as a stick figure.
    pub network: bool,
    pub frustum: bool,
    /// The tracked hands (dimmed while the headset does not see them).
    pub hand_targets: bool,
    /// TAMT's forecasts of hidden hands.
    pub forecasts: bool,
}

impl Default for Toggles {
    fn default() -> Self {
        Self { avatar: true, ground_truth: true, network: false, frustum: true, hand_targets: true, forecasts: true }
    }
}

pub const GROUND_TRUTH_COLOR: Vec4 = Vec4::new(0.35, 0.85, 0.45, 0.55);
pub const NETWORK_COLOR: Vec4 = Vec4::new(0.95, 0.85, 0.30, 0.8);
pub const FORECAST_COLOR: Vec4 = Vec4::new(1.0, 0.45, 0.1, 0.9);
pub const FRUSTUM_COLOR: Vec4 = Vec4::new(0.6, 0.75, 1.0, 0.45);

/// Where each hand target is drawn and whether it is bright (seen) or dimmed (hidden).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandTarget {
    pub pose: Pose6,
    pub seen: bool,
}

/// The hand targets of a frame: the recorded hands, bright when the network saw them.
pub fn hand_targets(current: &Current) -> [Option<HandTarget>; 2] {
    let recorded = [current.recorded.left_hand, current.recorded.right_hand];
    let seen = [current.seen.left_hand.is_some(), current.seen.right_hand.is_some()];
    [0, 1].map(|h| recorded[h].map(|pose| HandTarget { pose, seen: seen[h] }))
}

fn frustum_overlay(overlay: &mut Overlay, head: &Pose6, frustum: &Frustum) {
    let depth = 0.45;
    let (tx, ty) =
        ((0.5 * frustum.fov_horizontal_deg).to_radians().tan(), (0.5 * frustum.fov_vertical_deg).to_radians().tan());
    let corner = |sx: f32, sy: f32| head.position_m + head.rotation * (Vec3::new(sx * tx, sy * ty, 1.0) * depth);
    let corners = [corner(1.0, 1.0), corner(-1.0, 1.0), corner(-1.0, -1.0), corner(1.0, -1.0)];
    for (k, c) in corners.iter().enumerate() {
        overlay.line(head.position_m, *c, 0.006, FRUSTUM_COLOR);
        overlay.line(*c, corners[(k + 1) % 4], 0.006, FRUSTUM_COLOR);
    }
    overlay.frame_axes(head.position_m, head.rotation, 0.12, 0.9);
}

/// Fill `frame` for the current state. `skin` is scratch reused across frames.
pub fn build_frame(
    current: &Current,
    toggles: &Toggles,
    retargeter: &Retargeter,
    camera: &OrbitCamera,
    aspect: f32,
    height_px: f32,
    frustum: &Frustum,
    skin: &mut SkinPose,
    frame: &mut FrameData,
) {
    let body = &current.output.body;
    frame.eye_m = camera.eye_m();
    frame.clip_from_world = camera.clip_from_world(aspect);
    frame.floor_center_m = Vec3::new(camera.target_m.x, 0.0, camera.target_m.z);
    frame.pixel_angle_rad = camera.fov_y_deg.to_radians() / height_px.max(1.0);
    frame.skinning.clear();
    if toggles.avatar {
        retargeter.pose_body(body, skin);
        frame.skinning.extend_from_slice(&skin.skinning);
    }
    frame.contacts.clear();
    // Contact shading: a soft dark blob under each foot that fades as the foot lifts, and a
    // wide faint one under the pelvis (cheaper than a shadow map on a software rasteriser).
    for j in [joint::LEFT_FOOT, joint::RIGHT_FOOT, joint::LEFT_ANKLE, joint::RIGHT_ANKLE, joint::PELVIS] {
        let p = body.joints_m[j];
        let height_m = p.y.max(0.0);
        let (radius_m, strength) = if j == joint::PELVIS {
            (0.35, 0.3)
        } else {
            (0.08 * (1.0 + 2.0 * height_m), 0.5 * (1.0 - height_m / 0.4).clamp(0.0, 1.0))
        };
        frame.contacts.push(Vec4::new(p.x, p.z, radius_m, strength));
    }
    let mut overlay = Overlay::new(frame.eye_m);
    if toggles.ground_truth
        && let Some(gt) = &current.ground_truth_m
    {
        overlay.stick_figure(gt, 0.018, GROUND_TRUTH_COLOR);
    }
    if toggles.network {
        overlay.stick_figure(&current.output.network.joints_m, 0.014, NETWORK_COLOR);
    }
    if toggles.frustum {
        frustum_overlay(&mut overlay, &current.recorded.head, frustum);
    }
    let targets = hand_targets(current);
    if toggles.hand_targets {
        for target in targets.iter().flatten() {
            let alpha = if target.seen { 0.95 } else { 0.25 };
            overlay.marker(target.pose.position_m, 0.03, Vec4::new(0.3, 0.8, 1.0, alpha));
            overlay.frame_axes(target.pose.position_m, target.pose.rotation, 0.09, alpha);
        }
    }
    if toggles.forecasts {
        let seen = [current.seen.left_hand.is_some(), current.seen.right_hand.is_some()];
        for (h, forecast) in current.output.network.hand_forecasts.iter().enumerate() {
            if !seen[h] {
                overlay.marker(forecast.position_m, 0.025, FORECAST_COLOR);
                overlay.line(
                    forecast.position_m,
                    forecast.position_m + forecast.rotation * Vec3::X * if h == 0 { 0.08 } else { -0.08 },
                    0.008,
                    FORECAST_COLOR,
                );
            }
        }
    }
    frame.overlay = overlay;
}
