//! [`NemoAvatar`]: put it on the entity a humanoid glTF scene is spawned under (Bevy's
//! `SceneRoot` entity, or any entity whose descendants are the file's nodes) and the plugin
//! drives that scene. [`NemoAvatarState`] says how far it got.

use std::path::Path;
use std::sync::Arc;

use bevy::ecs::component::Component;
use bevy::ecs::entity::Entity;
use nemo_avatar::avatar::{Avatar, AvatarError};
use nemo_core::model::UserHeight;

use crate::input::HeadsetInput;

/// A character to drive: the same file the scene was spawned from, loaded by nemo-avatar (its
/// skin, rest pose and node names). The plugin owns the entity's `Transform` from the first
/// driven frame on (`nemo_from_scene`: the character calibrated into stage space); place the
/// stage by parenting the entity under another (an OpenXR tracking root).
#[derive(Component, Debug, Clone)]
#[require(HeadsetInput, NemoAvatarState)]
pub struct NemoAvatar {
    pub avatar: Arc<Avatar>,
    /// The user's height, or `Estimate` from the headset (read when the avatar joins the batch).
    pub user_height: UserHeight,
}

impl NemoAvatar {
    pub fn new(avatar: Avatar) -> Self {
        Self { avatar: Arc::new(avatar), user_height: UserHeight::Estimate }
    }

    /// Load the glTF / VRM file the scene is spawned from (errors name the file).
    pub fn load(path: &Path) -> Result<Self, AvatarError> {
        Ok(Self::new(Avatar::load(path)?))
    }

    /// nemo's generated mannequin (`nemo_avatar::mannequin::mannequin_glb` writes the same
    /// character as a `.glb` for Bevy's glTF loader).
    pub fn mannequin() -> Result<Self, AvatarError> {
        Ok(Self::new(Avatar::mannequin()?))
    }
}

/// How the plugin got on with an avatar.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub enum NemoAvatarState {
    /// The scene has not spawned under the entity yet.
    #[default]
    Waiting,
    /// Every skin joint found: `joints[j]` is skin joint j's entity. Driven once its
    /// `HeadsetInput` has a sample.
    Bound { joints: Vec<Entity> },
    /// Not drivable; the reason was logged once and the scene is left as it is.
    Failed(String),
}

impl NemoAvatarState {
    pub fn is_bound(&self) -> bool {
        matches!(self, Self::Bound { .. })
    }
}
