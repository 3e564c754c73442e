//! nemo-viewer: a skinned glTF avatar animated live by HMD-NeMo — from tracking logs or a UDP
//! stream — in an egui window, or offscreen (screenshots, recordings, benchmarks).
//!
//! Library parts an engine can use without the UI (and, with `default-features = false`,
//! without building eframe or wgpu): [`retarget`] (NeMo-22 → any humanoid glTF skin),
//! [`avatar`] (loading it), [`mannequin`] (the generated default avatar), [`live`] (UDP frames
//! through `nemo_core::log::OnlineResampler`). With the default feature `app`: [`render`] (the
//! wgpu scene renderer), [`headless`] and the window ([`app`]).

#[cfg(feature = "app")]
pub mod app;
pub mod avatar;
pub mod engine;
pub mod glb;
#[cfg(feature = "app")]
pub mod headless;
pub mod live;
pub mod mannequin;
pub mod playback;
#[cfg(feature = "app")]
pub mod render;
pub mod retarget;
#[cfg(feature = "app")]
pub mod view;

/// Find a repository file from the working directory or from this crate's source tree, so the
/// binary finds its assets and weights from anywhere inside a checkout.
pub fn repo_path(relative: &str) -> std::path::PathBuf {
    let here = std::path::PathBuf::from(relative);
    if here.exists() {
        return here;
    }
    let from_crate = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(relative);
    if from_crate.exists() { from_crate } else { here }
}
