//! [`DriverBatch`]: many characters stepped together — a crowd, or every avatar in a game — the
//! way [`crate::driver::AvatarDriver`] steps one. One `SessionBatch` runs the network for all of
//! them (each weight row read once per frame for the whole batch), each avatar keeps its own
//! `Refiner`, `OnlineResampler` and rig, and each avatar's body is bit for bit what its own
//! `RefinedSession` gives on the same frames (`tests/batch.rs`).
//!
//! The batch steps in lockstep at 60 Hz: [`DriverBatch::step`] takes one frame per avatar.
//! [`DriverBatch::push`] resamples each avatar's own input clock; [`DriverBatch::advance`] then
//! steps as many 60 Hz frames as the avatar with the most ready frames has, and an avatar that
//! has fewer (its input arrived late, or stopped) holds its last frame for the rest — the
//! headset standing still — counted in [`DriverBatch::held_frames`]. Avatars fed on one clock
//! never hold.

use std::time::Instant;

use glam::Mat4;
use nemo_core::headset::HmdFrame;
use nemo_core::log::{OnlineResampler, Rejected, ResampledFrame};
use nemo_core::model::{BatchSizeError, BodyPose, HmdNemo, SessionBatch, SettingError, UserHeight};
use nemo_fit::refine::{FitMode, FitSettings, Refiner, session_shown_body};

use crate::avatar::Avatar;
use crate::driver::{DRIVER_RATE_HZ, DriverError};
use crate::retarget::SkinPose;
use crate::rig::{AvatarPose, CharacterRig};

/// Where the last [`DriverBatch::step`] or [`DriverBatch::advance`] spent its time [s], summed
/// over the 60 Hz frames it stepped.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatchTimings {
    /// 60 Hz frames stepped.
    pub frames: usize,
    /// The network (`SessionBatch::step`), all avatars together.
    pub network_s: f64,
    /// The refinement onto the observed head and hands, every avatar.
    pub fit_s: f64,
    /// The body onto each character's skin and the bone locals (`CharacterRig::pose`).
    pub retarget_s: f64,
}

/// One avatar's own state beside the shared network.
#[derive(Debug, Clone)]
struct Member {
    refiner: Refiner,
    rig: CharacterRig,
    resampler: OnlineResampler,
    /// 60 Hz frames resampled since the last `advance`, oldest first.
    ready: Vec<ResampledFrame>,
    /// The frame it stepped last (what it holds when it has none ready).
    last: Option<HmdFrame>,
    held_frames: u64,
}

/// A sample [`DriverBatch::push`] did not take.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PushError {
    #[error(transparent)]
    Rejected(#[from] Rejected),
    #[error("avatar {index} of a batch of {avatars}")]
    NoAvatar { index: usize, avatars: usize },
}

/// HMD-NeMo, its refinement and a retargeted character for each of many avatars (module doc).
#[derive(Debug, Clone)]
pub struct DriverBatch<'m> {
    batch: SessionBatch<'m>,
    members: Vec<Member>,
    /// Per avatar, beside `members` so each can be handed out as one slice.
    bodies: Vec<BodyPose>,
    skins: Vec<SkinPose>,
    poses: Vec<AvatarPose>,
    /// Frames stepped through `step` (its 60 Hz clock).
    frames: u64,
    timings: BatchTimings,
}

impl<'m> DriverBatch<'m> {
    /// A batch for `avatars` (each anything the retargeter accepts), all refined with `fit`.
    /// An avatar the retargeter refuses is an error that names its file.
    pub fn new<'a>(
        model: &'m HmdNemo,
        avatars: impl IntoIterator<Item = &'a Avatar>,
        fit: FitMode,
    ) -> Result<Self, DriverError> {
        let settings = FitSettings { mode: fit, ..FitSettings::default() };
        let avatars: Vec<&Avatar> = avatars.into_iter().collect();
        let mut batch = SessionBatch::new(model, avatars.len());
        batch.set_shown_body(session_shown_body(fit));
        let mut members = Vec::with_capacity(avatars.len());
        for (i, avatar) in avatars.iter().enumerate() {
            let skeleton = batch.skeleton(i).ok_or(SettingError::Stream { index: i, streams: avatars.len() })?;
            members.push(Member {
                refiner: Refiner::new(settings),
                rig: CharacterRig::new(avatar, skeleton)?,
                resampler: OnlineResampler::new(DRIVER_RATE_HZ),
                ready: Vec::new(),
                last: None,
                held_frames: 0,
            });
        }
        let n = members.len();
        // Before the first frame each avatar stands in the refiner's rest pose (as a driver does).
        let bodies = members.iter().map(|m| *m.refiner.pose()).collect();
        let mut out = Self {
            batch,
            members,
            bodies,
            skins: vec![SkinPose::default(); n],
            poses: vec![AvatarPose::default(); n],
            frames: 0,
            timings: BatchTimings::default(),
        };
        for i in 0..out.members.len() {
            out.retarget(i, 0.0);
        }
        Ok(out)
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Avatar `i`'s user height (or `Estimate`); the character is calibrated again onto it.
    /// Out of range (height or `i`) is an error and changes nothing.
    pub fn set_user_height(&mut self, i: usize, height: UserHeight) -> Result<(), DriverError> {
        self.batch.set_user_height(i, height)?;
        let streams = self.members.len();
        let (Some(skeleton), Some(member)) = (self.batch.skeleton(i), self.members.get_mut(i)) else {
            return Err(SettingError::Stream { index: i, streams }.into());
        };
        member.rig.recalibrate(skeleton)?;
        let time_s = self.poses[i].time_s;
        self.retarget(i, time_s);
        Ok(())
    }

    /// Split each frame's work over `threads` (same bits at any count); call before the first
    /// frame (`SessionBatch::set_threads`).
    pub fn set_threads(&mut self, threads: usize) -> Result<(), DriverError> {
        Ok(self.batch.set_threads(threads)?)
    }

    /// One 60 Hz frame for every avatar (`frames[i]` for avatar i) → every avatar's pose.
    pub fn step(&mut self, frames: &[HmdFrame]) -> Result<&[AvatarPose], BatchSizeError> {
        if frames.len() != self.members.len() {
            return Err(BatchSizeError { streams: self.members.len(), given: frames.len() });
        }
        self.timings = BatchTimings::default();
        let time_s = self.frames as f64 / DRIVER_RATE_HZ;
        self.step_frames(frames, &vec![time_s; frames.len()])?;
        self.frames += 1;
        Ok(self.poses())
    }

    /// Avatar `i`'s headset sample at `time_s` on its own clock (any rate): resampled to 60 Hz
    /// and queued for [`Self::advance`]. Returns the 60 Hz frames it now has ready.
    /// Out-of-order or non-finite times, and `i` out of range, are refused and change nothing.
    pub fn push(&mut self, i: usize, time_s: f64, frame: HmdFrame) -> Result<usize, PushError> {
        let avatars = self.members.len();
        let Some(member) = self.members.get_mut(i) else {
            return Err(PushError::NoAvatar { index: i, avatars });
        };
        member.resampler.push(time_s, frame)?;
        member.ready.extend(member.resampler.drain());
        Ok(member.ready.len())
    }

    /// Step every 60 Hz frame pushed so far (module doc: avatars short of frames hold their
    /// last one). Until every avatar has had a first frame nothing steps (an avatar with no
    /// frame has nothing to hold) and the others' frames stay queued. Returns the frames stepped.
    pub fn advance(&mut self) -> usize {
        self.timings = BatchTimings::default();
        let steps = self.members.iter().map(|m| m.ready.len()).max().unwrap_or(0);
        // Until an avatar has a first frame there is nothing it could hold: the batch waits
        // for it, keeping the others' frames queued.
        if steps == 0 || self.members.iter().any(|m| m.last.is_none() && m.ready.is_empty()) {
            return 0;
        }
        let mut frames = Vec::with_capacity(self.members.len());
        let mut times = Vec::with_capacity(self.members.len());
        let ready: Vec<Vec<ResampledFrame>> = self.members.iter_mut().map(|m| std::mem::take(&mut m.ready)).collect();
        for k in 0..steps {
            frames.clear();
            times.clear();
            for (i, queue) in ready.iter().enumerate() {
                let member = &mut self.members[i];
                match queue.get(k) {
                    Some(f) => {
                        if f.restarted {
                            // A gap the resampler would not bridge: not the same motion any more.
                            self.batch.reset(i);
                            member.refiner.reset();
                        }
                        frames.push(f.hmd);
                        times.push(f.time_s);
                    }
                    None => {
                        // `last` is set: either it stepped before or its queue's first frame did.
                        let held = member.last.or_else(|| queue.last().map(|f| f.hmd));
                        let Some(held) = held else { continue };
                        member.held_frames += 1;
                        frames.push(held);
                        times.push(self.poses[i].time_s);
                    }
                }
            }
            if self.step_frames(&frames, &times).is_err() {
                // Unreachable: one frame per member by construction. Stop rather than guess.
                return k;
            }
        }
        steps
    }

    /// Avatar `i`'s latest pose (`None` out of range).
    pub fn pose(&self, i: usize) -> Option<&AvatarPose> {
        self.poses.get(i)
    }

    /// Every avatar's latest pose, in the order they were given.
    pub fn poses(&self) -> &[AvatarPose] {
        &self.poses
    }

    /// Avatar `i`'s latest body in NeMo-22 (refined when a fit runs).
    pub fn body(&self, i: usize) -> Option<&BodyPose> {
        self.bodies.get(i)
    }

    /// Every avatar's latest refined body.
    pub fn bodies(&self) -> &[BodyPose] {
        &self.bodies
    }

    /// Avatar `i`'s skin in NeMo-22's world (world and skinning matrices per skin joint).
    pub fn skin(&self, i: usize) -> Option<&SkinPose> {
        self.skins.get(i)
    }

    /// Avatar `i`'s rig (its retargeter and avatar).
    pub fn rig(&self, i: usize) -> Option<&CharacterRig> {
        self.members.get(i).map(|m| &m.rig)
    }

    /// Avatar `i`'s calibration: `nemo = scale · rotation · scene + offset` (identity when out
    /// of range).
    pub fn nemo_from_scene(&self, i: usize) -> Mat4 {
        self.members.get(i).map_or(Mat4::IDENTITY, |m| m.rig.nemo_from_scene())
    }

    /// 60 Hz frames avatar `i` held (its input was short of the others'; module doc).
    pub fn held_frames(&self, i: usize) -> u64 {
        self.members.get(i).map_or(0, |m| m.held_frames)
    }

    /// Where the last `step` or `advance` spent its time.
    pub fn timings(&self) -> BatchTimings {
        self.timings
    }

    /// Forget avatar `i`'s motion (out of range: nothing happens).
    pub fn reset(&mut self, i: usize) {
        self.batch.reset(i);
        if let Some(m) = self.members.get_mut(i) {
            m.refiner.reset();
            m.resampler.reset();
            m.ready.clear();
            m.last = None;
        }
    }

    /// One 60 Hz frame of every member: the network together, then each member's fit and rig.
    fn step_frames(&mut self, frames: &[HmdFrame], times: &[f64]) -> Result<(), BatchSizeError> {
        let started = Instant::now();
        self.batch.step(frames)?;
        let network_done = Instant::now();
        let mut fit_s = 0.0;
        let mut retarget_s = 0.0;
        for (i, (frame, &time_s)) in frames.iter().zip(times).enumerate() {
            let (Some(network), Some(skeleton), Some(scale)) =
                (self.batch.poses().get(i), self.batch.skeleton(i), self.batch.user_scale(i))
            else {
                continue;
            };
            let fit_started = Instant::now();
            let member = &mut self.members[i];
            self.bodies[i] = *member.refiner.refine(network, frame, skeleton, scale);
            member.last = Some(*frame);
            let fit_done = Instant::now();
            fit_s += (fit_done - fit_started).as_secs_f64();
            self.retarget(i, time_s);
            retarget_s += fit_done.elapsed().as_secs_f64();
        }
        self.timings.frames += 1;
        self.timings.network_s += (network_done - started).as_secs_f64();
        self.timings.fit_s += fit_s;
        self.timings.retarget_s += retarget_s;
        Ok(())
    }

    fn retarget(&mut self, i: usize, time_s: f64) {
        let (Some(member), Some(body), Some(skin), Some(pose)) =
            (self.members.get(i), self.bodies.get(i), self.skins.get_mut(i), self.poses.get_mut(i))
        else {
            return;
        };
        member.rig.pose(body, skin, pose);
        pose.time_s = time_s;
    }
}
