//! The systems: bind each new avatar's joints, keep one [`DriverBatch`] over every driven
//! avatar, and each frame push the headset samples, step the batch and write the bones'
//! `Transform`s (before Bevy propagates them to `GlobalTransform`).

use std::time::Instant;

use bevy::ecs::entity::Entity;
use bevy::ecs::hierarchy::Children;
use bevy::ecs::name::Name;
use bevy::ecs::resource::Resource;
use bevy::ecs::system::{Query, ResMut};
use bevy::log::{error, warn};
use bevy::transform::components::Transform;
use nemo_avatar::batch::DriverBatch;
use nemo_avatar::rig::CharacterRig;
use nemo_core::model::HmdNemo;
use nemo_core::skeleton::Skeleton;
use nemo_fit::refine::FitMode;

use crate::avatar::{NemoAvatar, NemoAvatarState};
use crate::bind::bind_joints;
use crate::convert::{transform_from_bone, transform_from_matrix};
use crate::input::HeadsetInput;
use crate::timing::NemoTimings;

/// One driven avatar: its entity, its joints' entities, the last sample time it took.
#[derive(Debug, Clone)]
struct Member {
    entity: Entity,
    joints: Vec<Entity>,
    last_time_s: f64,
    rejected: u64,
}

/// Every driven avatar stepped together (a resource the plugin inserts). Avatars join when
/// their scene is bound and their `HeadsetInput` has a first sample, and leave when despawned;
/// the batch is rebuilt then (`SessionBatch` has a fixed number of streams), which restarts
/// every avatar's motion history — a fraction of a second of warm-up on the frame the set
/// of avatars changes.
#[derive(Resource, Debug)]
pub struct NemoDrivers {
    model: &'static HmdNemo,
    fit: FitMode,
    threads: usize,
    batch: Option<DriverBatch<'static>>,
    members: Vec<Member>,
    /// A set of avatars the batch could not be built for (logged once, not retried).
    refused: Vec<Entity>,
}

impl NemoDrivers {
    pub fn new(model: &'static HmdNemo, fit: FitMode, threads: usize) -> Self {
        Self { model, fit, threads, batch: None, members: Vec::new(), refused: Vec::new() }
    }

    /// The batch (`None` until an avatar is driven): poses, bodies and timings per avatar.
    pub fn batch(&self) -> Option<&DriverBatch<'static>> {
        self.batch.as_ref()
    }

    /// The avatar entity's index in the batch.
    pub fn index_of(&self, entity: Entity) -> Option<usize> {
        self.members.iter().position(|m| m.entity == entity)
    }

    /// The avatar entities in the batch's order.
    pub fn entities(&self) -> impl Iterator<Item = Entity> + '_ {
        self.members.iter().map(|m| m.entity)
    }
}

/// Bind every waiting avatar whose scene has spawned: its skin joints to entities by name,
/// and its skin checked by the retargeter. A scene that does not fit is logged once and left
/// alone.
pub fn bind_avatars(
    mut avatars: Query<(Entity, &NemoAvatar, &mut NemoAvatarState)>,
    children: Query<&Children>,
    names: Query<&Name>,
) {
    for (entity, avatar, mut state) in &mut avatars {
        if *state != NemoAvatarState::Waiting {
            continue;
        }
        let descendants: Vec<(Entity, &str)> =
            children.iter_descendants(entity).filter_map(|e| names.get(e).ok().map(|n| (e, n.as_str()))).collect();
        if descendants.is_empty() {
            continue; // the scene has not spawned yet
        }
        let joints = bind_joints(&avatar.avatar, descendants).map_err(|e| e.to_string());
        let checked = joints.and_then(|joints| {
            CharacterRig::new(&avatar.avatar, &Skeleton::neutral())
                .map(|_| joints)
                .map_err(|e| format!("{}: {e}", avatar.avatar.path.display()))
        });
        *state = match checked {
            Ok(joints) => NemoAvatarState::Bound { joints },
            Err(reason) => {
                error!("nemo: avatar entity {entity}: {reason}; the scene is left as spawned");
                NemoAvatarState::Failed(reason)
            }
        };
    }
}

/// Rebuild the batch when the set of driven avatars changed.
pub fn sync_batch(
    mut drivers: ResMut<NemoDrivers>,
    avatars: Query<(Entity, &NemoAvatar, &NemoAvatarState, &HeadsetInput)>,
) {
    let mut live: Vec<(Entity, &NemoAvatar, &Vec<Entity>)> = avatars
        .iter()
        .filter_map(|(entity, avatar, state, input)| match state {
            NemoAvatarState::Bound { joints } if input.latest.is_some() => Some((entity, avatar, joints)),
            _ => None,
        })
        .collect();
    live.sort_by_key(|(entity, ..)| *entity);
    let entities: Vec<Entity> = live.iter().map(|(e, ..)| *e).collect();
    if entities.iter().copied().eq(drivers.entities()) || entities == drivers.refused {
        return;
    }
    drivers.batch = None;
    drivers.members.clear();
    if live.is_empty() {
        return;
    }
    match build_batch(&drivers, &live) {
        Ok(batch) => {
            drivers.batch = Some(batch);
            drivers.members = live
                .iter()
                .map(|(entity, _, joints)| Member {
                    entity: *entity,
                    joints: (*joints).clone(),
                    last_time_s: f64::NEG_INFINITY,
                    rejected: 0,
                })
                .collect();
            drivers.refused.clear();
        }
        Err(reason) => {
            error!("nemo: cannot drive the avatars {entities:?}: {reason}");
            drivers.refused = entities;
        }
    }
}

fn build_batch(
    drivers: &NemoDrivers,
    live: &[(Entity, &NemoAvatar, &Vec<Entity>)],
) -> Result<DriverBatch<'static>, String> {
    let mut batch = DriverBatch::new(drivers.model, live.iter().map(|(_, a, _)| &*a.avatar), drivers.fit)
        .map_err(|e| e.to_string())?;
    batch.set_threads(drivers.threads).map_err(|e| format!("threads: {e}"))?;
    for (i, (entity, avatar, _)) in live.iter().enumerate() {
        batch.set_user_height(i, avatar.user_height).map_err(|e| format!("entity {entity}: user height: {e}"))?;
    }
    Ok(batch)
}

/// Push each avatar's new sample, step the batch, write the poses into the scenes.
pub fn step_avatars(
    mut drivers: ResMut<NemoDrivers>,
    inputs: Query<&HeadsetInput>,
    mut transforms: Query<&mut Transform>,
    mut timings: ResMut<NemoTimings>,
) {
    let NemoDrivers { batch: Some(batch), members, .. } = &mut *drivers else {
        *timings = NemoTimings::default();
        return;
    };
    for (i, member) in members.iter_mut().enumerate() {
        let Some(sample) = inputs.get(member.entity).ok().and_then(|input| input.latest) else { continue };
        if sample.time_s == member.last_time_s {
            continue; // the same sample as last frame: the runtime had nothing new
        }
        member.last_time_s = sample.time_s;
        if let Err(e) = batch.push(i, sample.time_s, sample.frame) {
            member.rejected += 1;
            // Logged on the 1st, 2nd, 4th, 8th … refusal: a broken clock does not flood the log.
            if member.rejected.is_power_of_two() {
                warn!(
                    "nemo: avatar entity {}: headset sample refused ({} so far): {e}",
                    member.entity, member.rejected
                );
            }
        }
    }
    let stepped = batch.advance();
    let step = batch.timings();
    let write_started = Instant::now();
    if stepped > 0 {
        for (i, member) in members.iter().enumerate() {
            let Some(pose) = batch.pose(i) else { continue };
            if let Ok(mut root) = transforms.get_mut(member.entity) {
                *root = transform_from_matrix(batch.nemo_from_scene(i));
            }
            for (bone, &joint) in pose.bones.iter().zip(&member.joints) {
                if let Ok(mut t) = transforms.get_mut(joint) {
                    *t = transform_from_bone(bone);
                }
            }
        }
    }
    *timings = NemoTimings {
        avatars: members.len(),
        frames: stepped,
        network_s: step.network_s,
        fit_s: step.fit_s,
        retarget_s: step.retarget_s,
        write_s: write_started.elapsed().as_secs_f64(),
    };
}
