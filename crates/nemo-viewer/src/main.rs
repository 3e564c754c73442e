//! `nemo-viewer`: the window (eframe), or headless `--screenshot`, `--record`, `--bench`.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use nemo_viewer::headless::{Headless, bench, default_weights, record, screenshot};

#[derive(Parser, Debug)]
#[command(name = "nemo-viewer", about = "A skinned avatar driven live by HMD-NeMo from a tracking log or a UDP stream")]
struct Args {
    /// A tracking log (.nemolog), any rate.
    #[arg(long)]
    log: Option<PathBuf>,
    /// HMD-NeMo weights.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// A humanoid glTF 2.0 avatar (.glb or .gltf); default: the generated mannequin.
    #[arg(long)]
    avatar: Option<PathBuf>,
    /// Write the generated mannequin to this .glb file and exit (to open it in Blender, or
    /// to start an avatar of your own from its bones).
    #[arg(long)]
    write_mannequin: Option<PathBuf>,
    /// Take frames over UDP at this address (one .nemolog frame line per datagram).
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// With --screenshot: the frame to render (60 Hz index).
    #[arg(long, default_value_t = 0)]
    frame: usize,
    /// Render one frame to this PNG and exit.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Render the whole log to this animated PNG and exit.
    #[arg(long)]
    record: Option<PathBuf>,
    /// With --record: frames per second of the animation (the network still runs at 60).
    #[arg(long, default_value_t = 30)]
    record_fps: u32,
    /// Render this many frames offscreen and report the speed.
    #[arg(long)]
    bench: Option<usize>,
    /// With --bench: write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Image size for --screenshot, --record and --bench.
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Hand tracking (field of view applied) or motion controllers; default: the log's.
    #[arg(long)]
    scenario: Option<nemo_core::visibility::Scenario>,
    /// Show the network's raw body as a stick figure.
    #[arg(long)]
    show_network: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let weights = args.weights.clone().unwrap_or_else(default_weights);
    if let Some(out) = &args.write_mannequin {
        let glb = nemo_avatar::mannequin::mannequin_glb(&nemo_core::skeleton::Skeleton::neutral());
        std::fs::write(out, glb).with_context(|| format!("cannot write {}", out.display()))?;
        println!("mannequin -> {}", out.display());
        return Ok(());
    }
    let headless = args.screenshot.is_some() || args.record.is_some() || args.bench.is_some();
    if headless {
        let log = args.log.clone().context("--screenshot, --record and --bench need --log FILE")?;
        let mut h = Headless::new(&weights, &log, args.avatar.as_deref())?;
        if let Some(s) = args.scenario {
            let mut settings = h.player.settings();
            settings.scenario = s;
            h.player.set_settings(settings)?;
        }
        h.toggles.network = args.show_network;
        eprintln!("adapter: {}", h.gpu.adapter);
        if let Some(out) = &args.screenshot {
            screenshot(&mut h, args.frame, out, args.width, args.height)?;
            println!("screenshot of frame {} -> {}", args.frame, out.display());
        }
        if let Some(out) = &args.record {
            let frames = record(&mut h, out, args.width, args.height, args.record_fps)?;
            println!("{frames} frames at {} fps -> {}", args.record_fps, out.display());
        }
        if let Some(frames) = args.bench {
            let report = bench(&mut h, frames.max(1), args.width, args.height)?;
            let json = serde_json::to_string_pretty(&report)?;
            println!("{json}");
            if let Some(out) = &args.json {
                std::fs::write(out, format!("{json}\n")).with_context(|| format!("cannot write {}", out.display()))?;
            }
        }
        return Ok(());
    }
    nemo_viewer::app::run_window(nemo_viewer::app::Launch {
        weights,
        avatar: args.avatar,
        log: args.log,
        listen: args.listen,
        scenario: args.scenario,
    })
}
