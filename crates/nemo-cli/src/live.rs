//! `nemo live`: a headless bridge from a headset's stream to full-body trackers over OSC, the
//! protocol VRChat reads (`nemo_avatar::osc`; docs/vrchat.md). Input: `.nemolog` frame lines
//! over UDP (`--listen`), or a log replayed at its own pace (`--log F --realtime`), both through
//! an `OnlineResampler` to 60 Hz; each 60 Hz frame runs HMD-NeMo and its refinement and goes out
//! as one timetagged OSC bundle. Runs until Ctrl-C (or `--seconds`), prints a status line every
//! few seconds and the counters at the end; an absent OSC receiver is counted, never fatal.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use nemo_avatar::live::LiveReceiver;
use nemo_avatar::osc::{OscSender, Tracker, world_rotations};
use nemo_core::log::{OnlineResampler, ResampledFrame, parse_log};
use nemo_core::model::{HmdNemo, UserHeight};
use nemo_fit::refine::{FitMode, RefinedSession};

#[derive(clap::Args)]
pub struct Args {
    /// HMD-NeMo weights: weights/nemo.pt or .safetensors.
    #[arg(long)]
    weights: PathBuf,
    /// Receive one `.nemolog` frame line per UDP datagram here (any rate).
    #[arg(long, conflicts_with = "log")]
    listen: Option<SocketAddr>,
    /// Replay this log instead (with --realtime: at its own pace).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Replay --log at its timestamps' pace (required with --log).
    #[arg(long, requires = "log")]
    realtime: bool,
    /// Replay faster (2: twice its pace); the bodies are the same, only the wall clock changes.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Send the OSC bundles here (VRChat listens on 127.0.0.1:9000).
    #[arg(long, default_value = "127.0.0.1:9000")]
    osc: SocketAddr,
    /// Trackers to send: any of hip, chest, feet, knees, elbows (VRChat advises few).
    #[arg(long, default_value = "hip,feet")]
    trackers: String,
    /// The user's height [m] (default: estimated from the headset's height).
    #[arg(long)]
    user_height: Option<f32>,
    /// Scale positions by the user's height over this avatar height [m], as VRChat's example
    /// does (default: real-world metres, unscaled).
    #[arg(long)]
    avatar_height: Option<f32>,
    /// Refinement onto the observed head and hands: none, l2, robust, auto.
    #[arg(long, default_value = "auto")]
    fit: FitMode,
    /// Keep the weight matrices as bf16 (f32 arithmetic): half the bytes a frame reads, so a
    /// frame whose weights left the caches while the bridge waited for the next datagram
    /// takes about half as long (BENCHMARKS.md, "nemo live"); bodies within a degree of f32's.
    #[arg(long)]
    bf16: bool,
    /// Seconds between status lines.
    #[arg(long, default_value_t = 5.0)]
    status_every: f64,
    /// Stop after this many seconds (default: run until Ctrl-C, or the end of --log).
    #[arg(long)]
    seconds: Option<f64>,
    /// Write what each bundle carried, per frame, as JSON Lines (OpenXR frame: the joints and
    /// world rotations behind each tracker, and the head): what a test compares the received
    /// trackers with.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write the counters and the latency and output-interval statistics here as JSON.
    #[arg(long)]
    stats_json: Option<PathBuf>,
}

/// Where headset frames come from.
enum Source {
    Udp(LiveReceiver),
    Replay {
        frames: Vec<nemo_core::log::LogFrame>,
        next: usize,
        started: Instant,
        t0: f64,
        speed: f64,
        resampler: OnlineResampler,
    },
}

impl Source {
    /// The 60 Hz frames ready within `timeout`, each with when the input that completed it
    /// arrived; `None` once a replay has ended.
    fn next(&mut self, timeout: Duration) -> Option<Vec<(ResampledFrame, Instant)>> {
        match self {
            Self::Udp(r) => Some(r.wait(timeout)),
            Self::Replay { frames, next, started, t0, speed, resampler } => {
                let f = frames.get(*next)?;
                let due = Duration::from_secs_f64(((f.time_s - *t0) / *speed).max(0.0));
                if let Some(wait) = due.checked_sub(started.elapsed()) {
                    std::thread::sleep(wait.min(timeout));
                    if wait > timeout {
                        return Some(Vec::new());
                    }
                }
                let arrived = Instant::now();
                *next += 1;
                let _ = resampler.push(f.time_s, f.hmd);
                Some(resampler.drain().map(|r| (r, arrived)).collect())
            }
        }
    }
}

/// Counters and timings.
#[derive(Default)]
struct Counters {
    frames_out: u64,
    latency_s: Vec<f64>,
    intervals_s: Vec<f64>,
    last_sent: Option<Instant>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

pub fn run(args: &Args) -> Result<()> {
    let trackers = Tracker::parse_list(&args.trackers).map_err(|e| anyhow::anyhow!("--trackers: {e}"))?;
    anyhow::ensure!(args.speed > 0.0 && args.speed.is_finite(), "--speed must be positive, got {}", args.speed);
    let loaded = HmdNemo::load(&args.weights)?;
    let model = if args.bf16 { loaded.to_bf16() } else { loaded };
    let mut session = RefinedSession::new(&model, args.fit);
    session.session_mut().set_user_height(match args.user_height {
        Some(h) => UserHeight::Given(h),
        None => UserHeight::Estimate,
    })?;
    let mut source = match (&args.listen, &args.log) {
        (Some(addr), _) => Source::Udp(LiveReceiver::bind(*addr).with_context(|| format!("cannot listen on {addr}"))?),
        (None, Some(path)) => {
            anyhow::ensure!(
                args.realtime,
                "--log needs --realtime (nemo live replays at the log's pace; nemo run processes a log offline)"
            );
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            let log = parse_log(&text, &path.display().to_string())?;
            anyhow::ensure!(!log.frames.is_empty(), "{}: the log has no frames", path.display());
            let t0 = log.frames[0].time_s;
            Source::Replay {
                frames: log.frames,
                next: 0,
                started: Instant::now(),
                t0,
                speed: args.speed,
                resampler: OnlineResampler::new(60.0),
            }
        }
        (None, None) => anyhow::bail!("give --listen HOST:PORT or --log FILE --realtime"),
    };
    let mut out = OscSender::new(args.osc, trackers.clone()).context("cannot open a UDP socket")?;
    let mut record = match &args.record {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot write {}", p.display()))?,
        )),
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst)).context("cannot install the Ctrl-C handler")?;
    }
    println!(
        "nemo live: {} -> OSC {} ({}), fit {}; Ctrl-C stops",
        match (&args.listen, &args.log) {
            (Some(a), _) => format!("UDP {a}"),
            (_, Some(p)) => format!("{} at {}x", p.display(), args.speed),
            _ => String::new(),
        },
        args.osc,
        trackers.iter().map(|t| t.name()).collect::<Vec<_>>().join(", "),
        args.fit
    );
    let started = Instant::now();
    let (mut last_status, mut frames_at_status, mut packets_at_status) = (Instant::now(), 0u64, 0u64);
    let mut c = Counters::default();
    let mut replayed = 0u64;
    while !stop.load(Ordering::SeqCst) && args.seconds.is_none_or(|s| started.elapsed().as_secs_f64() < s) {
        let Some(frames) = source.next(Duration::from_millis(50)) else { break };
        for (frame, arrived) in frames {
            if frame.restarted {
                session.reset();
            }
            let body = *session.step(&frame.hmd);
            let scale = match args.avatar_height {
                Some(a) if a > 0.0 => session.session().skeleton().height_m() / a,
                _ => 1.0,
            };
            out.scale = scale;
            out.send(&body, &frame.hmd.head).map_err(|e| anyhow::anyhow!(e))?;
            let sent = Instant::now();
            c.latency_s.push(sent.duration_since(arrived).as_secs_f64());
            if let Some(prev) = c.last_sent.replace(sent) {
                c.intervals_s.push(sent.duration_since(prev).as_secs_f64());
            }
            c.frames_out += 1;
            if let Some(r) = &mut record {
                let world = world_rotations(&body);
                let trackers_json: serde_json::Map<String, serde_json::Value> = trackers
                    .iter()
                    .map(|t| {
                        let j = t.joint();
                        (
                            t.number().to_string(),
                            serde_json::json!({"p": body.joints_m[j].to_array(), "q": world[j].to_array()}),
                        )
                    })
                    .collect();
                let line = serde_json::json!({
                    "t": frame.time_s,
                    "scale": scale,
                    "trackers": trackers_json,
                    "head": {"p": frame.hmd.head.position_m.to_array(), "q": frame.hmd.head.rotation.to_array()},
                });
                writeln!(r, "{line}")?;
            }
        }
        if let Source::Replay { next, .. } = &source {
            replayed = *next as u64;
        }
        if last_status.elapsed().as_secs_f64() >= args.status_every {
            let dt = last_status.elapsed().as_secs_f64();
            let packets = match &source {
                Source::Udp(r) => r.stats.packets,
                Source::Replay { .. } => replayed,
            };
            let mut recent: Vec<f64> =
                c.latency_s[c.latency_s.len().saturating_sub((c.frames_out - frames_at_status) as usize)..].to_vec();
            recent.sort_by(f64::total_cmp);
            println!(
                "{}",
                status_line(
                    &source,
                    &c,
                    out.send_errors,
                    (packets - packets_at_status) as f64 / dt,
                    (c.frames_out - frames_at_status) as f64 / dt,
                    percentile(&recent, 0.5)
                )
            );
            (last_status, frames_at_status, packets_at_status) = (Instant::now(), c.frames_out, packets);
        }
    }
    if let Some(r) = &mut record {
        r.flush()?;
    }
    // Send errors: no receiver (ICMP port unreachable) or a full buffer, counted by the sender.
    let summary = summary(&source, &mut c, out.send_errors, started.elapsed().as_secs_f64());
    println!("stopped: {}", summary["line"].as_str().unwrap_or_default());
    if let Some(path) = &args.stats_json {
        std::fs::write(path, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

fn status_line(
    source: &Source,
    c: &Counters,
    send_errors: u64,
    input_hz: f64,
    output_hz: f64,
    median_latency_s: f64,
) -> String {
    let (malformed, late) = match source {
        Source::Udp(r) => (r.stats.malformed, r.stats.out_of_order),
        Source::Replay { .. } => (0, 0),
    };
    format!(
        "in {input_hz:.1} Hz, out {output_hz:.1} Hz ({} frames), malformed {malformed}, late {late}, OSC send errors {}, latency median {:.2} ms",
        c.frames_out,
        send_errors,
        median_latency_s * 1e3
    )
}

fn summary(source: &Source, c: &mut Counters, send_errors: u64, seconds: f64) -> serde_json::Value {
    let (packets, malformed, late) = match source {
        Source::Udp(r) => (r.stats.packets, r.stats.malformed, r.stats.out_of_order),
        Source::Replay { next, .. } => (*next as u64, 0, 0),
    };
    c.latency_s.sort_by(f64::total_cmp);
    let mut intervals = c.intervals_s.clone();
    intervals.sort_by(f64::total_cmp);
    let ms = |v: f64| v * 1e3;
    let line = format!(
        "{seconds:.1} s, {packets} packets in ({malformed} malformed, {late} late), {} frames out, {} OSC send errors; latency median {:.2} ms, p99 {:.2} ms; output interval median {:.2} ms, p1 {:.2}, p99 {:.2}",
        c.frames_out,
        send_errors,
        ms(percentile(&c.latency_s, 0.5)),
        ms(percentile(&c.latency_s, 0.99)),
        ms(percentile(&intervals, 0.5)),
        ms(percentile(&intervals, 0.01)),
        ms(percentile(&intervals, 0.99)),
    );
    serde_json::json!({
        "line": line,
        "seconds": seconds,
        "packets": packets,
        "malformed": malformed,
        "late": late,
        "frames_out": c.frames_out,
        "osc_send_errors": send_errors,
        "latency_ms": {"median": ms(percentile(&c.latency_s, 0.5)), "p99": ms(percentile(&c.latency_s, 0.99)), "max": ms(c.latency_s.last().copied().unwrap_or(f64::NAN))},
        "interval_ms": {"median": ms(percentile(&intervals, 0.5)), "p1": ms(percentile(&intervals, 0.01)), "p99": ms(percentile(&intervals, 0.99))},
    })
}
