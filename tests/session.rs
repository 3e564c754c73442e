//! The streaming session with the shipped weights: Send, reset, user height, offline runs.

use std::path::{Path, PathBuf};

use glam::Vec3;
use nemo_core::headset::{HmdFrame, Pose6};
use nemo_core::log::{TrackingLog, read_log};
use nemo_core::model::{BodyPose, HmdNemo, Session, UserHeight, run_log};
use nemo_core::skeleton::joint;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn model() -> HmdNemo {
    HmdNemo::load(&root().join("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"))
}

fn demo(name: &str) -> TrackingLog {
    read_log(&root().join("demo").join(name)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn sessions_are_send_and_cheap() {
    fn send<T: Send>() {}
    send::<Session<'static>>();
    send::<HmdNemo>();
    let m = model();
    let sessions: Vec<Session> = (0..64).map(|_| Session::new(&m)).collect();
    assert_eq!(sessions.len(), 64);
}

/// A log as a user `factor` times the neutral body's size would have recorded it.
fn scaled(log: &TrackingLog, factor: f32) -> TrackingLog {
    let s = |p: Pose6| Pose6 { rotation: p.rotation, position_m: p.position_m * factor };
    let mut out = log.clone();
    for f in &mut out.frames {
        f.hmd =
            HmdFrame { head: s(f.hmd.head), left_hand: f.hmd.left_hand.map(s), right_hand: f.hmd.right_hand.map(s) };
    }
    out
}

/// Mean distance [m] between the body's wrists and the tracked wrists.
fn reach_error_m(log: &TrackingLog, bodies: &[BodyPose]) -> f32 {
    let mut sum = 0.0;
    let mut n = 0;
    for (f, b) in log.frames.iter().zip(bodies) {
        for (hand, j) in [(f.hmd.left_hand, joint::LEFT_WRIST), (f.hmd.right_hand, joint::RIGHT_WRIST)] {
            if let Some(h) = hand {
                sum += (b.joints_m[j] - h.position_m).length();
                n += 1;
            }
        }
    }
    sum / n.max(1) as f32
}

#[test]
fn short_and_tall_users_get_a_body_that_reaches_their_hands() {
    let m = model();
    let log = demo("walk-mc.nemolog");
    let neutral = reach_error_m(&log, &run_log(&m, &log, UserHeight::Neutral).unwrap_or_else(|e| panic!("{e}")));
    for height in [1.55f32, 1.95] {
        let factor = height / 1.745;
        let user = scaled(&log, factor);
        let given =
            reach_error_m(&user, &run_log(&m, &user, UserHeight::Given(height)).unwrap_or_else(|e| panic!("{e}")));
        let estimated =
            reach_error_m(&user, &run_log(&m, &user, UserHeight::Estimate).unwrap_or_else(|e| panic!("{e}")));
        let ignored = reach_error_m(&user, &run_log(&m, &user, UserHeight::Neutral).unwrap_or_else(|e| panic!("{e}")));
        println!(
            "{height} m: hand reach error {:.1} cm given, {:.1} cm estimated, {:.1} cm ignoring height (neutral body on its own log: {:.1} cm)",
            given * 100.0,
            estimated * 100.0,
            ignored * 100.0,
            neutral * 100.0
        );
        assert!(given <= neutral * factor.max(1.0) + 0.01, "{height} m: {given} vs neutral {neutral}");
        assert!(estimated <= neutral * factor.max(1.0) + 0.02, "{height} m: estimated {estimated}");
        assert!(given < ignored, "{height} m: scaling must help ({given} vs {ignored})");
    }
}

#[test]
fn reset_starts_the_stream_again() {
    let m = model();
    let log = demo("walk-ht.nemolog");
    let mut s = Session::new(&m);
    let first: Vec<BodyPose> = log.frames.iter().take(30).map(|f| *s.step(&f.hmd)).collect();
    s.reset();
    let again: Vec<BodyPose> = log.frames.iter().take(30).map(|f| *s.step(&f.hmd)).collect();
    assert_eq!(first, again);
    let root: Vec<Vec3> = first.iter().map(|b| b.root_m).collect();
    assert!(root.iter().all(|r| r.is_finite()));
}

/// A batch steps whole frames — encoding, network, FK — exactly as each stream's own session
/// would: streams at different points of the log, of different heights, one reset midway,
/// spread over threads (9 streams on 2 threads: split by streams) or not.
#[test]
fn a_batch_of_frames_gives_every_stream_its_own_sessions_bodies() {
    use nemo_core::model::SessionBatch;
    let m = model();
    let log = demo("walk-ht.nemolog");
    let n = 9;
    let heights = |i: usize| if i % 3 == 0 { UserHeight::Estimate } else { UserHeight::Given(1.5 + 0.05 * i as f32) };
    let frame = |i: usize, t: usize| log.frames[(t + 17 * i) % log.frames.len()].hmd;
    let mut want = vec![Vec::new(); n];
    for (i, bodies) in want.iter_mut().enumerate() {
        let mut s = Session::new(&m);
        s.set_user_height(heights(i)).unwrap_or_else(|e| panic!("{e}"));
        for t in 0..40 {
            if i == 4 && t == 20 {
                s.reset();
            }
            bodies.push(*s.step(&frame(i, t)));
        }
    }
    for threads in [1, 2] {
        let mut batch = SessionBatch::new(&m, n);
        batch.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
        for i in 0..n {
            batch.set_user_height(i, heights(i)).unwrap_or_else(|e| panic!("{e}"));
        }
        for t in 0..40 {
            if t == 20 {
                batch.reset(4);
            }
            let frames: Vec<HmdFrame> = (0..n).map(|i| frame(i, t)).collect();
            let bodies = batch.step(&frames).unwrap_or_else(|e| panic!("{e}"));
            for (i, b) in bodies.iter().enumerate() {
                assert_eq!(*b, want[i][t], "{threads} thread(s), stream {i}, frame {t}");
            }
        }
    }
}

/// The compute floor's count, against the architecture written out by hand (DESIGN.md,
/// "Performance model"): embeddings, five GRUs, four encoder layers over five tokens (the
/// four products and attention's tokens² × d twice), two TAMTs, the decoder.
#[test]
fn a_frame_is_13_3_million_multiply_adds() {
    let (hidden, embed, tokens) = (256, 128, 5);
    let embeddings = 5 * (6 + 3 + 6 + 3) * 32;
    let grus = 5 * (embed + hidden) * 3 * hidden;
    let encoder =
        4 * (tokens * (hidden * 3 * hidden + hidden * hidden + 2 * hidden * 512) + 2 * tokens * tokens * hidden);
    let tamt = 2 * (2 * hidden * 256 + 256 * 256 + 256 * embed + 256 * 256 + 256 * 9);
    let decoder = 5 * hidden * 512 + 512 * (22 * 6 + 3);
    let want = embeddings + grus + encoder + tamt + decoder;
    assert_eq!(want, 13_333_312);
    assert_eq!(model().multiply_adds_per_frame(), want);
    assert_eq!(model().to_bf16().multiply_adds_per_frame(), want);
}

/// The products `nemo bench` holds one by one against the roofline are the whole frame: their
/// bytes and multiply-adds add up to the model's, f32 and bf16, and they are in the order a
/// frame runs them (the embeddings' small products first, the decoder's 512 × 1280 last).
#[test]
fn a_frames_products_add_up_to_the_frame() {
    for m in [model(), model().to_bf16()] {
        let products = m.products_per_frame();
        assert_eq!(products.iter().map(|p| p.multiply_adds).sum::<usize>(), m.multiply_adds_per_frame());
        assert_eq!(products.iter().map(|p| p.weight_bytes).sum::<usize>(), m.weight_bytes());
        let first = products.first().map(|p| p.multiply_adds);
        let last = products.last().map(|p| p.multiply_adds);
        assert_eq!((first, last), (Some(6 * 32), Some(512 * (22 * 6 + 3))));
    }
}

/// Every product of a frame belongs to one phase of `nemo_core::phases`, in the numbers the
/// architecture gives: 20 embedding MLPs, 10 GRU gate products, per encoder layer one in- and
/// one out-projection, the scores, two feed-forward products and the norms, 5 products per
/// hand's TAMT and the decoder's 2; the GRU update has none.
#[test]
fn every_product_has_its_phase() {
    use nemo_core::phases::Phase;
    let products = model().products_by_phase();
    let count = |phase| products.iter().filter(|(p, _)| *p == phase).count();
    let want = [
        (Phase::Embedding, 20),
        (Phase::GruGates, 10),
        (Phase::GruUpdate, 0),
        (Phase::InProjection, 4),
        (Phase::Attention, 4),
        (Phase::OutProjection, 4),
        (Phase::Norms, 4),
        (Phase::FeedForward, 8),
        (Phase::Tamt, 10),
        (Phase::Decoder, 2),
    ];
    for (phase, n) in want {
        assert_eq!(count(phase), n, "{phase}");
    }
    assert_eq!(want.map(|(p, _)| p), Phase::ALL);
    let costs: Vec<_> = products.iter().map(|(_, c)| *c).collect();
    assert_eq!(costs, model().products_per_frame());
}

/// A recorded frame spends time in every phase — one avatar on one and two threads, three
/// avatars on a pool — no more than the record's own wall time, and gives the same bits as a
/// frame not recorded.
#[test]
fn a_recorded_frame_times_every_phase_and_keeps_its_bits() {
    use nemo_core::model::SessionBatch;
    use nemo_core::phases::{Phase, record};
    let m = model();
    let features: [f32; 90] = std::array::from_fn(|i| (i as f32 * 0.37).sin() * 0.5);
    let observed = [true, false];
    for (threads, streams) in [(1, 1), (2, 1), (2, 3)] {
        let mut plain = SessionBatch::new(&m, streams);
        let mut timed = SessionBatch::new(&m, streams);
        plain.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
        timed.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
        let xs = vec![features; streams];
        let os = vec![observed; streams];
        for frame in 0..3 {
            let want: Vec<u32> = plain
                .step_features(&xs, &os)
                .unwrap_or_else(|e| panic!("{e}"))
                .iter()
                .flat_map(|o| o.pose.map(f32::to_bits))
                .collect();
            let t = std::time::Instant::now();
            let (got, times) = record(|| {
                timed
                    .step_features(&xs, &os)
                    .map(|out| out.iter().flat_map(|o| o.pose.map(f32::to_bits)).collect::<Vec<u32>>())
            });
            let wall = t.elapsed().as_secs_f64();
            assert_eq!(
                got.unwrap_or_else(|e| panic!("{e}")),
                want,
                "{threads} threads, {streams} streams, frame {frame}"
            );
            for phase in Phase::ALL {
                assert!(times.seconds(phase) > 0.0, "{phase}: {times:?} ({threads} threads, {streams} streams)");
            }
            assert!(times.total_seconds() <= wall, "{times:?} in {wall} s");
        }
    }
}

/// The session's re-entry easing on the hand-tracking demo: a raw session (easing 0) and an
/// eased one see the same frames; they differ only on the first `REENTRY_EASING_FRAMES` frames
/// after a hand comes back into view (the network's state is the same in both), where the
/// eased arm moves less on the return frame than the network's own: it goes 1/6 of the way to
/// the network's arm then (with the truth's own motion on top, so not 1/6 of the jump; 5.35
/// against 8.55 cm on this demo's one return), and at least a quarter less must show.
#[test]
fn reentry_easing_changes_only_the_frames_after_a_return_and_shrinks_the_jump() {
    use nemo_core::model::REENTRY_EASING_FRAMES;
    let m = model();
    let log = demo("walk-ht.nemolog");
    let mut raw = Session::new(&m);
    raw.set_shown_body(nemo_core::model::ShownBody::NETWORK);
    // The easing alone (smoothing has a test of its own below).
    let mut eased = Session::new(&m);
    eased.set_output_smoothing(nemo_core::model::OutputSmoothing::OFF);
    // A batch eases each stream as its own session does.
    let mut batch = nemo_core::model::SessionBatch::new(&m, 2);
    batch.set_output_smoothing(nemo_core::model::OutputSmoothing::OFF);
    let seen = |f: &HmdFrame| [f.left_hand.is_some(), f.right_hand.is_some()];
    let arms = [
        [joint::LEFT_SHOULDER, joint::LEFT_ELBOW, joint::LEFT_WRIST],
        [joint::RIGHT_SHOULDER, joint::RIGHT_ELBOW, joint::RIGHT_WRIST],
    ];
    let (mut seen_for, mut returns, mut eased_frames) = ([u32::MAX; 2], 0, 0);
    let (mut raw_jump_m, mut eased_jump_m) = (0.0f32, 0.0f32);
    let (mut raw_prev, mut eased_prev) = (*raw.pose(), *eased.pose());
    for (k, frame) in log.frames.iter().enumerate() {
        let (r, e) = (*raw.step(&frame.hmd), *eased.step(&frame.hmd));
        let bodies = batch.step(&[frame.hmd, frame.hmd]).unwrap_or_else(|err| panic!("{err}"));
        assert!(bodies[0] == e && bodies[1] == e, "frame {k}: the batch's body is not the eased session's");
        let mut easing_now = false;
        for (hand, now) in seen(&frame.hmd).into_iter().enumerate() {
            seen_for[hand] = if now { seen_for[hand].saturating_add(1) } else { 0 };
            easing_now |= (1..=REENTRY_EASING_FRAMES).contains(&seen_for[hand]);
            if seen_for[hand] == 1 && k > 0 {
                returns += 1;
                let moved = |a: &BodyPose, b: &BodyPose| {
                    arms[hand].iter().map(|&j| (a.joints_m[j] - b.joints_m[j]).length()).fold(0.0f32, f32::max)
                };
                raw_jump_m += moved(&r, &raw_prev);
                eased_jump_m += moved(&e, &eased_prev);
            }
        }
        if easing_now {
            eased_frames += usize::from(e != r);
        } else {
            assert_eq!(e, r, "frame {k}: no hand is returning, yet the eased body is not the network's");
        }
        (raw_prev, eased_prev) = (r, e);
    }
    assert!(returns > 0, "the demo has no hand coming back into view");
    assert!(eased_frames > 0, "nothing was eased over {returns} returns");
    assert!(
        eased_jump_m < 0.75 * raw_jump_m,
        "mean jump on a return: eased {:.2} cm, network {:.2} cm over {returns} returns",
        100.0 * eased_jump_m / returns as f32,
        100.0 * raw_jump_m / returns as f32
    );
}

/// A session smooths the network's body and nothing else: on the HT demo its every body is the
/// network's own bodies passed through `ShownBody::default()` outside the session (so the
/// network's state never sees the smoothing), a batch gives each stream the same bits, and the
/// joints' mean third difference (what the jitter metric averages) is smaller than the
/// network's by at least a tenth.
#[test]
fn output_smoothing_filters_the_shown_body_only_and_lowers_the_jerk() {
    use nemo_core::model::{SessionBatch, ShownBody};
    let m = model();
    let log = demo("walk-ht.nemolog");
    let mut raw = Session::new(&m);
    raw.set_shown_body(ShownBody::NETWORK);
    let mut shown = Session::new(&m);
    let mut batch = SessionBatch::new(&m, 2);
    let mut outside = ShownBody::default();
    let (mut raw_bodies, mut shown_bodies) = (Vec::new(), Vec::new());
    let mut previous = *shown.pose();
    for (k, frame) in log.frames.iter().enumerate() {
        let (r, s) = (*raw.step(&frame.hmd), *shown.step(&frame.hmd));
        let observed = [frame.hmd.left_hand.is_some(), frame.hmd.right_hand.is_some()];
        let want = outside.apply(observed, &previous, r, raw.skeleton());
        assert_eq!(s, want, "frame {k}: the session's body is not its network's, smoothed and eased");
        let bodies = batch.step(&[frame.hmd, frame.hmd]).unwrap_or_else(|err| panic!("{err}"));
        assert!(bodies[0] == s && bodies[1] == s, "frame {k}: the batch's body is not the session's");
        previous = s;
        raw_bodies.push(r);
        shown_bodies.push(s);
    }
    let jerk = |bodies: &[BodyPose]| {
        let mut sum = 0.0f64;
        for t in 3..bodies.len() {
            for j in 0..bodies[t].joints_m.len() {
                let p = |k: usize| bodies[k].joints_m[j].as_dvec3();
                sum += (p(t) - 3.0 * p(t - 1) + 3.0 * p(t - 2) - p(t - 3)).length();
            }
        }
        sum
    };
    let (raw_jerk, shown_jerk) = (jerk(&raw_bodies), jerk(&shown_bodies));
    assert!(shown_jerk < 0.9 * raw_jerk, "mean third difference: shown {shown_jerk:.4}, network {raw_jerk:.4}");
}
