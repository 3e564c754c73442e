//! `AvatarDriver` as an engine uses it: the demo log in, the character's bone transforms out.
//! Checked against an independent walk of each file's node tree (the `gltf` crate's own nodes
//! and transforms), against a plain `RefinedSession`'s bits, and at an input rate that is not
//! 60 Hz.

use std::path::{Path, PathBuf};

use glam::Mat4;
use nemo_avatar::avatar::Avatar;
use nemo_avatar::driver::AvatarDriver;
use nemo_core::log::read_log;
use nemo_core::model::HmdNemo;
use nemo_fit::refine::{FitMode, RefinedSession};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shared_assets() -> PathBuf {
    match std::env::var_os("NEMO_ASSETS") {
        Some(dir) => dir.into(),
        None => root().join("../shared/assets"),
    }
}

fn model() -> HmdNemo {
    HmdNemo::load(&root().join("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"))
}

/// (name, avatar, the file's bytes: for the mannequin, the bytes the generator writes).
fn avatars() -> Vec<(String, Avatar, Vec<u8>)> {
    let skeleton = nemo_core::skeleton::Skeleton::neutral();
    let mut out = vec![(
        "mannequin".to_string(),
        Avatar::mannequin().unwrap_or_else(|e| panic!("{e}")),
        nemo_avatar::mannequin::mannequin_glb(&skeleton),
    )];
    for file in ["quaternius-human-male.glb", "quaternius-human-female.glb"] {
        let path = shared_assets().join(file);
        assert!(path.exists(), "no avatar at {}: put ../shared beside the checkout or set NEMO_ASSETS", path.display());
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
        out.push((file.to_string(), Avatar::from_bytes(&bytes, &path).unwrap_or_else(|e| panic!("{e}")), bytes));
    }
    out
}

/// Every node's scene transform with the driver's locals on the skin's joints and the file's
/// own on every other node, walked from the scene's roots by the `gltf` crate.
fn scene_transforms(bytes: &[u8], avatar: &Avatar, locals: &[Mat4]) -> Vec<Mat4> {
    let gltf = gltf::Gltf::from_slice(bytes).unwrap_or_else(|e| panic!("{e}"));
    let doc = &gltf.document;
    let mut global = vec![Mat4::IDENTITY; doc.nodes().len()];
    let scene = doc.default_scene().or_else(|| doc.scenes().next()).unwrap_or_else(|| panic!("no scene"));
    let mut stack: Vec<(gltf::Node<'_>, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let local = match avatar.skeleton.index_of_node(node.index()) {
            Some(j) => locals[j],
            None => Mat4::from_cols_array_2d(&node.transform().matrix()),
        };
        global[node.index()] = parent * local;
        stack.extend(node.children().map(|c| (c, global[node.index()])));
    }
    global
}

#[test]
fn bone_locals_compose_through_each_files_own_hierarchy_to_the_retargeted_skin() {
    let model = model();
    let log = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    for (name, avatar, bytes) in avatars() {
        let mut driver = AvatarDriver::new(&model, &avatar, FitMode::Auto).unwrap_or_else(|e| panic!("{name}: {e}"));
        for f in log.frames.iter().take(120) {
            driver.step(&f.hmd);
        }
        let pose = driver.pose().clone();
        let locals: Vec<Mat4> = pose.bones.iter().map(|b| b.matrix()).collect();
        let scene = scene_transforms(&bytes, &avatar, &locals);
        let nemo_from_scene = driver.nemo_from_scene();
        let mut worst_m: f32 = 0.0;
        for (i, joint) in avatar.skeleton.joints.iter().enumerate() {
            let via_tree = (nemo_from_scene * scene[joint.node]).w_axis.truncate();
            let retargeted = driver.skin().position_m(i);
            worst_m = worst_m.max(via_tree.distance(retargeted));
            // Bones keep their lengths: a joint under a joint keeps the file's rest translation.
            if joint.parent.is_some() && joint.above == Mat4::IDENTITY {
                let rest = joint.rest_local.w_axis.truncate();
                let now = pose.bones[i].translation;
                assert!(
                    now.distance(rest) <= 1e-4 * rest.length().max(1.0),
                    "{name}: {} moved {rest} -> {now}",
                    joint.name
                );
            }
        }
        assert!(worst_m <= 1e-4, "{name}: a bone composed through the file's hierarchy is {worst_m} m off the skin");
        // And the character stands where the body is: its head bone near NeMo-22's head.
        let head = driver.body().joints_m[nemo_core::skeleton::joint::HEAD];
        let nearest = (0..avatar.skeleton.joints.len())
            .map(|i| driver.skin().position_m(i).distance(head))
            .fold(f32::INFINITY, f32::min);
        assert!(nearest < 0.15, "{name}: no bone within 15 cm of the head ({nearest} m)");
    }
}

#[test]
fn the_drivers_body_is_a_refined_sessions_bit_for_bit() {
    let model = model();
    let log = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let mut driver = AvatarDriver::new(&model, &avatar, FitMode::Auto).unwrap_or_else(|e| panic!("{e}"));
    let mut plain = RefinedSession::new(&model, FitMode::Auto);
    for (k, f) in log.frames.iter().take(240).enumerate() {
        driver.step(&f.hmd);
        let body = *plain.step(&f.hmd);
        assert_eq!(driver.body(), &body, "frame {k}");
    }
}

#[test]
fn pushing_at_90_hz_steps_the_network_at_60() {
    let model = model();
    let log = read_log(&root().join("demo/walk-mc.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let mut driver = AvatarDriver::new(&model, &avatar, FitMode::None).unwrap_or_else(|e| panic!("{e}"));
    // The 60 Hz log as a 90 Hz stream: every frame at 1.5x its index over 90 Hz is not what
    // a headset sends, so take frames at 90 Hz times and the nearest recorded pose.
    let (mut stepped, mut pushed) = (0, 0);
    for k in 0..270 {
        let t = k as f64 / 90.0;
        let frame = &log.frames[((t * 60.0).round() as usize).min(log.frames.len() - 1)];
        stepped += driver.push(t, frame.hmd).unwrap_or_else(|e| panic!("{e}"));
        pushed += 1;
    }
    // 3 s of input: 180 frames at 60 Hz, less the one instant not yet passed.
    assert_eq!(pushed, 270);
    assert!((179..=180).contains(&stepped), "{stepped} frames stepped");
    assert!((driver.pose().time_s - 179.0 / 60.0).abs() < 1.0 / 60.0, "{}", driver.pose().time_s);
    let out_of_order = driver.push(1.0, log.frames[0].hmd);
    assert!(out_of_order.is_err(), "a frame from the past must be refused");
}

/// What an engine embeds builds none of the viewer's UI or GPU stack.
#[test]
fn the_dependency_tree_holds_no_ui_gpu_or_cli_crate() {
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "-p", "nemo-avatar", "-e", "normal", "--prefix", "none", "--offline"])
        .current_dir(root())
        .output()
        .unwrap_or_else(|e| panic!("cargo tree: {e}"));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8_lossy(&out.stdout);
    assert!(tree.lines().count() > 10, "cargo tree printed too little:\n{tree}");
    for banned in ["eframe", "egui", "wgpu", "winit", "clap", "bevy"] {
        let hit: Vec<&str> =
            tree.lines().filter(|l| l.split_whitespace().next().is_some_and(|c| c.starts_with(banned))).collect();
        assert!(hit.is_empty(), "nemo-avatar depends on {banned}: {hit:?}");
    }
}
