//! Source rigs known to nemo and how each maps onto NeMo-22.

use glam::Vec3;

use crate::skeleton::JOINT_COUNT;

/// Where a canonical bone points to in the source rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The source joint of this name.
    Joint(&'static str),
    /// The End Site of the source joint of this name.
    EndSite(&'static str),
    /// A leaf: the bone arriving at the joint (from its parent) gives the direction.
    Incoming,
}

/// How to find each source joint's "forward" reference axis, in its own local frame,
/// to fix the twist that a bone direction alone leaves open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RestFrames {
    /// In the zero pose the rig stands in a T-pose facing +Z with every local frame
    /// aligned to the world (CMU): the reference axes are world axes.
    WorldAligned,
    /// The zero pose is not a standing pose (Bandai Namco: every bone along its parent's
    /// +X). The reference axis of each canonical joint is given in the source joint's local
    /// frame, measured once from a standing frame and snapped to the nearest signed axis
    /// (see DESIGN.md, "Retargeting").
    LocalAxes(&'static [[f32; 3]; JOINT_COUNT]),
}

/// A source rig: a joint map, the bone each canonical joint aims along, and its rest frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rig {
    pub name: &'static str,
    /// Source joint whose world rotation drives each canonical joint (`None`: the joint
    /// keeps an identity local rotation, e.g. spine3, which neither rig has).
    pub joints: [Option<&'static str>; JOINT_COUNT],
    /// Where each canonical joint's bone points in the source.
    pub aim: [Target; JOINT_COUNT],
    pub rest: RestFrames,
    /// The files start with reference frames that are not motion (CMU's Daz-friendly
    /// conversion prepends one or two, root rotation exactly zero): skip them when present.
    pub leading_reference_frame: bool,
}

/// Canonical "aim" children: the bone of joint j points from j toward this canonical joint
/// (or, for leaves, along the incoming bone). spine2 aims at the neck because neither rig has
/// a third spine joint.
pub const CANONICAL_AIM: [Option<usize>; JOINT_COUNT] = [
    Some(3),  // pelvis → spine1
    Some(4),  // left_hip → left_knee
    Some(5),  // right_hip → right_knee
    Some(6),  // spine1 → spine2
    Some(7),  // left_knee → left_ankle
    Some(8),  // right_knee → right_ankle
    Some(12), // spine2 → neck
    Some(10), // left_ankle → left_foot
    Some(11), // right_ankle → right_foot
    Some(12), // spine3 → neck
    None,     // left_foot (leaf)
    None,     // right_foot (leaf)
    Some(15), // neck → head
    Some(16), // left_collar → left_shoulder
    Some(17), // right_collar → right_shoulder
    None,     // head (leaf)
    Some(18), // left_shoulder → left_elbow
    Some(19), // right_shoulder → right_elbow
    Some(20), // left_elbow → left_wrist
    Some(21), // right_elbow → right_wrist
    None,     // left_wrist (leaf)
    None,     // right_wrist (leaf)
];

/// The canonical reference ("forward") axis per joint, world frame at rest: +Z (the body's
/// front) for every bone but those that themselves point forward (ankles, feet), which
/// use +Y (up).
pub fn canonical_reference_axis(joint: usize) -> Vec3 {
    if matches!(joint, 7 | 8 | 10 | 11) { Vec3::Y } else { Vec3::Z }
}

use Target::{EndSite, Incoming, Joint};

/// CMU's 43-joint "Daz-friendly" rig: T-pose facing +Z in its zero pose.
pub const CMU: Rig = Rig {
    name: "cmu",
    joints: [
        Some("hip"),
        Some("lThigh"),
        Some("rThigh"),
        Some("abdomen"),
        Some("lShin"),
        Some("rShin"),
        Some("chest"),
        Some("lFoot"),
        Some("rFoot"),
        None,
        None,
        None,
        Some("neck"),
        Some("lCollar"),
        Some("rCollar"),
        Some("head"),
        Some("lShldr"),
        Some("rShldr"),
        Some("lForeArm"),
        Some("rForeArm"),
        Some("lHand"),
        Some("rHand"),
    ],
    aim: [
        Joint("abdomen"),
        Joint("lShin"),
        Joint("rShin"),
        Joint("chest"),
        Joint("lFoot"),
        Joint("rFoot"),
        Joint("neck"),
        EndSite("lFoot"),
        EndSite("rFoot"),
        Incoming,
        Incoming,
        Incoming,
        Joint("head"),
        Joint("lShldr"),
        Joint("rShldr"),
        Incoming,
        Joint("lForeArm"),
        Joint("rForeArm"),
        Joint("lHand"),
        Joint("rHand"),
        Incoming,
        Incoming,
    ],
    rest: RestFrames::WorldAligned,
    leading_reference_frame: true,
};

/// Bandai Namco Research Motion's 22-entry rig; its zero pose lies along +X.
pub const BANDAI_NAMCO: Rig = Rig {
    name: "bandai-namco",
    joints: [
        Some("Hips"),
        Some("UpperLeg_L"),
        Some("UpperLeg_R"),
        Some("Spine"),
        Some("LowerLeg_L"),
        Some("LowerLeg_R"),
        Some("Chest"),
        Some("Foot_L"),
        Some("Foot_R"),
        None,
        Some("Toes_L"),
        Some("Toes_R"),
        Some("Neck"),
        Some("Shoulder_L"),
        Some("Shoulder_R"),
        Some("Head"),
        Some("UpperArm_L"),
        Some("UpperArm_R"),
        Some("LowerArm_L"),
        Some("LowerArm_R"),
        Some("Hand_L"),
        Some("Hand_R"),
    ],
    aim: [
        Joint("Spine"),
        Joint("LowerLeg_L"),
        Joint("LowerLeg_R"),
        Joint("Chest"),
        Joint("Foot_L"),
        Joint("Foot_R"),
        Joint("Neck"),
        Joint("Toes_L"),
        Joint("Toes_R"),
        Incoming,
        Incoming,
        Incoming,
        Joint("Head"),
        Joint("UpperArm_L"),
        Joint("UpperArm_R"),
        Incoming,
        Joint("LowerArm_L"),
        Joint("LowerArm_R"),
        Joint("Hand_L"),
        Joint("Hand_R"),
        Incoming,
        Incoming,
    ],
    rest: RestFrames::LocalAxes(&BANDAI_REFERENCE_AXES),
    leading_reference_frame: false,
};

/// Bandai Namco: each canonical joint's reference axis (`canonical_reference_axis`) as seen
/// in the source joint's local frame. Measured by `tests::bandai_reference_axes_match_data`
/// on a standing frame and snapped to signed axes.
pub const BANDAI_REFERENCE_AXES: [[f32; 3]; JOINT_COUNT] = [
    [0.0, 0.0, 1.0],  // pelvis ← Hips: Z
    [0.0, 0.0, 1.0],  // left_hip ← UpperLeg_L: Z
    [0.0, 0.0, -1.0], // right_hip ← UpperLeg_R: -Z
    [0.0, 1.0, 0.0],  // spine1 ← Spine: Y
    [0.0, 0.0, 1.0],  // left_knee ← LowerLeg_L: Z
    [0.0, 0.0, -1.0], // right_knee ← LowerLeg_R: -Z
    [0.0, 1.0, 0.0],  // spine2 ← Chest: Y
    [0.0, 0.0, 1.0],  // left_ankle ← Foot_L: Z
    [0.0, 0.0, -1.0], // right_ankle ← Foot_R: -Z
    [0.0, 0.0, 1.0],  // spine3 (unmapped): Z
    [0.0, 0.0, 1.0],  // left_foot ← Toes_L: Z
    [0.0, 0.0, -1.0], // right_foot ← Toes_R: -Z
    [0.0, 1.0, 0.0],  // neck ← Neck: Y
    [0.0, 0.0, 1.0],  // left_collar ← Shoulder_L: Z
    [0.0, 0.0, -1.0], // right_collar ← Shoulder_R: -Z
    [0.0, 1.0, 0.0],  // head ← Head: Y
    [0.0, 0.0, 1.0],  // left_shoulder ← UpperArm_L: Z
    [0.0, 0.0, -1.0], // right_shoulder ← UpperArm_R: -Z
    [0.0, 0.0, 1.0],  // left_elbow ← LowerArm_L: Z
    [0.0, 0.0, -1.0], // right_elbow ← LowerArm_R: -Z
    [0.0, 0.0, 1.0],  // left_wrist ← Hand_L: Z
    [0.0, 0.0, -1.0], // right_wrist ← Hand_R: -Z
];

/// The rig whose joint names this file's hierarchy carries.
pub fn detect(joint_names: &[&str]) -> Option<&'static Rig> {
    [&CMU, &BANDAI_NAMCO].into_iter().find(|rig| {
        rig.joints.iter().flatten().all(|name| joint_names.contains(name))
            && rig.aim.iter().all(|t| match t {
                Joint(n) | EndSite(n) => joint_names.contains(n),
                Incoming => true,
            })
    })
}
