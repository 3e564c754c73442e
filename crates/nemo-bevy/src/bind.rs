//! Matching a character's skin joints to the entities of its spawned scene by node name, as
//! Bevy's glTF loader names them (`Name` = the node's name, `GltfNode{index}` when it has
//! none).

use std::collections::HashMap;

use bevy::ecs::entity::Entity;
use nemo_avatar::avatar::Avatar;

/// Why a scene cannot be driven as the avatar.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BindError {
    #[error("{file}: the scene has no entity named {missing:?} (skin joints missing: {count} of {joints})")]
    Missing { file: String, missing: Vec<String>, count: usize, joints: usize },
    #[error("{file}: {count} entities of the scene are named {name:?}: which is the joint is ambiguous")]
    Ambiguous { file: String, name: String, count: usize },
}

/// The names Bevy's loader may have given skin joint `j`'s node: the file's name, or for an
/// unnamed node (which nemo-avatar calls `node{index}`) Bevy's `GltfNode{index}`.
fn candidate_names(name: &str, node: usize) -> [String; 2] {
    let unnamed = name == format!("node{node}");
    [name.to_string(), if unnamed { format!("GltfNode{node}") } else { name.to_string() }]
}

/// Each skin joint's entity among `descendants` (entity, name), in the skin's order.
pub fn bind_joints<'a>(
    avatar: &Avatar,
    descendants: impl IntoIterator<Item = (Entity, &'a str)>,
) -> Result<Vec<Entity>, BindError> {
    let mut by_name: HashMap<&str, Vec<Entity>> = HashMap::new();
    for (entity, name) in descendants {
        by_name.entry(name).or_default().push(entity);
    }
    let file = avatar.path.display().to_string();
    let joints = &avatar.skeleton.joints;
    let mut found = Vec::with_capacity(joints.len());
    let mut missing = Vec::new();
    for joint in joints {
        let names = candidate_names(&joint.name, joint.node);
        match names.iter().find_map(|n| by_name.get(n.as_str()).map(|e| (n, e))) {
            Some((_, entities)) if entities.len() == 1 => found.push(entities[0]),
            Some((name, entities)) => {
                return Err(BindError::Ambiguous { file, name: name.clone(), count: entities.len() });
            }
            None => missing.push(joint.name.clone()),
        }
    }
    if missing.is_empty() {
        Ok(found)
    } else {
        let count = missing.len();
        missing.truncate(5);
        Err(BindError::Missing { file, missing, count, joints: joints.len() })
    }
}
