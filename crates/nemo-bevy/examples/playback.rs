//! A `.nemolog` replayed at its own pace onto a character in a Bevy window: the scene spawned
//! by Bevy's glTF loader, driven by `NemoPlugin`, with a floor, a light and a camera that
//! follows the walker.
//!
//! `cargo run --release --manifest-path crates/nemo-bevy/Cargo.toml --example playback -- demo/walk-ht.nemolog [--avatar X.glb] [--screenshot OUT.png --at-s SECONDS]`
//!
//! Without `--avatar`: nemo's mannequin, written as a `.glb` for the loader. `--screenshot`
//! saves the window at SECONDS into the log (default 6) and exits.

use std::path::{Path, PathBuf};

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, save_to_disk};
use bevy::window::{PrimaryWindow, WindowResolution};
use nemo_bevy::{HeadsetInput, NemoAvatar, NemoAvatarState, NemoPlugin, NemoTimings};
use nemo_core::log::{TrackingLog, read_log};

struct Args {
    log: PathBuf,
    avatar: Option<PathBuf>,
    screenshot: Option<PathBuf>,
    at_s: f64,
}

fn parse_args() -> Result<Args, String> {
    let usage = "usage: playback LOG.nemolog [--avatar X.glb] [--screenshot OUT.png [--at-s S]]";
    let mut args = std::env::args().skip(1);
    let mut out = Args { log: PathBuf::new(), avatar: None, screenshot: None, at_s: 6.0 };
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value; {usage}"));
        match a.as_str() {
            "--avatar" => out.avatar = Some(value()?.into()),
            "--screenshot" => out.screenshot = Some(value()?.into()),
            "--at-s" => out.at_s = value()?.parse().map_err(|e| format!("--at-s: {e}"))?,
            _ if a.starts_with("--") => return Err(format!("unknown option {a}; {usage}")),
            _ => out.log = a.into(),
        }
    }
    if out.log.as_os_str().is_empty() {
        return Err(usage.into());
    }
    Ok(out)
}

/// The log and where in it the replay is.
#[derive(Resource)]
struct Playback {
    log: TrackingLog,
    /// Seconds of real time at which the log's first frame plays.
    started_s: Option<f64>,
    /// The next frame to hand to the headset input.
    next: usize,
    /// Added to the log's times after each loop, so the input's clock keeps moving forward.
    loop_offset_s: f64,
    character: Entity,
    screenshot: Option<(PathBuf, f64)>,
    shot_taken_at: Option<u64>,
    update_s: Vec<f64>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let log = read_log(&args.log)?;
    let plugin = NemoPlugin::load(&nemo_avatar::repo_path("weights/nemo.safetensors"))?;
    // Bevy's asset server reads from one folder: the avatar's own, or a temporary one holding
    // the generated mannequin.
    let (avatar, folder, file) = match &args.avatar {
        Some(path) => {
            let path = path.canonicalize().map_err(|e| format!("{}: {e}", path.display()))?;
            let folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let file = path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
            (NemoAvatar::load(&path)?, folder, file)
        }
        None => {
            let folder = std::env::temp_dir().join(format!("nemo-bevy-{}", std::process::id()));
            std::fs::create_dir_all(&folder)?;
            let glb = nemo_avatar::mannequin::mannequin_glb(&nemo_core::skeleton::Skeleton::neutral());
            std::fs::write(folder.join("mannequin.glb"), glb)?;
            (NemoAvatar::mannequin()?, folder, "mannequin.glb".to_string())
        }
    };
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins.set(AssetPlugin { file_path: folder.to_string_lossy().into_owned(), ..default() }).set(
            WindowPlugin {
                primary_window: Some(Window {
                    title: "nemo-bevy playback".into(),
                    resolution: WindowResolution::new(1280, 720),
                    ..default()
                }),
                ..default()
            },
        ),
        plugin,
    ));
    let scene = app.world().resource::<AssetServer>().load(GltfAssetLabel::Scene(0).from_asset(file));
    let character = app.world_mut().spawn((WorldAssetRoot(scene), avatar)).id();
    app.insert_resource(Playback {
        log,
        started_s: None,
        next: 0,
        loop_offset_s: 0.0,
        character,
        screenshot: args.screenshot.map(|p| (p, args.at_s)),
        shot_taken_at: None,
        update_s: Vec::new(),
    })
    .add_systems(Startup, setup);
    register_gltf_world_types(&mut app);
    app.add_systems(Update, (feed_headset, follow_camera, screenshot)).add_systems(Last, report_timings);
    app.run();
    Ok(())
}

/// The components Bevy's glTF loader puts in a scene's world: spawning that world needs their
/// reflection registered. Bevy's `reflect_auto_register` feature (in its default features)
/// does it for every type; it is left off here because it rebuilds nearly all of Bevy.
fn register_gltf_world_types(app: &mut App) {
    use bevy::camera::primitives::Aabb;
    use bevy::camera::visibility::{DynamicSkinnedMeshBounds, InheritedVisibility, NoFrustumCulling, ViewVisibility};
    use bevy::gltf::{
        GltfExtras, GltfMaterialExtras, GltfMaterialName, GltfMeshExtras, GltfMeshName, GltfSceneExtras, GltfSceneName,
    };
    use bevy::mesh::morph::{MeshMorphWeights, MorphWeights};
    use bevy::mesh::skinning::SkinnedMesh;
    use bevy::transform::components::TransformTreeChanged;
    app.register_type::<Name>()
        .register_type::<Transform>()
        .register_type::<GlobalTransform>()
        .register_type::<TransformTreeChanged>()
        .register_type::<ChildOf>()
        .register_type::<Children>()
        .register_type::<Visibility>()
        .register_type::<InheritedVisibility>()
        .register_type::<ViewVisibility>()
        .register_type::<Aabb>()
        .register_type::<NoFrustumCulling>()
        .register_type::<DynamicSkinnedMeshBounds>()
        .register_type::<Mesh3d>()
        .register_type::<MeshMaterial3d<StandardMaterial>>()
        .register_type::<SkinnedMesh>()
        .register_type::<MorphWeights>()
        .register_type::<MeshMorphWeights>()
        .register_type::<GltfExtras>()
        .register_type::<GltfSceneExtras>()
        .register_type::<GltfSceneName>()
        .register_type::<GltfMeshExtras>()
        .register_type::<GltfMeshName>()
        .register_type::<GltfMaterialExtras>()
        .register_type::<GltfMaterialName>();
}

fn setup(mut commands: Commands, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>) {
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(60.0, 60.0))),
        MeshMaterial3d(materials.add(StandardMaterial { base_color: Color::srgb(0.35, 0.37, 0.4), ..default() })),
    ));
    commands.spawn((
        DirectionalLight { illuminance: 8000.0, shadow_maps_enabled: true, ..default() },
        Transform::from_xyz(3.0, 8.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands
        .spawn((Camera3d::default(), Transform::from_xyz(0.0, 1.6, 4.0).looking_at(Vec3::new(0.0, 1.0, 0.0), Vec3::Y)));
}

/// Hand the headset input the newest log frame due by now (the log at its own pace; a frame
/// Bevy's frame rate skips is interpolated over by the plugin's resampler).
fn feed_headset(time: Res<Time<Real>>, mut playback: ResMut<Playback>, mut inputs: Query<&mut HeadsetInput>) {
    let now_s = time.elapsed_secs_f64();
    let p = &mut *playback;
    let (Some(first), Some(last)) = (p.log.frames.first(), p.log.frames.last()) else { return };
    let (first_s, period_s) = (first.time_s, last.time_s - first.time_s + 1.0 / 60.0);
    let started_s = *p.started_s.get_or_insert(now_s);
    let log_now_s = now_s - started_s + first_s;
    let mut due = None;
    while let Some(f) = p.log.frames.get(p.next) {
        if f.time_s + p.loop_offset_s > log_now_s {
            break;
        }
        due = Some((f.time_s + p.loop_offset_s, f.hmd));
        p.next += 1;
        if p.next == p.log.frames.len() {
            p.next = 0;
            p.loop_offset_s += period_s;
        }
    }
    if let (Some((t, hmd)), Ok(mut input)) = (due, inputs.get_mut(p.character)) {
        input.set(t, hmd);
    }
}

/// Keep the walker in view: the camera 3.5 m off its hips, turned to them.
fn follow_camera(
    playback: Res<Playback>,
    states: Query<&NemoAvatarState>,
    globals: Query<&GlobalTransform>,
    mut camera: Query<&mut Transform, With<Camera3d>>,
) {
    let Ok(NemoAvatarState::Bound { joints }) = states.get(playback.character) else { return };
    let (Some(&hips), Ok(mut cam)) = (joints.first(), camera.single_mut()) else { return };
    let Ok(hips) = globals.get(hips) else { return };
    let target = hips.translation();
    let goal = target + Vec3::new(2.2, 0.8, 2.8);
    cam.translation = cam.translation.lerp(goal, 0.1);
    cam.look_at(target, Vec3::Y);
}

fn screenshot(
    mut commands: Commands,
    mut playback: ResMut<Playback>,
    time: Res<Time<Real>>,
    frames: Res<bevy::diagnostic::FrameCount>,
    windows: Query<(), With<PrimaryWindow>>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some((path, at_s)) = playback.screenshot.clone() else { return };
    let played_s = playback.started_s.map_or(0.0, |s| time.elapsed_secs_f64() - s);
    match playback.shot_taken_at {
        None if played_s >= at_s && !windows.is_empty() => {
            commands.spawn(Screenshot::primary_window()).observe(save_to_disk(path));
            playback.shot_taken_at = Some(frames.0 as u64);
        }
        // A few frames for the capture to be read back and written.
        Some(frame) if frames.0 as u64 > frame + 10 => {
            exit.write(AppExit::Success);
        }
        _ => {}
    }
}

/// Every 120 frames: what nemo took per update (the network, the fit, the bone writes).
fn report_timings(
    timings: Res<NemoTimings>,
    mut playback: ResMut<Playback>,
    frames: Res<bevy::diagnostic::FrameCount>,
) {
    if timings.frames > 0 {
        playback.update_s.push(timings.network_s + timings.fit_s + timings.retarget_s + timings.write_s);
    }
    if frames.0.is_multiple_of(120) && !playback.update_s.is_empty() {
        let mut s = std::mem::take(&mut playback.update_s);
        s.sort_by(f64::total_cmp);
        info!(
            "nemo: {} avatar(s), median {:.2} ms per stepped update (network {:.2}, fit {:.2}, retarget+write {:.2} ms last)",
            timings.avatars,
            s[s.len() / 2] * 1e3,
            timings.network_s * 1e3,
            timings.fit_s * 1e3,
            (timings.retarget_s + timings.write_s) * 1e3
        );
    }
}
