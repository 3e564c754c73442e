//! Update time per frame with N avatars in a window-less app (MinimalPlugins, TransformPlugin,
//! NemoPlugin; the single-threaded executor without the `window` feature): one 60 Hz log frame
//! per `App::update`, the network, the fit, retargeting + bone writes and Bevy's transform
//! propagation timed apart; medians over the measured frames.
//!
//! `cargo run --release --manifest-path crates/nemo-bevy/Cargo.toml --no-default-features --example bench -- [AVATARS...] [--frames N] [--threads T] [--log walk-mc.nemolog]`
//!
//! The default log is the HT demo (hands often out of view); the MC one has both hands tracked
//! throughout, so the fit has both hands to fit every frame.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use bevy::prelude::*;
use bevy::transform::TransformSystems;
use common::{log, mannequin, model, spawn_gltf_scene};
use nemo_bevy::{HeadsetInput, NemoAvatar, NemoPlugin, NemoSystems, NemoTimings};
use nemo_fit::refine::FitMode;

/// When Bevy's propagation started and how long it took in the last update.
#[derive(Resource, Default)]
struct Propagation {
    started: Option<Instant>,
    last_s: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut counts = Vec::new();
    let (mut frames, mut threads, mut warmup) = (300usize, 1usize, 30usize);
    let mut log_name = "walk-ht.nemolog".to_string();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames = args.next().ok_or("--frames N")?.parse()?,
            "--threads" => threads = args.next().ok_or("--threads T")?.parse()?,
            "--warmup" => warmup = args.next().ok_or("--warmup N")?.parse()?,
            "--log" => log_name = args.next().ok_or("--log NAME (in demo/)")?,
            n => counts.push(n.parse::<usize>()?),
        }
    }
    if counts.is_empty() {
        counts = vec![1, 16];
    }
    let model = model();
    let walk = log(&log_name);
    let (_, avatar, bytes) = mannequin();
    println!(
        "{:>7} {:>9} {:>9} {:>9} {:>14} {:>11} {:>12}   (medians over {frames} frames of {log_name}, ms; threads {threads})",
        "avatars", "update", "network", "fit", "retarget+write", "propagate", "other Bevy"
    );
    for &n in &counts {
        let mut app = App::new();
        app.add_plugins((
            MinimalPlugins,
            TransformPlugin,
            NemoPlugin::new(model).with_fit(FitMode::Auto).with_threads(threads),
        ))
        .init_resource::<Propagation>()
        .add_systems(
            PostUpdate,
            (
                (|mut p: ResMut<Propagation>| p.started = Some(Instant::now()))
                    .after(NemoSystems)
                    .before(TransformSystems::Propagate),
                (|mut p: ResMut<Propagation>| p.last_s = p.started.map_or(0.0, |s| s.elapsed().as_secs_f64()))
                    .after(TransformSystems::Propagate),
            ),
        );
        let entities: Vec<Entity> = (0..n)
            .map(|_| {
                let world = app.world_mut();
                let e = world.spawn((NemoAvatar::new(avatar.clone()), Transform::default())).id();
                spawn_gltf_scene(world, e, &bytes);
                e
            })
            .collect();
        let mut rows: Vec<[f64; 6]> = Vec::new();
        for (k, frame) in walk.frames.iter().cycle().take(warmup + frames).enumerate() {
            let time_s = k as f64 / 60.0;
            for &e in &entities {
                if let Some(mut input) = app.world_mut().get_mut::<HeadsetInput>(e) {
                    input.set(time_s, frame.hmd);
                }
            }
            let started = Instant::now();
            app.update();
            let update_s = started.elapsed().as_secs_f64();
            let t = *app.world().resource::<NemoTimings>();
            let propagate_s = app.world().resource::<Propagation>().last_s;
            let nemo_s = t.network_s + t.fit_s + t.retarget_s + t.write_s;
            if k >= warmup {
                rows.push([
                    update_s,
                    t.network_s,
                    t.fit_s,
                    t.retarget_s + t.write_s,
                    propagate_s,
                    update_s - nemo_s - propagate_s,
                ]);
            }
        }
        let median = |c: usize| {
            let mut v: Vec<f64> = rows.iter().map(|r| r[c]).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN) * 1e3
        };
        println!(
            "{n:>7} {:>9.3} {:>9.3} {:>9.3} {:>14.3} {:>11.3} {:>12.3}",
            median(0),
            median(1),
            median(2),
            median(3),
            median(4),
            median(5)
        );
    }
    Ok(())
}
