//! `DriverBatch`: several characters through one `SessionBatch` give each the bits it gets
//! alone (an `AvatarDriver`), at 60 Hz and through `push` at a rate that is not 60 Hz; avatars
//! short of input hold their last frame; bad indices are errors.

use std::path::{Path, PathBuf};

use nemo_avatar::avatar::Avatar;
use nemo_avatar::batch::{DriverBatch, PushError};
use nemo_avatar::driver::AvatarDriver;
use nemo_core::log::{read_log, resample};
use nemo_core::model::HmdNemo;
use nemo_fit::refine::FitMode;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn model() -> HmdNemo {
    HmdNemo::load(&root().join("weights/nemo.safetensors")).unwrap_or_else(|e| panic!("{e}"))
}

fn avatars() -> Vec<Avatar> {
    let path = root().join("../shared/assets/quaternius-human-male.glb");
    assert!(path.exists(), "no avatar at {}: put ../shared beside the checkout", path.display());
    vec![
        Avatar::mannequin().unwrap_or_else(|e| panic!("{e}")),
        Avatar::load(&path).unwrap_or_else(|e| panic!("{e}")),
        Avatar::mannequin().unwrap_or_else(|e| panic!("{e}")),
    ]
}

#[test]
fn each_avatar_of_a_batch_gets_the_bits_of_its_own_driver() {
    let model = model();
    let avatars = avatars();
    let ht = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let mc = read_log(&root().join("demo/walk-mc.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    // Different motion per avatar, so a mix-up of streams cannot pass.
    let logs = [&ht, &mc, &ht];
    let offsets = [0usize, 0, 40];
    let mut batch = DriverBatch::new(&model, &avatars, FitMode::Auto).unwrap_or_else(|e| panic!("{e}"));
    let mut alone: Vec<AvatarDriver<'_>> =
        avatars.iter().map(|a| AvatarDriver::new(&model, a, FitMode::Auto).unwrap_or_else(|e| panic!("{e}"))).collect();
    for k in 0..90 {
        let frames: Vec<_> = (0..3).map(|i| logs[i].frames[k + offsets[i]].hmd).collect();
        let poses = batch.step(&frames).unwrap_or_else(|e| panic!("{e}")).to_vec();
        for (i, driver) in alone.iter_mut().enumerate() {
            let own = driver.step(&frames[i]).clone();
            assert_eq!(poses[i], own, "avatar {i}, frame {k}: the batch's pose differs from its own driver's");
            assert_eq!(batch.body(i), Some(driver.body()), "avatar {i}, frame {k}: body");
        }
    }
    assert!(batch.timings().network_s > 0.0 && batch.timings().frames == 1);
    assert_eq!(batch.step(&[ht.frames[0].hmd]).err().map(|e| e.given), Some(1));
}

#[test]
fn push_resamples_each_avatar_like_its_own_driver_and_holds_an_avatar_that_is_short() {
    let model = model();
    let avatars = &avatars()[..2];
    let log = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let log90 = resample(&log, 90.0).unwrap_or_else(|e| panic!("{e}"));
    let mut batch = DriverBatch::new(&model, avatars, FitMode::Auto).unwrap_or_else(|e| panic!("{e}"));
    let mut alone = AvatarDriver::new(&model, &avatars[0], FitMode::Auto).unwrap_or_else(|e| panic!("{e}"));
    for f in log90.frames.iter().take(150) {
        for i in 0..2 {
            batch.push(i, f.time_s, f.hmd).unwrap_or_else(|e| panic!("{e}"));
        }
        let stepped = batch.advance();
        assert_eq!(stepped, alone.push(f.time_s, f.hmd).unwrap_or_else(|e| panic!("{e}")));
        assert_eq!(batch.pose(0), Some(alone.pose()), "at {} s", f.time_s);
    }
    assert_eq!((batch.held_frames(0), batch.held_frames(1)), (0, 0));
    // Avatar 1's input stops: avatar 0 goes on, avatar 1 holds its last frame.
    let held_body = *batch.body(1).unwrap_or_else(|| panic!("no body"));
    let mut stepped = 0;
    for f in log90.frames.iter().skip(150).take(30) {
        batch.push(0, f.time_s, f.hmd).unwrap_or_else(|e| panic!("{e}"));
        stepped += batch.advance();
    }
    assert!(stepped >= 19, "{stepped} frames stepped");
    assert_eq!(batch.held_frames(1), stepped as u64);
    assert_ne!(batch.body(1), Some(&held_body), "a held headset still moves the body on (the network runs)");
    assert!(matches!(batch.push(2, 100.0, log.frames[0].hmd), Err(PushError::NoAvatar { index: 2, avatars: 2 })));
    assert!(matches!(batch.push(0, 0.0, log.frames[0].hmd), Err(PushError::Rejected(_))));
}

#[test]
fn a_batch_waits_for_every_avatars_first_frame_and_refuses_a_bad_avatar() {
    let model = model();
    let avatars = &avatars()[..2];
    let log = read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let mut batch = DriverBatch::new(&model, avatars, FitMode::None).unwrap_or_else(|e| panic!("{e}"));
    let rest = batch.pose(0).cloned();
    for f in log.frames.iter().take(10) {
        batch.push(0, f.time_s, f.hmd).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(batch.advance(), 0, "avatar 1 has had no frame yet");
    }
    assert_eq!(batch.pose(0).cloned(), rest);
    batch.push(1, log.frames[9].time_s, log.frames[9].hmd).unwrap_or_else(|e| panic!("{e}"));
    assert!(batch.advance() >= 8, "avatar 0's queued frames step once avatar 1 has one");
    assert!(batch.set_user_height(5, nemo_core::model::UserHeight::Estimate).is_err());
}
