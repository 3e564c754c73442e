//! What Blender's check compares against (scripts/blender_check.sh): the demo log through an
//! `AvatarDriver`, exported as `OUT/body.glb` (the mannequin or `--avatar`) and
//! `OUT/body.bvh`, plus `OUT/expected.json` — at the first, middle and last frames, every skin
//! joint's position in the glTF scene [m] (by joint name) and every NeMo-22 joint's FK position
//! in the BVH's centimetres.
//!
//! `cargo run --release -p nemo-avatar --example export_check -- OUT [AVATAR.glb]`

use std::path::PathBuf;

use nemo_avatar::avatar::Avatar;
use nemo_avatar::driver::AvatarDriver;
use nemo_avatar::export::bvh::{BVH_UNITS_PER_M, BvhWriter};
use nemo_avatar::export::gltf::GltfWriter;
use nemo_core::skeleton::JOINT_NAMES;
use nemo_fit::refine::FitMode;
use serde_json::json;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: export_check OUT [AVATAR.glb]")?);
    std::fs::create_dir_all(&out)?;
    let root = nemo_avatar::repo_path(".");
    let model = nemo_core::model::HmdNemo::load(&root.join("weights/nemo.pt"))?;
    let log = nemo_core::log::resample(&nemo_core::log::read_log(&root.join("demo/walk-ht.nemolog"))?, 60.0)?;
    let bytes = match args.next() {
        Some(p) => std::fs::read(p)?,
        None => nemo_avatar::mannequin::mannequin_glb(&nemo_core::skeleton::Skeleton::neutral()),
    };
    let avatar = Avatar::from_bytes(&bytes, std::path::Path::new("avatar.glb"))?;
    let mut driver = AvatarDriver::new(&model, &avatar, FitMode::Auto)?;
    let n = log.frames.len();
    let mut gltf = GltfWriter::create(&out.join("body.glb"), &bytes, driver.rig(), &["walk-ht".into()])?;
    let mut bvh = None;
    let sampled = [0, n / 2, n - 1];
    let mut expected = Vec::new();
    for (k, f) in log.frames.iter().enumerate() {
        let pose = driver.step(&f.hmd).clone();
        gltf.push(0, &pose)?;
        let body = *driver.body();
        let writer = match &mut bvh {
            Some(w) => w,
            None => bvh.insert(BvhWriter::create(&out.join("body.bvh"), driver.skeleton(), n, 60.0)?),
        };
        writer.frame(&body.local_rotations, body.root_m)?;
        if sampled.contains(&k) {
            let scene: serde_json::Map<String, serde_json::Value> = avatar
                .skeleton
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| (j.name.clone(), json!(pose.scene_from_joint[i].w_axis.truncate().to_array())))
                .collect();
            let fk: serde_json::Map<String, serde_json::Value> = JOINT_NAMES
                .iter()
                .zip(body.joints_m)
                .map(|(name, p)| (name.to_string(), json!((p * BVH_UNITS_PER_M).to_array())))
                .collect();
            expected.push(json!({"frame": k, "time_s": k as f64 / 60.0, "gltf_scene_m": scene, "bvh_cm": fk}));
        }
    }
    gltf.finish()?;
    bvh.ok_or("no frames")?.finish()?;
    std::fs::write(
        out.join("expected.json"),
        serde_json::to_string_pretty(&json!({"frames": n, "samples": expected}))?,
    )?;
    println!("{}: body.glb, body.bvh, expected.json ({n} frames)", out.display());
    Ok(())
}
