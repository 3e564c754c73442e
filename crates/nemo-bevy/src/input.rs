//! [`HeadsetInput`]: what the app writes each frame for an avatar — the headset's and the
//! hands' poses with a timestamp. In a real app they come from OpenXR (`bevy_mod_openxr`; the
//! mapping is in docs/engines.md), in the example from a `.nemolog`.

use bevy::ecs::component::Component;
use bevy::transform::components::Transform;
use nemo_core::headset::HmdFrame;
use nemo_core::log::openxr::{Tracked, to_canonical};

use crate::convert::pose_from_transform;

/// One headset sample: its time on the input's clock and the frame in nemo's canonical frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadsetSample {
    /// Seconds on any clock that moves forward (the runtime's display time, a log's `t`).
    pub time_s: f64,
    pub frame: HmdFrame,
}

/// The latest headset sample for the avatar on the same entity. Write it whenever the runtime
/// has a new one (any rate); the plugin resamples to 60 Hz and takes each sample once: the same
/// time again is skipped (nothing new this frame), a time that goes backwards or is not finite
/// is refused with a logged warning.
#[derive(Component, Debug, Clone, Copy, Default, PartialEq)]
pub struct HeadsetInput {
    /// `None` until the app writes one: the avatar stays as it was spawned until then.
    pub latest: Option<HeadsetSample>,
}

impl HeadsetInput {
    /// A frame already in nemo's canonical frames (what a `.nemolog` reader returns).
    pub fn set(&mut self, time_s: f64, frame: HmdFrame) {
        self.latest = Some(HeadsetSample { time_s, frame });
    }

    /// Poses as OpenXR gives them in stage space (`bevy_mod_openxr`: relative to the
    /// `XrTrackingRoot`): the view (head) pose and each hand's wrist joint pose, `None` while a
    /// hand is not tracked. Scale is ignored.
    pub fn set_openxr(&mut self, time_s: f64, head: &Transform, left: Option<&Transform>, right: Option<&Transform>) {
        self.set(time_s, frame_from_openxr(head, left, right));
    }
}

/// OpenXR's stage-space poses as nemo's frame. Stage space and nemo's world share axes and
/// units (right-handed, +Y up, metres), so positions pass unchanged; the local frames differ by
/// fixed rotations (`nemo_core::log::openxr`: the view looks along −Z, nemo's head along +Z;
/// OpenXR's wrist points −Z to the fingers, nemo's left wrist +X and right wrist −X).
pub fn frame_from_openxr(head: &Transform, left: Option<&Transform>, right: Option<&Transform>) -> HmdFrame {
    let canonical = |which: Tracked, t: &Transform| {
        let mut pose = pose_from_transform(t);
        pose.rotation = to_canonical(which, pose.rotation);
        pose
    };
    HmdFrame {
        head: canonical(Tracked::Head, head),
        left_hand: left.map(|t| canonical(Tracked::LeftWrist, t)),
        right_hand: right.map(|t| canonical(Tracked::RightWrist, t)),
    }
}
