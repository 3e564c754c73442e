//! nemo-bevy: HMD-NeMo in Bevy — full-body avatars from a headset's head and hand poses.
//!
//! - [`NemoPlugin`] ([`plugin`]): the model (loaded once, kept for the process: [`model`]), the
//!   fit mode and threads; its systems run in `PostUpdate` before transform propagation.
//! - [`NemoAvatar`] ([`avatar`]): on the entity a humanoid glTF scene is spawned under, with
//!   the same file loaded by nemo-avatar; its skin joints are matched to the scene's entities
//!   by node name ([`bind`]).
//! - [`HeadsetInput`] ([`input`]): the app writes the headset's and hands' poses into it, any
//!   rate, with a timestamp (OpenXR's stage-space poses convert with `set_openxr`).
//! - [`drive`]: every driven avatar steps together through one `nemo_avatar::batch::DriverBatch`
//!   (one `SessionBatch` for the network); each mapped bone's `Transform` and the avatar's root
//!   are written each 60 Hz frame. [`NemoTimings`] says where the time went.
//!
//! Bevy brings glam 0.32, nemo uses 0.34: [`convert`] passes values through arrays.
//!
//! Add it, attach it, it moves (a window-less app here; the `playback` example spawns the
//! scene with Bevy's glTF loader and renders it):
//!
//! ```no_run
//! use bevy::prelude::*;
//! use nemo_bevy::{HeadsetInput, NemoAvatar, NemoPlugin};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let plugin = NemoPlugin::load("weights/nemo.safetensors".as_ref())?;   // errors name the file
//! let avatar = NemoAvatar::load("my-character.glb".as_ref())?;           // any humanoid glTF / VRM
//! let mut app = App::new();
//! app.add_plugins((MinimalPlugins, TransformPlugin, plugin));
//! // The scene spawned from the same file goes under this entity (e.g. with `SceneRoot`).
//! let character = app.world_mut().spawn((avatar, Transform::default())).id();
//! // Each frame, the headset's stage-space poses as OpenXR gives them (hands: None when lost):
//! let head = Transform::from_xyz(0.0, 1.6, 0.0);
//! if let Some(mut input) = app.world_mut().get_mut::<HeadsetInput>(character) {
//!     input.set_openxr(0.0, &head, None, None);
//! }
//! app.update(); // the bones' Transforms are written, then propagated
//! # Ok(()) }
//! ```

pub mod avatar;
pub mod bind;
pub mod convert;
pub mod drive;
pub mod input;
pub mod model;
pub mod plugin;
pub mod timing;

pub use avatar::{NemoAvatar, NemoAvatarState};
pub use drive::NemoDrivers;
pub use input::{HeadsetInput, HeadsetSample};
pub use model::NemoModel;
pub use plugin::{NemoPlugin, NemoSystems};
pub use timing::NemoTimings;
