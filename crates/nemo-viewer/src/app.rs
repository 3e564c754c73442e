//! The window: eframe with the wgpu renderer. [`ViewerState`] holds everything and draws the
//! UI into any `egui::Ui` (so egui_kittest drives it without a window); the 3D viewport is a
//! paint callback whose [`SceneRenderer`] lives in egui-wgpu's callback resources, built once,
//! and receives each frame's [`FrameData`].

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use eframe::egui;
use eframe::egui_wgpu;
use egui_plot::{Legend, Line, Plot, PlotPoints};
use nemo_core::log::read_log;
use nemo_core::model::{HmdNemo, UserHeight};
use nemo_core::visibility::{Frustum, Scenario};

use crate::engine::{BodyEngine, FitChoice, StepOutput, ViewerEngine, load_model, viewer_engine};
use crate::playback::{Current, FPS, Player};
use crate::render::{FrameData, OrbitCamera, SceneRenderer};
use crate::view::{HandTarget, Toggles, build_frame, hand_targets};
use nemo_avatar::avatar::Avatar;
use nemo_avatar::live::LiveReceiver;
use nemo_avatar::osc::{OscSender, Tracker, VRCHAT_OSC_PORT};
use nemo_avatar::retarget::{Retargeter, SkinPose};
use nemo_core::model::FaultCounts;

/// What the command line asks the window to open.
#[derive(Debug, Clone)]
pub struct Launch {
    pub weights: PathBuf,
    /// A glTF avatar; `None`: the generated mannequin.
    pub avatar: Option<PathBuf>,
    pub log: Option<PathBuf>,
    pub listen: Option<SocketAddr>,
    pub scenario: Option<Scenario>,
}

/// A live stream's engine and state.
#[derive(Debug)]
pub struct LiveState {
    pub receiver: LiveReceiver,
    pub engine: ViewerEngine,
    pub scenario: Scenario,
    pub current: Option<Current>,
    pub frames: u64,
}

/// What the open-file dialog is choosing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choosing {
    Log,
    Avatar,
    /// Where to export the loaded log (a save dialog).
    Export,
}

impl Choosing {
    /// Which files the dialog lists (folders always).
    fn accepts(self, path: &Path) -> bool {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match self {
            Self::Log => ext.as_deref() == Some("nemolog"),
            Self::Avatar => matches!(ext.as_deref(), Some("glb" | "gltf" | "vrm")),
            Self::Export => matches!(ext.as_deref(), Some("glb" | "gltf" | "bvh")),
        }
    }
}

/// The whole viewer, independent of eframe.
#[derive(Debug)]
pub struct ViewerState {
    model: &'static HmdNemo,
    pub player: Option<Player<ViewerEngine>>,
    pub live: Option<LiveState>,
    pub avatar: Avatar,
    pub retargeter: Retargeter,
    pub camera: OrbitCamera,
    pub toggles: Toggles,
    pub playing: bool,
    /// Playback speed (1 = real time).
    pub speed: f32,
    pub looping: bool,
    /// Seconds of log time not yet stepped.
    pending_s: f64,
    pub status: String,
    pub open_path: String,
    pub given_height_m: f32,
    frame: FrameData,
    skin: SkinPose,
    /// Whether a wgpu renderer is installed (false under egui_kittest without wgpu).
    pub render_enabled: bool,
    /// The open-file dialog while it is shown.
    pub file_dialog: Option<(Choosing, egui_file::FileDialog)>,
    /// A new avatar whose GPU meshes the window must rebuild before the next frame.
    pub avatar_changed: bool,
    /// "Send OSC": each stepped frame's trackers to a receiver (VRChat's OSC Trackers), with
    /// the settings `nemo live` takes.
    pub osc: Option<OscSender>,
    pub osc_target: String,
    pub osc_trackers: String,
}

impl ViewerState {
    pub fn new(model: &'static HmdNemo, avatar: Avatar) -> Result<Self> {
        let retargeter = Retargeter::new(&avatar, &nemo_core::skeleton::Skeleton::neutral())?;
        Ok(Self {
            model,
            player: None,
            live: None,
            avatar,
            retargeter,
            camera: OrbitCamera::default(),
            toggles: Toggles::default(),
            playing: false,
            speed: 1.0,
            looping: true,
            pending_s: 0.0,
            status: String::new(),
            open_path: String::new(),
            given_height_m: 1.745,
            frame: FrameData::default(),
            skin: SkinPose::default(),
            render_enabled: false,
            file_dialog: None,
            avatar_changed: false,
            osc: None,
            osc_target: format!("127.0.0.1:{VRCHAT_OSC_PORT}"),
            osc_trackers: "hip,feet".into(),
        })
    }

    /// Replace the avatar (errors go to the status line as well as to the caller): the bone map
    /// and calibration are redone for the current body; the window rebuilds the GPU meshes.
    pub fn open_avatar(&mut self, path: &Path) -> Result<()> {
        let skeleton = self.engine_skeleton().unwrap_or_else(nemo_core::skeleton::Skeleton::neutral);
        let result =
            Avatar::load(path).map_err(anyhow::Error::from).and_then(|a| Ok((Retargeter::new(&a, &skeleton)?, a)));
        match result {
            Ok((retargeter, avatar)) => {
                self.status = format!(
                    "avatar {}: {} bones ({}), {} triangles",
                    path.display(),
                    avatar.skeleton.joints.len(),
                    retargeter.map.preset.name(),
                    avatar.indices.len() / 3
                );
                self.avatar = avatar;
                self.retargeter = retargeter;
                self.avatar_changed = true;
                Ok(())
            }
            Err(e) => {
                self.status = format!("{e:#}");
                Err(e)
            }
        }
    }

    /// A dropped or chosen file: an avatar by its extension, else a log.
    pub fn open_file(&mut self, path: &Path) -> Result<()> {
        if Choosing::Avatar.accepts(path) { self.open_avatar(path) } else { self.open_log(path) }
    }

    /// Show the open-file dialog for logs or avatars, starting in the folder of the last one.
    pub fn browse(&mut self, choosing: Choosing) {
        let start = match choosing {
            Choosing::Log | Choosing::Export => PathBuf::from(self.open_path.trim()),
            Choosing::Avatar => self.avatar.path.clone(),
        };
        let folder = start.parent().filter(|p| p.is_dir()).map(Path::to_path_buf);
        let dialog = match choosing {
            Choosing::Export => egui_file::FileDialog::save_file().default_filename("body.glb"),
            _ => egui_file::FileDialog::open_file(),
        };
        let mut dialog = dialog
            .title(match choosing {
                Choosing::Log => "Open a tracking log (.nemolog)",
                Choosing::Avatar => "Open a humanoid avatar (.glb, .gltf, .vrm)",
                Choosing::Export => "Export the motion (.glb or .gltf: animation on the avatar; .bvh: NeMo-22)",
            })
            .show_files_filter(Box::new(move |p: &Path| choosing.accepts(p)))
            .show_rename(false)
            .show_new_folder(false);
        if let Some(f) = folder {
            dialog = dialog.initial_path(f);
        }
        dialog.open();
        self.file_dialog = Some((choosing, dialog));
    }

    fn file_dialog_ui(&mut self, ctx: &egui::Context) {
        let Some((choosing, dialog)) = &mut self.file_dialog else { return };
        let choosing = *choosing;
        let chosen = if dialog.show(ctx).selected() { dialog.path().map(Path::to_path_buf) } else { None };
        let closed = !dialog.visible();
        if let Some(path) = chosen {
            self.file_dialog = None;
            let _ = match choosing {
                Choosing::Log => self.open_log(&path),
                Choosing::Avatar => self.open_avatar(&path),
                Choosing::Export => self.export(&path),
            };
        } else if closed {
            self.file_dialog = None;
        }
    }

    /// The body the running engine animates (the live stream's, else the log's), if any.
    fn engine_skeleton(&self) -> Option<nemo_core::skeleton::Skeleton> {
        match (&self.live, &self.player) {
            (Some(live), _) => Some(live.engine.skeleton()),
            (None, Some(p)) => Some(p.skeleton()),
            _ => None,
        }
    }

    /// Export the loaded log with the current settings and avatar (the status line says how it
    /// went).
    pub fn export(&mut self, path: &Path) -> Result<()> {
        let result = match &self.player {
            Some(p) => crate::export::export_log(p, &self.avatar, path),
            None => Err(anyhow::anyhow!("no log loaded to export")),
        };
        match result {
            Ok(summary) => {
                self.status = summary;
                Ok(())
            }
            Err(e) => {
                self.status = format!("{e:#}");
                Err(e)
            }
        }
    }

    /// Open a log (errors go to the status line as well as to the caller).
    pub fn open_log(&mut self, path: &Path) -> Result<()> {
        let result = read_log(path)
            .map_err(anyhow::Error::from)
            .and_then(|log| Player::new(&log, &path.display().to_string(), viewer_engine(self.model)));
        match result {
            Ok(player) => {
                self.status = format!("{}: {} frames at 60 Hz", path.display(), player.len());
                self.open_path = path.display().to_string();
                self.player = Some(player);
                self.pending_s = 0.0;
                Ok(())
            }
            Err(e) => {
                self.status = format!("{e:#}");
                Err(e)
            }
        }
    }

    pub fn listen(&mut self, addr: SocketAddr) -> Result<()> {
        let receiver = LiveReceiver::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
        self.status = format!("listening on {}", receiver.local_addr().unwrap_or(addr));
        self.live = Some(LiveState {
            receiver,
            engine: viewer_engine(self.model),
            scenario: Scenario::Ht,
            current: None,
            frames: 0,
        });
        Ok(())
    }

    /// The frame on screen: the live stream's when listening, else the log's.
    pub fn current(&self) -> Option<Current> {
        match &self.live {
            Some(live) => live.current,
            None => self.player.as_ref().and_then(|p| p.current().copied()),
        }
    }

    /// The hand targets on screen (what the HT toggle dims).
    pub fn hand_targets(&self) -> [Option<HandTarget>; 2] {
        self.current().map(|c| hand_targets(&c)).unwrap_or([None, None])
    }

    /// Advance playback by `dt_s` of wall time (steps the network once per 60 Hz frame).
    pub fn advance(&mut self, dt_s: f64) {
        let stepped = self.poll_live() + self.advance_player(dt_s);
        if stepped > 0 {
            self.send_osc();
        }
    }

    /// Turn "Send OSC" on with the target and trackers in the side panel (errors go to the
    /// status line), or off.
    pub fn set_osc(&mut self, on: bool) -> Result<()> {
        if !on {
            self.osc = None;
            return Ok(());
        }
        let result = (|| -> Result<OscSender> {
            let target: std::net::SocketAddr =
                self.osc_target.trim().parse().map_err(|e| anyhow::anyhow!("OSC target '{}': {e}", self.osc_target))?;
            let trackers = Tracker::parse_list(&self.osc_trackers).map_err(|e| anyhow::anyhow!("OSC trackers: {e}"))?;
            Ok(OscSender::new(target, trackers)?)
        })();
        match result {
            Ok(s) => {
                self.osc = Some(s);
                Ok(())
            }
            Err(e) => {
                self.status = format!("{e:#}");
                Err(e)
            }
        }
    }

    /// The frame on screen to the OSC receiver (once per stepped frame batch: the latest).
    fn send_osc(&mut self) {
        let Some(current) = self.current() else { return };
        if let Some(osc) = &mut self.osc {
            if let Err(e) = osc.send(&current.output.body, &current.recorded.head) {
                self.status = e;
            }
        }
    }

    /// Playback frames stepped for `dt_s` of wall time.
    fn advance_player(&mut self, dt_s: f64) -> usize {
        let mut stepped = 0;
        let Some(player) = &mut self.player else { return 0 };
        if !self.playing || self.live.is_some() {
            return 0;
        }
        self.pending_s += dt_s * f64::from(self.speed);
        // A stalled UI must not queue seconds of frames: at most a quarter second per call.
        self.pending_s = self.pending_s.min(0.25 * f64::from(self.speed.max(1.0)));
        while self.pending_s >= 1.0 / FPS {
            self.pending_s -= 1.0 / FPS;
            if player.index() + 1 >= player.len() {
                if self.looping {
                    player.seek(0);
                } else {
                    self.playing = false;
                    break;
                }
            } else {
                player.step_forward();
            }
            stepped += 1;
        }
        stepped
    }

    fn poll_live(&mut self) -> usize {
        let mut stepped = 0;
        let Some(live) = &mut self.live else { return 0 };
        let frustum = Frustum::default();
        for resampled in live.receiver.poll() {
            let seen = frustum.apply(&resampled.hmd, live.scenario);
            let output: StepOutput = live.engine.step(&seen);
            live.current = Some(Current {
                index: live.frames as usize,
                output,
                seen,
                recorded: resampled.hmd,
                ground_truth_m: None,
            });
            live.frames += 1;
            stepped += 1;
        }
        stepped
    }

    fn sync_retargeter(&mut self) {
        let Some(skeleton) = self.engine_skeleton() else { return };
        if (skeleton.height_m() - self.retargeter.calibrated_height_m).abs() > 1e-4 {
            match Retargeter::new(&self.avatar, &skeleton) {
                Ok(r) => self.retargeter = r,
                Err(e) => self.status = e.to_string(),
            }
        }
    }

    /// The scene for the current frame at this aspect ratio.
    pub fn frame_data(&mut self, aspect: f32, height_px: f32) -> Option<FrameData> {
        self.sync_retargeter();
        let current = self.current()?;
        self.camera.follow_pelvis(current.output.body.root_m);
        let frustum = self.player.as_ref().map(|p| p.frustum).unwrap_or_default();
        build_frame(
            &current,
            &self.toggles,
            &self.retargeter,
            &self.camera,
            aspect,
            height_px,
            &frustum,
            &mut self.skin,
            &mut self.frame,
        );
        Some(self.frame.clone())
    }

    fn keyboard(&mut self, ui: &egui::Ui) {
        // Shortcuts only when no text field has focus.
        if ui.ctx().memory(|m| m.focused().is_some()) {
            return;
        }
        let (space, left, right, home, end, faster, slower) = ui.input(|i| {
            (
                i.key_pressed(egui::Key::Space),
                i.key_pressed(egui::Key::ArrowLeft),
                i.key_pressed(egui::Key::ArrowRight),
                i.key_pressed(egui::Key::Home),
                i.key_pressed(egui::Key::End),
                i.key_pressed(egui::Key::Plus) || i.key_pressed(egui::Key::Equals),
                i.key_pressed(egui::Key::Minus),
            )
        });
        if space {
            self.playing = !self.playing;
        }
        if faster {
            self.speed = (self.speed * 2.0).min(8.0);
        }
        if slower {
            self.speed = (self.speed / 2.0).max(0.125);
        }
        if let Some(p) = &mut self.player {
            let i = p.index();
            if left {
                p.seek(i.saturating_sub(1));
            }
            if right {
                p.seek(i + 1);
            }
            if home {
                p.seek(0);
            }
            if end {
                p.seek(p.len() - 1);
            }
        }
    }

    /// Draw the whole UI and advance time by the frame's `dt`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let dt = ui.input(|i| f64::from(i.stable_dt)).min(0.1);
        self.advance(dt);
        self.keyboard(ui);
        let dropped: Vec<PathBuf> = ui.input(|i| {
            i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect()
        });
        if let Some(path) = dropped.first() {
            let _ = self.open_file(path);
        }
        self.file_dialog_ui(ui.ctx());
        egui::Panel::top("transport").show(ui, |ui| self.transport_ui(ui));
        egui::Panel::left("settings").default_size(230.0).show(ui, |ui| self.settings_ui(ui));
        egui::Panel::bottom("plots").default_size(190.0).resizable(true).show(ui, |ui| self.plots_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| self.viewport_ui(ui));
        if self.playing || self.live.is_some() {
            ui.ctx().request_repaint();
        }
    }

    fn transport_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let label = if self.playing { "Pause" } else { "Play" };
            if ui.button(label).on_hover_text("Space").clicked() {
                self.playing = !self.playing;
            }
            if let Some(p) = &mut self.player {
                if ui.button("Prev").on_hover_text("previous frame (Left)").clicked() {
                    let i = p.index();
                    p.seek(i.saturating_sub(1));
                }
                if ui.button("Next").on_hover_text("next frame (Right)").clicked() {
                    p.step_forward();
                }
                let mut index = p.index();
                let last = p.len() - 1;
                let slider = egui::Slider::new(&mut index, 0..=last).text("frame");
                if ui.add(slider).on_hover_text("timeline: drag to scrub").changed() {
                    p.seek(index);
                }
                ui.label(format!("{:6.2} s / {:.2} s", p.time_s(), last as f64 / FPS));
            }
            ui.add(egui::Slider::new(&mut self.speed, 0.125..=8.0).logarithmic(true).text("speed"));
            ui.checkbox(&mut self.looping, "loop");
        });
        if !self.status.is_empty() {
            ui.label(&self.status);
        }
        let faults = match (&self.live, &self.player) {
            (Some(live), _) => Some(live.engine.faults()),
            (None, Some(p)) => Some(p.engine().faults()),
            (None, None) => None,
        };
        if let Some(f) = faults.filter(FaultCounts::any) {
            // The fault policy kept the body going; say what it did rather than hide it.
            ui.colored_label(egui::Color32::from_rgb(230, 140, 40), format!("faults: {f}"))
                .on_hover_text("held: the head could not be used, the last good frame was fed; bad outputs: the network's body was not finite or out of range, the previous body stayed");
        }
    }

    fn settings_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Log");
        ui.horizontal(|ui| {
            let label = ui.label("path");
            ui.add(egui::TextEdit::singleline(&mut self.open_path).desired_width(150.0)).labelled_by(label.id);
            if ui.button("Open").clicked() {
                let path = PathBuf::from(self.open_path.trim());
                let _ = self.open_log(&path);
            }
        });
        ui.horizontal(|ui| {
            if ui.button("Browse…").on_hover_text("choose a .nemolog").clicked() {
                self.browse(Choosing::Log);
            }
            let export = ui.add_enabled(self.player.is_some(), egui::Button::new("Export…"));
            if export.on_hover_text("write the log's motion as .glb / .gltf (on this avatar) or .bvh, with the current fit and scenario").clicked() {
                self.browse(Choosing::Export);
            }
        });
        ui.label("or drop a .nemolog (or an avatar .glb) on the window");
        ui.separator();
        let mut on = self.osc.is_some();
        let toggle = ui.checkbox(&mut on, "Send OSC (VRChat trackers)").on_hover_text(
            "each frame's trackers as VRChat's OSC Trackers read them: Unity's frame, Euler Z-X-Y degrees",
        );
        if toggle.changed() {
            let _ = self.set_osc(on);
        }
        ui.add_enabled_ui(self.osc.is_none(), |ui| {
            ui.horizontal(|ui| {
                let label = ui.label("to");
                ui.add(egui::TextEdit::singleline(&mut self.osc_target).desired_width(130.0)).labelled_by(label.id);
            });
            ui.horizontal(|ui| {
                let label = ui.label("trackers");
                ui.add(egui::TextEdit::singleline(&mut self.osc_trackers).desired_width(130.0))
                    .labelled_by(label.id)
                    .on_hover_text("any of hip, chest, feet, knees, elbows");
            });
        });
        if let Some(osc) = &self.osc {
            ui.label(format!("sent {} bundles, {} send errors", osc.sent, osc.send_errors));
        }
        if let Some(live) = &mut self.live {
            ui.separator();
            ui.heading("Live (UDP)");
            let s = &live.receiver.stats;
            ui.label(format!(
                "packets {}\nframes out (60 Hz) {}\nmalformed {}\nout of order {}\nrestarts {}",
                s.packets, s.frames_out, s.malformed, s.out_of_order, s.restarts
            ));
            if let Some(e) = &s.last_error {
                ui.label(egui::RichText::new(e).small());
            }
            ui.horizontal(|ui| {
                ui.radio_value(&mut live.scenario, Scenario::Mc, "MC");
                ui.radio_value(&mut live.scenario, Scenario::Ht, "HT");
            });
        }
        if let Some(p) = &mut self.player {
            ui.separator();
            ui.heading("Tracking");
            let mut settings = p.settings();
            ui.horizontal(|ui| {
                ui.radio_value(&mut settings.scenario, Scenario::Mc, "MC")
                    .on_hover_text("motion controllers: always tracked");
                ui.radio_value(&mut settings.scenario, Scenario::Ht, "HT")
                    .on_hover_text("hand tracking: hands outside the headset's field of view are hidden");
            });
            ui.label("user height");
            let estimated = matches!(settings.height, UserHeight::Estimate);
            ui.horizontal(|ui| {
                if ui.radio(estimated, "estimated").clicked() {
                    settings.height = UserHeight::Estimate;
                }
                if ui.radio(!estimated, "given").clicked() {
                    settings.height = UserHeight::Given(self.given_height_m);
                }
            });
            if !estimated {
                let r = ui.add(egui::Slider::new(&mut self.given_height_m, 1.2..=2.2).text("m"));
                if r.drag_stopped() || r.lost_focus() {
                    settings.height = UserHeight::Given(self.given_height_m);
                }
            }
            let has_fit = p.engine().has_fit();
            ui.add_enabled_ui(has_fit, |ui| {
                egui::ComboBox::from_label("fit").selected_text(settings.fit.label()).show_ui(ui, |ui| {
                    for choice in FitChoice::ALL {
                        ui.selectable_value(&mut settings.fit, choice, choice.label());
                    }
                });
            })
            .response
            .on_disabled_hover_text("the fit (nemo-fit) is not wired into this build");
            if let Err(e) = p.set_settings(settings) {
                self.status = format!("{e:#}");
            }
        }
        ui.separator();
        ui.heading("Show");
        let has_gt = self.player.as_ref().is_some_and(Player::has_ground_truth);
        ui.checkbox(&mut self.toggles.avatar, "avatar");
        ui.add_enabled(has_gt, egui::Checkbox::new(&mut self.toggles.ground_truth, "ground truth (green)"));
        ui.checkbox(&mut self.toggles.network, "network body (yellow)");
        ui.checkbox(&mut self.toggles.frustum, "headset frustum");
        ui.checkbox(&mut self.toggles.hand_targets, "hand targets");
        ui.checkbox(&mut self.toggles.forecasts, "forecasts of hidden hands (orange)");
        ui.checkbox(&mut self.camera.follow, "camera follows");
        ui.separator();
        ui.label(format!(
            "avatar: {}\n{} ({} bones)",
            self.avatar.path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default(),
            self.retargeter.map.preset.name(),
            self.avatar.skeleton.joints.len()
        ));
        if ui.button("Avatar…").on_hover_text("load a humanoid .glb / .gltf / .vrm").clicked() {
            self.browse(Choosing::Avatar);
        }
        ui.label(
            egui::RichText::new("drag: orbit, right-drag: pan, wheel: zoom\nkeys: Space, Left/Right, Home, End, +/-")
                .small(),
        );
    }

    fn plots_ui(&mut self, ui: &mut egui::Ui) {
        let Some(p) = &self.player else {
            ui.label("no log");
            return;
        };
        let upto = p.stats.len().min(p.index() + 1);
        let stats = &p.stats[..upto];
        let series = |f: &dyn Fn(&crate::playback::FrameStats) -> Option<f64>| -> Vec<[f64; 2]> {
            stats.iter().enumerate().filter_map(|(k, s)| Some([k as f64 / FPS, f(s)?])).collect()
        };
        let width = (ui.available_width() / 3.0 - 8.0).max(100.0);
        ui.horizontal(|ui| {
            Plot::new("errors").width(width).legend(Legend::default()).show(ui, |plot| {
                plot.line(Line::new("MPJPE cm", PlotPoints::from(series(&|s| s.mpjpe_cm))));
                plot.line(Line::new("head+hands cm", PlotPoints::from(series(&|s| s.head_hands_cm))));
            });
            Plot::new("visibility").width(width).legend(Legend::default()).show(ui, |plot| {
                plot.line(Line::new(
                    "left seen",
                    PlotPoints::from(series(&|s| Some(f64::from(u8::from(s.visible[0]))))),
                ));
                plot.line(Line::new(
                    "right seen",
                    PlotPoints::from(series(&|s| Some(1.1 * f64::from(u8::from(s.visible[1]))))),
                ));
            });
            Plot::new("compute").width(width).legend(Legend::default()).show(ui, |plot| {
                plot.line(Line::new("network ms", PlotPoints::from(series(&|s| Some(s.network_ms)))));
                plot.line(Line::new("fit ms", PlotPoints::from(series(&|s| Some(s.fit_ms)))));
            });
        });
    }

    fn viewport_ui(&mut self, ui: &mut egui::Ui) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            self.camera.orbit(d.x, d.y);
        }
        if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
            let d = response.drag_delta();
            self.camera.pan(d.x, d.y);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll);
            }
        }
        ui.painter().rect_filled(rect, 0.0, egui::Color32::from_rgb(111, 115, 124));
        let aspect = rect.width() / rect.height().max(1.0);
        let height_px = rect.height() * ui.ctx().pixels_per_point();
        let Some(frame) = self.frame_data(aspect, height_px) else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "open a .nemolog",
                egui::FontId::proportional(18.0),
                egui::Color32::WHITE,
            );
            return;
        };
        if self.render_enabled {
            ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, SceneCallback { frame }));
        } else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "(no 3D renderer)",
                egui::FontId::proportional(14.0),
                egui::Color32::WHITE,
            );
        }
    }
}

/// One frame's data handed to the long-lived renderer in egui-wgpu's callback resources.
struct SceneCallback {
    frame: FrameData,
}

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &eframe::wgpu::Device,
        queue: &eframe::wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut eframe::wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<eframe::wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<SceneRenderer>() {
            renderer.prepare(device, queue, &self.frame);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut eframe::wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(renderer) = resources.get::<SceneRenderer>() {
            renderer.draw(render_pass);
        }
    }
}

struct ViewerApp {
    state: ViewerState,
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.state.ui(ui);
        if std::mem::take(&mut self.state.avatar_changed)
            && let Some(rs) = frame.wgpu_render_state()
        {
            match SceneRenderer::new(&rs.device, rs.target_format, &self.state.avatar) {
                Ok(renderer) => {
                    rs.renderer.write().callback_resources.insert(renderer);
                }
                Err(e) => self.state.status = format!("{e:#}"),
            }
        }
    }
}

/// Open the window (needs a display).
pub fn run_window(launch: Launch) -> Result<()> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        anyhow::bail!(
            "no display (DISPLAY and WAYLAND_DISPLAY are unset): use --screenshot, --record or --bench, or run under xvfb-run"
        );
    }
    let model = load_model(&launch.weights)?;
    let avatar = Avatar::load_or_mannequin(launch.avatar.as_deref())?;
    let mut state = ViewerState::new(model, avatar)?;
    if let Some(log) = &launch.log {
        state.open_log(log)?;
        state.playing = true;
        if let (Some(s), Some(p)) = (launch.scenario, &mut state.player) {
            let mut settings = p.settings();
            settings.scenario = s;
            p.set_settings(settings)?;
        }
    }
    if let Some(addr) = launch.listen {
        state.listen(addr)?;
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 820.0]).with_title("nemo-viewer"),
        // The scene's depth buffer: egui-wgpu attaches it to the pass the callback draws in.
        depth_buffer: 32,
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(egui_wgpu::WgpuSetupCreateNew {
                native_adapter_selector: Some(std::sync::Arc::new(|adapters, surface| {
                    crate::render::adapter::choose(adapters, surface).cloned().ok_or_else(|| {
                        format!(
                            "no adapter can draw to this window (found: {})",
                            crate::render::adapter::describe(adapters)
                        )
                    })
                })),
                ..egui_wgpu::WgpuSetupCreateNew::without_display_handle()
            }),
            ..Default::default()
        },
        ..Default::default()
    };
    eframe::run_native(
        "nemo-viewer",
        options,
        Box::new(move |cc| {
            if let Some(rs) = cc.wgpu_render_state.as_ref() {
                let renderer = SceneRenderer::new(&rs.device, rs.target_format, &state.avatar)
                    .map_err(|e| -> Box<dyn std::error::Error + Send + Sync> { e.to_string().into() })?;
                rs.renderer.write().callback_resources.insert(renderer);
                state.render_enabled = true;
            }
            Ok(Box::new(ViewerApp { state }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window failed: {e}"))
}
