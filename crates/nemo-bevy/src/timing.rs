//! [`NemoTimings`]: where the last update's nemo work went (the example and the bench print it).

use bevy::ecs::resource::Resource;

/// The last `step_avatars` run [s] (zeros on a frame with no 60 Hz frame due).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct NemoTimings {
    pub avatars: usize,
    /// 60 Hz frames stepped this update (0, 1, or more after a slow frame).
    pub frames: usize,
    /// The network, all avatars together.
    pub network_s: f64,
    /// The refinement onto the observed head and hands, every avatar.
    pub fit_s: f64,
    /// The body onto each character's skin and its bone locals.
    pub retarget_s: f64,
    /// Writing the bones' `Transform`s into the scenes.
    pub write_s: f64,
}
