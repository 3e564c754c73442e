//! "No allocation per step after the first few": a counting global allocator around
//! `Session::step` and `SessionBatch::step`. A `Session`, on any number of threads (its
//! helpers take their halves by pointer, `tensor/team.rs`): none at all. A batch on a pool:
//! rayon's job injector (each frame enters the pool once) allocates one ~1.5 KB block every 63
//! frames, and a worker grows its per-thread output buffer the first time a frame lands on
//! it; nothing else, and never per frame.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use nemo_core::headset::{HmdFrame, Pose6};
use nemo_core::model::{HmdNemo, Session, SessionBatch, UserHeight};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is System's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn frame(f: usize) -> HmdFrame {
    let t = f as f32 / 60.0;
    let pose = |x: f32, y: f32| Pose6 {
        rotation: glam::Quat::from_rotation_y(0.3 * t.sin()),
        position_m: glam::Vec3::new(x + 0.2 * t.sin(), y, 0.1 * t),
    };
    HmdFrame {
        head: pose(0.0, 1.62),
        left_hand: (f % 7 != 0).then(|| pose(-0.25, 1.1)),
        right_hand: (f % 5 != 0).then(|| pose(0.25, 1.1)),
    }
}

#[test]
fn stepping_allocates_nothing_after_the_first_frames() {
    let model = HmdNemo::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights/nemo.pt"))
        .unwrap_or_else(|e| panic!("{e}"));
    for threads in [1, 2, 3] {
        let mut session = Session::new(&model);
        session.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
        session.set_user_height(UserHeight::Estimate).unwrap_or_else(|e| panic!("{e}"));
        // Warm-up: the per-thread partial-output buffer grows on the first frames.
        for f in 0..30 {
            session.step(&frame(f));
        }
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for f in 30..330 {
            std::hint::black_box(session.step(&frame(f)));
        }
        let n = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert_eq!(n, 0, "{threads} thread(s): {n} allocations over 300 steps of a Session");

        let mut batch = SessionBatch::new(&model, 16);
        batch.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
        let frames: Vec<HmdFrame> = (0..16).map(frame).collect();
        for _ in 0..10 {
            batch.step(&frames).unwrap_or_else(|e| panic!("{e}"));
        }
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for _ in 0..50 {
            std::hint::black_box(batch.step(&frames).map(|p| p[0].root_m).unwrap_or_else(|e| panic!("{e}")));
        }
        let n = ALLOCATIONS.load(Ordering::Relaxed) - before;
        let bound = if threads == 1 { 0 } else { 50 / 63 + 1 + threads };
        assert!(
            n <= bound,
            "{threads} thread(s): {n} allocations over 50 steps of a 16-stream batch (at most {bound})"
        );
    }
}
