//! Without a window: `--screenshot` (one frame as PNG), `--record` (the whole log as an
//! animated PNG), `--bench` (frames per second of network + retargeting + rendering at a size).
//! Offscreen wgpu throughout, so none of them needs a display.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use nemo_core::log::read_log;

use crate::engine::{ViewerEngine, load_model, viewer_engine};
use crate::playback::Player;
use crate::render::offscreen::{Gpu, OffscreenTarget, write_png};
use crate::render::{FrameData, OrbitCamera, SceneRenderer};
use crate::view::{Toggles, build_frame};
use nemo_avatar::avatar::Avatar;
use nemo_avatar::retarget::{Retargeter, SkinPose};

/// Everything a headless run holds.
pub struct Headless {
    pub player: Player<ViewerEngine>,
    pub avatar: Avatar,
    pub retargeter: Retargeter,
    pub gpu: Gpu,
    pub renderer: SceneRenderer,
    pub camera: OrbitCamera,
    pub toggles: Toggles,
    skin: SkinPose,
    frame: FrameData,
}

impl std::fmt::Debug for Headless {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Headless").field("avatar", &self.avatar.path).field("adapter", &self.gpu.adapter).finish()
    }
}

impl Headless {
    /// `avatar`: a glTF file, or `None` for the generated mannequin.
    pub fn new(weights: &Path, log: &Path, avatar: Option<&Path>) -> Result<Self> {
        let model = load_model(weights)?;
        let tracking = read_log(log)?;
        let player = Player::new(&tracking, &log.display().to_string(), viewer_engine(model))?;
        let avatar = Avatar::load_or_mannequin(avatar)?;
        let retargeter = Retargeter::new(&avatar, &player.skeleton())?;
        let gpu = Gpu::new()?;
        let renderer = SceneRenderer::new(&gpu.device, crate::render::offscreen::OFFSCREEN_FORMAT, &avatar)?;
        Ok(Self {
            player,
            avatar,
            retargeter,
            gpu,
            renderer,
            camera: OrbitCamera::default(),
            toggles: Toggles::default(),
            skin: SkinPose::default(),
            frame: FrameData::default(),
        })
    }

    /// Re-calibrate when the session's body changed size (an estimated height settles during
    /// the first second).
    fn sync_retargeter(&mut self) -> Result<()> {
        let skeleton = self.player.skeleton();
        if (skeleton.height_m() - self.retargeter_height_m()).abs() > 1e-4 {
            self.retargeter = Retargeter::new(&self.avatar, &skeleton)?;
        }
        Ok(())
    }

    fn retargeter_height_m(&self) -> f32 {
        self.retargeter.calibrated_height_m
    }

    /// Render the current frame into `target`; with `read`, return its RGBA8 pixels.
    pub fn render(&mut self, target: &OffscreenTarget, read: bool) -> Result<Option<Vec<u8>>> {
        self.sync_retargeter()?;
        let Some(current) = self.player.current().copied() else { anyhow::bail!("no frame to render") };
        self.camera.follow_pelvis(current.output.body.root_m);
        build_frame(
            &current,
            &self.toggles,
            &self.retargeter,
            &self.camera,
            target.aspect(),
            target.height as f32,
            &self.player.frustum,
            &mut self.skin,
            &mut self.frame,
        );
        target.render(&self.gpu, &mut self.renderer, &self.frame, read)
    }
}

/// Frame `index` as a PNG.
pub fn screenshot(h: &mut Headless, index: usize, out: &Path, width: u32, height: u32) -> Result<()> {
    let target = OffscreenTarget::new(&h.gpu.device, width, height)?;
    h.player.seek(index);
    let rgba = h.render(&target, true)?.context("no pixels came back")?;
    write_png(out, width, height, &rgba)
}

/// The whole log as an animated PNG at `fps` (every 60/fps-th frame), plus the frame count.
pub fn record(h: &mut Headless, out: &Path, width: u32, height: u32, fps: u32) -> Result<usize> {
    let fps = fps.clamp(1, 60);
    let every = (60 / fps).max(1) as usize;
    let target = OffscreenTarget::new(&h.gpu.device, width, height)?;
    let count = h.player.len().div_ceil(every);
    let file = std::fs::File::create(out).with_context(|| format!("cannot write {}", out.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_animated(count as u32, 0).context("APNG header")?;
    encoder.set_frame_delay(every as u16, 60).context("APNG frame delay")?;
    encoder.set_compression(png::Compression::Balanced);
    let mut writer = encoder.write_header().with_context(|| format!("{}: APNG header", out.display()))?;
    for k in 0..count {
        // Every frame runs through the network (online); every `every`-th is drawn.
        h.player.seek(k * every);
        let rgba = h.render(&target, true)?.context("no pixels came back")?;
        writer.write_image_data(&rgba).with_context(|| format!("{}: frame {k}", out.display()))?;
    }
    writer.finish().with_context(|| format!("{}: APNG end", out.display()))?;
    Ok(count)
}

/// `--bench`'s figures (the JSON keys are the contract).
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchReport {
    pub frames: usize,
    pub fps_median: f64,
    pub frame_ms_median: f64,
    pub frame_ms_p95: f64,
    pub network_ms_median: f64,
    pub fit_ms_median: f64,
    pub retarget_ms_median: f64,
    pub render_ms_median: f64,
    pub width: u32,
    pub height: u32,
    pub adapter: String,
    pub avatar: String,
    pub triangles: usize,
    pub log: String,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// `frames` frames, each: one network step (and fit), retargeting, drawing and waiting for the
/// GPU to finish (no read-back: a window presents, it does not read). Wraps around the log.
pub fn bench(h: &mut Headless, frames: usize, width: u32, height: u32) -> Result<BenchReport> {
    let target = OffscreenTarget::new(&h.gpu.device, width, height)?;
    h.player.seek(0);
    // One warm-up frame: pipelines compile lazily on some drivers.
    h.render(&target, false)?;
    let (mut frame_ms, mut network_ms, mut fit_ms, mut retarget_ms, mut render_ms) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut skin = SkinPose::default();
    for _ in 0..frames {
        let started = Instant::now();
        if h.player.index() + 1 >= h.player.len() {
            h.player.seek(0);
        } else {
            h.player.step_forward();
        }
        let Some(current) = h.player.current().copied() else { anyhow::bail!("no frame") };
        let stepped = Instant::now();
        h.retargeter.pose_body(&current.output.body, &mut skin);
        let retargeted = Instant::now();
        h.render(&target, false)?;
        let done = Instant::now();
        frame_ms.push((done - started).as_secs_f64() * 1e3);
        network_ms.push(current.output.network_s * 1e3);
        fit_ms.push(current.output.fit_s * 1e3);
        retarget_ms.push((retargeted - stepped).as_secs_f64() * 1e3);
        // `render` retargets again inside build_frame; count that once, under rendering.
        render_ms.push((done - retargeted).as_secs_f64() * 1e3);
    }
    for v in [&mut frame_ms, &mut network_ms, &mut fit_ms, &mut retarget_ms, &mut render_ms] {
        v.sort_by(f64::total_cmp);
    }
    let frame_median = percentile(&frame_ms, 0.5);
    Ok(BenchReport {
        frames,
        fps_median: if frame_median > 0.0 { 1e3 / frame_median } else { 0.0 },
        frame_ms_median: frame_median,
        frame_ms_p95: percentile(&frame_ms, 0.95),
        network_ms_median: percentile(&network_ms, 0.5),
        fit_ms_median: percentile(&fit_ms, 0.5),
        retarget_ms_median: percentile(&retarget_ms, 0.5),
        render_ms_median: percentile(&render_ms, 0.5),
        width,
        height,
        adapter: h.gpu.adapter.clone(),
        avatar: h.avatar.path.display().to_string(),
        triangles: h.avatar.indices.len() / 3,
        log: h.player.log_name.clone(),
    })
}

/// Default paths relative to the repository.
pub fn default_weights() -> PathBuf {
    crate::repo_path("weights/nemo.pt")
}
