//! Placing a hand's shapes for a configuration, whole or a finger at a
//! time: what the executions (settling, grasping) share.

use prefgrasp_geometry::{HandShapes, PlacedShape, PosedHand};
use prefgrasp_kinematics::{Hand, HandConfiguration, LimitMode, Vector};

use crate::error::{GraspError, Result};

/// Which shapes each finger moves, and which belong to the palm.
pub(crate) struct Parts {
    /// `finger_shapes[f]`: indices into the hand's shapes.
    pub(crate) finger_shapes: Vec<Vec<usize>>,
    /// `finger_joints[f]`: the joints that place finger `f`'s shapes
    /// ([`prefgrasp_kinematics::HandModel::joints_placing`]).
    pub(crate) finger_joints: Vec<Vec<usize>>,
    pub(crate) palm_shapes: Vec<usize>,
}

pub(crate) fn parts(hand: &Hand, shapes: &HandShapes, owner: &[Option<usize>]) -> Parts {
    let mut finger_shapes = vec![Vec::new(); hand.fingers.len()];
    let mut palm_shapes = Vec::new();
    for (si, s) in shapes.shapes.iter().enumerate() {
        let chain = hand.model.chain_to(s.link);
        match chain.iter().rev().find_map(|&j| owner[j]) {
            Some(f) => finger_shapes[f].push(si),
            None => palm_shapes.push(si),
        }
    }
    let finger_joints = finger_shapes
        .iter()
        .map(|idx| {
            let links: Vec<usize> = idx.iter().map(|&i| shapes.shapes[i].link).collect();
            hand.model.joints_placing(&links)
        })
        .collect();
    Parts {
        finger_shapes,
        finger_joints,
        palm_shapes,
    }
}

pub(crate) fn subset(hand: &PosedHand, idx: &[usize]) -> PosedHand {
    PosedHand {
        shapes: idx.iter().map(|&i| hand.shapes[i]).collect(),
        palm: hand.palm,
        fingertips: Vec::new(),
    }
}

/// The value of every joint (mimic ones included) for configuration `q`.
pub(crate) fn joint_values(hand: &Hand, q: &[f64]) -> Vec<f64> {
    let joints = hand.model.joints();
    let mut v = vec![0.0; joints.len()];
    let mut done = vec![false; joints.len()];
    for k in 0..joints.len() {
        if let Some(d) = hand.model.dof_of_joint(k) {
            v[k] = q[d];
            done[k] = true;
        } else if joints[k].mimic.is_none() {
            done[k] = true;
        }
    }
    for _ in 0..joints.len() {
        let mut changed = false;
        for (k, j) in joints.iter().enumerate() {
            if !done[k]
                && let Some(m) = j.mimic
                && done[m.leader]
            {
                v[k] = m.multiplier * v[m.leader] + m.offset;
                done[k] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    v
}

/// Link poses and placed shapes of `config`.
pub(crate) fn place(
    hand: &Hand,
    shapes: &HandShapes,
    config: &HandConfiguration,
) -> Result<(Vec<PlacedShape>, prefgrasp_kinematics::LinkPoses)> {
    let poses = hand.link_poses(config, LimitMode::Clamp)?;
    Ok((shapes.place(&poses)?, poses))
}

/// Buffers of [`place_subset`]'s forward kinematics, reused across calls.
pub(crate) struct FkBuffers(std::cell::RefCell<(prefgrasp_kinematics::LinkPoses, Vec<f64>)>);

impl FkBuffers {
    pub(crate) fn new() -> Self {
        Self(std::cell::RefCell::new((
            prefgrasp_kinematics::LinkPoses {
                poses: Vec::new(),
                clamped: Vec::new(),
            },
            Vec::new(),
        )))
    }
}

/// The shapes `idx` of `config`, in that order, placed by forward
/// kinematics of the `joints` that place them only (the same poses, to the
/// bit, as the whole hand's).
pub(crate) fn place_subset(
    hand: &Hand,
    shapes: &HandShapes,
    config: &HandConfiguration,
    idx: &[usize],
    joints: &[usize],
    buffers: &FkBuffers,
) -> Result<Vec<PlacedShape>> {
    let mut b = buffers.0.borrow_mut();
    let (poses, scratch) = &mut *b;
    hand.model.fk_links_into(
        &config.base,
        &config.joints,
        LimitMode::Clamp,
        joints,
        scratch,
        poses,
    )?;
    idx.iter()
        .map(|&i| {
            let s = &shapes.shapes[i];
            let link = poses.poses[s.link];
            prefgrasp_geometry::check_pose("link", &link)?;
            Ok(PlacedShape::new(link * s.origin, s.primitive, Some(s.link)))
        })
        .collect()
}

pub(crate) fn pose_hand(
    hand: &Hand,
    shapes: &HandShapes,
    config: &HandConfiguration,
) -> Result<(PosedHand, prefgrasp_kinematics::LinkPoses)> {
    let poses = hand.link_poses(config, LimitMode::Clamp)?;
    Ok((PosedHand::new(hand, shapes, &poses)?, poses))
}

/// The shapes moved by `off`.
pub(crate) fn translated(shapes: &[PlacedShape], off: Vector) -> Vec<PlacedShape> {
    shapes
        .iter()
        .map(|s| {
            let mut s = *s;
            s.pose.translation += off;
            s.centre += off;
            s
        })
        .collect()
}

/// The checks every execution makes of its inputs: a finite, unit base
/// pose, a configuration of `hand`, and collision shapes of that hand.
pub(crate) fn check_plan(
    hand: &Hand,
    shapes: &HandShapes,
    planned: &HandConfiguration,
) -> Result<()> {
    prefgrasp_geometry::check_pose("planned base", &planned.base)?;
    hand.check_configuration(planned)?;
    if shapes.shapes.is_empty() {
        return Err(GraspError::NoShapes {
            hand: hand.name().to_owned(),
        });
    }
    if shapes
        .shapes
        .iter()
        .any(|s| s.link >= hand.model.links().len())
    {
        return Err(GraspError::NoShapes {
            hand: format!("{} (the shapes belong to another hand)", hand.name()),
        });
    }
    Ok(())
}
