//! `nemo`: prepare data, run and evaluate HMD-NeMo, make and inspect tracking logs, render skeletons.

mod bench;
mod eval;
mod faults;
mod live;
mod log;
mod machine;
mod phase_table;
mod prepare;
mod progress;
mod render;
mod roofline;
mod run;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "nemo", version, about = "HMD-NeMo: full-body avatar motion from a headset's head and hand poses")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Retarget every clip of a split onto NeMo-22 and write the training tensors.
    Prepare(prepare::Args),
    /// Run a tracking log through HMD-NeMo frame by frame; metrics when it has ground truth;
    /// the motion as JSON Lines, a glTF animation or BVH.
    Run(run::Args),
    /// A headset stream (UDP, or a log replayed in real time) to full-body trackers over OSC,
    /// as VRChat reads them.
    Live(live::Args),
    /// Evaluate weights on a split on the Rust path (the Python evaluation's metrics).
    Eval(eval::Args),
    /// Time one avatar's per-frame step against the memory-bandwidth floor.
    Bench(bench::Args),
    /// Tracking logs (.nemolog): make one from mocap, describe one.
    #[command(subcommand)]
    Log(log::LogCommand),
    /// Draw one frame of a BVH clip, retargeted, as a stick figure from three views.
    RenderSkeleton {
        /// The BVH clip.
        clip: PathBuf,
        /// Frame at 60 Hz after retargeting (default 0).
        #[arg(long, default_value_t = 0)]
        frame: usize,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `nemo bench | head` closes the pipe early. Rust ignores SIGPIPE, so the next `println!`
/// would panic; like other command-line tools, end quietly instead (nemo writes no sockets that
/// could raise it: OSC goes out over UDP).
#[cfg(unix)]
#[allow(unsafe_code)]
fn end_quietly_on_a_closed_pipe() {
    // SAFETY: first thing in `main`, before any other thread exists; SIG_DFL is always valid.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    end_quietly_on_a_closed_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Prepare(args) => prepare::run(&args),
        Command::RenderSkeleton { clip, frame, out } => render::run(&clip, frame, &out),
        Command::Log(command) => log::run(&command),
        Command::Run(args) => run::run(&args),
        Command::Live(args) => live::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Bench(args) => bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
