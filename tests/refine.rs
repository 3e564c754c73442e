//! Online refinement (nemo-fit) with the shipped weights on the demo logs: it pulls the body onto
//! the observed head and hands, keeps the network's body with `FitMode::None`, gives the same
//! bits at any thread count and in a batch, and never emits a non-finite joint.

use std::path::{Path, PathBuf};

use nemo_core::headset::EYES_FROM_HEAD_JOINT_M;
use nemo_core::log::{TrackingLog, read_log, resample};
use nemo_core::metrics::ReentryJumps;
use nemo_core::model::{BodyPose, HmdNemo, Session};
use nemo_core::skeleton::joint;
use nemo_fit::refine::{FitMode, FitSettings, RefinedBatch, RefinedSession};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn model() -> HmdNemo {
    HmdNemo::load(&root().join("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"))
}

fn demo(name: &str, frames: usize) -> TrackingLog {
    let log = read_log(&root().join("demo").join(name)).unwrap_or_else(|e| panic!("{e}"));
    let mut log = resample(&log, 60.0).unwrap_or_else(|e| panic!("{e}"));
    log.frames.truncate(frames);
    log
}

fn bits(p: &BodyPose) -> Vec<u32> {
    p.joints_m
        .iter()
        .flat_map(|j| j.to_array())
        .chain(p.local_rotations.iter().flat_map(|q| q.to_array()))
        .map(f32::to_bits)
        .collect()
}

/// Mean distance [cm] of the head joint and the tracked wrists from what the headset observed.
fn head_and_hands_residual_cm(log: &TrackingLog, bodies: &[BodyPose]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (f, b) in log.frames.iter().zip(bodies) {
        let head = f.hmd.head.position_m - f.hmd.head.rotation * EYES_FROM_HEAD_JOINT_M;
        sum += f64::from((b.joints_m[joint::HEAD] - head).length());
        n += 1;
        for (hand, wrist) in [(f.hmd.left_hand, joint::LEFT_WRIST), (f.hmd.right_hand, joint::RIGHT_WRIST)] {
            if let Some(h) = hand {
                sum += f64::from((b.joints_m[wrist] - h.position_m).length());
                n += 1;
            }
        }
    }
    100.0 * sum / n as f64
}

fn run(model: &HmdNemo, log: &TrackingLog, mode: FitMode, threads: usize) -> (Vec<BodyPose>, Vec<BodyPose>) {
    let mut s = RefinedSession::new(model, mode);
    s.session_mut().set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
    let mut refined = Vec::new();
    let mut network = Vec::new();
    for f in &log.frames {
        refined.push(*s.step(&f.hmd));
        network.push(*s.network_pose());
    }
    (refined, network)
}

#[test]
fn l2_pulls_head_and_controllers_onto_the_observations() {
    let m = model();
    let log = demo("walk-mc.nemolog", 300);
    let (refined, network) = run(&m, &log, FitMode::L2, 1);
    let (before, after) = (head_and_hands_residual_cm(&log, &network), head_and_hands_residual_cm(&log, &refined));
    eprintln!(
        "walk-mc, 300 frames: head and hands {before:.2} cm from the observations without the fit, {after:.2} cm with L2"
    );
    assert!(after < 0.5 && after < before / 3.0, "{before} -> {after}");
    for b in &refined {
        assert!(b.joints_m.iter().all(|j| j.is_finite()) && b.local_rotations.iter().all(|q| q.is_finite()));
    }
}

#[test]
fn no_fit_is_the_network_bit_for_bit() {
    let m = model();
    let log = demo("walk-ht.nemolog", 120);
    let (refined, _) = run(&m, &log, FitMode::None, 1);
    let mut plain = Session::new(&m);
    for (f, r) in log.frames.iter().zip(&refined) {
        assert_eq!(bits(plain.step(&f.hmd)), bits(r));
    }
}

#[test]
fn same_bits_at_any_thread_count_and_in_a_batch() {
    let m = model();
    let log = demo("walk-ht.nemolog", 150);
    let (one, _) = run(&m, &log, FitMode::Auto, 1);
    let (two, _) = run(&m, &log, FitMode::Auto, 2);
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(bits(a), bits(b));
    }
    // Two streams in a batch, the second a frame behind: each is its own session's.
    let mut batch = RefinedBatch::new(&m, 2, FitSettings::default());
    for t in 0..log.frames.len() {
        let frames = [log.frames[t].hmd, log.frames[t.saturating_sub(1)].hmd];
        let bodies = batch.step(&frames).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bits(&bodies[0]), bits(&one[t]), "stream 0, frame {t}");
        if t == 0 {
            assert_eq!(bits(&bodies[1]), bits(&one[0]));
        }
    }
}

#[test]
fn a_returning_hand_moves_the_arm_less_with_the_robust_fit_than_with_l2() {
    let m = model();
    let log = demo("walk-ht.nemolog", 1200);
    let tracked: Vec<[bool; 2]> =
        log.frames.iter().map(|f| [f.hmd.left_hand.is_some(), f.hmd.right_hand.is_some()]).collect();
    // The largest re-entry jump (nemo eval's metric; the ground truth side is not used here).
    let jump = |bodies: &[BodyPose]| {
        let joints: Vec<_> = bodies.iter().map(|b| b.joints_m).collect();
        ReentryJumps::of_sequence(&joints, &joints, &tracked).predicted_m.into_iter().fold(0.0, f64::max) as f32
    };
    let (l2, _) = run(&m, &log, FitMode::L2, 1);
    let (robust, _) = run(&m, &log, FitMode::Robust, 1);
    let (j_l2, j_robust) = (jump(&l2), jump(&robust));
    eprintln!("walk-ht: largest re-entry jump {:.1} cm with L2, {:.1} cm robust", j_l2 * 100.0, j_robust * 100.0);
    assert!(j_l2 > 0.0, "the demo must have a hand coming back");
    assert!(j_robust < j_l2);
}

#[test]
fn non_finite_observations_never_reach_the_body() {
    let m = model();
    let log = demo("walk-mc.nemolog", 60);
    let mut refiner = nemo_fit::refine::Refiner::new(FitSettings { mode: FitMode::L2, ..FitSettings::default() });
    let mut session = Session::new(&m);
    for (t, f) in log.frames.iter().enumerate() {
        let network = *session.step(&f.hmd);
        let mut frame = f.hmd;
        match t % 3 {
            0 => frame.head.position_m.x = f32::NAN,
            1 => {
                frame.left_hand = frame.left_hand.map(|mut h| {
                    h.position_m.y = f32::INFINITY;
                    h
                })
            }
            _ => {}
        }
        let body = refiner.refine(&network, &frame, session.skeleton(), session.user_scale());
        assert!(body.joints_m.iter().all(|j| j.is_finite()), "frame {t}");
        if t % 3 == 0 {
            assert_eq!(bits(body), bits(&network), "a NaN head must leave the network's body");
        }
    }
}
