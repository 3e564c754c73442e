//! nemo-viewer: a skinned glTF avatar animated live by HMD-NeMo — from tracking logs or a UDP
//! stream — in an egui window, or offscreen (screenshots, recordings, benchmarks).
//!
//! The avatar side — loading, retargeting, the mannequin, the live UDP input, export — is
//! `nemo-avatar`, which an engine embeds without this crate. Here: the engines behind the
//! viewer ([`engine`]), log playback with snapshots ([`playback`]), and with the default
//! feature `app` the wgpu scene renderer ([`render`]), the headless modes ([`headless`]) and
//! the window ([`app`]).

#[cfg(feature = "app")]
pub mod app;
pub mod engine;
pub mod export;
#[cfg(feature = "app")]
pub mod headless;
pub mod playback;
#[cfg(feature = "app")]
pub mod render;
#[cfg(feature = "app")]
pub mod view;

/// Find a repository file from the working directory or from the source tree.
pub use nemo_avatar::repo_path;
