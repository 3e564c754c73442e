//! The exporters against readers that are not nemo's writers: the BVH through nemo's own BVH
//! reader (a round trip to 0.1 mm), the glTF through the `gltf` crate (its animation sampled
//! and composed through the file's node tree onto the retargeted skin, to 0.1 mm), and the
//! failures (an unwritable path, no frames) leave nothing behind under the final name.
//! The Khronos validator and Blender check the same files outside cargo (scripts/).

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use nemo_avatar::avatar::Avatar;
use nemo_avatar::driver::AvatarDriver;
use nemo_avatar::export::ExportError;
use nemo_avatar::export::bvh::{BVH_UNITS_PER_M, BvhWriter};
use nemo_avatar::export::gltf::GltfWriter;
use nemo_avatar::rig::CharacterRig;
use nemo_core::log::read_log;
use nemo_core::model::HmdNemo;
use nemo_core::skeleton::{JOINT_COUNT, JOINT_NAMES};
use nemo_fit::refine::FitMode;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("nemo-export-{}-{name}", std::process::id()))
}

fn model() -> HmdNemo {
    HmdNemo::load(&root().join("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"))
}

const FRAMES: usize = 150;

#[test]
fn bvh_round_trips_through_nemos_reader_to_a_tenth_of_a_millimetre() {
    let model = model();
    let log = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let mut driver = AvatarDriver::new(&model, &avatar, FitMode::Auto).unwrap_or_else(|e| panic!("{e}"));
    let path = temp("round.bvh");
    let skeleton = nemo_core::skeleton::Skeleton::neutral();
    let mut writer = BvhWriter::create(&path, &skeleton, FRAMES, 60.0).unwrap_or_else(|e| panic!("{e}"));
    let mut truth = Vec::new();
    for f in log.frames.iter().take(FRAMES) {
        driver.step(&f.hmd);
        let body = *driver.body();
        writer.frame(&body.local_rotations, body.root_m).unwrap_or_else(|e| panic!("{e}"));
        truth.push(body.joints_m);
    }
    writer.finish().unwrap_or_else(|e| panic!("{e}"));
    let bvh = nemo_core::bvh::read_bvh(&path).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_file(&path);
    assert_eq!(bvh.frame_count(), FRAMES);
    assert!((bvh.fps() - 60.0).abs() < 1e-3);
    let mut worst_m: f32 = 0.0;
    for (f, joints) in truth.iter().enumerate() {
        let world = bvh.world(Some(f));
        for j in 0..JOINT_COUNT {
            let i = bvh.joint_index(JOINT_NAMES[j]).unwrap_or_else(|| panic!("no joint {}", JOINT_NAMES[j]));
            worst_m = worst_m.max((world[i].position / BVH_UNITS_PER_M).distance(joints[j]));
        }
    }
    assert!(worst_m <= 1e-4, "the BVH's joints are up to {worst_m} m off the body's");
}

/// The value of an animation channel at keyframe `k`.
fn keyframe(doc: &gltf::Document, blob: &[u8], sampler: &gltf::animation::Sampler<'_>, k: usize) -> Vec<f32> {
    let acc = sampler.output();
    let view = acc.view().unwrap_or_else(|| panic!("no view"));
    let width = acc.dimensions().multiplicity();
    let at = view.offset() + acc.offset() + 4 * width * k;
    let _ = doc;
    (0..width).map(|c| f32::from_le_bytes(blob[at + 4 * c..at + 4 * c + 4].try_into().unwrap_or_default())).collect()
}

#[test]
fn gltf_animation_composes_through_the_file_onto_the_retargeted_skin() {
    let model = model();
    let log = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let assets = match std::env::var_os("NEMO_ASSETS") {
        Some(d) => PathBuf::from(d),
        None => root().join("../shared/assets"),
    };
    let skeleton = nemo_core::skeleton::Skeleton::neutral();
    let sources: Vec<(String, Vec<u8>)> = vec![
        ("mannequin".into(), nemo_avatar::mannequin::mannequin_glb(&skeleton)),
        (
            "quaternius-human-male".into(),
            std::fs::read(assets.join("quaternius-human-male.glb")).unwrap_or_else(|e| panic!("{e}")),
        ),
    ];
    for (name, bytes) in sources {
        let avatar = Avatar::from_bytes(&bytes, Path::new(&name)).unwrap_or_else(|e| panic!("{e}"));
        let mut driver = AvatarDriver::new(&model, &avatar, FitMode::Auto).unwrap_or_else(|e| panic!("{e}"));
        let path = temp(&format!("{name}.glb"));
        let mut writer =
            GltfWriter::create(&path, &bytes, driver.rig(), &["walk".into()]).unwrap_or_else(|e| panic!("{e}"));
        let mut skins = Vec::new();
        for f in log.frames.iter().take(FRAMES) {
            let pose = driver.step(&f.hmd).clone();
            writer.push(0, &pose).unwrap_or_else(|e| panic!("{e}"));
            skins.push((0..avatar.skeleton.joints.len()).map(|i| driver.skin().position_m(i)).collect::<Vec<Vec3>>());
        }
        writer.finish().unwrap_or_else(|e| panic!("{e}"));
        let written = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let _ = std::fs::remove_file(&path);
        // What nemo reads back is still the same avatar.
        Avatar::from_bytes(&written, &path).unwrap_or_else(|e| panic!("{name}: re-read: {e}"));
        let gltf = gltf::Gltf::from_slice(&written).unwrap_or_else(|e| panic!("{name}: {e}"));
        let blob = gltf.blob.clone().unwrap_or_default();
        let doc = &gltf.document;
        let anim = doc.animations().next().unwrap_or_else(|| panic!("{name}: no animation"));
        let nemo_from_scene = driver.nemo_from_scene();
        for k in [0, FRAMES / 2, FRAMES - 1] {
            // The file's rest locals, with the animated channels at keyframe k.
            let mut local: Vec<Mat4> = doc.nodes().map(|n| Mat4::from_cols_array_2d(&n.transform().matrix())).collect();
            let mut trs: Vec<(Vec3, Quat, Vec3)> = local
                .iter()
                .map(|m| {
                    let (s, r, t) = m.to_scale_rotation_translation();
                    (t, r, s)
                })
                .collect();
            for ch in anim.channels() {
                let v = keyframe(doc, &blob, &ch.sampler(), k);
                let n = ch.target().node().index();
                match ch.target().property() {
                    gltf::animation::Property::Rotation => {
                        let q = Quat::from_array([v[0], v[1], v[2], v[3]]);
                        assert!((q.length() - 1.0).abs() < 1e-6, "{name}: a rotation of length {}", q.length());
                        trs[n].1 = q;
                    }
                    gltf::animation::Property::Translation => trs[n].0 = Vec3::new(v[0], v[1], v[2]),
                    _ => panic!("{name}: unexpected channel"),
                }
            }
            for (m, (t, r, s)) in local.iter_mut().zip(&trs) {
                *m = Mat4::from_scale_rotation_translation(*s, *r, *t);
            }
            let scene = doc.default_scene().or_else(|| doc.scenes().next()).unwrap_or_else(|| panic!("no scene"));
            let mut global = vec![Mat4::IDENTITY; local.len()];
            let mut stack: Vec<(gltf::Node<'_>, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
            while let Some((node, parent)) = stack.pop() {
                global[node.index()] = parent * local[node.index()];
                stack.extend(node.children().map(|c| (c, global[node.index()])));
            }
            let worst = avatar
                .skeleton
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| (nemo_from_scene * global[j.node]).w_axis.truncate().distance(skins[k][i]))
                .fold(0.0f32, f32::max);
            assert!(worst <= 1e-4, "{name} frame {k}: the animation puts a bone {worst} m off the skin");
        }
        // Times: from 0, strictly increasing, min and max given.
        let input = anim.samplers().next().map(|s| s.input()).unwrap_or_else(|| panic!("no sampler"));
        assert_eq!(input.count(), FRAMES);
        assert_eq!(input.min(), Some(serde_json::json!([0.0])));
        assert!(input.max().is_some());
    }
}

#[test]
fn failed_exports_name_the_file_and_leave_nothing_under_its_name() {
    let dir = temp("no-such-dir");
    let path = dir.join("out.bvh");
    let err = BvhWriter::create(&path, &nemo_core::skeleton::Skeleton::neutral(), 10, 60.0)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains(&path.display().to_string()) && err.contains("cannot write"), "{err}");

    let path = temp("empty.bvh");
    let err = BvhWriter::create(&path, &nemo_core::skeleton::Skeleton::neutral(), 0, 60.0).err();
    assert!(matches!(err, Some(ExportError::NoFrames { .. })), "{err:?}");
    assert!(!path.exists());

    // Fewer frames than announced: an error, and neither the file nor its partial remains.
    let path = temp("short.bvh");
    let mut w =
        BvhWriter::create(&path, &nemo_core::skeleton::Skeleton::neutral(), 5, 60.0).unwrap_or_else(|e| panic!("{e}"));
    w.frame(&[Quat::IDENTITY; JOINT_COUNT], Vec3::new(0.0, 0.9, 0.0)).unwrap_or_else(|e| panic!("{e}"));
    let err = w.finish().err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("5 frames were announced, 1 written"), "{err}");
    assert!(!path.exists(), "a short BVH was left under its name");
    assert!(!temp("short.bvh.partial").exists(), "the partial file was left behind");

    // A glTF export with no frames pushed.
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let rig = CharacterRig::new(&avatar, &nemo_core::skeleton::Skeleton::neutral()).unwrap_or_else(|e| panic!("{e}"));
    let bytes = nemo_avatar::mannequin::mannequin_glb(&nemo_core::skeleton::Skeleton::neutral());
    let path = temp("empty.glb");
    let w = GltfWriter::create(&path, &bytes, &rig, &["x".into()]).unwrap_or_else(|e| panic!("{e}"));
    let err = w.finish().err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("no frames") && err.contains("empty.glb"), "{err}");
    assert!(!path.exists());
    // A source that is not a GLB.
    let err = GltfWriter::create(&path, b"{\"asset\":{\"version\":\"2.0\"}}", &rig, &["x".into()]).err();
    assert!(err.map(|e| e.to_string()).unwrap_or_default().contains("not a binary glTF"));
}
