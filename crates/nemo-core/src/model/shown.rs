//! What a session does to the network's body before it shows it: smoothing frame to frame
//! (`smoothing.rs`), then easing an arm whose hand came back (`reentry.rs`). A refinement
//! after the session wants the network's body as it is ([`ShownBody::NETWORK`]).

use super::reentry::ReentryEasing;
use super::session::BodyPose;
use super::smoothing::OutputSmoothing;
use crate::skeleton::Skeleton;

/// One stream's way from the network's body to the shown one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShownBody {
    pub smoothing: OutputSmoothing,
    pub easing: ReentryEasing,
}

impl ShownBody {
    /// The network's body as it is: no smoothing, no easing.
    pub const NETWORK: Self = Self { smoothing: OutputSmoothing::OFF, easing: ReentryEasing::OFF };

    /// The body to show for `network`, this frame's usable output: smoothed, then a returning
    /// arm eased from `previous` (the body shown last frame). `observed`: each hand tracked.
    pub fn apply(
        &mut self,
        observed: [bool; 2],
        previous: &BodyPose,
        network: BodyPose,
        skeleton: &Skeleton,
    ) -> BodyPose {
        let smoothed = self.smoothing.apply(network, skeleton);
        self.easing.apply(observed, previous, smoothed, skeleton)
    }

    /// Forget the bodies seen so far (after a restart, a reset or an unusable output).
    pub fn reset(&mut self) {
        self.smoothing.reset();
        self.easing.reset();
    }
}
