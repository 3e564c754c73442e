//! The network's weights, shared by every avatar for the life of the app.
//!
//! `RefinedSession`/`SessionBatch` borrow the model (`&'m HmdNemo`) and Bevy's resources must be
//! `'static`, so the model has to outlive every driver without a borrow checker to prove it
//! inside the ECS. The plugin leaks it once (`Box::leak`): a few MB held until the process
//! exits, which it would be anyway, with no `unsafe` and no self-referential struct. The cost is
//! that building another plugin from another file leaks another model — build one per process.

use std::path::Path;

use bevy::ecs::resource::Resource;
use nemo_core::model::{HmdNemo, LoadError};

/// The model every avatar's network runs (a resource the plugin inserts).
#[derive(Resource, Debug, Clone, Copy)]
pub struct NemoModel(pub &'static HmdNemo);

impl NemoModel {
    /// Load weights (`.safetensors` or `.pt`) and keep them for the rest of the process.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        Ok(Self::leak(HmdNemo::load(path)?))
    }

    /// Keep an already loaded model for the rest of the process.
    pub fn leak(model: HmdNemo) -> Self {
        Self(Box::leak(Box::new(model)))
    }
}
