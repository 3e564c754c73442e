//! nemo-avatar: HMD-NeMo's body on a character, with no UI and no GPU — what an engine embeds.
//!
//! - [`avatar`]: a humanoid glTF 2.0 / VRM 0.x / 1.0 avatar loaded (skin, rest pose, meshes).
//! - [`retarget`]: NeMo-22 onto any humanoid skin (bone presets, T/A-pose calibration, the
//!   hands onto the wrists).
//! - [`mannequin`]: the generated default avatar, on NeMo-22's own bones.
//! - [`rig`]: a NeMo-22 body → the character's own bone locals, in the file's hierarchy.
//! - [`driver`]: [`driver::AvatarDriver`], the one type an engine holds per character:
//!   headset frames in at any rate, the character's bone transforms out at 60 Hz.
//! - [`batch`]: [`batch::DriverBatch`], many characters stepped together through one
//!   `SessionBatch` (each with the bits of its own driver).
//! - [`live`]: `.nemolog` frame lines over UDP through `nemo_core::log::OnlineResampler`.
//! - [`osc`]: the body as VRChat's OSC trackers (Unity's frame and Euler order).
//! - [`export`]: the motion as a glTF animation on the character, and as BVH; streamed.
//! - [`glb`]: a glTF binary writer (the mannequin and the tests use it).
//!
//! Layering inside the crate (no cycles): `glb`, `avatar` ← `retarget` ← `mannequin`
//! (`Avatar::mannequin` lives there);
//! `retarget` ← `rig` ← `driver` ← `batch`, and `rig` ← `export`.

pub mod avatar;
pub mod batch;
pub mod driver;
pub mod export;
pub mod glb;
pub mod live;
pub mod mannequin;
pub mod osc;
pub mod retarget;
pub mod rig;

/// Find a repository file from the working directory or from this crate's source tree, so
/// binaries and tests find the demo logs and weights from anywhere inside a checkout.
pub fn repo_path(relative: &str) -> std::path::PathBuf {
    let here = std::path::PathBuf::from(relative);
    if here.exists() {
        return here;
    }
    let from_crate = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(relative);
    if from_crate.exists() { from_crate } else { here }
}
