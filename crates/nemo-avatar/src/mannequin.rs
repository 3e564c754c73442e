//! The default avatar, generated: an artist's mannequin on NeMo-22's own bones — rounded
//! limbs, a torso, a head wearing a headset — written as a skinned glTF 2.0 binary so that it
//! goes through the same loader and retargeting as any user avatar (and can be saved with
//! `nemo-viewer --write-mannequin FILE.glb` to open in Blender).
//!
//! Each part is rigid on one bone (weights 1.0): the rounded ends of neighbouring parts
//! overlap at the joint, so bending never stretches a surface, and the shapes stay exact on
//! a software rasteriser that has no time for blend-shape tricks. Bones carry the Unreal
//! mannequin names, the rest pose is NeMo-22's T-pose (Y up, metres, facing +Z), so the
//! retargeted hands and head land exactly on the network's joints.

use glam::{Mat4, Vec3};
use nemo_core::skeleton::{JOINT_COUNT, PARENTS, Skeleton, joint};
use serde_json::json;

use std::path::Path;

use crate::avatar::{Avatar, AvatarError};
use crate::glb::write_glb;
use crate::retarget::Preset;

/// Around-the-axis segments of every rounded part.
const SEGMENTS: usize = 20;
/// Rings per hemispherical end cap.
const CAP_RINGS: usize = 5;

/// Linear RGB of the three materials.
const BODY_RGB: [f32; 3] = [0.30, 0.42, 0.62];
const JOINT_RGB: [f32; 3] = [0.09, 0.11, 0.15];
const HEADSET_RGB: [f32; 3] = [0.03, 0.03, 0.035];

/// One material's triangles, rigidly skinned.
#[derive(Default)]
struct Surface {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    joints: Vec<[u16; 4]>,
    indices: Vec<u32>,
}

impl Surface {
    fn vertex(&mut self, p: Vec3, n: Vec3, bone: usize) -> u32 {
        let index = self.positions.len() as u32;
        self.positions.push(p.to_array());
        self.normals.push(n.normalize_or_zero().to_array());
        self.joints.push([bone as u16, 0, 0, 0]);
        index
    }

    /// Triangles between consecutive rings of `SEGMENTS + 1` vertices (the seam is doubled).
    fn stitch_rings(&mut self, first: u32, rings: usize) {
        let row = (SEGMENTS + 1) as u32;
        for r in 0..rings.saturating_sub(1) as u32 {
            for s in 0..SEGMENTS as u32 {
                let a = first + r * row + s;
                let b = a + row;
                // Counter-clockwise seen from outside (glTF's front faces).
                self.indices.extend_from_slice(&[a, a + 1, b, a + 1, b + 1, b]);
            }
        }
    }

    /// A capsule from `a` to `b` whose radius tapers from `radius_a_m` to `radius_b_m`, its
    /// cross-section stretched by `width` across the body (world X projected off the axis) and
    /// by `depth` front to back.
    fn capsule(&mut self, bone: usize, a: Vec3, b: Vec3, radius_a_m: f32, radius_b_m: f32, width: f32, depth: f32) {
        let axis = (b - a).normalize_or(Vec3::Y);
        let length = a.distance(b);
        let across = {
            let x = Vec3::X - axis * axis.dot(Vec3::X);
            if x.length() > 0.3 { x.normalize() } else { (Vec3::Z - axis * axis.dot(Vec3::Z)).normalize() }
        };
        let front = axis.cross(across);
        let slope = if length > 0.0 { (radius_a_m - radius_b_m) / length } else { 0.0 };
        // (centre along the axis, radius, normal's axial part) per ring, cap to cap.
        let mut rings: Vec<(f32, f32, f32)> = Vec::new();
        for i in 0..=CAP_RINGS {
            let theta = std::f32::consts::FRAC_PI_2 * (1.0 - i as f32 / CAP_RINGS as f32);
            rings.push((-radius_a_m * theta.sin(), radius_a_m * theta.cos(), -theta.sin()));
        }
        for i in 0..=CAP_RINGS {
            let theta = std::f32::consts::FRAC_PI_2 * i as f32 / CAP_RINGS as f32;
            rings.push((length + radius_b_m * theta.sin(), radius_b_m * theta.cos(), theta.sin()));
        }
        let first = self.positions.len() as u32;
        for &(along, radius, normal_axial) in &rings {
            for s in 0..=SEGMENTS {
                let phi = std::f32::consts::TAU * s as f32 / SEGMENTS as f32;
                let (sin, cos) = phi.sin_cos();
                let radial = across * (cos * width) + front * (sin * depth);
                let normal_radial = across * (cos / width) + front * (sin / depth);
                let side = (1.0 - normal_axial * normal_axial).max(0.0).sqrt();
                // On the straight part the surface leans by the taper.
                let axial = if normal_axial.abs() < 1e-6 { slope } else { normal_axial };
                let n = normal_radial.normalize_or_zero() * side + axis * axial;
                self.vertex(a + axis * along + radial * radius, n, bone);
            }
        }
        self.stitch_rings(first, rings.len());
    }

    /// An ellipsoid with these semi-axes (world X, Y, Z at rest).
    fn ellipsoid(&mut self, bone: usize, centre: Vec3, radii_m: Vec3) {
        let rings = 2 * CAP_RINGS + 1;
        let first = self.positions.len() as u32;
        for r in 0..rings {
            let theta = std::f32::consts::PI * r as f32 / (rings - 1) as f32;
            for s in 0..=SEGMENTS {
                let phi = std::f32::consts::TAU * s as f32 / SEGMENTS as f32;
                let unit = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                self.vertex(centre + unit * radii_m, unit / radii_m, bone);
            }
        }
        self.stitch_rings(first, rings);
    }
}

/// The mannequin's three surfaces on `skeleton`'s rest pose.
fn surfaces(skeleton: &Skeleton) -> [(Surface, [f32; 3]); 3] {
    use joint::*;
    let p = skeleton.rest_positions_m();
    // Part sizes follow the body's height.
    let k = skeleton.height_m() / Skeleton::neutral().height_m();
    let mut body = Surface::default();
    let mut joints = Surface::default();
    let mut headset = Surface::default();

    // Torso: pelvis, abdomen, chest, wider than deep.
    body.ellipsoid(PELVIS, p[PELVIS] + Vec3::new(0.0, -0.03, 0.0) * k, Vec3::new(0.155, 0.10, 0.105) * k);
    body.capsule(PELVIS, p[PELVIS], p[SPINE1], 0.11 * k, 0.105 * k, 1.25, 0.85);
    body.capsule(SPINE1, p[SPINE1], p[SPINE2], 0.105 * k, 0.11 * k, 1.2, 0.85);
    body.capsule(SPINE2, p[SPINE2], p[SPINE3], 0.11 * k, 0.12 * k, 1.25, 0.85);
    body.capsule(SPINE3, p[SPINE3], p[NECK] - Vec3::Y * 0.03 * k, 0.12 * k, 0.10 * k, 1.35, 0.85);
    body.capsule(NECK, p[NECK], p[HEAD], 0.045 * k, 0.042 * k, 1.0, 1.0);
    // Head, and a headset on the face: it shows where the person looks.
    // The crown sits exactly at the skeleton's height: the retargeter scales an avatar by its
    // mesh height, so the mannequin then keeps scale 1.
    let crown_m = nemo_core::skeleton::HEAD_TOP_ABOVE_HEAD_JOINT_M * k;
    body.ellipsoid(HEAD, p[HEAD] + Vec3::new(0.0, crown_m - 0.105 * k, 0.01 * k), Vec3::new(0.08, 0.105, 0.095) * k);
    headset.ellipsoid(HEAD, p[HEAD] + Vec3::new(0.0, 0.10, 0.075) * k, Vec3::new(0.085, 0.042, 0.05) * k);
    headset.capsule(
        HEAD,
        p[HEAD] + Vec3::new(-0.082, 0.105, 0.0) * k,
        p[HEAD] + Vec3::new(0.082, 0.105, 0.0) * k,
        0.012 * k,
        0.012 * k,
        1.0,
        1.0,
    );

    for (collar, shoulder, elbow, wrist) in
        [(LEFT_COLLAR, LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST), (RIGHT_COLLAR, RIGHT_SHOULDER, RIGHT_ELBOW, RIGHT_WRIST)]
    {
        body.capsule(collar, p[collar], p[shoulder], 0.05 * k, 0.052 * k, 1.0, 1.0);
        body.capsule(shoulder, p[shoulder], p[elbow], 0.05 * k, 0.04 * k, 1.0, 1.0);
        body.capsule(elbow, p[elbow], p[wrist], 0.038 * k, 0.03 * k, 1.0, 1.0);
        // A mitten along the forearm's direction, flat like a palm facing down in the T-pose.
        let along = (p[wrist] - p[elbow]).normalize_or(Vec3::X);
        body.ellipsoid(wrist, p[wrist] + along * 0.085 * k, Vec3::new(0.085, 0.024, 0.045) * k);
        joints.ellipsoid(shoulder, p[shoulder], Vec3::splat(0.056 * k));
        joints.ellipsoid(elbow, p[elbow], Vec3::splat(0.043 * k));
        joints.ellipsoid(wrist, p[wrist], Vec3::splat(0.033 * k));
    }
    for (hip, knee, ankle, foot) in
        [(LEFT_HIP, LEFT_KNEE, LEFT_ANKLE, LEFT_FOOT), (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE, RIGHT_FOOT)]
    {
        body.capsule(hip, p[hip], p[knee], 0.08 * k, 0.055 * k, 1.0, 1.0);
        body.capsule(knee, p[knee], p[ankle], 0.05 * k, 0.038 * k, 1.0, 1.0);
        // The sole meets the floor at rest: ankle and ball radii equal their heights.
        let heel = p[ankle] - Vec3::new(0.0, 0.0, 0.03) * k;
        body.capsule(ankle, heel, p[foot], 0.04 * k, p[foot].y.max(0.015), 1.1, 1.0);
        body.capsule(foot, p[foot], p[foot] + Vec3::new(0.0, 0.0, 0.06) * k, p[foot].y.max(0.015), 0.018 * k, 1.1, 1.0);
        joints.ellipsoid(knee, p[knee], Vec3::splat(0.058 * k));
        joints.ellipsoid(ankle, p[ankle], Vec3::splat(0.042 * k));
    }
    [(body, BODY_RGB), (joints, JOINT_RGB), (headset, HEADSET_RGB)]
}

/// The mannequin on `skeleton` (its rest pose), as a GLB file's bytes.
pub fn mannequin_glb(skeleton: &Skeleton) -> Vec<u8> {
    let rest = skeleton.rest_positions_m();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    // One buffer view and accessor per array; returns the accessor's index.
    let mut push = |bytes: &[u8], accessor: serde_json::Value| -> usize {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    let f32s = |v: &mut dyn Iterator<Item = f32>| -> Vec<u8> { v.flat_map(f32::to_le_bytes).collect() };

    let inverse_binds: Vec<u8> = f32s(&mut rest.iter().flat_map(|&p| Mat4::from_translation(-p).to_cols_array()));
    let ibm = push(&inverse_binds, json!({"componentType": 5126, "count": JOINT_COUNT, "type": "MAT4"}));

    let mut primitives = Vec::new();
    let mut materials = Vec::new();
    let names = ["body", "joints", "headset"];
    for (i, (surface, rgb)) in surfaces(skeleton).into_iter().enumerate() {
        let count = surface.positions.len();
        let (lo, hi) = surface
            .positions
            .iter()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
                (lo.min(Vec3::from_array(*p)), hi.max(Vec3::from_array(*p)))
            });
        let position = push(
            &f32s(&mut surface.positions.iter().flatten().copied()),
            json!({"componentType": 5126, "count": count, "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}),
        );
        let normal = push(
            &f32s(&mut surface.normals.iter().flatten().copied()),
            json!({"componentType": 5126, "count": count, "type": "VEC3"}),
        );
        let joints_bytes: Vec<u8> = surface.joints.iter().flatten().flat_map(|j| j.to_le_bytes()).collect();
        let joints = push(&joints_bytes, json!({"componentType": 5123, "count": count, "type": "VEC4"}));
        let weights = push(
            &f32s(&mut (0..count).flat_map(|_| [1.0, 0.0, 0.0, 0.0])),
            json!({"componentType": 5126, "count": count, "type": "VEC4"}),
        );
        let index_bytes: Vec<u8> = surface.indices.iter().flat_map(|k| k.to_le_bytes()).collect();
        let indices =
            push(&index_bytes, json!({"componentType": 5125, "count": surface.indices.len(), "type": "SCALAR"}));
        primitives.push(json!({
            "attributes": {"POSITION": position, "NORMAL": normal, "JOINTS_0": joints, "WEIGHTS_0": weights},
            "indices": indices,
            "material": i,
        }));
        materials.push(json!({
            "name": names[i],
            "pbrMetallicRoughness": {"baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7},
        }));
    }

    // Nodes 0..22: the bones (NeMo-22's order, UE mannequin names); node 22: the skinned mesh.
    let nodes: Vec<serde_json::Value> = (0..JOINT_COUNT)
        .map(|j| {
            let children: Vec<usize> = (0..JOINT_COUNT).filter(|&c| PARENTS[c] == Some(j)).collect();
            let mut node = json!({
                "name": Preset::UnrealMannequin.bone_name(j),
                "translation": skeleton.offsets_m[j].to_array(),
            });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            node
        })
        .chain(std::iter::once(json!({"name": "nemo_mannequin", "mesh": 0, "skin": 0})))
        .collect();
    let root = json!({
        "asset": {"version": "2.0", "generator": concat!("nemo-viewer ", env!("CARGO_PKG_VERSION"), " mannequin")},
        "scene": 0,
        "scenes": [{"nodes": [joint::PELVIS, JOINT_COUNT]}],
        "nodes": nodes,
        "skins": [{"joints": (0..JOINT_COUNT).collect::<Vec<_>>(), "inverseBindMatrices": ibm, "skeleton": joint::PELVIS}],
        "meshes": [{"name": "nemo_mannequin", "primitives": primitives}],
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    write_glb(&serde_json::to_vec(&root).unwrap_or_default(), &bin)
}

/// The name the generated avatar goes by (in errors and the viewer's side panel).
pub const MANNEQUIN_NAME: &str = "nemo-mannequin.glb";

// The constructors live here, not in `avatar.rs`, so loading a file never depends on the
// generator (the generator depends on the loader's types and the bone names).
impl Avatar {
    /// The generated default avatar ([`crate::mannequin`]) on NeMo-22's neutral body.
    pub fn mannequin() -> Result<Self, AvatarError> {
        let skeleton = nemo_core::skeleton::Skeleton::neutral();
        Self::from_bytes(&mannequin_glb(&skeleton), Path::new(MANNEQUIN_NAME))
    }

    /// The avatar at `path`, or the generated mannequin when there is none.
    pub fn load_or_mannequin(path: Option<&Path>) -> Result<Self, AvatarError> {
        match path {
            Some(p) => Self::load(p),
            None => Self::mannequin(),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use nemo_core::skeleton::{JOINT_NAMES, Skeleton};

    use super::*;
    use crate::avatar::Avatar;
    use crate::retarget::{Reach, Retargeter, SkinPose};

    /// glTF's front faces are counter-clockwise: each triangle's winding normal must point
    /// where its vertex normals do, or Blender and engines that cull back faces show the
    /// inside of the mannequin (it rendered black in Blender until this was checked).
    #[test]
    fn triangles_wind_counter_clockwise_around_their_normals() {
        let avatar = Avatar::from_bytes(&mannequin_glb(&Skeleton::neutral()), Path::new("mannequin.glb"))
            .unwrap_or_else(|e| panic!("{e}"));
        let (mut front, mut back) = (0, 0);
        for t in avatar.indices.chunks_exact(3) {
            let v = |k: usize| &avatar.vertices[t[k] as usize];
            let p = |k: usize| Vec3::from_array(v(k).position_m);
            let winding = (p(1) - p(0)).cross(p(2) - p(0));
            if winding.length() < 1e-8 {
                continue; // slivers under 0.005 mm² at the poles and cap rims: no direction
            }
            let normal: Vec3 = (0..3).map(|k| Vec3::from_array(v(k).normal)).sum();
            if winding.dot(normal) > 0.0 {
                front += 1
            } else {
                back += 1;
            }
        }
        assert_eq!(back, 0, "{back} triangles wind clockwise ({front} counter-clockwise)");
    }

    #[test]
    fn the_mannequin_is_a_valid_skinned_humanoid_on_nemo_22_bones() {
        let skeleton = Skeleton::neutral();
        let avatar =
            Avatar::from_bytes(&mannequin_glb(&skeleton), Path::new("mannequin.glb")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(avatar.skeleton.joints.len(), JOINT_COUNT);
        assert!(avatar.indices.len() / 3 > 5_000, "{} triangles", avatar.indices.len() / 3);
        // Standing on the floor, as tall as the skeleton says, facing +Z (the headset in front).
        let (lo, hi) = avatar.bounds_m();
        assert!(lo.y.abs() < 1e-4, "lowest point {} m", lo.y);
        assert!((hi.y - skeleton.height_m()).abs() < 1e-4, "top {} m, skeleton {} m", hi.y, skeleton.height_m());
        let r = Retargeter::new(&avatar, &skeleton).unwrap_or_else(|e| panic!("{e}"));
        assert!(r.map.bones.iter().all(Option::is_some), "unmapped: {:?}", r.map.bones);
        for (j, bone) in r.map.bones.iter().enumerate() {
            assert_eq!(*bone, Some(j), "{} maps to bone {bone:?}", JOINT_NAMES[j]);
        }
    }

    #[test]
    fn retargeted_mannequin_bones_sit_exactly_on_the_network_joints() {
        let skeleton = Skeleton::neutral().scaled(1.07);
        let avatar =
            Avatar::from_bytes(&mannequin_glb(&skeleton), Path::new("mannequin.glb")).unwrap_or_else(|e| panic!("{e}"));
        let mut r = Retargeter::new(&avatar, &skeleton).unwrap_or_else(|e| panic!("{e}"));
        r.reach = Reach::Rotations;
        let mut local = [glam::Quat::IDENTITY; JOINT_COUNT];
        local[joint::LEFT_SHOULDER] = glam::Quat::from_rotation_z(-0.9);
        local[joint::RIGHT_ELBOW] = glam::Quat::from_rotation_y(1.1);
        local[joint::SPINE2] = glam::Quat::from_rotation_x(0.3);
        local[joint::LEFT_KNEE] = glam::Quat::from_rotation_x(0.8);
        let root = glam::Vec3::new(0.3, 0.9, -0.2);
        let world = nemo_core::fk::forward_kinematics(&skeleton, &local, root);
        let joints_m = world.map(|w| w.position_m);
        let mut out = SkinPose::default();
        r.pose(&local, root, &joints_m, &mut out);
        for j in 0..JOINT_COUNT {
            let e = out.position_m(j).distance(joints_m[j]);
            assert!(e < 1e-4, "{}: {e} m off", JOINT_NAMES[j]);
        }
    }
}
