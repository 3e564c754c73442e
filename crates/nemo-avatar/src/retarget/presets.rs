//! Which avatar bone plays which NeMo-22 joint: bone-name presets (Unreal mannequin and
//! Quaternius, Mixamo, VRM humanoid names) and VRM's own humanoid table (0.x `VRM`, 1.0
//! `VRMC_vrm` extensions), which names nodes directly and wins when present.

use nemo_core::skeleton::{JOINT_COUNT, JOINT_NAMES, joint};

use crate::avatar::Avatar;

/// A naming convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// Unreal Engine mannequin names (`pelvis`, `spine_01`, `upperarm_l`…), as Quaternius uses.
    UnrealMannequin,
    /// Mixamo (`mixamorig:Hips`, `LeftArm`…; any `prefix:` is ignored).
    Mixamo,
    /// VRM humanoid bone names used as node names (`hips`, `leftUpperArm`…).
    VrmNames,
    /// VRM 0.x: the `VRM.humanoid.humanBones` table.
    Vrm0,
    /// VRM 1.0: the `VRMC_vrm.humanoid.humanBones` table.
    Vrm1,
}

impl Preset {
    pub fn name(self) -> &'static str {
        match self {
            Self::UnrealMannequin => "UE mannequin / Quaternius",
            Self::Mixamo => "Mixamo",
            Self::VrmNames => "VRM bone names",
            Self::Vrm0 => "VRM 0.x",
            Self::Vrm1 => "VRM 1.0",
        }
    }

    /// The first name this preset looks for as NeMo-22 `joint`'s bone (lower case).
    pub fn bone_name(self, joint: usize) -> &'static str {
        names(self)[joint.min(JOINT_COUNT - 1)][0]
    }
}

/// The NeMo-22 joints an avatar must have (spine1–3 and the collars, neck and toes are
/// optional: their rotations are then carried by the nearest mapped bone).
pub const REQUIRED: [usize; 14] = [
    joint::PELVIS,
    joint::LEFT_HIP,
    joint::RIGHT_HIP,
    joint::LEFT_KNEE,
    joint::RIGHT_KNEE,
    joint::LEFT_ANKLE,
    joint::RIGHT_ANKLE,
    joint::HEAD,
    joint::LEFT_SHOULDER,
    joint::RIGHT_SHOULDER,
    joint::LEFT_ELBOW,
    joint::RIGHT_ELBOW,
    joint::LEFT_WRIST,
    joint::RIGHT_WRIST,
];

/// Candidate names per NeMo-22 joint (SMPL order), compared case-insensitively after
/// dropping any `prefix:`.
fn names(preset: Preset) -> [&'static [&'static str]; JOINT_COUNT] {
    match preset {
        Preset::UnrealMannequin => [
            &["pelvis"],
            &["thigh_l"],
            &["thigh_r"],
            &["spine_01"],
            &["calf_l"],
            &["calf_r"],
            &["spine_02"],
            &["foot_l"],
            &["foot_r"],
            &["spine_03"],
            &["ball_l"],
            &["ball_r"],
            &["neck_01"],
            &["clavicle_l"],
            &["clavicle_r"],
            &["head"],
            &["upperarm_l"],
            &["upperarm_r"],
            &["lowerarm_l"],
            &["lowerarm_r"],
            &["hand_l"],
            &["hand_r"],
        ],
        Preset::Mixamo => [
            &["hips"],
            &["leftupleg"],
            &["rightupleg"],
            &["spine"],
            &["leftleg"],
            &["rightleg"],
            &["spine1"],
            &["leftfoot"],
            &["rightfoot"],
            &["spine2"],
            &["lefttoebase"],
            &["righttoebase"],
            &["neck"],
            &["leftshoulder"],
            &["rightshoulder"],
            &["head"],
            &["leftarm"],
            &["rightarm"],
            &["leftforearm"],
            &["rightforearm"],
            &["lefthand"],
            &["righthand"],
        ],
        Preset::VrmNames | Preset::Vrm0 | Preset::Vrm1 => VRM_BONES.map(|b| -> &'static [&'static str] {
            match b {
                "hips" => &["hips"],
                "leftUpperLeg" => &["leftupperleg"],
                "rightUpperLeg" => &["rightupperleg"],
                "spine" => &["spine"],
                "leftLowerLeg" => &["leftlowerleg"],
                "rightLowerLeg" => &["rightlowerleg"],
                "chest" => &["chest"],
                "leftFoot" => &["leftfoot"],
                "rightFoot" => &["rightfoot"],
                "upperChest" => &["upperchest"],
                "leftToes" => &["lefttoes"],
                "rightToes" => &["righttoes"],
                "neck" => &["neck"],
                "leftShoulder" => &["leftshoulder"],
                "rightShoulder" => &["rightshoulder"],
                "head" => &["head"],
                "leftUpperArm" => &["leftupperarm"],
                "rightUpperArm" => &["rightupperarm"],
                "leftLowerArm" => &["leftlowerarm"],
                "rightLowerArm" => &["rightlowerarm"],
                "leftHand" => &["lefthand"],
                _ => &["righthand"],
            }
        }),
    }
}

/// VRM humanoid bone per NeMo-22 joint (SMPL order).
pub const VRM_BONES: [&str; JOINT_COUNT] = [
    "hips",
    "leftUpperLeg",
    "rightUpperLeg",
    "spine",
    "leftLowerLeg",
    "rightLowerLeg",
    "chest",
    "leftFoot",
    "rightFoot",
    "upperChest",
    "leftToes",
    "rightToes",
    "neck",
    "leftShoulder",
    "rightShoulder",
    "head",
    "leftUpperArm",
    "rightUpperArm",
    "leftLowerArm",
    "rightLowerArm",
    "leftHand",
    "rightHand",
];

/// Which avatar skin joint drives each NeMo-22 joint.
#[derive(Debug, Clone, PartialEq)]
pub struct BoneMap {
    pub preset: Preset,
    /// Index into `AvatarSkeleton::joints` per NeMo-22 joint.
    pub bones: [Option<usize>; JOINT_COUNT],
}

/// An avatar that is not a humanoid this viewer can drive.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{path}: not a humanoid: no preset matches (best: {best}, which lacks {}); expected bones such as {}",
    missing.join(", "),
    expected.join(", ")
)]
pub struct NotHumanoid {
    pub path: String,
    pub best: &'static str,
    /// NeMo-22 joints with no bone, each with the names looked for.
    pub missing: Vec<String>,
    pub expected: Vec<String>,
}

fn normalise(name: &str) -> String {
    name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase()
}

fn required_joints() -> impl Iterator<Item = usize> {
    REQUIRED.into_iter()
}

fn by_names(avatar: &Avatar, preset: Preset) -> [Option<usize>; JOINT_COUNT] {
    let table = names(preset);
    let skin_names: Vec<String> = avatar.skeleton.joints.iter().map(|j| normalise(&j.name)).collect();
    std::array::from_fn(|j| table[j].iter().find_map(|want| skin_names.iter().position(|n| n == want)))
}

/// VRM's humanoid table: 0.x is a list of `{bone, node}`, 1.0 a map `bone → {node}`.
fn by_vrm_table(avatar: &Avatar) -> Option<(Preset, [Option<usize>; JOINT_COUNT])> {
    let ext = avatar.root_extensions.as_ref()?;
    let node_of: Box<dyn Fn(&str) -> Option<u64>> = if let Some(v1) = ext.get("VRMC_vrm") {
        let bones = v1.get("humanoid")?.get("humanBones")?.clone();
        Box::new(move |b| bones.get(b)?.get("node")?.as_u64())
    } else if let Some(v0) = ext.get("VRM") {
        let bones = v0.get("humanoid")?.get("humanBones")?.as_array()?.clone();
        Box::new(move |b| {
            bones.iter().find(|e| e.get("bone").and_then(|x| x.as_str()) == Some(b))?.get("node")?.as_u64()
        })
    } else {
        return None;
    };
    let preset = if ext.get("VRMC_vrm").is_some() { Preset::Vrm1 } else { Preset::Vrm0 };
    let bones = std::array::from_fn(|j| {
        let node = usize::try_from(node_of(VRM_BONES[j])?).ok()?;
        avatar.skeleton.index_of_node(node)
    });
    Some((preset, bones))
}

/// Map an avatar's bones: VRM's table when the file has one, else the name preset that finds
/// the most required bones.
pub fn map_bones(avatar: &Avatar) -> Result<BoneMap, NotHumanoid> {
    let mut candidates: Vec<(Preset, [Option<usize>; JOINT_COUNT])> = Vec::new();
    if let Some(vrm) = by_vrm_table(avatar) {
        candidates.push(vrm);
    }
    for preset in [Preset::UnrealMannequin, Preset::Mixamo, Preset::VrmNames] {
        candidates.push((preset, by_names(avatar, preset)));
    }
    let missing_of = |bones: &[Option<usize>; JOINT_COUNT]| -> Vec<usize> {
        let mut m: Vec<usize> = required_joints().filter(|&j| bones[j].is_none()).collect();
        // Some spine bone is needed to bend the torso.
        if [joint::SPINE1, joint::SPINE2, joint::SPINE3].iter().all(|&j| bones[j].is_none()) {
            m.push(joint::SPINE1);
        }
        m
    };
    // The first candidate with nothing missing (VRM's table comes first); else report the closest.
    let best = candidates.iter().min_by_key(|(_, b)| missing_of(b).len()).cloned();
    let (preset, bones) = best.unwrap_or((Preset::UnrealMannequin, [None; JOINT_COUNT]));
    let missing = missing_of(&bones);
    if missing.is_empty() {
        return Ok(BoneMap { preset, bones });
    }
    let table = names(preset);
    Err(NotHumanoid {
        path: avatar.path.display().to_string(),
        best: preset.name(),
        missing: missing.iter().map(|&j| format!("{} ({})", JOINT_NAMES[j], table[j].join(" or "))).collect(),
        expected: required_joints().map(|j| table[j][0].to_string()).collect(),
    })
}
