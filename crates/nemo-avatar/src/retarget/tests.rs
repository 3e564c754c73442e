//! Retargeting tests: generated glTF skeletons with Mixamo, VRM 0.x and VRM 1.0 naming, in T-
//! and A-pose, with rolled joint frames and facing either way, must reproduce NeMo-22's joints
//! exactly (they have NeMo-22's proportions); the CC0 Quaternius avatars (`../shared/assets`) must put their
//! hands on NeMo-22's wrists and their head on its head; a non-humanoid is refused by name.

use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use nemo_core::fk::forward_kinematics;
use nemo_core::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS, Skeleton, joint};
use serde_json::{Value, json};

use super::*;
use crate::avatar::Avatar;
use crate::glb::write_glb;

const MIXAMO: [&str; JOINT_COUNT] = [
    "mixamorig:Hips",
    "mixamorig:LeftUpLeg",
    "mixamorig:RightUpLeg",
    "mixamorig:Spine",
    "mixamorig:LeftLeg",
    "mixamorig:RightLeg",
    "mixamorig:Spine1",
    "mixamorig:LeftFoot",
    "mixamorig:RightFoot",
    "mixamorig:Spine2",
    "mixamorig:LeftToeBase",
    "mixamorig:RightToeBase",
    "mixamorig:Neck",
    "mixamorig:LeftShoulder",
    "mixamorig:RightShoulder",
    "mixamorig:Head",
    "mixamorig:LeftArm",
    "mixamorig:RightArm",
    "mixamorig:LeftForeArm",
    "mixamorig:RightForeArm",
    "mixamorig:LeftHand",
    "mixamorig:RightHand",
];

/// How a generated rig differs from NeMo-22's rest.
#[derive(Clone, Copy)]
struct Rig {
    /// Arms lowered by this angle at the shoulders (0: T-pose; 45°: A-pose) [deg].
    arms_down_deg: f32,
    /// Every joint frame turned by a different arbitrary rotation (bone roll conventions).
    rolled: bool,
    /// Facing −Z (VRM 0.x) instead of +Z.
    facing_minus_z: bool,
    /// Uniform size relative to NeMo-22.
    scale: f32,
}

/// A GLB with one skin over `names` (NeMo-22's tree, `None` = absent bone) plus a `tip` bone
/// under each hand, the root `extensions` given, and no mesh.
fn rig_glb(names: &[Option<&str>; JOINT_COUNT], rig: Rig, extensions: Option<Value>) -> Vec<u8> {
    let skeleton = Skeleton::neutral().scaled(rig.scale);
    // Rest world positions with the arms lowered about the body's forward axis at the shoulders.
    let mut local = [Quat::IDENTITY; JOINT_COUNT];
    local[joint::LEFT_SHOULDER] = Quat::from_rotation_z(-rig.arms_down_deg.to_radians());
    local[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(rig.arms_down_deg.to_radians());
    let world = forward_kinematics(&skeleton, &local, skeleton.offsets_m[0]);
    let facing = if rig.facing_minus_z { Quat::from_rotation_y(std::f32::consts::PI) } else { Quat::IDENTITY };
    let roll = |j: usize| {
        if rig.rolled {
            Quat::from_euler(glam::EulerRot::XYZ, 0.7 * j as f32, 1.3 - 0.4 * j as f32, 0.2 * (j * j) as f32)
                .normalize()
        } else {
            Quat::IDENTITY
        }
    };
    // Bones: the 22 (some absent) and two tips; globals in the file's space.
    let mut globals: Vec<(String, Mat4, Option<usize>)> = Vec::new();
    let mut index_of = [None; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        let Some(name) = names[j] else { continue };
        let mut parent = PARENTS[j];
        while let Some(p) = parent {
            if index_of[p].is_some() {
                break;
            }
            parent = PARENTS[p];
        }
        let rotation = facing * world[j].rotation * roll(j);
        let g = Mat4::from_rotation_translation(rotation, facing * world[j].position_m);
        index_of[j] = Some(globals.len());
        globals.push((name.to_string(), g, parent.and_then(|p| index_of[p])));
    }
    for (w, e) in [(joint::LEFT_WRIST, joint::LEFT_ELBOW), (joint::RIGHT_WRIST, joint::RIGHT_ELBOW)] {
        let dir = (world[w].position_m - world[e].position_m).normalize();
        let tip = world[w].position_m + dir * 0.1 * rig.scale;
        let g = Mat4::from_rotation_translation(facing * world[w].rotation, facing * tip);
        globals.push((format!("tip_{w}"), g, index_of[w]));
    }
    let mut nodes = Vec::new();
    let mut ibm_bytes = Vec::new();
    for (i, (name, g, parent)) in globals.iter().enumerate() {
        let local = match parent {
            Some(p) => globals[*p].1.inverse() * *g,
            None => *g,
        };
        let (_, r, t) = local.to_scale_rotation_translation();
        let children: Vec<usize> = globals.iter().enumerate().filter(|(_, b)| b.2 == Some(i)).map(|(k, _)| k).collect();
        let mut node = json!({"name": name, "rotation": r.to_array(), "translation": t.to_array()});
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        nodes.push(node);
        for f in g.inverse().to_cols_array() {
            ibm_bytes.extend_from_slice(&f.to_le_bytes());
        }
    }
    let roots: Vec<usize> = globals.iter().enumerate().filter(|(_, b)| b.2.is_none()).map(|(k, _)| k).collect();
    let mut root = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "skins": [{"joints": (0..globals.len()).collect::<Vec<_>>(), "inverseBindMatrices": 0}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": globals.len(), "type": "MAT4"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": ibm_bytes.len()}],
        "buffers": [{"byteLength": ibm_bytes.len()}],
    });
    if let Some(ext) = extensions {
        root["extensions"] = ext;
    }
    write_glb(&serde_json::to_vec(&root).unwrap_or_default(), &ibm_bytes)
}

fn load(bytes: &[u8], name: &str) -> Avatar {
    match Avatar::from_bytes(bytes, Path::new(name)) {
        Ok(a) => a,
        Err(e) => panic!("{name}: {e}"),
    }
}

/// Deterministic varied poses: walking-like swings on every joint and a moving root.
fn poses() -> Vec<([Quat; JOINT_COUNT], Vec3)> {
    (0..12)
        .map(|k| {
            let t = k as f32 * 0.37;
            let local = std::array::from_fn(|j| {
                let a = 0.6 * (t + j as f32).sin();
                Quat::from_euler(glam::EulerRot::YXZ, 0.5 * a, 0.8 * (1.3 * t + 0.5 * j as f32).cos(), 0.4 * a)
            });
            (local, Vec3::new(0.3 * t, 0.9 + 0.05 * t.sin(), -0.2 * t))
        })
        .collect()
}

/// Largest distance between each mapped bone and its NeMo-22 joint over `poses()` [m], and the
/// same for the hand tips against NeMo-22's wrist frames.
fn worst_error_m(avatar: &Avatar, reach: Reach) -> (f32, f32) {
    let skeleton = Skeleton::neutral();
    let mut r = match Retargeter::new(avatar, &skeleton) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    r.reach = reach;
    let mut out = SkinPose::default();
    let (mut joints_worst, mut tips_worst) = (0.0f32, 0.0f32);
    let tips: Vec<(usize, usize)> = avatar
        .skeleton
        .joints
        .iter()
        .enumerate()
        .filter_map(|(i, j)| Some((i, j.name.strip_prefix("tip_")?.parse().ok()?)))
        .collect();
    for (local, root) in poses() {
        let world = forward_kinematics(&skeleton, &local, root);
        let joints_m = world.map(|w| w.position_m);
        r.pose(&local, root, &joints_m, &mut out);
        for (j, bone) in r.map.bones.iter().enumerate() {
            if let Some(b) = bone {
                joints_worst = joints_worst.max(out.position_m(*b).distance(joints_m[j]));
            }
        }
        for &(i, w) in &tips {
            let e = if w == joint::LEFT_WRIST { joint::LEFT_ELBOW } else { joint::RIGHT_ELBOW };
            let rest = skeleton.rest_positions_m();
            let dir = (rest[w] - rest[e]).normalize();
            let expected = joints_m[w] + world[w].rotation * (dir * 0.1);
            tips_worst = tips_worst.max(out.position_m(i).distance(expected));
        }
    }
    (joints_worst, tips_worst)
}

fn some_names(names: &[&'static str; JOINT_COUNT]) -> [Option<&'static str>; JOINT_COUNT] {
    names.map(Some)
}

#[test]
fn mixamo_t_pose_lands_every_joint_exactly() {
    let bytes = rig_glb(
        &some_names(&MIXAMO),
        Rig { arms_down_deg: 0.0, rolled: false, facing_minus_z: false, scale: 1.0 },
        None,
    );
    let avatar = load(&bytes, "mixamo-t.glb");
    let map = map_bones(&avatar).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(map.preset, Preset::Mixamo);
    let (joints, tips) = worst_error_m(&avatar, Reach::Rotations);
    assert!(joints < 1e-3 && tips < 1e-3, "joints {joints} m, tips {tips} m");
}

#[test]
fn a_pose_rolled_frames_and_other_sizes_are_calibrated_away() {
    for rig in [
        Rig { arms_down_deg: 45.0, rolled: false, facing_minus_z: false, scale: 1.0 },
        Rig { arms_down_deg: 40.0, rolled: true, facing_minus_z: false, scale: 0.8 },
        Rig { arms_down_deg: 0.0, rolled: true, facing_minus_z: true, scale: 1.3 },
    ] {
        let bytes = rig_glb(&some_names(&MIXAMO), rig, None);
        let avatar = load(&bytes, "mixamo-variant.glb");
        for reach in [Reach::Rotations, Reach::HandsOnTargets] {
            let (joints, tips) = worst_error_m(&avatar, reach);
            assert!(
                joints < 2e-3 && tips < 2e-3,
                "A {}° rolled {} -Z {} scale {} {reach:?}: joints {joints} m, tips {tips} m",
                rig.arms_down_deg,
                rig.rolled,
                rig.facing_minus_z,
                rig.scale
            );
        }
    }
}

fn vrm_node_names() -> [Option<&'static str>; JOINT_COUNT] {
    // Node names that match no preset: only the VRM table can map them.
    std::array::from_fn(|j| {
        Some(
            [
                "n00", "n01", "n02", "n03", "n04", "n05", "n06", "n07", "n08", "n09", "n10", "n11", "n12", "n13",
                "n14", "n15", "n16", "n17", "n18", "n19", "n20", "n21",
            ][j],
        )
    })
}

#[test]
fn vrm_0_and_1_humanoid_tables_map_nodes() {
    // VRM 0.x faces -Z and lists {bone, node}; upperChest omitted (optional in VRM).
    let mut names = vrm_node_names();
    names[joint::SPINE3] = None;
    let node_of = |j: usize| -> usize {
        // Nodes are numbered in NeMo order over the bones present.
        (0..j).filter(|&k| names[k].is_some()).count()
    };
    let bones0: Vec<Value> = (0..JOINT_COUNT)
        .filter(|&j| names[j].is_some())
        .map(|j| json!({"bone": VRM_BONES[j], "node": node_of(j), "useDefaultValues": true}))
        .collect();
    let vrm0 = json!({"VRM": {"specVersion": "0.0", "humanoid": {"humanBones": bones0}}});
    let bytes = rig_glb(&names, Rig { arms_down_deg: 0.0, rolled: true, facing_minus_z: true, scale: 1.1 }, Some(vrm0));
    let avatar = load(&bytes, "vrm0.vrm");
    let map = map_bones(&avatar).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(map.preset, Preset::Vrm0);
    assert_eq!(map.bones[joint::SPINE3], None);
    let (joints, _) = worst_error_m(&avatar, Reach::HandsOnTargets);
    // spine3 absent: spine2's bone swings onto NeMo-22's spine2 → neck; the neck is then off
    // only by how much spine3's bend shortens that span.
    assert!(joints < 0.04, "VRM 0.x: {joints} m");

    let names = vrm_node_names();
    let bones1: serde_json::Map<String, Value> =
        (0..JOINT_COUNT).map(|j| (VRM_BONES[j].to_string(), json!({"node": j}))).collect();
    let vrm1 = json!({"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": bones1}}});
    let bytes =
        rig_glb(&names, Rig { arms_down_deg: 30.0, rolled: true, facing_minus_z: false, scale: 0.9 }, Some(vrm1));
    let avatar = load(&bytes, "vrm1.vrm");
    let map = map_bones(&avatar).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(map.preset, Preset::Vrm1);
    let (joints, tips) = worst_error_m(&avatar, Reach::Rotations);
    assert!(joints < 2e-3 && tips < 2e-3, "VRM 1.0: joints {joints} m, tips {tips} m");
}

#[test]
fn vrm_bone_names_without_a_table_use_the_name_preset() {
    let names: [Option<&str>; JOINT_COUNT] = VRM_BONES.map(Some);
    let bytes = rig_glb(&names, Rig { arms_down_deg: 0.0, rolled: false, facing_minus_z: false, scale: 1.0 }, None);
    let map = map_bones(&load(&bytes, "vrm-names.glb")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(map.preset, Preset::VrmNames);
    assert!(map.bones.iter().all(Option::is_some));
}

#[test]
fn a_non_humanoid_is_refused_naming_the_bones_it_lacks() {
    let mut names: [Option<&str>; JOINT_COUNT] = [None; JOINT_COUNT];
    names[0] = Some("tail_root");
    names[3] = Some("tail_01");
    names[6] = Some("tail_02");
    let bytes = rig_glb(&names, Rig { arms_down_deg: 0.0, rolled: false, facing_minus_z: false, scale: 1.0 }, None);
    let avatar = load(&bytes, "dragon-tail.glb");
    let err = Retargeter::new(&avatar, &Skeleton::neutral()).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.starts_with("dragon-tail.glb: not a humanoid"), "{err}");
    for lacking in ["pelvis (pelvis)", "left_wrist (hand_l)", "head (head)", "right_knee (calf_r)"] {
        assert!(err.contains(lacking), "{lacking} missing from: {err}");
    }
    // A Mixamo rig missing its left hand names exactly that.
    let mut names = some_names(&MIXAMO);
    names[joint::LEFT_WRIST] = None;
    let bytes = rig_glb(&names, Rig { arms_down_deg: 0.0, rolled: false, facing_minus_z: false, scale: 1.0 }, None);
    let err = map_bones(&load(&bytes, "one-hand.glb")).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("best: Mixamo, which lacks left_wrist (lefthand)"), "{err}");
}

#[test]
fn malformed_gltf_is_an_error_naming_the_file() {
    let err = Avatar::from_bytes(b"glTF\x02\0\0\0garbage", Path::new("broken.glb")).err().map(|e| e.to_string());
    assert!(err.as_deref().is_some_and(|e| e.starts_with("broken.glb: not a valid glTF 2.0 file")), "{err:?}");
    let no_skin = write_glb(br#"{"asset":{"version":"2.0"},"nodes":[{"name":"a"}]}"#, &[]);
    let err = Avatar::from_bytes(&no_skin, Path::new("static.glb")).err().map(|e| e.to_string());
    assert!(err.as_deref().is_some_and(|e| e.contains("static.glb: no skin")), "{err:?}");
}

/// Where the CC0 avatars live: `../shared/assets` beside the checkout (they are not committed),
/// or `NEMO_ASSETS`.
fn shared_assets() -> std::path::PathBuf {
    match std::env::var_os("NEMO_ASSETS") {
        Some(dir) => dir.into(),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets"),
    }
}

/// The CC0 Quaternius avatars, on the demo log's ground truth: where their hand bones and head
/// land against NeMo-22's wrists and head.
#[test]
fn quaternius_avatars_put_hands_on_the_wrists_and_the_head_on_the_head() {
    let log = match nemo_core::log::read_log(&crate::repo_path("demo/walk-mc.nemolog")) {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    let skeleton = Skeleton::neutral();
    for file in ["quaternius-human-male.glb", "quaternius-human-female.glb"] {
        let path = shared_assets().join(file);
        assert!(path.exists(), "no avatar at {}: put ../shared beside the checkout or set NEMO_ASSETS", path.display());
        let avatar = match Avatar::load(&path) {
            Ok(a) => a,
            Err(e) => panic!("{e}"),
        };
        let mut r = match Retargeter::new(&avatar, &skeleton) {
            Ok(r) => r,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(r.map.preset, Preset::UnrealMannequin, "{file}");
        let mut out = SkinPose::default();
        for reach in [Reach::Rotations, Reach::HandsOnTargets] {
            r.reach = reach;
            let (mut hands_sum, mut hands_max, mut head_sum, mut head_max, mut n) = (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0);
            for frame in log.frames.iter().step_by(10) {
                let Some(gt) = frame.ground_truth else { continue };
                let joints_m = gt.world(&skeleton).map(|w| w.position_m);
                r.pose(&gt.local_rotations, gt.root_m, &joints_m, &mut out);
                for w in [joint::LEFT_WRIST, joint::RIGHT_WRIST] {
                    let Some(b) = r.map.bones[w] else { panic!("{file}: {} unmapped", JOINT_NAMES[w]) };
                    let e = out.position_m(b).distance(joints_m[w]);
                    hands_sum += e;
                    hands_max = hands_max.max(e);
                }
                let Some(h) = r.map.bones[joint::HEAD] else { panic!("{file}: head unmapped") };
                let e = out.position_m(h).distance(joints_m[joint::HEAD]);
                head_sum += e;
                head_max = head_max.max(e);
                n += 1;
            }
            let n = n.max(1) as f32;
            println!(
                "{file} {reach:?}: hands mean {:.2} cm max {:.2} cm; head mean {:.2} cm max {:.2} cm ({} frames)",
                100.0 * hands_sum / (2.0 * n),
                100.0 * hands_max,
                100.0 * head_sum / n,
                100.0 * head_max,
                n
            );
            if reach == Reach::HandsOnTargets {
                assert!(hands_max < 0.01, "{file}: a hand {hands_max} m off its wrist");
            } else {
                // Rotations alone: the avatar's own arm lengths and shoulder width decide.
                assert!(hands_max < 0.14, "{file}: a hand {hands_max} m off its wrist");
            }
            assert!(head_max < 0.10, "{file}: head {head_max} m off");
        }
    }
}
