//! [`NemoPlugin`]: the model, the fit mode and the threads; the systems in `PostUpdate`,
//! before transform propagation (the app writes `HeadsetInput` in `Update` or earlier).

use std::path::Path;

use bevy::app::{App, Plugin, PostUpdate};
use bevy::ecs::schedule::{IntoScheduleConfigs, SystemSet};
use bevy::transform::TransformSystems;
use nemo_core::model::LoadError;
use nemo_fit::refine::FitMode;

use crate::drive::{NemoDrivers, bind_avatars, step_avatars, sync_batch};
use crate::model::NemoModel;
use crate::timing::NemoTimings;

/// The plugin's systems (bind, batch, step and write), for ordering an app's own around them.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct NemoSystems;

/// HMD-NeMo for every [`crate::NemoAvatar`] in the app.
#[derive(Debug, Clone)]
pub struct NemoPlugin {
    pub model: NemoModel,
    /// How each body is refined onto the observed head and hands (default `Auto`).
    pub fit: FitMode,
    /// Threads for the network's products (same bits at any count; default 1).
    pub threads: usize,
}

impl NemoPlugin {
    pub fn new(model: NemoModel) -> Self {
        Self { model, fit: FitMode::Auto, threads: 1 }
    }

    /// Load the weights (`weights/nemo.safetensors` or a `.pt`); errors name the file. Loads
    /// before the app starts, so a missing file is the caller's error to handle, not a panic.
    pub fn load(weights: &Path) -> Result<Self, LoadError> {
        Ok(Self::new(NemoModel::load(weights)?))
    }

    pub fn with_fit(mut self, fit: FitMode) -> Self {
        self.fit = fit;
        self
    }

    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads;
        self
    }
}

impl Plugin for NemoPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.model)
            .insert_resource(NemoDrivers::new(self.model.0, self.fit, self.threads))
            .init_resource::<NemoTimings>()
            .add_systems(
                PostUpdate,
                (bind_avatars, sync_batch, step_avatars)
                    .chain()
                    .in_set(NemoSystems)
                    .before(TransformSystems::Propagate),
            );
    }
}
