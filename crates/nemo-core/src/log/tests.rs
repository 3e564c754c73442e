//! `.nemolog` reading, writing and resampling; one test per malformed case.

use glam::{Quat, Vec3};

use super::*;
use crate::motion::{Motion, Pose};
use crate::skeleton::Skeleton;
use crate::visibility::{Frustum, Scenario};

/// A smooth synthetic motion sampled at `fps` (or at the given times).
fn pose_at(t: f64) -> Pose {
    let skeleton = Skeleton::neutral();
    let mut p = Pose::rest(&skeleton);
    let t = t as f32;
    for (j, q) in p.local_rotations.iter_mut().enumerate() {
        *q = Quat::from_euler(
            glam::EulerRot::ZXY,
            0.3 * (t * 1.3 + j as f32).sin(),
            0.2 * (t * 0.7 + j as f32).cos(),
            0.25 * (t * 0.9).sin(),
        );
    }
    p.root_m = Vec3::new(0.4 * t, 0.9 + 0.02 * (3.0 * t).sin(), 0.1 * t);
    p
}

fn log_at_times(times: &[f64], scenario: Scenario) -> TrackingLog {
    let skeleton = Skeleton::neutral();
    let motion = Motion { fps: 60.0, poses: times.iter().map(|t| pose_at(*t)).collect() };
    let mut log = log_from_motion(&motion, &skeleton, &Frustum::default(), scenario, "synthetic");
    for (f, t) in log.frames.iter_mut().zip(times) {
        f.time_s = *t;
    }
    log
}

fn valid_text() -> String {
    log_to_string(&log_at_times(&[0.0, 0.1, 0.2, 0.3], Scenario::Mc))
}

fn with_line(text: &str, n: usize, f: impl Fn(&str) -> String) -> String {
    text.lines().enumerate().map(|(i, l)| if i + 1 == n { f(l) } else { l.to_string() } + "\n").collect()
}

fn err(text: &str) -> LogError {
    match parse_log(text, "demo.nemolog") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => {
            assert!(e.to_string().starts_with(&format!("demo.nemolog:{}: ", e.line)), "{e}");
            e
        }
    }
}

#[test]
fn write_then_read_gives_the_same_frames() {
    let log = log_at_times(&[0.0, 1.0 / 60.0, 2.0 / 60.0], Scenario::Ht);
    let back = parse_log(&log_to_string(&log), "x").expect("valid");
    assert_eq!(back.header, log.header);
    assert_eq!(back.frames.len(), 3);
    for (a, b) in log.frames.iter().zip(&back.frames) {
        assert!((a.time_s - b.time_s).abs() < 1e-9, "timestamps are written to the nanosecond");
        assert!(a.hmd.head.rotation.dot(b.hmd.head.rotation).abs() > 1.0 - 1e-6);
        assert!(a.hmd.head.position_m.abs_diff_eq(b.hmd.head.position_m, 1e-6));
        assert_eq!(a.hmd.left_hand.is_some(), b.hmd.left_hand.is_some());
        let (ga, gb) = (a.ground_truth.expect("gt"), b.ground_truth.expect("gt"));
        for (qa, qb) in ga.local_rotations.iter().zip(&gb.local_rotations) {
            assert!(qa.dot(*qb).abs() > 1.0 - 1e-6);
        }
    }
    assert!(back.has_ground_truth());
}

#[test]
fn resampling_from_72_90_and_120_hz_lands_on_the_60_hz_poses() {
    for rate in [72.0, 90.0, 120.0] {
        let times: Vec<f64> = (0..=(2.0 * rate) as usize).map(|k| k as f64 / rate).collect();
        let r = resample(&log_at_times(&times, Scenario::Mc), 60.0).expect("a valid rate");
        assert_eq!(r.frames.len(), 121, "{rate} Hz");
        check_against_truth(&r, rate);
    }
}

#[test]
fn resampling_jittered_timestamps() {
    // 90 Hz with ±3 ms of jitter, deterministic.
    let times: Vec<f64> = (0..180).map(|k| k as f64 / 90.0 + 0.003 * ((k * 7919 % 13) as f64 / 6.0 - 1.0)).collect();
    let r = resample(&log_at_times(&times, Scenario::Mc), 60.0).expect("a valid rate");
    assert!((r.frames[1].time_s - r.frames[0].time_s - 1.0 / 60.0).abs() < 1e-12);
    check_against_truth(&r, 90.0);
}

fn check_against_truth(r: &TrackingLog, rate: f64) {
    let skeleton = Skeleton::neutral();
    for f in &r.frames {
        let want = crate::headset::hmd_frame_from_body(&pose_at(f.time_s).world(&skeleton));
        // Linear interpolation of a smooth motion sampled at `rate`: error ~ (dt)^2.
        let tol = 0.5 / (rate * rate) as f32 + 1e-5;
        assert!(f.hmd.head.position_m.distance(want.head.position_m) < tol, "t = {} at {rate} Hz", f.time_s);
        let hand = f.hmd.left_hand.expect("MC: tracked");
        assert!(hand.position_m.distance(want.left_hand.map_or(Vec3::ZERO, |h| h.position_m)) < 4.0 * tol);
    }
}

#[test]
fn a_hand_missing_on_either_side_stays_missing_after_resampling() {
    let mut log = log_at_times(&[0.0, 0.05, 0.1], Scenario::Mc);
    log.frames[1].hmd.left_hand = None;
    let r = resample(&log, 60.0).expect("a valid rate");
    assert!(r.frames.iter().filter(|f| f.time_s > 0.0 && f.time_s < 0.1).all(|f| f.hmd.left_hand.is_none()));
    assert!(r.frames[0].hmd.left_hand.is_none(), "frame 0 interpolates toward a frame without the hand");
}

#[test]
fn malformed_json() {
    let e = err(&with_line(&valid_text(), 3, |l| l[..l.len() / 2].to_string()));
    assert_eq!(e.line, 3);
}

#[test]
fn nan_is_refused() {
    let e = err(&with_line(&valid_text(), 2, |l| l.replacen("\"t\":0.0", "\"t\":NaN", 1)));
    assert_eq!(e.line, 2);
    assert!(e.message.contains("NaN"), "{e}");
}

#[test]
fn infinite_number_is_refused() {
    let text = with_line(&valid_text(), 3, |l| {
        let start = l.find("\"p\":[").map_or(0, |i| i + 5);
        let end = start + l[start..].find(',').unwrap_or(0);
        format!("{}1e999{}", &l[..start], &l[end..])
    });
    let e = err(&text);
    assert_eq!(e.line, 3);
    assert!(e.message.contains("out of range"), "{e}");
}

#[test]
fn zero_quaternion() {
    let text = with_line(&valid_text(), 2, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        v["head"]["q"] = serde_json::json!([0.0, 0.0, 0.0, 0.0]);
        v.to_string()
    });
    let e = err(&text);
    assert_eq!((e.line, e.field.as_deref()), (2, Some("head.q")));
    assert!(e.message.contains("not a unit quaternion"), "{e}");
}

#[test]
fn non_unit_quaternion() {
    let text = with_line(&valid_text(), 4, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        v["right"]["q"] = serde_json::json!([0.0, 0.0, 0.0, 1.5]);
        v.to_string()
    });
    let e = err(&text);
    assert_eq!((e.line, e.field.as_deref()), (4, Some("right.q")));
}

#[test]
fn time_going_backwards() {
    let text = with_line(&valid_text(), 4, |l| l.replacen("\"t\":0.2", "\"t\":0.05", 1));
    let e = err(&text);
    assert_eq!((e.line, e.field.as_deref()), (4, Some("t")));
    assert!(e.message.contains("backwards"), "{e}");
}

#[test]
fn missing_field() {
    let text = with_line(&valid_text(), 3, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.remove("head");
        }
        v.to_string()
    });
    let e = err(&text);
    assert_eq!(e.line, 3);
    assert!(e.message.contains("missing field `head`"), "{e}");
}

#[test]
fn wrong_type_names_the_field() {
    let text = with_line(&valid_text(), 3, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        v["left"]["p"] = serde_json::json!("here");
        v.to_string()
    });
    let e = err(&text);
    assert_eq!((e.line, e.field.as_deref()), (3, Some("left.p")));
}

#[test]
fn unknown_field() {
    let e = err(&with_line(&valid_text(), 2, |l| l.replacen("\"left\"", "\"lft\"", 1)));
    assert_eq!(e.line, 2);
    assert!(e.message.contains("unknown field `lft`"), "{e}");
}

#[test]
fn empty_file() {
    let e = err("");
    assert_eq!(e.line, 1);
    assert!(e.message.contains("empty file"));
    let e = err("\n\n");
    assert!(e.message.contains("empty file"));
}

#[test]
fn header_only() {
    let text: String = valid_text().lines().take(1).map(|l| l.to_string() + "\n").collect();
    let e = err(&text);
    assert_eq!(e.line, 1);
    assert!(e.message.contains("no frames"));
}

#[test]
fn wrong_format_and_version() {
    let e = err(&with_line(&valid_text(), 1, |l| l.replacen("\"nemolog\"", "\"otherlog\"", 1)));
    assert_eq!((e.line, e.field.as_deref()), (1, Some("format")));
    let e = err(&with_line(&valid_text(), 1, |l| l.replacen("\"version\":1", "\"version\":7", 1)));
    assert_eq!((e.line, e.field.as_deref()), (1, Some("version")));
}

#[test]
fn truncated_last_line() {
    let text = valid_text();
    let cut = &text[..text.len() - 40];
    let e = err(cut);
    assert_eq!(e.line, 5);
    assert!(e.message.contains("truncated last line"), "{e}");
}

#[test]
fn ground_truth_with_the_wrong_joint_count() {
    let text = with_line(&valid_text(), 2, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        if let Some(r) = v["gt"]["rotations"].as_array_mut() {
            r.pop();
        }
        v.to_string()
    });
    let e = err(&text);
    assert_eq!((e.line, e.field.as_deref()), (2, Some("gt.rotations")));
    assert!(e.message.contains("expected 22"), "{e}");
}

#[test]
fn unreadable_file() {
    let e = read_log(std::path::Path::new("/nonexistent/x.nemolog")).expect_err("missing");
    assert!(e.to_string().starts_with("/nonexistent/x.nemolog:0: cannot read file"), "{e}");
}

// What real writers produce, accepted.

#[test]
fn a_byte_order_mark_crlf_and_trailing_blank_lines_are_accepted() {
    let plain = parse_log(&valid_text(), "x").expect("valid");
    let windows = format!("\u{feff}{}\r\n\r\n\n", valid_text().replace('\n', "\r\n"));
    let back = parse_log(&windows, "x").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back, plain);
}

#[test]
fn quaternions_rounded_to_few_decimals_are_renormalised() {
    // Norm 1.005: what 2-3 decimals can leave; read as the unit quaternion it rounds.
    let text = with_line(&valid_text(), 3, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        v["head"]["q"] = serde_json::json!([0.0, 0.0, 0.0, 1.005]);
        v.to_string()
    });
    let log = parse_log(&text, "x").unwrap_or_else(|e| panic!("{e}"));
    assert!((log.frames[1].hmd.head.rotation.length() - 1.0).abs() < 1e-6);
    // Norm 1.02 is beyond rounding: refused, naming the tolerance.
    let text = with_line(&valid_text(), 3, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        v["head"]["q"] = serde_json::json!([0.0, 0.0, 0.0, 1.02]);
        v.to_string()
    });
    let e = err(&text);
    assert_eq!((e.line, e.field.as_deref()), (3, Some("head.q")));
    assert!(e.message.contains("0.01"), "{e}");
}

// Timestamps and bounded resampling.

#[test]
fn negative_and_absurd_times_are_refused() {
    for (t, line) in [("-0.5", 2), ("1e12", 2)] {
        let text = with_line(&valid_text(), line, |l| l.replacen("\"t\":0.0", &format!("\"t\":{t}"), 1));
        let e = err(&text);
        assert_eq!((e.line, e.field.as_deref()), (line, Some("t")), "{t}: {e}");
    }
}

#[test]
fn resampling_never_bridges_a_long_gap_so_its_output_is_bounded_by_its_input() {
    // Two takes a day apart: 0.3 s of frames each; without the bound this would be 5.2 M frames.
    let day = 86_400.0;
    let times = [0.0, 0.1, 0.2, 0.3, day, day + 0.1, day + 0.2, day + 0.3];
    let r = resample(&log_at_times(&times, Scenario::Mc), 60.0).expect("a valid rate");
    assert_eq!(r.frames.len(), 19 + 19, "0.3 s at 60 Hz is 19 frames, twice");
    assert!(r.frames[19].time_s >= day && r.frames[19].time_s < day + 1.0 / 60.0);
    // Grid times stay on t0 + k / 60 after the gap.
    let k = (r.frames[19].time_s - r.frames[0].time_s) * 60.0;
    assert!((k - k.round()).abs() < 1e-3, "{k}");
    // The worst case: every frame one gap apart over 1e9 s — one output frame per input frame
    // at most (a lone frame between gaps lies on the grid or is dropped), not 6e10.
    let times: Vec<f64> = (0..50).map(|k| k as f64 * 2e7).collect();
    let r = resample(&log_at_times(&times, Scenario::Mc), 60.0).expect("a valid rate");
    assert!(r.frames.len() <= times.len(), "{}", r.frames.len());
    // Within the interpolated gap: bridged as before.
    let r = resample(&log_at_times(&[0.0, 0.4], Scenario::Mc), 60.0).expect("a valid rate");
    assert_eq!(r.frames.len(), 25);
}

#[test]
fn resampling_refuses_rates_it_cannot_make() {
    let log = log_at_times(&[0.0, 0.1], Scenario::Mc);
    for rate in [0.0, -60.0, f64::NAN, f64::INFINITY, 1e9] {
        assert!(resample(&log, rate).is_err(), "{rate}");
    }
}

#[test]
fn resampling_skips_frames_a_log_built_in_memory_has_out_of_order() {
    let mut log = log_at_times(&[0.0, 0.1, 0.2, 0.3], Scenario::Mc);
    log.frames[2].time_s = 0.05;
    log.frames[1].time_s = f64::NAN;
    let r = resample(&log, 60.0).expect("a valid rate");
    assert_eq!(r.frames.len(), 19);
    assert!(r.frames.iter().all(|f| f.hmd.head.rotation.is_finite() && f.hmd.head.position_m.is_finite()));
}

#[test]
fn a_file_larger_than_the_bound_is_refused_before_it_is_read() {
    let path = std::env::temp_dir().join(format!("nemo-huge-{}.nemolog", std::process::id()));
    let file = std::fs::File::create(&path).expect("temp file");
    // Sparse: no disk space, no memory; the reader must refuse it from its length.
    file.set_len(MAX_LOG_BYTES + 1).expect("sparse length");
    let e = read_log(&path).expect_err("too big");
    let _ = std::fs::remove_file(&path);
    assert_eq!(e.line, 0);
    assert!(e.message.contains("more than the"), "{e}");
}

#[test]
fn text_that_is_not_utf8_names_its_line() {
    let path = std::env::temp_dir().join(format!("nemo-latin1-{}.nemolog", std::process::id()));
    let mut bytes = valid_text().into_bytes();
    let second_line = bytes.iter().position(|b| *b == b'\n').expect("lines") + 5;
    bytes[second_line] = 0xff;
    std::fs::write(&path, &bytes).expect("temp file");
    let e = read_log(&path).expect_err("not UTF-8");
    let _ = std::fs::remove_file(&path);
    assert_eq!(e.line, 2, "{e}");
}
