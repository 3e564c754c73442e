//! Many avatars stepped together: [`SessionBatch`].

use std::sync::Arc;

use glam::{Quat, Vec3};

use super::engine::{Engine, Stream, thread_pool};
use super::reentry::ReentryEasing;
use super::session::{BodyPose, MAX_THREADS, SettingError, UserHeight, body_pose_from_output, is_usable, rest_pose};
use super::shown::ShownBody;
use super::smoothing::OutputSmoothing;
use super::{HmdNemo, NetworkOutput};
use crate::headset::{HmdFrame, Pose6};
use crate::skeleton::Skeleton;
use crate::tensor::kernels::Path;

/// A frame count that does not match the batch.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("a batch of {streams} streams was given {given} frames")]
pub struct BatchSizeError {
    pub streams: usize,
    pub given: usize,
}

/// Streams per thread from which a batch splits by streams (each thread steps its own
/// contiguous share, with no synchronisation inside the frame) rather than per product.
const STREAMS_PER_THREAD_TO_SPLIT: usize = 4;
/// Streams per task when their signal sides are spread over the pool.
const STREAM_TASK: usize = 8;

/// Many avatars stepped together (a crowd in a game): one frame of every stream per call.
/// Each weight row is read once for all of them, so throughput grows with the batch; each
/// stream's result is bit for bit what its own [`super::Session`] would give.
#[derive(Debug, Clone)]
pub struct SessionBatch<'m> {
    model: &'m HmdNemo,
    path: Path,
    /// Contiguous shares of the streams, one per thread when the batch is split by streams
    /// (`pool` runs them side by side), else one engine that splits each product.
    parts: Vec<Engine<'m>>,
    pool: Option<Arc<rayon::ThreadPool>>,
    streams: Vec<Stream>,
    encoded: Vec<[f32; 90]>,
    observed: Vec<[bool; 2]>,
    headings: Vec<Pose6>,
    outputs: Vec<NetworkOutput>,
    poses: Vec<BodyPose>,
}

impl<'m> SessionBatch<'m> {
    pub fn new(model: &'m HmdNemo, streams: usize) -> Self {
        Self::with_path(model, Path::detect(), streams)
    }

    pub fn with_path(model: &'m HmdNemo, path: Path, streams: usize) -> Self {
        let stream = Stream::new();
        Self {
            model,
            path,
            parts: vec![Engine::new(model, path, streams)],
            pool: None,
            poses: vec![rest_pose(&stream.skeleton); streams],
            streams: vec![stream; streams],
            encoded: vec![[0.0; 90]; streams],
            observed: vec![[false; 2]; streams],
            headings: vec![Pose6 { rotation: Quat::IDENTITY, position_m: Vec3::ZERO }; streams],
            outputs: vec![NetworkOutput::default(); streams],
        }
    }

    pub fn len(&self) -> usize {
        self.streams.len()
    }

    pub fn is_empty(&self) -> bool {
        self.streams.is_empty()
    }

    /// Use `threads` threads: with at least 4 streams per thread each thread steps its own
    /// share of the streams; otherwise each product is split. Either way the same bits.
    /// Streams keep their state across the change only when the split stays the same, so call
    /// this before the first frame.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), SettingError> {
        if !(1..=MAX_THREADS).contains(&threads) {
            return Err(SettingError::Threads(threads));
        }
        let n = self.streams.len();
        if threads > 1 && n >= STREAMS_PER_THREAD_TO_SPLIT * threads {
            let chunk = n.div_ceil(threads);
            self.parts =
                (0..n).step_by(chunk).map(|start| Engine::new(self.model, self.path, chunk.min(n - start))).collect();
            self.pool = thread_pool(threads).map_err(|source| SettingError::Pool { threads, source })?;
        } else {
            let mut engine = Engine::new(self.model, self.path, n);
            engine.set_threads(threads)?;
            self.parts = vec![engine];
            self.pool = None;
        }
        Ok(())
    }

    /// Every stream's re-entry easing, as [`super::Session::set_reentry_easing`].
    pub fn set_reentry_easing(&mut self, easing: ReentryEasing) {
        self.streams.iter_mut().for_each(|s| s.shown.easing = easing);
    }

    /// Every stream's output smoothing, as [`super::Session::set_output_smoothing`].
    pub fn set_output_smoothing(&mut self, smoothing: OutputSmoothing) {
        self.streams.iter_mut().for_each(|s| s.shown.smoothing = smoothing);
    }

    /// Both at once, as [`super::Session::set_shown_body`].
    pub fn set_shown_body(&mut self, shown: ShownBody) {
        self.streams.iter_mut().for_each(|s| s.shown = shown);
    }

    /// The skeleton stream `i`'s body is posed on (NeMo-22 scaled to its user), `None` when
    /// `i` is out of range.
    pub fn skeleton(&self, i: usize) -> Option<&Skeleton> {
        self.streams.get(i).map(|s| &s.skeleton)
    }

    /// Stream `i`'s scale (user height / 1.745 m), `None` when `i` is out of range.
    pub fn user_scale(&self, i: usize) -> Option<f32> {
        self.streams.get(i).map(|s| s.scale)
    }

    /// Every stream's body of the last step (the rest pose before the first).
    pub fn poses(&self) -> &[BodyPose] {
        &self.poses
    }

    /// Stream `i`'s user height; a height out of range, or `i` out of range, is an error.
    pub fn set_user_height(&mut self, i: usize, height: UserHeight) -> Result<(), SettingError> {
        let streams = self.streams.len();
        let s = self.streams.get_mut(i).ok_or(SettingError::Stream { index: i, streams })?;
        s.set_user_height(height.checked()?);
        Ok(())
    }

    /// Start stream `i` over (`i` out of range: nothing happens).
    pub fn reset(&mut self, i: usize) {
        if let Some(s) = self.streams.get_mut(i) {
            s.reset();
            let chunk = self.chunk();
            self.parts[i / chunk].state.reset(i % chunk);
        }
    }

    /// One 60 Hz frame of every stream, `frames[i]` for stream i → every body.
    pub fn step(&mut self, frames: &[HmdFrame]) -> Result<&[BodyPose], BatchSizeError> {
        self.check(frames.len())?;
        let Self { parts, pool, streams, encoded, observed, headings, outputs, poses, .. } = self;
        // Each stream's signal side (encoding its frame, then FK of its body) is its own: with
        // a pool the streams are spread over it like the network's parts, else run in order.
        let encode = |((stream, frame), ((encoded, observed), heading)): (
            (&mut Stream, &HmdFrame),
            ((&mut [f32; 90], &mut [bool; 2]), &mut Pose6),
        )| {
            // The session's input policy (unusable hands untracked, an unusable head held, a
            // restart after a teleport or a long hold: the network state in `restart_states`).
            let s = stream.signal(frame);
            stream.restart_pending |= s.restart;
            (*encoded, *observed, *heading) = (s.features, s.observed, s.heading);
        };
        type PoseJob<'a> = (((&'a mut BodyPose, &'a NetworkOutput), &'a Pose6), (&'a mut Stream, &'a [bool; 2]));
        let pose = |(((pose, out), heading), (stream, observed)): PoseJob| {
            // Never a NaN body: an unusable output keeps the stream's previous body.
            let body = body_pose_from_output(out, heading, &stream.skeleton, stream.scale);
            if is_usable(&body) {
                *pose = stream.shown.apply(*observed, pose, body, &stream.skeleton);
            } else {
                stream.faults.bad_outputs += 1;
                stream.shown.reset();
            }
        };
        let chunk = chunk_of(parts);
        match pool.as_deref() {
            Some(pool) => {
                use rayon::prelude::*;
                pool.install(|| {
                    streams
                        .par_iter_mut()
                        .zip(frames)
                        .zip(encoded.par_iter_mut().zip(observed.par_iter_mut()).zip(headings.par_iter_mut()))
                        .with_min_len(STREAM_TASK)
                        .for_each(encode)
                });
                restart_states(parts, streams, chunk);
                run(parts, Some(pool), chunk, encoded, observed, outputs);
                pool.install(|| {
                    poses
                        .par_iter_mut()
                        .zip(&*outputs)
                        .zip(&*headings)
                        .zip(streams.par_iter_mut().zip(&*observed))
                        .with_min_len(STREAM_TASK)
                        .for_each(pose)
                });
            }
            None => {
                streams
                    .iter_mut()
                    .zip(frames)
                    .zip(encoded.iter_mut().zip(observed.iter_mut()).zip(headings.iter_mut()))
                    .for_each(encode);
                restart_states(parts, streams, chunk);
                run(parts, None, chunk, encoded, observed, outputs);
                poses.iter_mut().zip(&*outputs).zip(&*headings).zip(streams.iter_mut().zip(&*observed)).for_each(pose);
            }
        }
        Ok(poses)
    }

    /// Already-encoded features of every stream → the network's outputs.
    pub fn step_features(
        &mut self,
        features: &[[f32; 90]],
        observed: &[[bool; 2]],
    ) -> Result<&[NetworkOutput], BatchSizeError> {
        self.check(features.len())?;
        self.check(observed.len())?;
        let chunk = self.chunk();
        run(&mut self.parts, self.pool.as_deref(), chunk, features, observed, &mut self.outputs);
        Ok(&self.outputs)
    }

    fn chunk(&self) -> usize {
        chunk_of(&self.parts)
    }

    fn check(&self, given: usize) -> Result<(), BatchSizeError> {
        if given == self.streams.len() { Ok(()) } else { Err(BatchSizeError { streams: self.streams.len(), given }) }
    }
}

/// Streams per part: every part but the last holds this many.
/// The network state of every stream whose signal side restarted this frame starts afresh.
fn restart_states(parts: &mut [Engine], streams: &mut [Stream], chunk: usize) {
    for (i, s) in streams.iter_mut().enumerate() {
        if std::mem::take(&mut s.restart_pending)
            && let Some(part) = parts.get_mut(i / chunk)
        {
            part.state.reset(i % chunk);
        }
    }
}

fn chunk_of(parts: &[Engine]) -> usize {
    parts.first().map_or(1, |p| p.state.streams().max(1))
}

/// One frame of every stream: each part steps its `chunk` of the streams (side by side in
/// `pool`, if any), then their outputs are gathered in stream order.
fn run(
    parts: &mut [Engine],
    pool: Option<&rayon::ThreadPool>,
    chunk: usize,
    features: &[[f32; 90]],
    observed: &[[bool; 2]],
    outputs: &mut [NetworkOutput],
) {
    match pool {
        Some(pool) => {
            use rayon::prelude::*;
            pool.install(|| {
                parts
                    .par_iter_mut()
                    .zip(features.par_chunks(chunk).zip(observed.par_chunks(chunk)))
                    .for_each(|(p, (f, o))| p.run(f, o, None))
            });
        }
        None => {
            for (p, (f, o)) in parts.iter_mut().zip(features.chunks(chunk).zip(observed.chunks(chunk))) {
                p.run(f, o, None);
            }
        }
    }
    for (out, part) in outputs.chunks_mut(chunk).zip(parts.iter()) {
        out.clone_from_slice(&part.outputs);
    }
}
