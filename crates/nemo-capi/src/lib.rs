//! nemo's C ABI: HMD-NeMo and its refinement for engines that are not written in Rust (Unity
//! through P/Invoke, Unreal, Godot's GDExtension, plain C). The header `include/nemo.h` is
//! generated from this file by cbindgen (`tests/header.rs` fails when it is stale;
//! `NEMO_BLESS=1` rewrites it).
//!
//! Conventions: every function returns a [`NemoStatus`]; on failure a message is kept per
//! thread and [`nemo_last_error`] copies it out. Null pointers are refused, structs are passed
//! with their size (`sizeof`), so a caller built against another version of the header is
//! refused instead of read past. No panic crosses the boundary: each call runs under
//! `catch_unwind` and a panic becomes `NEMO_STATUS_PANIC`.
//!
//! Threads: a `NemoModel` is immutable and may be shared by sessions on any threads; a
//! `NemoSession` must be used by one thread at a time (it may move between threads).

#![allow(unsafe_code)] // the C boundary: raw pointers in, raw pointers out (each use says why it is sound)

use std::cell::RefCell;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;

use glam::{Quat, Vec3};
use nemo_core::headset::{HmdFrame, Pose6};
use nemo_core::model::{HmdNemo, OutputSmoothing, ReentryEasing, UserHeight};
use nemo_fit::refine::{FitMode, RefinedSession};

/// The ABI's version: bumped whenever a struct or a signature changes.
pub const NEMO_ABI_VERSION: u32 = 1;
/// NeMo-22's joint count.
pub const NEMO_JOINTS: usize = 22;

/// What a call did.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NemoStatus {
    Ok = 0,
    /// A pointer argument was null.
    NullPointer = 1,
    /// A struct's size did not match this library's (a header of another version).
    WrongSize = 2,
    /// The weights could not be loaded (the message names the file and why).
    Load = 3,
    /// A setting out of range (the message says which).
    Setting = 4,
    /// A string argument was not UTF-8.
    InvalidString = 5,
    /// A bug in nemo: a panic was caught at the boundary (the message has it).
    Panic = 6,
}

/// A pose in OpenXR's stage space: metres, right-handed, +Y up; quaternion x, y, z, w.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NemoPose {
    pub position: [f32; 3],
    pub rotation: [f32; 4],
}

/// One frame of headset data: the head, and each hand with whether it is tracked now.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NemoFrame {
    pub head: NemoPose,
    pub left_hand: NemoPose,
    pub right_hand: NemoPose,
    /// 0: not tracked this frame (the pose is ignored); anything else: tracked.
    pub left_tracked: u8,
    pub right_tracked: u8,
}

/// The body after a step, in the stage's world.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NemoBody {
    /// World joint positions [m], NeMo-22 order (pelvis first).
    pub joints: [[f32; 3]; NEMO_JOINTS],
    /// Local rotations (x, y, z, w) in the parent's frame; the pelvis's is its world rotation.
    pub local_rotations: [[f32; 4]; NEMO_JOINTS],
    /// Pelvis world position [m].
    pub root: [f32; 3],
    /// Each hand's forecast pose for the next frame (what stands in while it is hidden).
    pub hand_forecasts: [NemoPose; 2],
}

/// How the body is refined onto the observed head and hands.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NemoFit {
    None = 0,
    L2 = 1,
    Robust = 2,
    /// L2 with motion controllers, robust once a hand drops out (the paper's choice).
    Auto = 3,
}

/// Loaded weights (opaque).
pub struct NemoModel {
    model: Arc<HmdNemo>,
}

/// One avatar's stream (opaque): the network's state, the refinement, the user's height.
pub struct NemoSession {
    // Declared first, dropped first: it borrows from `_model`, which this session keeps alive
    // (so freeing the model before its sessions is safe).
    session: RefinedSession<'static>,
    _model: Arc<HmdNemo>,
}

impl std::fmt::Debug for NemoModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("NemoModel")
    }
}

impl std::fmt::Debug for NemoSession {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NemoSession").field("mode", &self.session.mode()).finish()
    }
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

fn fail(status: NemoStatus, message: impl Into<String>) -> NemoStatus {
    LAST_ERROR.with(|e| *e.borrow_mut() = message.into());
    status
}

/// Run `f` with panics caught: no unwinding crosses into C.
fn guard(f: impl FnOnce() -> NemoStatus) -> NemoStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(status) => status,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            fail(NemoStatus::Panic, format!("nemo panicked (a bug, please report it): {what}"))
        }
    }
}

/// The body of every call that changes one session's settings: a null session is refused with
/// the call's name, and `change`'s status is the call's.
///
/// # Safety
/// `session` is null or a live session not used by another thread during the call.
unsafe fn with_session(
    session: *mut NemoSession,
    call: &str,
    change: impl FnOnce(&mut NemoSession) -> NemoStatus,
) -> NemoStatus {
    guard(|| {
        // SAFETY: null or live and unshared by the caller's contract.
        match unsafe { session.as_mut() } {
            Some(s) => change(s),
            None => fail(NemoStatus::NullPointer, format!("{call}: session is null")),
        }
    })
}

/// A setting's outcome as the call's status; why it was refused goes to `nemo_last_error`.
fn setting(result: Result<(), impl std::fmt::Display>) -> NemoStatus {
    match result {
        Ok(()) => NemoStatus::Ok,
        Err(e) => fail(NemoStatus::Setting, e.to_string()),
    }
}

fn check_size<T>(given: usize, what: &str) -> Result<(), NemoStatus> {
    let want = std::mem::size_of::<T>();
    if given == want {
        Ok(())
    } else {
        Err(fail(
            NemoStatus::WrongSize,
            format!("{what}: size {given} given, this library's is {want} (a header of another version?)"),
        ))
    }
}

/// The ABI version this library implements ([`NEMO_ABI_VERSION`]).
#[unsafe(no_mangle)]
pub extern "C" fn nemo_abi_version() -> u32 {
    NEMO_ABI_VERSION
}

/// Copy the calling thread's last error message into `buffer` (NUL-terminated, cut to
/// `capacity`), and return its full length in bytes without the NUL: call with a null buffer
/// to size one. 0 when there was no error.
///
/// # Safety
/// `buffer` is null or points to `capacity` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_last_error(buffer: *mut c_char, capacity: usize) -> usize {
    LAST_ERROR.with(|e| {
        let message = e.borrow();
        if !buffer.is_null() && capacity > 0 {
            let n = message.len().min(capacity - 1);
            // SAFETY: the caller gives `capacity` writable bytes at `buffer`; n + 1 <= capacity.
            unsafe {
                std::ptr::copy_nonoverlapping(message.as_ptr(), buffer.cast::<u8>(), n);
                *buffer.add(n) = 0;
            }
        }
        message.len()
    })
}

/// Load weights (`.pt` as `torch.save` writes them, or `.safetensors`) from a UTF-8 path.
/// On success `*out` holds a model to free with [`nemo_model_free`].
///
/// # Safety
/// `path` is null or a NUL-terminated string; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_model_load(path: *const c_char, out: *mut *mut NemoModel) -> NemoStatus {
    guard(|| {
        if path.is_null() || out.is_null() {
            return fail(NemoStatus::NullPointer, "nemo_model_load: path and out must not be null");
        }
        // SAFETY: non-null and NUL-terminated by the contract above.
        let Ok(path) = unsafe { CStr::from_ptr(path) }.to_str() else {
            return fail(NemoStatus::InvalidString, "nemo_model_load: the path is not UTF-8");
        };
        match HmdNemo::load(std::path::Path::new(path)) {
            Ok(model) => {
                let boxed = Box::new(NemoModel { model: Arc::new(model) });
                // SAFETY: `out` is non-null and writable by the contract.
                unsafe { *out = Box::into_raw(boxed) };
                NemoStatus::Ok
            }
            Err(e) => fail(NemoStatus::Load, e.to_string()),
        }
    })
}

/// Free a model (null is allowed). Sessions made from it stay valid: they keep the weights.
///
/// # Safety
/// `model` is null or came from [`nemo_model_load`] and is not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_model_free(model: *mut NemoModel) {
    if !model.is_null() {
        // SAFETY: it came from Box::into_raw in nemo_model_load and is freed once.
        drop(unsafe { Box::from_raw(model) });
    }
}

/// A new session on `model` refining with `fit` (a `NemoFit` value); free it with
/// [`nemo_session_free`].
///
/// # Safety
/// `model` is null or a live model; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_new(model: *const NemoModel, fit: u32, out: *mut *mut NemoSession) -> NemoStatus {
    guard(|| {
        if model.is_null() || out.is_null() {
            return fail(NemoStatus::NullPointer, "nemo_session_new: model and out must not be null");
        }
        let fit = match fit_mode(fit) {
            Ok(f) => f,
            Err(s) => return s,
        };
        // SAFETY: a live model by the contract.
        let weights = unsafe { &*model }.model.clone();
        // SAFETY: the reference points into the Arc's allocation, which `_model` keeps alive for
        // as long as the session exists; the session field is dropped before `_model`.
        let borrowed: &'static HmdNemo = unsafe { &*Arc::as_ptr(&weights) };
        let session = RefinedSession::new(borrowed, fit);
        // SAFETY: `out` is non-null and writable.
        unsafe { *out = Box::into_raw(Box::new(NemoSession { session, _model: weights })) };
        NemoStatus::Ok
    })
}

/// Free a session (null is allowed).
///
/// # Safety
/// `session` is null or came from [`nemo_session_new`] and is not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_free(session: *mut NemoSession) {
    if !session.is_null() {
        // SAFETY: from Box::into_raw in nemo_session_new, freed once.
        drop(unsafe { Box::from_raw(session) });
    }
}

/// A `NemoFit` value from C (an integer there: anything else is refused, never transmuted).
fn fit_mode(fit: u32) -> Result<FitMode, NemoStatus> {
    Ok(match fit {
        x if x == NemoFit::None as u32 => FitMode::None,
        x if x == NemoFit::L2 as u32 => FitMode::L2,
        x if x == NemoFit::Robust as u32 => FitMode::Robust,
        x if x == NemoFit::Auto as u32 => FitMode::Auto,
        other => return Err(fail(NemoStatus::Setting, format!("fit mode {other} is not a NemoFit (0-3)"))),
    })
}

/// The user's height in metres (0.5–2.6 exclusive), or 0 to estimate it from the headset.
///
/// # Safety
/// `session` is null or a live session not used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_set_user_height(session: *mut NemoSession, height_m: f32) -> NemoStatus {
    // SAFETY: forwarded from this call's contract.
    unsafe {
        with_session(session, "nemo_session_set_user_height", |s| {
            let height = if height_m == 0.0 { UserHeight::Estimate } else { UserHeight::Given(height_m) };
            setting(s.session.session_mut().set_user_height(height))
        })
    }
}

/// Without a fit (`NEMO_FIT_NONE`), ease a returning hand's arm onto the network's output over
/// `frames` frames (5 by default; 0: the network's body as it is; at most 120). A fit eases the
/// arm itself: the setting applies whenever the fit is none.
///
/// # Safety
/// `session` is null or a live session not used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_set_reentry_easing(session: *mut NemoSession, frames: u32) -> NemoStatus {
    // SAFETY: forwarded from this call's contract.
    unsafe {
        with_session(session, "nemo_session_set_reentry_easing", |s| {
            setting(ReentryEasing::new(frames).map(|easing| s.session.set_reentry_easing(easing)))
        })
    }
}

/// Without a fit (`NEMO_FIT_NONE`), smooth the network's body frame to frame at `strength`
/// (0.25 by default; 0: the network's body as it is; 1: the strongest; outside 0–1 or NaN is
/// refused). It never lags a body moving at constant velocity. A fit gets the network's body as
/// it is: the setting applies whenever the fit is none.
///
/// # Safety
/// `session` is null or a live session not used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_set_output_smoothing(session: *mut NemoSession, strength: f32) -> NemoStatus {
    // SAFETY: forwarded from this call's contract.
    unsafe {
        with_session(session, "nemo_session_set_output_smoothing", |s| {
            setting(OutputSmoothing::new(strength).map(|smoothing| s.session.set_output_smoothing(smoothing)))
        })
    }
}

/// Change how the body is refined (a `NemoFit` value; takes effect at the next step).
///
/// # Safety
/// `session` is null or a live session not used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_set_fit(session: *mut NemoSession, fit: u32) -> NemoStatus {
    // SAFETY: forwarded from this call's contract.
    unsafe {
        with_session(session, "nemo_session_set_fit", |s| match fit_mode(fit) {
            Ok(f) => {
                s.session.set_mode(f);
                NemoStatus::Ok
            }
            Err(status) => status,
        })
    }
}

/// Forget the motion (a new user, a teleport); the height setting stays.
///
/// # Safety
/// `session` is null or a live session not used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_reset(session: *mut NemoSession) -> NemoStatus {
    // SAFETY: forwarded from this call's contract.
    unsafe {
        with_session(session, "nemo_session_reset", |s| {
            s.session.reset();
            NemoStatus::Ok
        })
    }
}

fn pose6(p: &NemoPose) -> Pose6 {
    Pose6 { position_m: Vec3::from_array(p.position), rotation: Quat::from_array(p.rotation) }
}

fn nemo_pose(p: &Pose6) -> NemoPose {
    NemoPose { position: p.position_m.to_array(), rotation: p.rotation.to_array() }
}

/// One frame recorded at `time_s` (any clock, seconds; about 60 Hz — resample faster or
/// slower sources) → the body. Bad data follows the session's fault policy (a NaN hand counts
/// as untracked, a NaN head holds the last frame, a time that does not move forward is
/// skipped), so the body is always finite. `frame_size` and `body_size` are
/// `sizeof(NemoFrame)` and `sizeof(NemoBody)`.
///
/// # Safety
/// `session` is null or live and unshared during the call; `frame` is null or readable for
/// `frame_size` bytes; `out` is null or writable for `body_size` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nemo_session_step(
    session: *mut NemoSession,
    time_s: f64,
    frame: *const NemoFrame,
    frame_size: usize,
    out: *mut NemoBody,
    body_size: usize,
) -> NemoStatus {
    guard(|| {
        if session.is_null() || frame.is_null() || out.is_null() {
            return fail(NemoStatus::NullPointer, "nemo_session_step: session, frame and out must not be null");
        }
        if let Err(s) = check_size::<NemoFrame>(frame_size, "nemo_session_step: frame")
            .and_then(|()| check_size::<NemoBody>(body_size, "nemo_session_step: body"))
        {
            return s;
        }
        // SAFETY: non-null, sized as checked, live and unshared by the contract.
        let (s, f) = unsafe { (&mut *session, &*frame) };
        let hmd = HmdFrame {
            head: pose6(&f.head),
            left_hand: (f.left_tracked != 0).then(|| pose6(&f.left_hand)),
            right_hand: (f.right_tracked != 0).then(|| pose6(&f.right_hand)),
        };
        let body = s.session.step_at(time_s, &hmd);
        let result = NemoBody {
            joints: body.joints_m.map(|p| p.to_array()),
            local_rotations: body.local_rotations.map(|q| q.to_array()),
            root: body.root_m.to_array(),
            hand_forecasts: body.hand_forecasts.map(|h| nemo_pose(&h)),
        };
        // SAFETY: `out` is non-null and writable for sizeof(NemoBody) bytes (checked above).
        unsafe { out.write(result) };
        NemoStatus::Ok
    })
}

/// A log's frames as the C and Python replay tests read them: one line per frame — time, the
/// head, left and right poses (px py pz qx qy qz qw; an untracked hand as the identity), the
/// two tracked flags — in Rust's shortest round-trip decimals, which `strtof`/`strtod` and
/// Python's `float` read back to the same bits. Test support, not part of the C ABI.
#[doc(hidden)]
pub fn replay_frames_text(log: &nemo_core::log::TrackingLog) -> String {
    let pose = |p: &Pose6| {
        let (t, q) = (p.position_m, p.rotation);
        format!("{} {} {} {} {} {} {}", t.x, t.y, t.z, q.x, q.y, q.z, q.w)
    };
    let mut text = String::new();
    for f in &log.frames {
        let h = &f.hmd;
        let l = h.left_hand.as_ref().map(pose).unwrap_or_else(|| "0 0 0 0 0 0 1".into());
        let r = h.right_hand.as_ref().map(pose).unwrap_or_else(|| "0 0 0 0 0 0 1".into());
        let (lt, rt) = (u8::from(h.left_hand.is_some()), u8::from(h.right_hand.is_some()));
        text += &format!("{} {} {l} {r} {lt} {rt}\n", f.time_s, pose(&h.head));
    }
    text
}
