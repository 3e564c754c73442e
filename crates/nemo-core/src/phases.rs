//! Where a frame's time goes, phase by phase: [`record`] runs a closure (one or more frames of
//! a `Session` or `SessionBatch`) and returns, with its result, the time the network spent in
//! each [`Phase`] of those frames (`nemo bench --phases` prints them beside each phase's own
//! floor). Nothing is timed outside a `record`: there, each phase boundary costs one
//! thread-local look, a few nanoseconds against a frame of hundreds of microseconds.
//!
//! The boundaries are marked by the thread that runs the frame, between the products it splits
//! over other threads (whose halves it waits for), so a phase's time is the frame's wall-clock
//! time in it, the waits for other threads included.

use std::cell::RefCell;
use std::time::Instant;

/// A stretch of one frame of the network (`model/network.rs`), in the order a frame runs them;
/// a phase that recurs (the encoder's four layers) adds up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Phase {
    /// The 20 small per-signal MLPs, the initial states of a starting stream, hidden hands'
    /// tokens put in.
    Embedding,
    /// The GRUs' ten gate products (input and hidden side of each of five GRUs).
    GruGates,
    /// The GRUs' gates and new states from those products, and the states laid out as tokens.
    GruUpdate,
    /// The encoder's query, key and value products (four layers).
    InProjection,
    /// Scores, softmax and the mix of values across the five tokens.
    Attention,
    /// The attention's output products.
    OutProjection,
    /// Residual adds and layer norms.
    Norms,
    /// The encoder's two feed-forward products and the ReLU between them.
    FeedForward,
    /// Both hands' temporally adaptable mask tokens: next token and forecast.
    Tamt,
    /// The decoder's two products and the output copied out.
    Decoder,
}

/// How many phases there are.
pub const PHASE_COUNT: usize = 10;

impl Phase {
    /// Every phase, in frame order.
    pub const ALL: [Phase; PHASE_COUNT] = [
        Phase::Embedding,
        Phase::GruGates,
        Phase::GruUpdate,
        Phase::InProjection,
        Phase::Attention,
        Phase::OutProjection,
        Phase::Norms,
        Phase::FeedForward,
        Phase::Tamt,
        Phase::Decoder,
    ];

    /// A short name for tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Embedding => "embedding",
            Phase::GruGates => "gru_gates",
            Phase::GruUpdate => "gru_update",
            Phase::InProjection => "in_projection",
            Phase::Attention => "attention",
            Phase::OutProjection => "out_projection",
            Phase::Norms => "norms",
            Phase::FeedForward => "feed_forward",
            Phase::Tamt => "tamt",
            Phase::Decoder => "decoder",
        }
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Seconds spent in each phase.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    seconds: [f64; PHASE_COUNT],
}

impl PhaseTimes {
    /// Seconds in `phase`.
    pub fn seconds(&self, phase: Phase) -> f64 {
        self.seconds[phase as usize]
    }

    /// Seconds in all phases together: the network's part of the frames.
    pub fn total_seconds(&self) -> f64 {
        self.seconds.iter().sum()
    }
}

/// The running clock of a `record` on this thread.
#[derive(Debug)]
pub(crate) struct Clock {
    /// When the phase now running began.
    since: Instant,
    times: PhaseTimes,
}

thread_local! {
    static CLOCK: RefCell<Option<Clock>> = const { RefCell::new(None) };
}

/// Puts the outer clock back however the recorded closure ends.
struct Restore(Option<Option<Clock>>);

impl Drop for Restore {
    fn drop(&mut self) {
        if let Some(outer) = self.0.take() {
            CLOCK.with(|c| *c.borrow_mut() = outer);
        }
    }
}

/// Runs `f` with this thread's phase clock on, and returns what it returned with the time the
/// frames inside spent in each phase. Nested records each get their own.
///
/// ```no_run
/// use nemo_core::headset::HmdFrame;
/// use nemo_core::model::{HmdNemo, Session};
/// use nemo_core::phases::{Phase, record};
///
/// # fn frame() -> HmdFrame { unimplemented!() }
/// let model = HmdNemo::load("weights/nemo.pt".as_ref())?;
/// let mut session = Session::new(&model);
/// let (body, times) = record(|| *session.step(&frame()));
/// println!("{:.1} µs in the feed-forward products", times.seconds(Phase::FeedForward) * 1e6);
/// # let _ = body;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn record<R>(f: impl FnOnce() -> R) -> (R, PhaseTimes) {
    let outer = CLOCK.with(|c| c.replace(Some(Clock { since: Instant::now(), times: PhaseTimes::default() })));
    let mut restore = Restore(Some(outer));
    let result = f();
    let mine = CLOCK.with(|c| c.replace(restore.0.take().flatten()));
    (result, mine.map(|k| k.times).unwrap_or_default())
}

/// A frame starts: what follows is timed from now.
pub(crate) fn start() {
    CLOCK.with(|c| {
        if let Some(k) = c.borrow_mut().as_mut() {
            k.since = Instant::now();
        }
    });
}

/// `phase` has just ended: the time since the last boundary is its.
pub(crate) fn end(phase: Phase) {
    CLOCK.with(|c| {
        if let Some(k) = c.borrow_mut().as_mut() {
            let now = Instant::now();
            k.times.seconds[phase as usize] += (now - k.since).as_secs_f64();
            k.since = now;
        }
    });
}

/// Runs `f` on `pool`, taking this thread's clock (if any) along to the thread that runs it.
pub(crate) fn install<R: Send>(pool: &rayon::ThreadPool, f: impl FnOnce() -> R + Send) -> R {
    match CLOCK.with(|c| c.borrow_mut().take()) {
        None => pool.install(f),
        Some(clock) => {
            let (result, clock) = pool.install(move || {
                let outer = CLOCK.with(|c| c.replace(Some(clock)));
                let result = f();
                (result, CLOCK.with(|c| c.replace(outer)))
            });
            CLOCK.with(|c| *c.borrow_mut() = clock);
            result
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Marks outside a record time nothing; inside, each phase gets the time up to its end.
    #[test]
    fn only_a_record_times_and_each_phase_gets_its_stretch() {
        end(Phase::Tamt);
        let wall = Instant::now();
        let ((), times) = record(|| {
            start();
            std::thread::sleep(std::time::Duration::from_millis(3));
            end(Phase::Embedding);
            end(Phase::Decoder);
            std::thread::sleep(std::time::Duration::from_millis(1));
            end(Phase::Decoder);
        });
        let wall = wall.elapsed().as_secs_f64();
        assert!(times.seconds(Phase::Embedding) >= 3e-3, "{times:?}");
        assert!(times.seconds(Phase::Decoder) >= 1e-3, "{times:?}");
        // No stretch counted twice (the second `end(Decoder)` only adds the sleep after the
        // first), whatever the load: bounded by the record's own wall time, not a fixed figure.
        assert!(times.total_seconds() <= wall, "{times:?} in {wall} s");
        assert_eq!(times.seconds(Phase::Tamt), 0.0);
        assert!(CLOCK.with(|c| c.borrow().is_none()), "the clock stays on after the record");
    }

    /// A clock carried to a pool's thread comes back with what was timed there.
    #[test]
    fn a_pool_thread_times_for_the_record() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap_or_else(|e| panic!("{e}"));
        let (on, times) = record(|| {
            install(&pool, || {
                start();
                std::thread::sleep(std::time::Duration::from_millis(2));
                end(Phase::Attention);
                std::thread::current().id()
            })
        });
        assert_ne!(on, std::thread::current().id());
        assert!(times.seconds(Phase::Attention) >= 2e-3, "{times:?}");
    }
}
