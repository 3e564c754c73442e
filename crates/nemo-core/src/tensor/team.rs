//! A fork-join for one avatar's frame: helper threads that spin while a frame runs.
//!
//! One avatar's frame splits about thirty products, each of 2–35 µs, over the threads. With
//! `rayon::join` each split cost about 1.7 µs on the 2-vCPU AMD EPYC guest (a job pushed on a
//! deque, stolen, its latch set), a third of a 5 µs half-product. Here a helper waits on one
//! cache line of its own, spinning for as long as a frame runs ([`Team::run`]) and parked
//! between frames, so handing it a job is one store and taking the result one load.
//!
//! Which thread computes a half changes no bits: the halves are cut as before (`compute.rs`)
//! and each output is still computed by one thread in one order. Outside [`Team::run`] — a
//! batch of avatars inside a rayon pool — [`join`] is `rayon::join`; with no helper free (a
//! team has at most one helper fewer than the cores, `Engine::set_threads`) both halves run
//! in turn.

// A job on the owner's stack handed to another thread by pointer: what scoped threads do,
// without a spawn per job. Sound because the owner waits for DONE before its frame returns.
#![allow(unsafe_code)]

use std::any::Any;
use std::cell::{Cell, UnsafeCell};
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::{self, JoinHandle, Thread};

/// A helper's states; the owner moves it IDLE → CLAIMED → READY, the helper READY → DONE, and
/// the owner DONE → IDLE.
const IDLE: u8 = 0;
const CLAIMED: u8 = 1;
const READY: u8 = 2;
const DONE: u8 = 3;
const STOP: u8 = 4;

/// Spins (about 20 µs) before a waiting thread — the owner waiting for a half, a helper waiting
/// for the next — starts yielding its core at each look: where other threads need the cores
/// (an engine's render thread, more threads than cores), a frame's threads must not keep
/// them by spinning.
const SPINS_BEFORE_YIELD: u32 = 1 << 10;

/// A type-erased `FnOnce` on the owner's stack: valid until the owner sees DONE.
#[derive(Clone, Copy)]
struct JobRef {
    data: *const (),
    call: unsafe fn(*const ()),
}

/// One helper's cache line: its state and the job it was given.
#[repr(align(128))]
struct Slot {
    state: AtomicU8,
    sleeping: AtomicBool,
    job: UnsafeCell<Option<JobRef>>,
    /// The helper's thread, set by the helper before it first parks.
    thread: OnceLock<Thread>,
}

impl Slot {
    fn wake(&self) {
        if let Some(t) = self.thread.get() {
            t.unpark();
        }
    }
}

// SAFETY: `job` is written only by the owner that claimed the slot (IDLE → CLAIMED, a CAS) and
// read only by the helper after it sees READY (release/acquire on `state`).
unsafe impl Sync for Slot {}
// SAFETY: the job pointer is only followed between READY and DONE, while its owner waits.
unsafe impl Send for Slot {}

struct Shared {
    slots: Vec<Slot>,
    /// Frames running now ([`Team::run`] calls); helpers spin while it is above zero.
    active: AtomicUsize,
}

/// `helpers` threads that [`join`] hands halves to while a frame runs; dropped, they stop.
pub struct Team {
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Team").field("helpers", &self.threads.len()).finish()
    }
}

thread_local! {
    /// The team of the frame this thread is running, if any.
    static CURRENT: Cell<*const Shared> = const { Cell::new(std::ptr::null()) };
}

impl Team {
    /// A team of `helpers` threads (the caller's thread is the first of `helpers + 1`).
    pub fn new(helpers: usize) -> std::io::Result<Self> {
        let slots = (0..helpers)
            .map(|_| Slot {
                state: AtomicU8::new(IDLE),
                sleeping: AtomicBool::new(false),
                job: UnsafeCell::new(None),
                thread: OnceLock::new(),
            })
            .collect();
        let shared = Arc::new(Shared { slots, active: AtomicUsize::new(0) });
        let mut threads = Vec::with_capacity(helpers);
        for index in 0..helpers {
            let mine = Arc::clone(&shared);
            let spawned =
                thread::Builder::new().name(format!("nemo-team-{}", index + 1)).spawn(move || helper(&mine, index));
            match spawned {
                Ok(handle) => threads.push(handle),
                Err(e) => {
                    // The ones already started stop with the team.
                    drop(Self { shared, threads });
                    return Err(e);
                }
            }
        }
        Ok(Self { shared, threads })
    }

    /// How many helper threads the team has.
    pub fn helpers(&self) -> usize {
        self.threads.len()
    }

    /// Runs `f` (one frame) on this thread with the helpers awake: every [`join`] inside it
    /// may hand its second half to an idle helper.
    pub fn run<R>(&self, f: impl FnOnce() -> R) -> R {
        let shared = &*self.shared;
        shared.active.fetch_add(1, Ordering::SeqCst);
        for slot in &shared.slots {
            if slot.sleeping.load(Ordering::SeqCst) {
                slot.wake();
            }
        }
        let outer = CURRENT.with(|c| c.replace(shared));
        let result = panic::catch_unwind(AssertUnwindSafe(f));
        CURRENT.with(|c| c.set(outer));
        shared.active.fetch_sub(1, Ordering::SeqCst);
        result.unwrap_or_else(|p| panic::resume_unwind(p))
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        for slot in &self.shared.slots {
            slot.state.store(STOP, Ordering::SeqCst);
        }
        for handle in self.threads.drain(..) {
            handle.thread().unpark();
            // A helper only ever stops here; its own panics were caught and handed over.
            let _ = handle.join();
        }
    }
}

fn helper(shared: &Shared, index: usize) {
    let slot = &shared.slots[index];
    let _ = slot.thread.set(thread::current());
    // A job's own splits may use the other helpers.
    CURRENT.with(|c| c.set(shared));
    let mut spins = 0u32;
    loop {
        match slot.state.load(Ordering::Acquire) {
            READY => {
                spins = 0;
                // SAFETY: READY was stored after the job (release); the owner waits for DONE.
                let job = unsafe { (*slot.job.get()).take() };
                if let Some(job) = job {
                    // SAFETY: `job` points at the owner's `Pending`, alive until DONE.
                    unsafe { (job.call)(job.data) };
                }
                slot.state.store(DONE, Ordering::Release);
            }
            STOP => return,
            _ if shared.active.load(Ordering::Relaxed) > 0 => wait_a_little(&mut spins),
            _ => {
                // Between frames: park. `sleeping` is set before the last look, and wakers set
                // their flag before they look at `sleeping` (both SeqCst), so a wake is never lost.
                slot.sleeping.store(true, Ordering::SeqCst);
                let state = slot.state.load(Ordering::SeqCst);
                if state != READY && state != STOP && shared.active.load(Ordering::SeqCst) == 0 {
                    thread::park();
                }
                slot.sleeping.store(false, Ordering::SeqCst);
                spins = 0;
            }
        }
    }
}

/// One look's wait: a spin for the first `SPINS_BEFORE_YIELD` looks, then a yield of the core.
fn wait_a_little(spins: &mut u32) {
    *spins = spins.saturating_add(1);
    if *spins < SPINS_BEFORE_YIELD {
        std::hint::spin_loop();
    } else {
        thread::yield_now();
    }
}

/// The second half of a join, waiting on the owner's stack for a helper to run it.
struct Pending<B, RB> {
    work: Option<B>,
    result: Option<Result<RB, Box<dyn Any + Send>>>,
}

unsafe fn call_pending<B: FnOnce() -> RB, RB>(data: *const ()) {
    // SAFETY: `data` is the owner's `Pending<B, RB>`; only this helper touches it until DONE.
    let pending = unsafe { &mut *(data as *mut Pending<B, RB>) };
    if let Some(work) = pending.work.take() {
        pending.result = Some(panic::catch_unwind(AssertUnwindSafe(work)));
    }
}

/// `(a(), b())`, `b` on an idle helper of the running frame's team where there is one;
/// inside a rayon pool through `rayon::join`; otherwise one after the other.
pub fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    let team = CURRENT.with(Cell::get);
    if team.is_null() {
        // Outside a pool, rayon::join would start rayon's global pool: run both in turn.
        return if rayon::current_thread_index().is_some() { rayon::join(a, b) } else { (a(), b()) };
    }
    // SAFETY: CURRENT is set inside `Team::run`, which borrows the team, and on the team's
    // helper threads, which hold an `Arc` of it.
    let shared = unsafe { &*team };
    let Some(slot) = shared
        .slots
        .iter()
        .find(|s| s.state.compare_exchange(IDLE, CLAIMED, Ordering::Acquire, Ordering::Relaxed).is_ok())
    else {
        return (a(), b());
    };
    let mut pending = Pending { work: Some(b), result: None };
    let job = JobRef { data: (&raw mut pending).cast::<()>().cast_const(), call: call_pending::<B, RB> };
    // SAFETY: this thread claimed the slot; the helper reads `job` only after READY.
    unsafe { *slot.job.get() = Some(job) };
    slot.state.store(READY, Ordering::SeqCst);
    if slot.sleeping.load(Ordering::SeqCst) {
        slot.wake();
    }
    let ra = panic::catch_unwind(AssertUnwindSafe(a));
    let mut spins = 0u32;
    while slot.state.load(Ordering::Acquire) != DONE {
        wait_a_little(&mut spins);
    }
    slot.state.store(IDLE, Ordering::Release);
    let rb = pending.result.take();
    match (ra, rb) {
        (Ok(ra), Some(Ok(rb))) => (ra, rb),
        (Err(p), _) | (_, Some(Err(p))) => panic::resume_unwind(p),
        // The helper always runs the job it was given before DONE.
        (Ok(_), None) => unreachable!("team: a helper finished without running its job"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn team(helpers: usize) -> Team {
        Team::new(helpers).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn a_frame_hands_the_second_half_to_the_helper() {
        let team = team(1);
        let me = thread::current().id();
        for _ in 0..100 {
            let (a, (b, on)) = team.run(|| join(|| 2 + 2, || (3 * 3, thread::current().id())));
            assert_eq!((a, b), (4, 9));
            assert_ne!(on, me, "the second half ran on the owner's thread");
        }
    }

    #[test]
    fn helpers_park_between_frames_and_wake_for_the_next() {
        let team = team(1);
        let me = thread::current().id();
        for _ in 0..3 {
            let on = team.run(|| join(|| (), || thread::current().id()).1);
            assert_ne!(on, me);
            thread::sleep(Duration::from_millis(20));
        }
    }

    #[test]
    fn nested_splits_use_every_helper() {
        let team = team(3);
        // Each quarter waits (up to 5 s) until all four have started: a quarter that finished
        // at once would free its helper for another quarter, and three threads would be right.
        let started = AtomicUsize::new(0);
        let quarter = || {
            started.fetch_add(1, Ordering::SeqCst);
            let t = std::time::Instant::now();
            while started.load(Ordering::SeqCst) < 4 && t.elapsed() < Duration::from_secs(5) {
                thread::yield_now();
            }
            thread::current().id()
        };
        let (left, right) = team.run(|| join(|| join(quarter, quarter), || join(quarter, quarter)));
        let mut ids = vec![left.0, left.1, right.0, right.1];
        ids.sort_by_key(|id| format!("{id:?}"));
        ids.dedup();
        assert_eq!(ids.len(), 4, "four quarters on four threads");
    }

    #[test]
    fn a_panic_in_the_helpers_half_reaches_the_owner_and_the_team_goes_on() {
        let team = team(1);
        let caught = panic::catch_unwind(AssertUnwindSafe(|| team.run(|| join(|| 1, || -> i32 { panic!("half") }))));
        let Err(message) = caught else { panic!("the helper's panic was lost") };
        assert_eq!(message.downcast_ref::<&str>(), Some(&"half"));
        assert_eq!(team.run(|| join(|| 1, || 2)), (1, 2));
    }

    #[test]
    fn a_panic_in_the_owners_half_waits_for_the_helper() {
        let team = team(1);
        let finished = AtomicBool::new(false);
        let caught = panic::catch_unwind(AssertUnwindSafe(|| {
            team.run(|| {
                join(
                    || panic!("owner"),
                    || {
                        thread::sleep(Duration::from_millis(10));
                        finished.store(true, Ordering::SeqCst);
                    },
                )
            })
        }));
        assert!(caught.is_err());
        assert!(finished.load(Ordering::SeqCst), "the owner unwound while the helper still ran");
    }

    #[test]
    fn outside_a_frame_both_halves_run() {
        assert_eq!(join(|| 1, || 2), (1, 2));
    }
}
