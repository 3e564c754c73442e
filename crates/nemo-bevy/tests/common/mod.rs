//! What the headless tests share: the model, the avatars and their files, a window-less app
//! with the plugin, and each file's node tree spawned the way Bevy's glTF loader spawns it
//! (an identity world-root entity under the scene's entity, then one entity per node with
//! `Name` = the node's name or `GltfNode{index}`, its `Transform`, and `ChildOf` its parent).

#![allow(dead_code, reason = "each test file uses its own part of these helpers")]

use std::path::{Path, PathBuf};

use bevy::prelude::*;
use nemo_avatar::avatar::Avatar;
use nemo_bevy::{NemoModel, NemoPlugin};
use nemo_core::log::{TrackingLog, read_log};
use nemo_fit::refine::FitMode;

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn model() -> NemoModel {
    NemoModel::load(&root().join("weights/nemo.safetensors")).unwrap_or_else(|e| panic!("{e}"))
}

pub fn log(name: &str) -> TrackingLog {
    read_log(&root().join("demo").join(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// (label, avatar, the glTF bytes the scene is spawned from).
pub fn mannequin() -> (String, Avatar, Vec<u8>) {
    let bytes = nemo_avatar::mannequin::mannequin_glb(&nemo_core::skeleton::Skeleton::neutral());
    ("mannequin".into(), Avatar::mannequin().unwrap_or_else(|e| panic!("{e}")), bytes)
}

/// A CC0 character from ../shared/assets: CI always has ../shared beside the clone, so a
/// missing file fails the test rather than skipping it.
pub fn quaternius() -> (String, Avatar, Vec<u8>) {
    let path = root().join("../shared/assets/quaternius-human-male.glb");
    assert!(path.exists(), "no avatar at {}: put ../shared beside the checkout", path.display());
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let avatar = Avatar::from_bytes(&bytes, &path).unwrap_or_else(|e| panic!("{e}"));
    ("quaternius-human-male".into(), avatar, bytes)
}

pub fn app(model: NemoModel, fit: FitMode) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin, NemoPlugin::new(model).with_fit(fit)));
    app
}

/// Spawn `bytes`' default scene under `parent` as Bevy's glTF loader does (module doc).
pub fn spawn_gltf_scene(world: &mut World, parent: Entity, bytes: &[u8]) {
    let gltf = gltf::Gltf::from_slice(bytes).unwrap_or_else(|e| panic!("{e}"));
    let doc = &gltf.document;
    let scene = doc.default_scene().or_else(|| doc.scenes().next()).unwrap_or_else(|| panic!("no scene"));
    let world_root = world.spawn((Name::new("world root"), Transform::IDENTITY, ChildOf(parent))).id();
    let mut stack: Vec<(gltf::Node<'_>, Entity)> = scene.nodes().map(|n| (n, world_root)).collect();
    while let Some((node, parent)) = stack.pop() {
        let (t, r, s) = node.transform().decomposed();
        let name = node.name().map_or_else(|| format!("GltfNode{}", node.index()), str::to_string);
        let transform =
            Transform { translation: Vec3::from_array(t), rotation: Quat::from_array(r), scale: Vec3::from_array(s) };
        let entity = world.spawn((Name::new(name), transform, ChildOf(parent))).id();
        stack.extend(node.children().map(|c| (c, entity)));
    }
}

/// Bit-for-bit equality of two values through their `Debug` text (Rust prints the shortest
/// string that reads back to the same float, and −0.0 as such), naming `what` on failure.
pub fn assert_same_bits<T: std::fmt::Debug>(a: &T, b: &T, what: &str) {
    let (a, b) = (format!("{a:?}"), format!("{b:?}"));
    assert!(a == b, "{what}: the bits differ\n  left:  {a}\n  right: {b}");
}
