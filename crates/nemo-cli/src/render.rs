//! `nemo render-skeleton`: one frame, retargeted, drawn as a stick figure from the front,
//! the left side and above, with the source rig (scaled) drawn thin behind it.
//!
//! Colours: the body's left in blue, its right in red, the midline in grey, the source rig
//! in green; the floor is a line (front/side) or a grid (top). The top view has +Z up.

use std::path::Path;

use anyhow::{Context, Result, bail};
use glam::{Vec2, Vec3};
use nemo_core::bvh::read_bvh;
use nemo_core::retarget::retarget;
use nemo_core::skeleton::{JOINT_COUNT, PARENTS, Skeleton};
use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Stroke, Transform};

const PANEL_W: u32 = 420;
const PANEL_H: u32 = 560;
const PX_PER_M: f32 = 230.0;

pub fn run(clip: &Path, frame: usize, out: &Path) -> Result<()> {
    let bvh = read_bvh(clip)?;
    let skeleton = Skeleton::neutral();
    let retargeted = retarget(&bvh, &skeleton, &clip.display().to_string())?;
    let motion_frame = (frame as f32 * bvh.fps() / 60.0).round() as usize;
    let Some(pose) = retargeted.motion.poses.get(motion_frame) else {
        bail!(
            "{}: frame {frame} (60 Hz) is past the clip's end ({} frames at {:.0} Hz)",
            clip.display(),
            retargeted.motion.len(),
            bvh.fps()
        );
    };
    let canonical: Vec<Vec3> = pose.world(&skeleton).iter().map(|j| j.position_m).collect();
    let source_frame = motion_frame + retargeted.first_source_frame;
    let source_world = bvh.world(Some(source_frame));
    let scale = retargeted.calibration.scale;
    let lift = Vec3::Y * retargeted.floor_shift_m;
    // A root the rig does not map (Bandai Namco's joint_Root, left at the stage origin) is no
    // bone of the body: its link to the hips is not drawn.
    let root_mapped = retargeted.calibration.rig.joints.contains(&Some(bvh.joints[0].name.as_str()));
    let source: Vec<(Vec3, Option<Vec3>)> = bvh
        .joints
        .iter()
        .zip(&source_world)
        .map(|(j, w)| {
            let parent = j.parent.filter(|&p| p != 0 || root_mapped);
            (w.position * scale + lift, parent.map(|p| source_world[p].position * scale + lift))
        })
        .collect();
    let image = draw(&canonical, &source).context("cannot allocate the image")?;
    image.save_png(out).with_context(|| format!("cannot write {}", out.display()))?;
    println!(
        "wrote {} (frame {frame} at 60 Hz = source frame {source_frame}, rig {})",
        out.display(),
        retargeted.calibration.rig.name
    );
    Ok(())
}

/// The three views: project a world point to panel pixels, centred on the pelvis.
fn views(center: Vec3) -> [Box<dyn Fn(Vec3) -> Vec2>; 3] {
    let floor_y = PANEL_H as f32 - 40.0;
    let cx = PANEL_W as f32 / 2.0;
    [
        // Front: camera at +Z looking toward −Z; the body's left (+X) appears on the right.
        Box::new(move |p: Vec3| Vec2::new(cx + (p.x - center.x) * PX_PER_M, floor_y - p.y * PX_PER_M)),
        // Left side: camera at +X looking toward −X; the body faces left (+Z is left).
        Box::new(move |p: Vec3| Vec2::new(cx - (p.z - center.z) * PX_PER_M, floor_y - p.y * PX_PER_M)),
        // Top: camera above looking down, +Z (forward) up the image, +X to the left.
        Box::new(move |p: Vec3| {
            Vec2::new(cx - (p.x - center.x) * PX_PER_M, PANEL_H as f32 / 2.0 - (p.z - center.z) * PX_PER_M)
        }),
    ]
}

fn side_color(j: usize) -> Color {
    let name = nemo_core::skeleton::JOINT_NAMES[j];
    if name.starts_with("left") {
        Color::from_rgba8(40, 90, 220, 255)
    } else if name.starts_with("right") {
        Color::from_rgba8(220, 50, 40, 255)
    } else {
        Color::from_rgba8(70, 70, 70, 255)
    }
}

fn line(pixmap: &mut Pixmap, a: Vec2, b: Vec2, color: Color, width: f32, dx: f32) {
    let mut pb = PathBuilder::new();
    pb.move_to(a.x + dx, a.y);
    pb.line_to(b.x + dx, b.y);
    let Some(path) = pb.finish() else { return };
    let mut paint = Paint::default();
    paint.set_color(color);
    paint.anti_alias = true;
    let stroke = Stroke { width, line_cap: tiny_skia::LineCap::Round, ..Stroke::default() };
    pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
}

fn draw(canonical: &[Vec3], source: &[(Vec3, Option<Vec3>)]) -> Option<Pixmap> {
    let mut pixmap = Pixmap::new(PANEL_W * 3, PANEL_H)?;
    pixmap.fill(Color::WHITE);
    let center = canonical[0];
    let grid = Color::from_rgba8(200, 200, 200, 255);
    let source_color = Color::from_rgba8(60, 180, 90, 200);
    for (v, project) in views(center).iter().enumerate() {
        let dx = (v as u32 * PANEL_W) as f32;
        // Panel separators and the floor.
        line(&mut pixmap, Vec2::new(0.0, 0.0), Vec2::new(0.0, PANEL_H as f32), grid, 2.0, dx);
        if v < 2 {
            line(
                &mut pixmap,
                Vec2::new(10.0, PANEL_H as f32 - 40.0),
                Vec2::new(PANEL_W as f32 - 10.0, PANEL_H as f32 - 40.0),
                grid,
                2.0,
                dx,
            );
        } else {
            for k in -4..=4 {
                let o = k as f32 * 0.25;
                line(
                    &mut pixmap,
                    project(center + Vec3::new(-1.0, 0.0, o)),
                    project(center + Vec3::new(1.0, 0.0, o)),
                    grid,
                    1.0,
                    dx,
                );
                line(
                    &mut pixmap,
                    project(center + Vec3::new(o, 0.0, -1.0)),
                    project(center + Vec3::new(o, 0.0, 1.0)),
                    grid,
                    1.0,
                    dx,
                );
            }
            // +Z (forward) arrow.
            let base = center + Vec3::new(0.0, 0.0, -1.0);
            line(&mut pixmap, project(base), project(base + Vec3::new(0.0, 0.0, 0.3)), Color::BLACK, 2.0, dx);
        }
        for (p, parent) in source {
            if let Some(q) = parent {
                line(&mut pixmap, project(*q), project(*p), source_color, 2.0, dx);
            }
        }
        for j in 0..JOINT_COUNT {
            if let Some(p) = PARENTS[j] {
                line(&mut pixmap, project(canonical[p]), project(canonical[j]), side_color(j), 5.0, dx);
            }
        }
        // The head joint, as a dot.
        let head = canonical[nemo_core::skeleton::joint::HEAD];
        line(&mut pixmap, project(head), project(head), Color::BLACK, 12.0, dx);
    }
    Some(pixmap)
}
