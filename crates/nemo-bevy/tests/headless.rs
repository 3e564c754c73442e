//! The plugin in a window-less app (MinimalPlugins + TransformPlugin): the mannequin and a CC0
//! character spawned as Bevy's glTF loader spawns them, 120 frames of the demo log, then
//! (a) every skin joint's `GlobalTransform` — what Bevy's own propagation made of the written
//! `Transform`s — equals the driver's world matrix within 0.1 mm, and (b) each avatar's body
//! has the bits of a plain `RefinedSession` on the same frames, every frame. A scene that is not
//! the avatar is refused with a logged reason and left alone.

mod common;

use bevy::prelude::*;
use common::{app, assert_same_bits, log, mannequin, model, quaternius, spawn_gltf_scene};
use nemo_bevy::{HeadsetInput, NemoAvatar, NemoAvatarState, NemoDrivers};
use nemo_core::model::UserHeight;
use nemo_fit::refine::{FitMode, RefinedSession};

const FRAMES: usize = 120;
const TOLERANCE_M: f32 = 1e-4;

#[test]
fn global_transforms_follow_the_driver_and_bodies_match_a_plain_refined_session() {
    let model = model();
    let walk = log("walk-ht.nemolog");
    let mut app = app(model, FitMode::Auto);
    let avatars = [mannequin(), quaternius()];
    let entities: Vec<Entity> = avatars
        .iter()
        .map(|(_, avatar, bytes)| {
            let world = app.world_mut();
            let e = world.spawn((NemoAvatar::new(avatar.clone()), Transform::default())).id();
            spawn_gltf_scene(world, e, bytes);
            e
        })
        .collect();
    // A plain session with NemoAvatar's defaults: fit Auto, the user height estimated.
    let mut plain: Vec<RefinedSession<'static>> = avatars
        .iter()
        .map(|_| {
            let mut s = RefinedSession::new(model.0, FitMode::Auto);
            s.session_mut().set_user_height(UserHeight::Estimate).unwrap_or_else(|e| panic!("{e}"));
            s
        })
        .collect();
    // One update without input: the scenes bind and propagate at rest; nothing steps.
    app.update();
    assert!(app.world().resource::<NemoDrivers>().batch().is_none(), "no sample yet, no batch");
    let rest: Vec<Vec3> = entities.iter().map(|&e| hips_position(&app, e)).collect();

    for frame in walk.frames.iter().take(FRAMES) {
        for &e in &entities {
            app.world_mut()
                .get_mut::<HeadsetInput>(e)
                .unwrap_or_else(|| panic!("no input"))
                .set(frame.time_s, frame.hmd);
        }
        app.update();
        let drivers = app.world().resource::<NemoDrivers>();
        let batch = drivers.batch().unwrap_or_else(|| panic!("no batch after a sample"));
        for ((label, ..), (&e, session)) in avatars.iter().zip(entities.iter().zip(&mut plain)) {
            let i = drivers.index_of(e).unwrap_or_else(|| panic!("{label}: not in the batch"));
            let expected = *session.step(&frame.hmd);
            let got = batch.body(i).unwrap_or_else(|| panic!("{label}: no body"));
            assert_same_bits(got, &expected, &format!("{label} at {} s: body vs RefinedSession", frame.time_s));
        }
    }

    let drivers = app.world().resource::<NemoDrivers>();
    let batch = drivers.batch().unwrap_or_else(|| panic!("no batch"));
    for (((label, avatar, _), &e), rest_hips) in avatars.iter().zip(&entities).zip(&rest) {
        let i = drivers.index_of(e).unwrap_or_else(|| panic!("{label}: not in the batch"));
        let NemoAvatarState::Bound { joints } = app.world().get::<NemoAvatarState>(e).cloned().unwrap_or_default()
        else {
            panic!("{label}: not bound");
        };
        let pose = batch.pose(i).unwrap_or_else(|| panic!("{label}: no pose"));
        let nemo_from_scene = batch.nemo_from_scene(i);
        let mut worst_m: f32 = 0.0;
        for (j, (&joint, scene_from_joint)) in joints.iter().zip(&pose.scene_from_joint).enumerate() {
            let expected = nemo_from_scene * *scene_from_joint;
            let got = app.world().get::<GlobalTransform>(joint).unwrap_or_else(|| panic!("{label}: joint {j}"));
            let got = got.to_matrix().to_cols_array();
            let expected = expected.to_cols_array();
            // Columns 0-2 carry rotation and scale (compared as the displacement of a point 1 m
            // out along each axis), column 3 the joint's position.
            let err = (0..16).map(|k| (got[k] - expected[k]).abs()).fold(0.0f32, f32::max);
            worst_m = worst_m.max(err);
            assert!(
                err <= TOLERANCE_M,
                "{label}: skin joint {j} ({}): GlobalTransform off the driver's world matrix by {err} (> {TOLERANCE_M})",
                avatar.skeleton.joints[j].name
            );
        }
        let hips = hips_position(&app, e);
        assert!(hips.distance(*rest_hips) > 0.05, "{label}: the hips did not move ({hips} vs rest {rest_hips})");
        println!("{label}: {} joints, worst GlobalTransform error {worst_m:.2e} after {FRAMES} frames", joints.len());
    }
}

/// The world position of the avatar's first skin joint (a root of its skeleton).
fn hips_position(app: &App, avatar: Entity) -> Vec3 {
    let Some(NemoAvatarState::Bound { joints }) = app.world().get::<NemoAvatarState>(avatar) else {
        panic!("avatar not bound: {:?}", app.world().get::<NemoAvatarState>(avatar));
    };
    app.world().get::<GlobalTransform>(joints[0]).map_or(Vec3::NAN, GlobalTransform::translation)
}

#[test]
fn a_scene_that_is_not_the_avatar_is_refused_and_left_alone() {
    let mut app = app(model(), FitMode::None);
    let (_, avatar, _) = mannequin();
    let world = app.world_mut();
    let e = world.spawn((NemoAvatar::new(avatar), Transform::from_xyz(1.0, 2.0, 3.0))).id();
    let cube = world.spawn((Name::new("Cube"), Transform::from_xyz(0.5, 0.0, 0.0), ChildOf(e))).id();
    let walk = log("walk-ht.nemolog");
    for frame in walk.frames.iter().take(5) {
        app.world_mut().get_mut::<HeadsetInput>(e).unwrap_or_else(|| panic!("no input")).set(frame.time_s, frame.hmd);
        app.update();
    }
    match app.world().get::<NemoAvatarState>(e) {
        Some(NemoAvatarState::Failed(reason)) => {
            assert!(reason.contains("no entity named") && reason.contains("mannequin"), "{reason}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    assert_eq!(app.world().get::<Transform>(e), Some(&Transform::from_xyz(1.0, 2.0, 3.0)));
    assert_eq!(app.world().get::<Transform>(cube), Some(&Transform::from_xyz(0.5, 0.0, 0.0)));
    assert!(app.world().resource::<NemoDrivers>().batch().is_none());
}
