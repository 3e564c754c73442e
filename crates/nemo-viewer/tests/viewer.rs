//! End-to-end tests of the viewer: the offscreen screenshot shows the avatar where the camera
//! should see it; a log sent over loopback UDP reaches the session at 60 Hz; the UI (egui_kittest,
//! no window) plays, hides hand targets under HT, and scrubs.
//!
//! The screenshot test needs a wgpu adapter; Mesa's software adapters serve (scripts/setup.sh
//! installs them). With none it fails, saying so; `NEMO_VIEWER_NO_GPU=1` skips it explicitly.
#![cfg(feature = "app")]

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::Vec3;
use nemo_avatar::avatar::Avatar;
use nemo_avatar::live::LiveReceiver;
use nemo_core::log::{TrackingLog, log_to_string, read_log, resample};
use nemo_core::visibility::Scenario;
use nemo_viewer::app::ViewerState;
use nemo_viewer::engine::load_model;
use nemo_viewer::headless::Headless;
use nemo_viewer::render::offscreen::OffscreenTarget;

fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(relative)
}

#[test]
fn screenshot_shows_the_avatar_inside_its_projected_box_and_nothing_far_outside() {
    if std::env::var_os("NEMO_VIEWER_NO_GPU").is_some_and(|v| v == "1") {
        eprintln!("NEMO_VIEWER_NO_GPU=1: screenshot test skipped on purpose");
        return;
    }
    let mut h = match Headless::new(&repo("weights/nemo.pt"), &repo("demo/walk-mc.nemolog"), None) {
        Ok(h) => h,
        Err(e) => panic!("{e:#}\n(set NEMO_VIEWER_NO_GPU=1 to skip this test on a machine with no adapter at all)"),
    };
    let (width, height) = (320u32, 180u32);
    let target = OffscreenTarget::new(&h.gpu.device, width, height).unwrap_or_else(|e| panic!("{e:#}"));
    h.player.seek(150);
    // Only the avatar differs between the two images: overlays off in both.
    h.toggles.ground_truth = false;
    h.toggles.frustum = false;
    h.toggles.hand_targets = false;
    h.toggles.forecasts = false;
    let with = h.render(&target, true).unwrap_or_else(|e| panic!("{e:#}")).unwrap_or_default();
    h.toggles.avatar = false;
    let without = h.render(&target, true).unwrap_or_else(|e| panic!("{e:#}")).unwrap_or_default();
    assert_eq!(with.len(), (width * height * 4) as usize);

    // The body's box on screen: its joints projected, padded by the flesh around them.
    let Some(current) = h.player.current().copied() else { panic!("no frame") };
    let clip_from_world = h.camera.clip_from_world(width as f32 / height as f32);
    let (mut lo, mut hi) = (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY));
    for p in current.output.body.joints_m.iter().chain([&(current.output.body.joints_m[15] + Vec3::Y * 0.2)]) {
        let c = clip_from_world * p.extend(1.0);
        let ndc = c.truncate() / c.w;
        let px = glam::Vec2::new((ndc.x + 1.0) * 0.5 * width as f32, (1.0 - ndc.y) * 0.5 * height as f32);
        lo = lo.min(px);
        hi = hi.max(px);
    }
    assert!(lo.x > 0.0 && lo.y > 0.0 && hi.x < width as f32 && hi.y < height as f32, "body off screen: {lo} {hi}");
    let differs = |x: usize, y: usize| {
        let i = (y * width as usize + x) * 4;
        with[i..i + 3] != without[i..i + 3]
    };
    let margin = 0.25 * (hi.y - lo.y);
    let (mut inside, mut inside_diff, mut far, mut far_diff) = (0, 0, 0, 0);
    for y in 0..height as usize {
        for x in 0..width as usize {
            let p = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            if p.cmpge(lo).all() && p.cmple(hi).all() {
                inside += 1;
                inside_diff += usize::from(differs(x, y));
            } else if p.x < lo.x - margin || p.x > hi.x + margin || p.y < lo.y - margin || p.y > hi.y + margin {
                far += 1;
                far_diff += usize::from(differs(x, y));
            }
        }
    }
    let inside_fraction = inside_diff as f64 / inside.max(1) as f64;
    assert!(inside_fraction > 0.15, "only {inside_diff} of {inside} pixels in the body's box show the avatar");
    assert!(far > 1000 && far_diff == 0, "{far_diff} of {far} pixels far outside the body's box changed");
}

/// A demo log re-timed to 90 Hz with jitter, sent over loopback with garbage and a repeat.
#[test]
fn a_log_sent_over_loopback_reaches_the_session_at_60_hz() {
    let log = read_log(&repo("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let mut frames = log.frames.clone();
    frames.truncate(240);
    let mut t = 0.0;
    for (k, f) in frames.iter_mut().enumerate() {
        f.time_s = t;
        f.ground_truth = None;
        t += (1.0 / 90.0) * (1.0 + 0.2 * ((k as f64) * 0.9).sin());
    }
    let retimed = TrackingLog { header: log.header.clone(), frames };
    let text = log_to_string(&retimed);
    let lines: Vec<&str> = text.lines().skip(1).collect();

    let mut receiver =
        LiveReceiver::bind("127.0.0.1:0".parse().unwrap_or_else(|e| panic!("{e}"))).unwrap_or_else(|e| panic!("{e}"));
    let to = receiver.local_addr().unwrap_or_else(|e| panic!("{e}"));
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    let mut received = Vec::new();
    let mut send = |payload: &[u8], received: &mut Vec<_>| {
        sender.send_to(payload, to).unwrap_or_else(|e| panic!("{e}"));
        // Drain as we go so the socket buffer never overflows.
        received.extend(receiver.poll());
    };
    for (k, line) in lines.iter().enumerate() {
        send(line.as_bytes(), &mut received);
        if k == 50 {
            send(b"{not json", &mut received);
            send(&[0xff, 0xfe, 0x00], &mut received);
            send(lines[40].as_bytes(), &mut received); // late and repeated
        }
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    let expected = (retimed.duration_s() * 60.0 + 1e-9).floor() as usize + 1;
    while received.len() < expected && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
        received.extend(receiver.poll());
    }
    let stats = receiver.stats.clone();
    assert_eq!(stats.packets, lines.len() as u64 + 3, "{stats:?}");
    assert_eq!((stats.malformed, stats.out_of_order), (2, 1), "{stats:?}");
    assert_eq!(received.len(), expected, "{stats:?}");
    // What the session received equals the offline resampling of the same log.
    let offline = resample(&retimed, 60.0).unwrap_or_else(|e| panic!("{e}"));
    for (a, b) in received.iter().zip(&offline.frames) {
        assert!((a.time_s - b.time_s).abs() < 1e-6);
        assert!(a.hmd.head.position_m.distance(b.hmd.head.position_m) < 1e-4);
    }
    // And a session steps them into bodies.
    let model = load_model(&repo("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e:#}"));
    let mut session = nemo_core::model::Session::new(model);
    let body = received.iter().map(|f| *session.step(&f.hmd)).last();
    assert!(body.is_some_and(|b| b.joints_m.iter().all(|p| p.is_finite())));
}

fn viewer() -> ViewerState {
    let model = load_model(&repo("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e:#}"));
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let mut state = ViewerState::new(model, avatar).unwrap_or_else(|e| panic!("{e:#}"));
    state.open_log(&repo("demo/walk-mc.nemolog")).unwrap_or_else(|e| panic!("{e:#}"));
    state
}

fn harness(state: ViewerState) -> egui_kittest::Harness<'static, ViewerState> {
    egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(1280.0, 800.0))
        .build_ui_state(|ui, state: &mut ViewerState| state.ui(ui), state)
}

use eframe::egui;
use egui_kittest::kittest::Queryable;

#[test]
fn ui_clicking_play_advances_the_frame() {
    let mut h = harness(viewer());
    h.run();
    let before = h.state().player.as_ref().map(|p| p.index()).unwrap_or(usize::MAX);
    h.get_by_label("Play").click();
    for _ in 0..30 {
        h.step();
    }
    let after = h.state().player.as_ref().map(|p| p.index()).unwrap_or(0);
    assert!(h.state().playing, "play did not start");
    assert!(after > before, "frame {before} → {after}");
}

#[test]
fn ui_toggling_ht_hides_a_hand_target() {
    let mut h = harness(viewer());
    // A frame where the MC log has both hands and the HT field of view loses one.
    let index = {
        let Some(p) = h.state_mut().player.as_mut() else { panic!("no player") };
        p.seek(300);
        p.index()
    };
    h.run();
    let seen = |h: &egui_kittest::Harness<'_, ViewerState>| h.state().hand_targets().map(|t| t.is_some_and(|t| t.seen));
    assert_eq!(seen(&h), [true, true], "MC: both hands tracked at frame {index}");
    h.get_by_label("HT").click();
    h.run();
    let settings = h.state().player.as_ref().map(|p| p.settings().scenario);
    assert_eq!(settings, Some(Scenario::Ht));
    assert!(seen(&h).contains(&false), "HT: a hand outside the headset's view must be dimmed: {:?}", seen(&h));
}

#[test]
fn ui_scrubbing_changes_the_pose() {
    let mut h = harness(viewer());
    h.run();
    let pose = |h: &egui_kittest::Harness<'_, ViewerState>| h.state().player.as_ref().and_then(|p| p.body().copied());
    let before = pose(&h);
    // The timeline slider takes keys once focused, as a scrub by keyboard.
    let slider = h.get_by_role_and_label(egui::accesskit::Role::Slider, "frame");
    slider.focus();
    h.run();
    for _ in 0..20 {
        h.key_press(egui::Key::ArrowRight);
        h.run();
    }
    let after = pose(&h);
    let index = h.state().player.as_ref().map(|p| p.index()).unwrap_or(0);
    assert!(index > 0, "the slider did not move");
    let moved = match (before, after) {
        (Some(a), Some(b)) => a.joints_m.iter().zip(&b.joints_m).map(|(x, y)| x.distance(*y)).fold(0.0, f32::max),
        _ => 0.0,
    };
    assert!(moved > 0.01, "scrubbing to frame {index} moved no joint ({moved} m)");
}

#[test]
fn ui_browse_opens_a_dialog_and_an_avatar_file_replaces_the_avatar() {
    // egui_file's path fields carry no accessible names; the viewer's own widgets are checked
    // by the other UI tests.
    let mut h = egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(1280.0, 800.0))
        .with_accessibility_check(false)
        .build_ui_state(|ui, state: &mut ViewerState| state.ui(ui), viewer());
    h.run();
    h.get_by_label("Browse…").click();
    h.run();
    assert!(matches!(h.state().file_dialog, Some((nemo_viewer::app::Choosing::Log, _))), "no log dialog");
    assert!(h.query_by_label_contains("Open a tracking log (.nemolog)").is_some(), "the dialog's window is not shown");
    h.key_press(egui::Key::Escape);
    h.run();
    h.run();
    assert!(h.state().file_dialog.is_none(), "Escape did not close the dialog");

    // A dropped .glb is an avatar, not a log: written here from the mannequin at 1.2× size.
    let dir = std::env::temp_dir().join(format!("nemo-viewer-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let file = dir.join("big-mannequin.glb");
    let skeleton = nemo_core::skeleton::Skeleton::neutral().scaled(1.2);
    std::fs::write(&file, nemo_avatar::mannequin::mannequin_glb(&skeleton)).unwrap_or_else(|e| panic!("{e}"));
    let before = h.state().avatar.bounds_m().1.y;
    h.state_mut().open_file(&file).unwrap_or_else(|e| panic!("{e:#}"));
    h.run();
    let after = h.state().avatar.bounds_m().1.y;
    assert!(h.state().avatar_changed, "the window was not told to rebuild the meshes");
    assert!((after / before - 1.2).abs() < 0.01, "avatar height {before} → {after} m");
    assert!(h.state().status.contains("big-mannequin.glb"), "{}", h.state().status);
    // A log still opens as a log, and a broken avatar is an error on the status line.
    let broken = dir.join("broken.glb");
    std::fs::write(&broken, b"glTF\x02\0\0\0nope").unwrap_or_else(|e| panic!("{e}"));
    assert!(h.state_mut().open_file(&broken).is_err());
    assert!(h.state().status.contains("broken.glb"), "{}", h.state().status);
    assert!((h.state().avatar.bounds_m().1.y - after).abs() < 1e-6, "a failed load must keep the avatar");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Export… with the loaded log and settings: a glTF the avatar loader re-reads with one
/// animation over every frame, and a BVH nemo's reader re-reads with every frame; the player
/// stays where it was.
#[test]
fn export_writes_the_loaded_log_as_gltf_and_bvh_with_the_current_settings() {
    let model = load_model(&repo("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"));
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let mut state = ViewerState::new(model, avatar).unwrap_or_else(|e| panic!("{e}"));
    state.open_log(&repo("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let frames = state.player.as_ref().map(|p| p.len()).unwrap_or_default();
    if let Some(p) = state.player.as_mut() {
        p.seek(100);
    }
    let dir = std::env::temp_dir().join(format!("nemo-viewer-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let glb = dir.join("walk.glb");
    state.export(&glb).unwrap_or_else(|e| panic!("{e}"));
    assert!(state.status.contains(&format!("exported {frames} frames")), "{}", state.status);
    assert_eq!(state.player.as_ref().map(|p| p.index()), Some(100), "export moved the player");
    let bytes = std::fs::read(&glb).unwrap_or_else(|e| panic!("{e}"));
    Avatar::from_bytes(&bytes, &glb).unwrap_or_else(|e| panic!("{e}"));
    let doc = gltf::Gltf::from_slice(&bytes).unwrap_or_else(|e| panic!("{e}"));
    let anim = doc.animations().next().unwrap_or_else(|| panic!("no animation"));
    assert_eq!(anim.name(), Some("walk-ht"));
    assert!(anim.samplers().all(|s| s.input().count() == frames));
    let bvh = dir.join("walk.bvh");
    state.export(&bvh).unwrap_or_else(|e| panic!("{e}"));
    let read = nemo_core::bvh::read_bvh(&bvh).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(read.frame_count(), frames);
    let bad = state.export(&dir.join("walk.fbx")).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(bad.contains("walk.fbx") && bad.contains(".bvh"), "{bad}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// "Send OSC": while the log plays, each step sends a bundle with the chosen trackers and the
/// head; a bad target is an error on the status line and sends nothing.
#[test]
fn send_osc_streams_the_played_frames_as_vrchat_trackers() {
    let model = load_model(&repo("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"));
    let avatar = Avatar::mannequin().unwrap_or_else(|e| panic!("{e}"));
    let mut state = ViewerState::new(model, avatar).unwrap_or_else(|e| panic!("{e}"));
    state.open_log(&repo("demo/walk-mc.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    state.osc_target = "not an address".into();
    assert!(state.set_osc(true).is_err() && state.status.contains("OSC target"), "{}", state.status);
    let receiver = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    receiver.set_read_timeout(Some(Duration::from_secs(2))).unwrap_or_else(|e| panic!("{e}"));
    state.osc_target = receiver.local_addr().map(|a| a.to_string()).unwrap_or_default();
    state.osc_trackers = "hip,feet,knees".into();
    state.set_osc(true).unwrap_or_else(|e| panic!("{e}"));
    state.playing = true;
    for _ in 0..10 {
        state.advance(1.0 / 60.0);
    }
    let mut buf = [0u8; 4096];
    let (n, _) = receiver.recv_from(&mut buf).unwrap_or_else(|e| panic!("no bundle: {e}"));
    let (_, packet) = rosc::decoder::decode_udp(&buf[..n]).unwrap_or_else(|e| panic!("{e}"));
    let rosc::OscPacket::Bundle(bundle) = packet else { panic!("not a bundle") };
    let addrs: Vec<String> = bundle
        .content
        .iter()
        .filter_map(|p| if let rosc::OscPacket::Message(m) = p { Some(m.addr.clone()) } else { None })
        .collect();
    assert_eq!(addrs.len(), 2 * 5 + 2, "{addrs:?}");
    for want in ["/tracking/trackers/1/position", "/tracking/trackers/6/rotation", "/tracking/trackers/head/rotation"] {
        assert!(addrs.iter().any(|a| a == want), "{want} missing from {addrs:?}");
    }
    assert!(state.osc.as_ref().is_some_and(|o| o.sent >= 9), "{:?}", state.osc.as_ref().map(|o| o.sent));
}
