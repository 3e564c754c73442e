//! Retargeting a BVH clip onto NeMo-22.
//!
//! Per rig, a joint map and a rest-pose calibration make a canonical local rotation mean the
//! same thing whichever rig it came from. For every mapped joint j a constant rotation
//! `source_from_canonical[j]` is built once per file from two directions known in both rigs'
//! rest frames — the bone's direction (toward the joint it aims at) and a reference axis
//! that fixes the twist — so that
//!
//! `world_from_canonical[j](t) = world_from_source[j](t) · source_from_canonical[j]`.
//!
//! Canonical local rotations then follow from the canonical tree. Root translation: the
//! canonical mid-hip point follows the source's mid-hip point, scaled by the ratio of leg
//! lengths (canonical / source), so a tall and a short actor both walk on the canonical body.

pub mod rig;

use glam::{Quat, Vec3};

use crate::bvh::Bvh;
use crate::fk::local_from_world_rotations;
use crate::motion::{Motion, Pose};
use crate::rotation::frame_from_pair;
use crate::skeleton::{JOINT_COUNT, Skeleton, joint};
pub use rig::{BANDAI_NAMCO, CMU, RestFrames, Rig, Target};
use rig::{CANONICAL_AIM, canonical_reference_axis};

/// Why a clip could not be retargeted.
#[derive(Debug, thiserror::Error)]
pub enum RetargetError {
    #[error("{origin}: the hierarchy matches no known rig (joints: {joints}); known rigs: cmu, bandai-namco")]
    UnknownRig { origin: String, joints: String },
    #[error("{origin}: rig '{rig}': cannot calibrate joint '{joint}': {why}")]
    Calibration { origin: String, rig: &'static str, joint: &'static str, why: String },
    #[error("{origin}: the clip has no frames")]
    Empty { origin: String },
}

/// Units of both shipped rigs' files.
pub const SOURCE_UNITS_TO_M: f32 = 0.01;

/// The per-file calibration of a source rig onto a canonical skeleton.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub rig: &'static Rig,
    /// Source joint index per canonical joint.
    source_joint: [Option<usize>; JOINT_COUNT],
    /// `source_from_canonical` per canonical joint (identity where unmapped).
    source_from_canonical: [Quat; JOINT_COUNT],
    /// Source mid-thigh joints, for the root.
    hips: (usize, usize),
    /// Source units → canonical metres (unit conversion × leg-length ratio).
    pub scale: f32,
}

impl Calibration {
    pub fn new(bvh: &Bvh, skeleton: &Skeleton, origin: &str) -> Result<Self, RetargetError> {
        let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
        let rig = rig::detect(&names)
            .ok_or_else(|| RetargetError::UnknownRig { origin: origin.to_string(), joints: names.join(", ") })?;
        let fail = |joint: usize, why: String| RetargetError::Calibration {
            origin: origin.to_string(),
            rig: rig.name,
            joint: crate::skeleton::JOINT_NAMES[joint],
            why,
        };
        let index = |name: &str| names.iter().position(|n| *n == name);
        let zero = bvh.world(None);
        let rest = skeleton.rest_positions_m();

        let mut source_joint = [None; JOINT_COUNT];
        let mut source_from_canonical = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            let Some(name) = rig.joints[j] else { continue };
            let s = index(name).ok_or_else(|| fail(j, format!("no joint '{name}'")))?;
            source_joint[j] = Some(s);
            let primary_source = match rig.aim[j] {
                Target::Joint(n) => {
                    zero[index(n).ok_or_else(|| fail(j, format!("no joint '{n}'")))?].position - zero[s].position
                }
                Target::EndSite(n) => {
                    let k = index(n).ok_or_else(|| fail(j, format!("no joint '{n}'")))?;
                    let end = bvh.joints[k].end_site.ok_or_else(|| fail(j, format!("joint '{n}' has no End Site")))?;
                    zero[k].position + end - zero[s].position
                }
                Target::Incoming => bvh.joints[s].offset,
            };
            // The head is a leaf whose bone (neck → head) leans forward in SMPL's rest pose;
            // aligning that lean would pitch the gaze. Its frame is instead the rig's rest
            // frame with the head upright: world up in a world-aligned rig, the head bone
            // itself in Bandai Namco's.
            let primary_source =
                if j == joint::HEAD && rig.rest == RestFrames::WorldAligned { Vec3::Y } else { primary_source };
            let primary_canonical = match CANONICAL_AIM[j] {
                Some(c) => rest[c] - rest[j],
                None if j == joint::HEAD => Vec3::Y,
                None => skeleton.offsets_m[j],
            };
            let reference_canonical = canonical_reference_axis(j);
            let reference_source = match rig.rest {
                RestFrames::WorldAligned => reference_canonical,
                RestFrames::LocalAxes(axes) => Vec3::from_array(axes[j]),
            };
            let frame_source = frame_from_pair(primary_source, reference_source).ok_or_else(|| {
                fail(
                    j,
                    format!(
                        "bone direction {primary_source} is zero or parallel to the reference axis {reference_source}"
                    ),
                )
            })?;
            let frame_canonical = frame_from_pair(primary_canonical, reference_canonical)
                .ok_or_else(|| fail(j, "canonical bone parallel to its reference axis".to_string()))?;
            source_from_canonical[j] = Quat::from_mat3(&(frame_source * frame_canonical.transpose())).normalize();
        }

        let leg = |hip: usize, knee: usize, ankle: usize| -> Result<f32, RetargetError> {
            let p = |c: usize| {
                source_joint[c].map(|s| zero[s].position).ok_or_else(|| fail(c, "leg joint unmapped".into()))
            };
            Ok((p(knee)? - p(hip)?).length() + (p(ankle)? - p(knee)?).length())
        };
        let source_leg = 0.5
            * (leg(joint::LEFT_HIP, joint::LEFT_KNEE, joint::LEFT_ANKLE)?
                + leg(joint::RIGHT_HIP, joint::RIGHT_KNEE, joint::RIGHT_ANKLE)?);
        if source_leg <= 0.0 {
            return Err(fail(joint::LEFT_HIP, "legs of zero length".into()));
        }
        let hips = match (source_joint[joint::LEFT_HIP], source_joint[joint::RIGHT_HIP]) {
            (Some(l), Some(r)) => (l, r),
            _ => return Err(fail(joint::LEFT_HIP, "hips unmapped".into())),
        };
        Ok(Self { rig, source_joint, source_from_canonical, hips, scale: skeleton.leg_length_m() / source_leg })
    }

    /// The canonical pose of one source frame.
    pub fn pose(&self, bvh: &Bvh, frame: usize, skeleton: &Skeleton) -> Pose {
        let world = bvh.world(Some(frame));
        let mut canonical_world = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            canonical_world[j] = match (self.source_joint[j], crate::skeleton::PARENTS[j]) {
                (Some(s), _) => (world[s].rotation * self.source_from_canonical[j]).normalize(),
                (None, Some(p)) => canonical_world[p],
                (None, None) => Quat::IDENTITY,
            };
        }
        let local_rotations = local_from_world_rotations(&canonical_world);
        let mid_hips_source = 0.5 * (world[self.hips.0].position + world[self.hips.1].position);
        let rest_mid_hips = 0.5 * (skeleton.offsets_m[joint::LEFT_HIP] + skeleton.offsets_m[joint::RIGHT_HIP]);
        let root_m = mid_hips_source * self.scale - canonical_world[joint::PELVIS] * rest_mid_hips;
        Pose { local_rotations, root_m }
    }

    /// World position [canonical m] of the source joint that drives canonical joint `j`,
    /// scaled like the root: what the retargeted joint should track.
    pub fn source_position_m(&self, world: &[crate::bvh::BvhWorld], j: usize) -> Option<Vec3> {
        self.source_joint[j].map(|s| world[s].position * self.scale)
    }
}

/// A clip retargeted onto NeMo-22, at the source's frame rate.
#[derive(Debug, Clone)]
pub struct Retargeted {
    pub motion: Motion,
    pub calibration: Calibration,
    /// Source frame of the motion's first frame (past any skipped reference frames).
    pub first_source_frame: usize,
    /// Vertical shift added to the root [m] so the clip's floor is the canonical floor.
    pub floor_shift_m: f32,
}

impl Retargeted {
    /// The source rig's world transforms at motion frame `frame` (past skipped reference frames).
    pub fn source_world(&self, bvh: &Bvh, frame: usize) -> Vec<crate::bvh::BvhWorld> {
        bvh.world(Some(frame + self.first_source_frame))
    }

    /// World position [canonical m] the retargeted joint `j` should track, from the source's
    /// `world` at that frame: the source joint, scaled and floor-shifted like the root.
    pub fn source_position_m(&self, world: &[crate::bvh::BvhWorld], j: usize) -> Option<Vec3> {
        self.calibration.source_position_m(world, j).map(|p| p + Vec3::Y * self.floor_shift_m)
    }
}

/// Fraction of frames whose lowest joint may lie below the floor (jumps, noise): the floor
/// is the 5th percentile of the per-frame lowest joint height.
const FLOOR_PERCENTILE: f32 = 0.05;

/// Retarget a whole clip onto `skeleton`, at the source's own frame rate.
///
/// The clip's floor is moved onto the canonical floor: the root is shifted vertically so the
/// 5th percentile of the lowest joint's height equals the rest pose's (the toes, 2 cm).
/// Sources disagree on where their floor is (one CMU walk has its hips 10 cm *below* zero).
pub fn retarget(bvh: &Bvh, skeleton: &Skeleton, origin: &str) -> Result<Retargeted, RetargetError> {
    let calibration = Calibration::new(bvh, skeleton, origin)?;
    let skip = if calibration.rig.leading_reference_frame {
        (0..bvh.frame_count()).take_while(|&f| is_reference_frame(bvh, f)).count()
    } else {
        0
    };
    if bvh.frame_count() <= skip {
        return Err(RetargetError::Empty { origin: origin.to_string() });
    }
    let mut poses: Vec<Pose> = (skip..bvh.frame_count()).map(|f| calibration.pose(bvh, f, skeleton)).collect();
    let mut lowest: Vec<f32> =
        poses.iter().map(|p| p.world(skeleton).iter().map(|j| j.position_m.y).fold(f32::INFINITY, f32::min)).collect();
    lowest.sort_by(f32::total_cmp);
    let floor = lowest[((lowest.len() - 1) as f32 * FLOOR_PERCENTILE).round() as usize];
    let rest_lowest = skeleton.rest_positions_m().iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let floor_shift_m = rest_lowest - floor;
    for p in &mut poses {
        p.root_m.y += floor_shift_m;
    }
    Ok(Retargeted { motion: Motion { fps: bvh.fps(), poses }, calibration, first_source_frame: skip, floor_shift_m })
}

/// Frame `frame` is a reference pose: the root's rotation channels are all exactly zero.
fn is_reference_frame(bvh: &Bvh, frame: usize) -> bool {
    let root = &bvh.joints[0];
    root.channels
        .iter()
        .enumerate()
        .filter(|(_, c)| {
            matches!(
                c,
                crate::bvh::Channel::Xrotation | crate::bvh::Channel::Yrotation | crate::bvh::Channel::Zrotation
            )
        })
        .all(|(k, _)| bvh.values[frame * bvh.channel_count + root.first_channel + k] == 0.0)
}
