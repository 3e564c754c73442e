#![allow(unsafe_code)] // calls the C ABI the way C does
//! The C ABI's cost per step against the Rust call it wraps: `nemo_session_step` (pointer and
//! size checks, `catch_unwind`, the frame and body copies) vs `RefinedSession::step_at` on the
//! same frames, fit off so the difference is the boundary's. Frames cycle through the demo log.

use criterion::{Criterion, criterion_group, criterion_main};
use nemo_capi::{NemoBody, NemoFit, NemoFrame, NemoModel, NemoPose, NemoSession, NemoStatus};
use nemo_core::model::HmdNemo;
use nemo_fit::refine::{FitMode, RefinedSession};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn bench(c: &mut Criterion) {
    let log = nemo_core::log::resample(
        &nemo_core::log::read_log(&root().join("demo/walk-ht.nemolog")).unwrap_or_else(|e| panic!("{e}")),
        60.0,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let pose =
        |p: &nemo_core::headset::Pose6| NemoPose { position: p.position_m.to_array(), rotation: p.rotation.to_array() };
    let frames: Vec<NemoFrame> = log
        .frames
        .iter()
        .map(|f| NemoFrame {
            head: pose(&f.hmd.head),
            left_hand: f.hmd.left_hand.as_ref().map(pose).unwrap_or(pose(&f.hmd.head)),
            right_hand: f.hmd.right_hand.as_ref().map(pose).unwrap_or(pose(&f.hmd.head)),
            left_tracked: u8::from(f.hmd.left_hand.is_some()),
            right_tracked: u8::from(f.hmd.right_hand.is_some()),
        })
        .collect();
    let weights = root().join("weights/nemo.pt");
    let model = HmdNemo::load(&weights).unwrap_or_else(|e| panic!("{e}"));
    let mut rust = RefinedSession::new(&model, FitMode::None);
    let (mut k, mut t) = (0usize, 0.0f64);
    c.bench_function("rust RefinedSession::step_at (fit none)", |b| {
        b.iter(|| {
            t += 1.0 / 60.0;
            k = (k + 1) % log.frames.len();
            std::hint::black_box(*rust.step_at(t, &log.frames[k].hmd));
        })
    });
    // A frame at a time that does not move forward is skipped by the session (the body stays),
    // so both calls do almost nothing: what remains is the boundary's own cost.
    c.bench_function("rust RefinedSession::step_at, skipped frame", |b| {
        b.iter(|| std::hint::black_box(*rust.step_at(0.0, &log.frames[0].hmd)))
    });
    let path = std::ffi::CString::new(weights.to_string_lossy().as_bytes()).unwrap_or_default();
    let (mut m, mut s): (*mut NemoModel, *mut NemoSession) = (std::ptr::null_mut(), std::ptr::null_mut());
    // SAFETY: valid pointers to locals; the handles are freed below.
    unsafe {
        assert_eq!(nemo_capi::nemo_model_load(path.as_ptr(), &mut m), NemoStatus::Ok);
        assert_eq!(nemo_capi::nemo_session_new(m, NemoFit::None as u32, &mut s), NemoStatus::Ok);
    }
    let mut body: NemoBody = unsafe { std::mem::zeroed() };
    let (mut k, mut t) = (0usize, 0.0f64);
    c.bench_function("C ABI nemo_session_step (fit none)", |b| {
        b.iter(|| {
            t += 1.0 / 60.0;
            k = (k + 1) % frames.len();
            // SAFETY: live handles, a readable frame and a writable body of the declared sizes.
            let status = unsafe {
                nemo_capi::nemo_session_step(s, t, &frames[k], size_of::<NemoFrame>(), &mut body, size_of::<NemoBody>())
            };
            std::hint::black_box((status, body.root));
        })
    });
    c.bench_function("C ABI nemo_session_step, skipped frame", |b| {
        b.iter(|| {
            // SAFETY: as above.
            let status = unsafe {
                nemo_capi::nemo_session_step(
                    s,
                    0.0,
                    &frames[0],
                    size_of::<NemoFrame>(),
                    &mut body,
                    size_of::<NemoBody>(),
                )
            };
            std::hint::black_box((status, body.root));
        })
    });
    // SAFETY: freed once, not used afterwards.
    unsafe {
        nemo_capi::nemo_session_free(s);
        nemo_capi::nemo_model_free(m);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
