//! Several avatars in one app step through one batch, and each gets the bits it gets alone:
//! every bone `Transform` the plugin wrote, compared with the same avatar in an app of its own.

mod common;

use bevy::prelude::*;
use common::{app, assert_same_bits, log, mannequin, model, quaternius, spawn_gltf_scene};
use nemo_avatar::avatar::Avatar;
use nemo_bevy::{HeadsetInput, NemoAvatar, NemoAvatarState, NemoDrivers, NemoModel};
use nemo_core::log::TrackingLog;
use nemo_fit::refine::FitMode;

const FRAMES: usize = 120;

/// Run `avatars` (each with its log and a frame offset into it) in one app; return each one's
/// bone `Transform`s after every frame.
fn run(model: NemoModel, avatars: &[(&Avatar, &[u8], &TrackingLog, usize)]) -> Vec<Vec<Vec<Transform>>> {
    let mut app = app(model, FitMode::Auto);
    let entities: Vec<Entity> = avatars
        .iter()
        .map(|(avatar, bytes, ..)| {
            let world = app.world_mut();
            let e = world.spawn((NemoAvatar::new((*avatar).clone()), Transform::default())).id();
            spawn_gltf_scene(world, e, bytes);
            e
        })
        .collect();
    let mut out = vec![Vec::new(); avatars.len()];
    for k in 0..FRAMES {
        for (&e, (_, _, log, offset)) in entities.iter().zip(avatars) {
            let frame = &log.frames[k + offset];
            // Every avatar on the same clock: the frame's index, not the log's own time.
            let time_s = k as f64 / 60.0;
            app.world_mut().get_mut::<HeadsetInput>(e).unwrap_or_else(|| panic!("no input")).set(time_s, frame.hmd);
        }
        app.update();
        for (i, &e) in entities.iter().enumerate() {
            let Some(NemoAvatarState::Bound { joints }) = app.world().get::<NemoAvatarState>(e) else {
                panic!("avatar {i} not bound");
            };
            let bones =
                joints.iter().map(|&j| *app.world().get::<Transform>(j).unwrap_or_else(|| panic!("joint"))).collect();
            out[i].push(bones);
        }
    }
    assert_eq!(app.world().resource::<NemoDrivers>().entities().count(), avatars.len());
    out
}

#[test]
fn each_avatar_of_a_batch_gets_the_bits_it_gets_alone() {
    let model = model();
    let (ht, mc) = (log("walk-ht.nemolog"), log("walk-mc.nemolog"));
    let (m, q) = (mannequin(), quaternius());
    // Different motion per avatar, so streams mixed up in the batch cannot pass.
    let setups: [(&Avatar, &[u8], &TrackingLog, usize); 3] =
        [(&m.1, &m.2, &ht, 0), (&q.1, &q.2, &mc, 0), (&m.1, &m.2, &ht, 45)];
    let together = run(model, &setups);
    for (i, setup) in setups.iter().enumerate() {
        let alone = run(model, std::slice::from_ref(setup));
        for k in 0..FRAMES {
            assert_same_bits(&together[i][k], &alone[0][k], &format!("avatar {i}, frame {k}"));
        }
    }
    assert_ne!(
        format!("{:?}", together[0][FRAMES - 1]),
        format!("{:?}", together[2][FRAMES - 1]),
        "offset logs differ"
    );
}
