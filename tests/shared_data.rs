//! Integration tests on real clips from `../shared/data` (unpacked by `scripts/setup.sh` into
//! `.cache/motion`, or wherever `NEMO_DATA` points): retargeting both rigs, the Bandai Namco
//! calibration table re-measured from the data, and `nemo prepare` end to end.

use std::path::{Path, PathBuf};

use glam::Vec3;
use nemo_core::bvh::read_bvh;
use nemo_core::dataset::{prepare_clip, split_clips};
use nemo_core::retarget::rig::{BANDAI_NAMCO, BANDAI_REFERENCE_AXES, CANONICAL_AIM, canonical_reference_axis};
use nemo_core::retarget::{Retargeted, Target, retarget};
use nemo_core::rotation::quat_to_axis_angle;
use nemo_core::skeleton::{JOINT_COUNT, PARENTS, Skeleton, joint};
use nemo_core::visibility::Frustum;

fn data_dir() -> PathBuf {
    let dir = std::env::var_os("NEMO_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.cache/motion"));
    assert!(
        dir.join("splits.json").exists(),
        "no motion data at {}: run scripts/setup.sh (it unpacks ../shared/data) or set NEMO_DATA",
        dir.display()
    );
    dir
}

const CLIPS: [&str; 4] = [
    "cmu/walk-run-jump/07_12.bvh",
    "cmu/salsa/01.bvh",
    "bandai-namco/dataset-1/dataset-1_bow_active_001.bvh",
    "bandai-namco/dataset-2/dataset-2_walk_active_024.bvh",
];

fn load(name: &str) -> (nemo_core::bvh::Bvh, Retargeted) {
    let path = data_dir().join(name);
    let bvh = read_bvh(&path).unwrap_or_else(|e| panic!("{e}"));
    let r = retarget(&bvh, &Skeleton::neutral(), name).unwrap_or_else(|e| panic!("{e}"));
    (bvh, r)
}

#[test]
fn every_retargeted_bone_points_where_the_source_bone_points() {
    let skeleton = Skeleton::neutral();
    for name in CLIPS {
        let (bvh, r) = load(name);
        let rig = r.calibration.rig;
        let mut worst = 0.0f32;
        for f in (0..r.motion.len()).step_by(7) {
            let canonical = r.motion.poses[f].world(&skeleton);
            let source = bvh.world(Some(f + r.first_source_frame));
            let at = |n: &str| bvh.joint_index(n).unwrap_or_else(|| panic!("{name}: no joint {n}"));
            for j in 0..JOINT_COUNT {
                let Some(src) = rig.joints[j] else { continue };
                if j == joint::HEAD {
                    continue; // the head is calibrated upright, not along its bone
                }
                let s = at(src);
                let source_dir = match rig.aim[j] {
                    Target::Joint(n) => source[at(n)].position - source[s].position,
                    Target::EndSite(n) => {
                        let k = at(n);
                        source[k].position + source[k].rotation * bvh.joints[k].end_site.unwrap_or(Vec3::ZERO)
                            - source[s].position
                    }
                    Target::Incoming => {
                        source[s].position - bvh.joints[s].parent.map_or(Vec3::ZERO, |p| source[p].position)
                    }
                };
                let canonical_dir = match CANONICAL_AIM[j] {
                    Some(c) => canonical[c].position_m - canonical[j].position_m,
                    None => canonical[j].position_m - PARENTS[j].map_or(Vec3::ZERO, |p| canonical[p].position_m),
                };
                worst = worst.max(source_dir.angle_between(canonical_dir).to_degrees());
            }
        }
        assert!(worst < 0.2, "{name}: a bone is off by {worst:.3}°");
    }
}

#[test]
fn retargeted_bodies_stand_upright_on_the_floor_and_knees_bend_as_hinges() {
    let skeleton = Skeleton::neutral();
    for name in CLIPS {
        let (_, r) = load(name);
        let world0 = r.motion.poses[0].world(&skeleton);
        let up = world0[joint::HEAD].position_m - world0[joint::PELVIS].position_m;
        assert!(up.normalize().y > 0.85, "{name}: upright at frame 0, pelvis→head {up}");
        let lowest = world0.iter().map(|j| j.position_m.y).fold(f32::INFINITY, f32::min);
        assert!(lowest > -0.05 && lowest < 0.15, "{name}: lowest joint at {lowest} m");
        // Knees flex about their own X axis: the mean axis of every clear bend lies along X.
        // (Mocap solves add off-axis noise; a twisted calibration would put it along Y or Z.)
        for knee in [joint::LEFT_KNEE, joint::RIGHT_KNEE] {
            let sum: Vec3 = r
                .motion
                .poses
                .iter()
                .map(|p| quat_to_axis_angle(p.local_rotations[knee]))
                .filter(|v| v.length() > 20f32.to_radians())
                .sum();
            if sum.length() > 0.0 {
                let axis = sum.normalize();
                assert!(axis.x.abs() > 0.9, "{name}: knee {knee} bends about {axis}");
            }
        }
    }
}

#[test]
fn a_walk_faces_where_it_goes() {
    let skeleton = Skeleton::neutral();
    for name in ["cmu/walk-run-jump/07_12.bvh", "bandai-namco/dataset-2/dataset-2_walk_active_024.bvh"] {
        let (_, r) = load(name);
        let first = r.motion.poses[0].root_m;
        let last = r.motion.poses[r.motion.len() - 1].root_m;
        let travel = Vec3::new(last.x - first.x, 0.0, last.z - first.z);
        let mid = r.motion.poses[r.motion.len() / 2].world(&skeleton);
        let facing = mid[joint::PELVIS].rotation * Vec3::Z;
        let left = mid[joint::LEFT_HIP].position_m - mid[joint::RIGHT_HIP].position_m;
        assert!(travel.length() > 1.0, "{name}: walks {travel}");
        assert!(facing.dot(travel.normalize()) > 0.7, "{name}: pelvis faces {facing}, walks {travel}");
        // Right-handed, Y up: facing × up points to the body's right, so left = up × facing.
        assert!(left.dot(Vec3::Y.cross(facing)) > 0.0, "{name}: the left hip is on the left");
    }
}

#[test]
fn bandai_reference_axes_match_a_standing_frame() {
    // Re-measure each joint's forward axis from the first frame of a bow (the actor stands
    // facing +Z) and snap it as the table was made: the table must come out again.
    let (bvh, _) = load("bandai-namco/dataset-1/dataset-1_bow_active_001.bvh");
    let world = bvh.world(Some(0));
    let zero = bvh.world(None);
    for j in 0..JOINT_COUNT {
        let Some(name) = BANDAI_NAMCO.joints[j] else {
            continue;
        };
        let s = bvh.joint_index(name).unwrap_or_else(|| panic!("no {name}"));
        let bone = match BANDAI_NAMCO.aim[j] {
            Target::Joint(n) => zero[bvh.joint_index(n).unwrap_or(s)].position - zero[s].position,
            _ => bvh.joints[s].offset,
        }
        .normalize();
        let local = world[s].rotation.conjugate() * canonical_reference_axis(j);
        let across = local - bone * bone.dot(local);
        let axis = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z]
            .into_iter()
            .max_by(|a, b| a.dot(across).total_cmp(&b.dot(across)))
            .unwrap_or(Vec3::Z);
        assert_eq!(axis.to_array(), BANDAI_REFERENCE_AXES[j], "joint {j} ({name}): measured {local}");
    }
}

#[test]
fn prepared_clips_have_consistent_shapes_and_visibility() {
    let dir = data_dir();
    let clips = split_clips(&dir, "test").unwrap_or_else(|e| panic!("{e}"));
    let skeleton = Skeleton::neutral();
    for path in clips.iter().step_by(80) {
        let c = prepare_clip(path, "clip", &skeleton, &Frustum::default()).unwrap_or_else(|e| panic!("{e}"));
        let n = c.motion.len();
        assert!(n > 10);
        assert_eq!(c.features_mc.len(), n);
        assert_eq!(c.features_ht.len(), n);
        assert!((c.motion.fps - 60.0).abs() < 1e-6);
        for (f, (mc, vis)) in c.features_mc.iter().zip(&c.visible_ht).enumerate() {
            assert!(mc.iter().all(|v| v.is_finite()), "frame {f}");
            let ht = &c.features_ht[f];
            assert_eq!(&ht[..18], &mc[..18], "the head is the same under HT");
            if !vis[0] {
                assert!(ht[18..36].iter().all(|v| *v == 0.0));
            }
        }
        assert!(c.retarget_error_m.iter().all(|e| *e < 0.4), "{:?}", c.retarget_error_m);
    }
}

#[test]
fn bvh_to_log_and_back_keeps_every_frame_and_pose() {
    use nemo_core::log::{log_from_motion, log_to_string, parse_log, resample};
    use nemo_core::visibility::Scenario;
    let (_, r) = load("cmu/walk-run-jump/07_12.bvh");
    let skeleton = Skeleton::neutral();
    let motion = r.motion.resampled(60.0);
    let log = log_from_motion(&motion, &skeleton, &Frustum::default(), Scenario::Ht, "07_12");
    let back = parse_log(&log_to_string(&log), "07_12.nemolog").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back.frames.len(), motion.len());
    let close = |a: glam::Quat, b: glam::Quat| a.dot(b).abs() > 1.0 - 1e-6;
    for (a, b) in log.frames.iter().zip(&back.frames) {
        assert!((a.time_s - b.time_s).abs() < 1e-9);
        assert!(close(a.hmd.head.rotation, b.hmd.head.rotation));
        assert!(a.hmd.head.position_m.abs_diff_eq(b.hmd.head.position_m, 1e-6));
        for (ha, hb) in [(a.hmd.left_hand, b.hmd.left_hand), (a.hmd.right_hand, b.hmd.right_hand)] {
            assert_eq!(ha.is_some(), hb.is_some());
            if let (Some(ha), Some(hb)) = (ha, hb) {
                assert!(close(ha.rotation, hb.rotation) && ha.position_m.abs_diff_eq(hb.position_m, 1e-6));
            }
        }
        let (ga, gb) = (a.ground_truth.unwrap_or(motion.poses[0]), b.ground_truth.unwrap_or(motion.poses[0]));
        assert!(ga.root_m.abs_diff_eq(gb.root_m, 1e-6));
        assert!(ga.local_rotations.iter().zip(&gb.local_rotations).all(|(x, y)| close(*x, *y)));
    }
    // Already at 60 Hz: resampling changes nothing.
    let same = resample(&back, 60.0).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(same.frames.len(), back.frames.len());
    assert!(
        same.frames
            .iter()
            .zip(&back.frames)
            .all(|(x, y)| { x.hmd.head.position_m.abs_diff_eq(y.hmd.head.position_m, 1e-6) })
    );
}
