//! The streaming fault policy (DESIGN.md, "Bad input and faults") with the shipped weights:
//! random frame streams never give a NaN or exploding body (proptest), each fault does what
//! the policy says, and settings out of range are errors.

use std::path::Path;
use std::sync::OnceLock;

use glam::{Quat, Vec3};
use nemo_core::headset::{HmdFrame, Pose6};
use nemo_core::model::{HmdNemo, Session, SessionBatch, SessionSignal, SettingError, UserHeight, is_finite};
use proptest::prelude::*;

fn model() -> &'static HmdNemo {
    static MODEL: OnceLock<HmdNemo> = OnceLock::new();
    MODEL.get_or_init(|| {
        HmdNemo::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights/nemo.pt"))
            .unwrap_or_else(|e| panic!("{e}"))
    })
}

/// A person standing and looking about at time t, hands in front.
fn standing(t: f32) -> HmdFrame {
    let head = Pose6 { rotation: Quat::from_rotation_y(0.5 * t.sin()), position_m: Vec3::new(0.0, 1.62, 0.0) };
    let hand = |side: f32| Pose6 {
        rotation: Quat::from_rotation_z(side * 0.3),
        position_m: Vec3::new(side * 0.25, 1.1 + 0.05 * t.sin(), 0.3),
    };
    HmdFrame { head, left_hand: Some(hand(1.0)), right_hand: Some(hand(-1.0)) }
}

fn warm(session: &mut Session, frames: usize) -> f64 {
    for k in 0..frames {
        session.step_at(k as f64 / 60.0, &standing(k as f32 / 60.0));
    }
    frames as f64 / 60.0
}

/// A number that is usually sensible and sometimes the worst a runtime sends.
fn wild(sensible: std::ops::Range<f32>) -> impl Strategy<Value = f32> {
    prop_oneof![
        12 => sensible,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(0.0f32),
        1 => Just(1e30f32),
    ]
}

fn pose() -> impl Strategy<Value = Pose6> {
    (
        (wild(-3.0..3.0), wild(0.0..2.2), wild(-3.0..3.0)),
        (wild(-1.0..1.0), wild(-1.0..1.0), wild(-1.0..1.0), wild(-1.0..1.0)),
        prop_oneof![8 => Just(true), 1 => Just(false)],
    )
        .prop_map(|((x, y, z), (qx, qy, qz, qw), normalise)| {
            let q = Quat::from_xyzw(qx, qy, qz, qw);
            // Mostly unit quaternions (some slightly off), sometimes whatever came.
            let q = if normalise && q.length() > 1e-3 { q.normalize() * 1.004 } else { q };
            Pose6 { rotation: q, position_m: Vec3::new(x, y, z) }
        })
}

fn frame() -> impl Strategy<Value = (f64, HmdFrame)> {
    (
        prop_oneof![8 => Just(1.0 / 60.0), 1 => -0.1f64..0.0, 1 => 0.0f64..3600.0, 1 => Just(f64::NAN)],
        pose(),
        proptest::option::weighted(0.7, pose()),
        proptest::option::weighted(0.7, pose()),
    )
        .prop_map(|(dt, head, left_hand, right_hand)| (dt, HmdFrame { head, left_hand, right_hand }))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_frame_streams_never_give_a_nan_or_exploding_body(
        frames in proptest::collection::vec(frame(), 1..80)
    ) {
        let mut session = Session::new(model());
        let mut t = 0.0;
        for (dt, f) in &frames {
            t += dt;
            let body = *session.step_at(t, f);
            prop_assert!(is_finite(&body), "{f:?}");
            // Unit rotations on a fixed skeleton: no joint leaves the body's reach of the root.
            for j in &body.joints_m {
                prop_assert!(j.distance(body.root_m) < 2.5, "{j} vs root {}", body.root_m);
            }
            prop_assert!(body.root_m.abs().max_element() < 1e4 + 10.0, "root {}", body.root_m);
            prop_assert!(body.local_rotations.iter().all(|q| (q.length() - 1.0).abs() < 1e-3));
        }
        // The same frames through plain `step` (no times): also never NaN.
        let mut session = Session::new(model());
        for (_, f) in &frames {
            prop_assert!(is_finite(session.step(f)));
        }
    }
}

#[test]
fn a_head_with_nan_holds_the_last_good_frame_and_a_long_hold_restarts() {
    let mut session = Session::new(model());
    let t = warm(&mut session, 30);
    let mut bad = standing(0.5);
    bad.head.position_m.x = f32::NAN;
    let body = *session.step_at(t, &bad);
    assert!(is_finite(&body));
    assert_eq!(session.faults().held_frames, 1);
    // Held for more than 30 frames: the next good frame restarts the stream.
    for k in 1..=31 {
        session.step_at(t + k as f64 / 60.0, &bad);
    }
    assert_eq!(session.faults().restarts, 0);
    session.step_at(t + 32.0 / 60.0, &standing(0.6));
    assert_eq!(session.faults().restarts, 1);
}

#[test]
fn a_stream_that_starts_without_a_usable_head_stands_neutral() {
    let mut session = Session::new(model());
    let mut bad = standing(0.0);
    bad.head.rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let body = *session.step(&bad);
    assert!(is_finite(&body));
    assert!(body.joints_m.iter().all(|j| j.y > -0.5 && j.y < 2.5), "a standing body: {:?}", body.joints_m);
}

#[test]
fn hands_that_cannot_be_used_count_as_untracked() {
    let (mut a, mut b) = (Session::new(model()), Session::new(model()));
    warm(&mut a, 20);
    warm(&mut b, 20);
    let mut bad = standing(0.4);
    bad.left_hand = bad.left_hand.map(|h| Pose6 { rotation: h.rotation * 3.0, ..h });
    bad.right_hand = bad.right_hand.map(|h| Pose6 { position_m: Vec3::splat(f32::INFINITY), ..h });
    let untracked = HmdFrame { left_hand: None, right_hand: None, ..bad };
    let got = *a.step(&bad);
    assert_eq!(got, *b.step(&untracked), "the same body as with both hands untracked");
    assert_eq!(a.faults().dropped_hands, 2);
}

#[test]
fn quaternions_slightly_off_unit_are_renormalised() {
    let (mut a, mut b) = (Session::new(model()), Session::new(model()));
    let f = standing(0.3);
    let off = HmdFrame { head: Pose6 { rotation: f.head.rotation * 1.005, ..f.head }, ..f };
    let (good, renormalised) = (*a.step(&f), *b.step(&off));
    // Renormalising rounds differently from the unit quaternion in the last bit, no more.
    for (x, y) in good.joints_m.iter().zip(&renormalised.joints_m) {
        assert!(x.distance(*y) < 1e-4, "{x} vs {y}");
    }
    assert_eq!((a.faults(), b.faults()), (Default::default(), Default::default()), "rounding is not a fault");
}

#[test]
fn time_gaps_restart_and_out_of_order_frames_are_skipped() {
    let mut session = Session::new(model());
    let t = warm(&mut session, 30);
    let before = *session.step_at(t, &standing(t as f32));
    // A burst of late packets: times before the last one are skipped, the body stays.
    for k in 0..5 {
        assert_eq!(*session.step_at(t - 0.2 + k as f64 * 0.01, &standing(0.0)), before);
    }
    assert_eq!(*session.step_at(f64::NAN, &standing(0.0)), before);
    assert_eq!(session.faults().skipped_frames, 6);
    // A gap of an hour: the stream restarts, and the body is finite.
    assert!(is_finite(session.step_at(t + 3600.0, &standing(1.0))));
    assert_eq!(session.faults().restarts, 1);
    // Within the gap bound: carried across.
    session.step_at(t + 3600.4, &standing(1.0));
    assert_eq!(session.faults().restarts, 1);
}

#[test]
fn a_teleport_restarts_the_stream() {
    let mut session = Session::new(model());
    warm(&mut session, 30);
    let mut far = standing(0.5);
    far.head.position_m += Vec3::new(5.0, 0.0, 0.0);
    for h in [&mut far.left_hand, &mut far.right_hand].into_iter().flatten() {
        h.position_m += Vec3::new(5.0, 0.0, 0.0);
    }
    let body = *session.step(&far);
    assert_eq!(session.faults().restarts, 1);
    assert!(body.root_m.distance(far.head.position_m) < 1.5, "the body is where the user now is");
}

#[test]
fn a_hand_flickering_every_frame_gives_finite_bodies() {
    let mut session = Session::new(model());
    for k in 0..240 {
        let mut f = standing(k as f32 / 60.0);
        if k % 2 == 0 {
            f.left_hand = None;
        }
        if k % 3 == 0 {
            f.right_hand = None;
        }
        let body = *session.step_at(k as f64 / 60.0, &f);
        assert!(is_finite(&body));
        assert!(body.joints_m.iter().all(|j| j.distance(f.head.position_m) < 2.5));
    }
    assert_eq!(session.faults(), Default::default(), "an untracked hand is not a fault");
}

#[test]
fn settings_out_of_range_are_errors_and_change_nothing() {
    let mut session = Session::new(model());
    session.set_user_height(UserHeight::Given(1.80)).unwrap_or_else(|e| panic!("{e}"));
    let scale = session.user_scale();
    for h in [0.0, -1.7, 9.0, f32::NAN, f32::INFINITY, 0.5, 2.6] {
        let e = session.set_user_height(UserHeight::Given(h)).expect_err("out of range");
        assert!(matches!(e, SettingError::UserHeight(_)), "{e}");
        assert!(e.to_string().contains("must be between"), "{e}");
    }
    assert_eq!(session.user_scale(), scale, "a refused height leaves the last one in place");
    assert!(matches!(session.set_threads(0), Err(SettingError::Threads(0))));
    assert!(session.set_threads(100_000).is_err());
    let mut batch = SessionBatch::new(model(), 2);
    assert!(matches!(batch.set_threads(0), Err(SettingError::Threads(0))));
    assert!(matches!(batch.set_user_height(5, UserHeight::Neutral), Err(SettingError::Stream { index: 5, .. })));
    assert!(batch.set_user_height(0, UserHeight::Given(0.0)).is_err());
}

#[test]
fn a_batch_applies_the_same_policy_as_its_sessions() {
    let mut batch = SessionBatch::new(model(), 2);
    let mut sessions = [Session::new(model()), Session::new(model())];
    for k in 0..40 {
        let mut frames = [standing(k as f32 / 60.0), standing(k as f32 / 50.0)];
        if k == 10 {
            frames[0].head.rotation = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
        }
        if k == 20 {
            frames[1].head.position_m.x += 3.0;
        }
        if k == 25 {
            frames[1].left_hand = frames[1].left_hand.map(|h| Pose6 { rotation: h.rotation * 0.0, ..h });
        }
        let bodies = batch.step(&frames).unwrap_or_else(|e| panic!("{e}")).to_vec();
        for (i, s) in sessions.iter_mut().enumerate() {
            assert_eq!(bodies[i], *s.step(&frames[i]), "stream {i}, frame {k}");
        }
    }
}

#[test]
fn the_signal_side_alone_applies_the_session_policy() {
    // The same stream through a session and through its signal side alone (what an engine
    // running the network itself, and the `session` fuzz target, drive): the same decisions,
    // and the features the session's network was given are what the signal side returns.
    let mut session = Session::new(model());
    let mut signal = SessionSignal::new();
    let mut nan_head = standing(0.0);
    nan_head.head.position_m.x = f32::NAN;
    let mut far = standing(0.0);
    far.head.position_m.x += 5.0;
    let mut stream: Vec<(f64, HmdFrame)> = (0..40).map(|k| (k as f64 / 60.0, standing(k as f32 / 60.0))).collect();
    stream.extend([
        (0.5, standing(0.0)),
        (f64::NAN, standing(0.0)),
        (0.7, nan_head),
        (0.72, far),
        (3600.0, standing(1.0)),
    ]);
    let mut admitted = 0;
    for (t, frame) in &stream {
        let body = *session.step_at(*t, frame);
        match signal.step_at(*t, frame) {
            Some(s) => {
                admitted += 1;
                assert!(s.features.iter().all(|f| f.is_finite()) && s.heading.position_m.is_finite());
                assert!(is_finite(&body));
            }
            None => assert_eq!(body, *session.pose(), "a skipped frame leaves the body"),
        }
        assert_eq!(signal.faults(), session.faults(), "at t = {t}");
    }
    assert_eq!(admitted, stream.len() - 2, "the late and the NaN-time frames are skipped");
    let faults = signal.faults();
    // Restarts: the 5 m step, then the hour's gap and (back from 5 m away) a second step.
    assert_eq!((faults.skipped_frames, faults.held_frames, faults.restarts), (2, 1, 3), "{faults:?}");
}
