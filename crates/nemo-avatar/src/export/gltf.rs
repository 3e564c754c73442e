//! The character with its motion as glTF 2.0: the avatar's own file — meshes, skin, materials,
//! inverse bind matrices, every node as it was — with animations appended: per animation a
//! rotation channel for each bone that moves (every mapped bone, and any other whose calibrated
//! rest differs from the file's) and a translation channel for the pelvis bone and the skin's
//! roots, sampled at the driver's 60 Hz with LINEAR interpolation. Rotations are unit
//! quaternions kept in one hemisphere frame to frame (so LINEAR never takes the long way),
//! times strictly increase from 0 with their min and max, and every accessor is 4-byte aligned.
//!
//! One change to the avatar's nodes: a skinned-mesh node that is some node's child becomes a
//! scene root. glTF ignores a skinned mesh node's own and inherited transforms (the joints
//! place the vertices), so nothing moves, and the validator's `NODE_SKINNED_MESH_NON_ROOT`
//! warning — which both CC0 Quaternius avatars carry as downloaded — is gone.
//!
//! Streaming: each channel's values go to a file of their own under `TARGET.parts/` as frames
//! come (64 KiB buffered per channel), and [`GltfWriter::finish`] writes the container — JSON,
//! then the avatar's binary chunk, then the channel files one after another — to
//! `TARGET.partial` and renames it. Memory is the avatar's file plus the buffers, whatever the
//! log's length.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Quat;
use serde_json::{Value, json};

use super::{ExportError, PartialFile};
use crate::rig::{AvatarPose, CharacterRig};

/// A bone's local rotation may differ from the file's rest by this much before it needs a
/// channel of its own [rad].
const REST_TOLERANCE_RAD: f32 = 1e-5;

#[derive(Debug)]
struct Channel {
    node: usize,
    joint: usize,
    path: &'static str,
    file: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    last: Option<Quat>,
}

#[derive(Debug)]
struct Animation {
    name: String,
    times: (PathBuf, std::io::BufWriter<std::fs::File>),
    channels: Vec<Channel>,
    frames: usize,
    first_time_s: Option<f64>,
    last_time_s: f32,
}

/// Summary of a finished export.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfSummary {
    pub bytes: u64,
    /// (name, frames, channels) per animation.
    pub animations: Vec<(String, usize, usize)>,
}

/// A glTF export in progress (see the module doc).
#[derive(Debug)]
pub struct GltfWriter {
    target: PathBuf,
    parts: PathBuf,
    json: Value,
    bin: Vec<u8>,
    animations: Vec<Animation>,
}

/// The JSON and binary chunks of a GLB.
fn split_glb(bytes: &[u8]) -> Result<(Value, Vec<u8>), String> {
    if !bytes.starts_with(b"glTF") {
        return Err("not a binary glTF (.glb/.vrm): export from a .gltf with external files is not supported; \
                    save the avatar as .glb"
            .into());
    }
    let u32_at = |at: usize| bytes.get(at..at + 4).and_then(|b| b.try_into().ok()).map(u32::from_le_bytes);
    let cut = || "the GLB is cut short".to_string();
    let json_len = u32_at(12).ok_or_else(cut)? as usize;
    let json_bytes = bytes.get(20..20 + json_len).ok_or_else(cut)?;
    let json: Value = serde_json::from_slice(json_bytes).map_err(|e| format!("its JSON chunk: {e}"))?;
    let at = 20 + json_len;
    let bin = match u32_at(at) {
        Some(n) if bytes.get(at + 4..at + 8) == Some(b"BIN\0") => {
            bytes.get(at + 8..at + 8 + n as usize).ok_or_else(cut)?.to_vec()
        }
        _ => Vec::new(),
    };
    Ok((json, bin))
}

impl GltfWriter {
    /// Start an export to `target` (`.glb`, or `.gltf` with a `.bin` beside it) of the avatar
    /// whose file is `source` (GLB or VRM bytes), with one animation per name.
    pub fn create(target: &Path, source: &[u8], rig: &CharacterRig, names: &[String]) -> Result<Self, ExportError> {
        let source_err = |message: String| ExportError::Source { path: target.to_path_buf(), message };
        let (mut json, bin) = split_glb(source).map_err(source_err)?;
        skinned_meshes_to_roots(&mut json);
        let buffers = json.get("buffers").and_then(Value::as_array).map_or(0, Vec::len);
        if buffers > 1 || json.pointer("/buffers/0/uri").is_some() {
            return Err(source_err("it has buffers outside the GLB; save the avatar as one .glb".into()));
        }
        let parts = {
            let mut n = target.file_name().map(|n| n.to_os_string()).unwrap_or_default();
            n.push(".parts");
            target.with_file_name(n)
        };
        let write_err = |source| ExportError::Write { path: target.to_path_buf(), source };
        std::fs::create_dir_all(&parts).map_err(write_err)?;
        let moving = moving_joints(rig);
        let mut animations = Vec::new();
        for (a, name) in names.iter().enumerate() {
            let open = |file: PathBuf| -> Result<(PathBuf, std::io::BufWriter<std::fs::File>), ExportError> {
                let f = std::fs::File::create(&file).map_err(write_err)?;
                Ok((file, std::io::BufWriter::with_capacity(1 << 16, f)))
            };
            let times = open(parts.join(format!("a{a}-time.f32")))?;
            let mut channels = Vec::new();
            for (joint, translate) in &moving {
                let node = rig.avatar.skeleton.joints[*joint].node;
                let paths: &[&'static str] = if *translate { &["rotation", "translation"] } else { &["rotation"] };
                for &path in paths {
                    let (file, out) = open(parts.join(format!("a{a}-j{joint}-{path}.f32")))?;
                    channels.push(Channel { node, joint: *joint, path, file, out, last: None });
                }
            }
            animations.push(Animation {
                name: name.clone(),
                times,
                channels,
                frames: 0,
                first_time_s: None,
                last_time_s: 0.0,
            });
        }
        Ok(Self { target: target.to_path_buf(), parts, json, bin, animations })
    }

    /// One frame of animation `index` (its time from the pose; the animation starts at 0).
    pub fn push(&mut self, index: usize, pose: &AvatarPose) -> Result<(), ExportError> {
        let count = self.animations.len();
        let target = self.target.clone();
        let err = |source| ExportError::Write { path: target.clone(), source };
        let anim = self.animations.get_mut(index).ok_or(ExportError::NoSuchAnimation {
            path: self.target.clone(),
            index,
            count,
        })?;
        let t0 = *anim.first_time_s.get_or_insert(pose.time_s);
        // Times from the frame count at 60 Hz: strictly increasing whatever the input clock did.
        let t = if anim.frames == 0 { 0.0 } else { (pose.time_s - t0).max(0.0) as f32 };
        let t = if anim.frames > 0 && t <= anim.last_time_s { anim.last_time_s + 1.0 / 60.0 } else { t };
        anim.times.1.write_all(&t.to_le_bytes()).map_err(err)?;
        anim.last_time_s = t;
        for c in &mut anim.channels {
            let bone = &pose.bones[c.joint];
            let mut write = |v: &[f32]| v.iter().try_for_each(|x| c.out.write_all(&x.to_le_bytes()));
            if c.path == "rotation" {
                let mut q = bone.rotation.normalize();
                if c.last.is_some_and(|l| l.dot(q) < 0.0) {
                    q = -q;
                }
                write(&q.to_array()).map_err(err)?;
                c.last = Some(q);
            } else {
                write(&bone.translation.to_array()).map_err(err)?;
            }
        }
        anim.frames += 1;
        Ok(())
    }

    /// Write the file and move it into place; the channel files are removed.
    pub fn finish(mut self) -> Result<GltfSummary, ExportError> {
        let target = self.target.clone();
        let err = |source| ExportError::Write { path: target.clone(), source };
        let mut files: Vec<PathBuf> = Vec::new();
        let mut offset = self.bin.len().next_multiple_of(4);
        let mut views = self.json.get("bufferViews").and_then(Value::as_array).cloned().unwrap_or_default();
        let mut accessors = self.json.get("accessors").and_then(Value::as_array).cloned().unwrap_or_default();
        let mut animations = self.json.get("animations").and_then(Value::as_array).cloned().unwrap_or_default();
        let mut summary = GltfSummary { bytes: 0, animations: Vec::new() };
        for anim in &mut self.animations {
            if anim.frames == 0 {
                return Err(ExportError::NoFrames { path: self.target.clone() });
            }
            anim.times.1.flush().map_err(err)?;
            let n = anim.frames;
            let mut add = |bytes: usize, accessor: Value, file: &Path| -> usize {
                views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes}));
                let mut a = accessor;
                a["bufferView"] = json!(views.len() - 1);
                accessors.push(a);
                files.push(file.to_path_buf());
                offset += bytes;
                accessors.len() - 1
            };
            let input = add(
                4 * n,
                json!({"componentType": 5126, "count": n, "type": "SCALAR", "min": [0.0], "max": [anim.last_time_s]}),
                &anim.times.0,
            );
            let (mut channels, mut samplers) = (Vec::new(), Vec::new());
            for c in &mut anim.channels {
                c.out.flush().map_err(err)?;
                let (kind, width) = if c.path == "rotation" { ("VEC4", 4) } else { ("VEC3", 3) };
                let output = add(4 * width * n, json!({"componentType": 5126, "count": n, "type": kind}), &c.file);
                samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
                channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": c.node, "path": c.path}}));
            }
            summary.animations.push((anim.name.clone(), n, channels.len()));
            animations.push(json!({"name": anim.name, "channels": channels, "samplers": samplers}));
        }
        let byte_length = offset;
        if byte_length > u32::MAX as usize - (1 << 20) {
            return Err(ExportError::TooLarge { path: self.target.clone() });
        }
        let json = &mut self.json;
        json["bufferViews"] = Value::Array(views);
        json["accessors"] = Value::Array(accessors);
        json["animations"] = Value::Array(animations);
        let as_gltf = self.target.extension().is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
        let bin_name = self.target.with_extension("bin");
        let mut buffer = json!({"byteLength": byte_length});
        if as_gltf {
            buffer["uri"] = json!(bin_name.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default());
        }
        json["buffers"] = json!([buffer]);
        let generator = "nemo (https://example.invalid/nemo): HMD-NeMo motion";
        json["asset"]["generator"] = json!(generator);
        let mut text = serde_json::to_vec(json).map_err(|e| err(e.into()))?;
        let bin_pad = self.bin.len().next_multiple_of(4) - self.bin.len();
        if as_gltf {
            let mut gltf = PartialFile::create(&self.target)?;
            gltf.write_all(&text)?;
            let mut bin = PartialFile::create(&bin_name)?;
            bin.write_all(&self.bin)?;
            bin.write_all(&vec![0; bin_pad])?;
            for f in &files {
                bin.append_file(f)?;
            }
            bin.commit()?;
            gltf.commit()?;
            summary.bytes = (text.len() + byte_length) as u64;
        } else {
            text.resize(text.len().next_multiple_of(4), b' ');
            let total = 12 + 8 + text.len() + 8 + byte_length;
            let mut glb = PartialFile::create(&self.target)?;
            glb.write_all(b"glTF")?;
            glb.write_all(&2u32.to_le_bytes())?;
            glb.write_all(&(total as u32).to_le_bytes())?;
            glb.write_all(&(text.len() as u32).to_le_bytes())?;
            glb.write_all(b"JSON")?;
            glb.write_all(&text)?;
            glb.write_all(&(byte_length as u32).to_le_bytes())?;
            glb.write_all(b"BIN\0")?;
            glb.write_all(&self.bin)?;
            glb.write_all(&vec![0; bin_pad])?;
            for f in &files {
                glb.append_file(f)?;
            }
            glb.commit()?;
            summary.bytes = total as u64;
        }
        Ok(summary)
    }
}

impl Drop for GltfWriter {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.parts);
    }
}

/// Move every skinned-mesh node that has a parent to the root of the scenes holding it.
fn skinned_meshes_to_roots(json: &mut Value) {
    let Some(nodes) = json.get("nodes").and_then(Value::as_array).cloned() else { return };
    let skinned = |i: usize| nodes.get(i).is_some_and(|n| n.get("skin").is_some() && n.get("mesh").is_some());
    let mut parent = vec![None; nodes.len()];
    for (p, n) in nodes.iter().enumerate() {
        for c in n.get("children").and_then(Value::as_array).into_iter().flatten().filter_map(Value::as_u64) {
            if let Some(slot) = parent.get_mut(c as usize) {
                *slot = Some(p);
            }
        }
    }
    let top = |mut i: usize| {
        let mut steps = 0;
        while let Some(p) = parent[i] {
            i = p;
            steps += 1;
            if steps > nodes.len() {
                break;
            }
        }
        i
    };
    let moved: Vec<(usize, usize)> =
        (0..nodes.len()).filter(|&i| skinned(i) && parent[i].is_some()).map(|i| (i, top(i))).collect();
    for &(i, root) in &moved {
        let Some(p) = parent[i] else { continue };
        if let Some(children) = json["nodes"][p].get_mut("children").and_then(Value::as_array_mut) {
            children.retain(|c| c.as_u64() != Some(i as u64));
            if children.is_empty() {
                json["nodes"][p].as_object_mut().map(|o| o.remove("children"));
            }
        }
        for scene in json.get_mut("scenes").and_then(Value::as_array_mut).into_iter().flatten() {
            if let Some(roots) = scene.get_mut("nodes").and_then(Value::as_array_mut) {
                if roots.iter().any(|r| r.as_u64() == Some(root as u64)) {
                    roots.push(json!(i));
                }
            }
        }
    }
}

/// The skin joints that need channels: `(joint, with translation)`. Rotation for every mapped
/// bone and for any other whose calibrated local (constant: it follows its parent rigidly)
/// differs from the file's rest; translation for the pelvis bone and the skin's roots.
fn moving_joints(rig: &CharacterRig) -> Vec<(usize, bool)> {
    let mapped: Vec<usize> = rig.retargeter.map.bones.iter().flatten().copied().collect();
    let pelvis = rig.retargeter.map.bones[nemo_core::skeleton::joint::PELVIS];
    let rest_body = nemo_core::model::rest_pose(&nemo_core::skeleton::Skeleton::neutral());
    let (mut skin, mut pose) = (Default::default(), AvatarPose::default());
    rig.pose(&rest_body, &mut skin, &mut pose);
    let joints = &rig.avatar.skeleton.joints;
    (0..joints.len())
        .filter_map(|i| {
            let root = joints[i].parent.is_none() || joints[i].above != glam::Mat4::IDENTITY;
            let translate = root || Some(i) == pelvis;
            let (_, file_rest, _) = joints[i].rest_local.to_scale_rotation_translation();
            let differs = pose.bones[i].rotation.angle_between(file_rest) > REST_TOLERANCE_RAD;
            (mapped.contains(&i) || differs || translate).then_some((i, translate))
        })
        .collect()
}
