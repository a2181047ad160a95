//! Placing a hand's shapes for a configuration, whole or a finger at a
//! time: what the executions (settling, grasping) share.

use prefgrasp_geometry::{HandShapes, PlacedShape, PosedHand};
use prefgrasp_kinematics::model::JointKind;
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

/// How far a point of shape `si` (placed as `placed` at the start of a
/// motion) can move per unit of the motion's parameter when finger
/// `finger`'s joints go linearly from the values `v0` to `v1` (every joint,
/// [`joint_values`]): the sum over the joints of the shape's chain that the
/// finger owns and that move of `|dq|` times the reach from that joint to
/// the shape's bounding sphere (prismatic joints: `|dq|`), the reach
/// measured through the chain's joint origins at the start (triangle
/// inequality along the chain). The executions' sweeps step by it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep_speed_bound(
    hand: &Hand,
    shapes: &HandShapes,
    poses: &prefgrasp_kinematics::LinkPoses,
    placed: &PlacedShape,
    si: usize,
    owner: &[Option<usize>],
    finger: usize,
    (v0, v1): (&[f64], &[f64]),
) -> f64 {
    let joints = hand.model.joints();
    let chain = hand.model.chain_to(shapes.shapes[si].link);
    let origins: Vec<Vector> = chain
        .iter()
        .map(|&k| (poses.poses[joints[k].parent] * joints[k].origin).translation)
        .collect();
    let mut reach =
        (placed.centre - origins.last().copied().unwrap_or(placed.centre)).length() + placed.radius;
    let mut bound = 0.0;
    for (pos, &k) in chain.iter().enumerate().rev() {
        if pos + 1 < origins.len() {
            reach += (origins[pos + 1] - origins[pos]).length();
        }
        let dq = (v1[k] - v0[k]).abs();
        if owner[k] == Some(finger) && dq > 0.0 {
            bound += match joints[k].kind {
                JointKind::Prismatic => dq,
                _ => dq * reach,
            };
        }
    }
    bound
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
    check_shapes(hand, shapes)
}

/// Checks that `shapes` are collision shapes of `hand` (some, none of
/// another hand's links).
pub(crate) fn check_shapes(hand: &Hand, shapes: &HandShapes) -> Result<()> {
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

/// Where [`advance_to_contact`] stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Advanced {
    /// The path parameter reached (a certified clear point).
    pub(crate) s: f64,
    /// Whether a shape touches there (within `h`).
    pub(crate) touching: bool,
}

/// The clearance of moving shapes at one point of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gap {
    /// The smallest certified clearance (`<= 0`: overlapping).
    pub(crate) min: f64,
    /// How far along the path parameter the shapes certainly stay clear:
    /// at least `min / speed` for the largest speed, more where each
    /// shape's own clearance is divided by its own speed bound.
    pub(crate) reach: f64,
}

/// Conservative advancement along a path parameter `s` from `s0` toward
/// `end` (`s0 <= end`), where `gap(s)` certifies the moving shapes'
/// clearance and clear reach ([`Gap`]) and `speed` bounds how fast any point
/// of them moves per unit of `s`; `g0 = gap(s0)`.
///
/// Steps of `reach + h / speed` from a gap, so that a step passes over no
/// contact deeper than `h`. A step that ends overlapping brackets the
/// first contact in `[s + reach, next]`: the lower end is certified clear
/// (no query), and the bracket is bisected, each clear midpoint's reach
/// raising the lower end the same way, until it is at most `h / speed`
/// wide; every point of the path before the lower end is then clear and
/// the lower end is within `h` of a contact. Stops touching at a clear
/// point whose clearance is at most `h`; not touching at `end` or when
/// `steps` reaches `max_steps` (`steps` counts the queries).
#[allow(clippy::too_many_arguments)]
pub(crate) fn advance_to_contact(
    mut gap: impl FnMut(f64) -> Result<Gap>,
    s0: f64,
    g0: Gap,
    end: f64,
    speed: f64,
    h: f64,
    steps: &mut usize,
    max_steps: usize,
) -> Result<Advanced> {
    // a certified reach, kept strictly short of the contact it bounds
    let short = |r: f64| r * (1.0 - 1e-9);
    let (mut s, mut g) = (s0, g0);
    loop {
        if g.min <= h {
            return Ok(Advanced { s, touching: true });
        }
        if s >= end || *steps >= max_steps {
            return Ok(Advanced { s, touching: false });
        }
        *steps += 1;
        let next = (s + g.reach + h / speed).min(end);
        let gn = gap(next)?;
        if gn.min > 0.0 {
            (s, g) = (next, gn);
            continue;
        }
        let (mut lo, mut hi) = ((s + short(g.reach)).min(next), next);
        while speed * (hi - lo) > h && *steps < max_steps {
            *steps += 1;
            let mid = 0.5 * (lo + hi);
            let gm = gap(mid)?;
            if gm.min > 0.0 {
                lo = (mid + short(gm.reach)).min(hi);
            } else {
                hi = mid;
            }
        }
        return Ok(Advanced {
            s: lo,
            touching: speed * (hi - lo) <= h,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gap of one shape moving at unit speed.
    fn one(d: f64) -> Gap {
        Gap { min: d, reach: d }
    }

    /// A point moving at unit speed toward a wall at `wall` (clearance
    /// `wall - s`, exact).
    fn wall_at(wall: f64) -> impl FnMut(f64) -> Result<Gap> {
        move |s| Ok(one(wall - s))
    }

    const H: f64 = 5e-5;

    #[test]
    fn a_head_on_wall_is_reached_in_one_step_and_never_passed() {
        let mut steps = 0;
        let a = advance_to_contact(wall_at(0.03), 0.0, one(0.03), 1.0, 1.0, H, &mut steps, 200)
            .unwrap();
        assert!(a.touching);
        assert!(a.s <= 0.03 && 0.03 - a.s <= H, "stopped at {}", a.s);
        assert!(steps <= 2, "{steps} queries");
    }

    #[test]
    fn a_slow_approach_stops_within_h_of_the_contact() {
        // the bound overestimates the speed fourfold: the clearance falls
        // at a quarter of the bound, so the steps are short but certified;
        // the contact is at s = 0.08, inside the path
        let wall = 0.02;
        let gap = move |s: f64| Ok(one(wall - 0.25 * s));
        let mut steps = 0;
        let a = advance_to_contact(gap, 0.0, one(wall), 1.0, 1.0, H, &mut steps, 10_000).unwrap();
        assert!(a.touching, "stopped at {} after {steps} queries", a.s);
        assert!(
            a.s <= wall / 0.25 && wall - 0.25 * a.s <= H,
            "stopped at {}",
            a.s
        );
    }

    #[test]
    fn a_thin_obstacle_between_steps_is_not_passed_over_by_more_than_h() {
        // clearance from a slab [0.01, 0.0101] the path crosses: a step
        // from far away must not jump over it
        let slab = |s: f64| -> Result<Gap> {
            Ok(one(if s < 0.01 {
                0.01 - s
            } else if s <= 0.0101 {
                0.0
            } else {
                s - 0.0101
            }))
        };
        let mut steps = 0;
        let a = advance_to_contact(slab, 0.0, one(0.01), 1.0, 1.0, H, &mut steps, 200).unwrap();
        assert!(a.touching);
        assert!(a.s < 0.01 && 0.01 - a.s <= H, "stopped at {}", a.s);
    }

    #[test]
    fn per_shape_reach_takes_longer_steps_and_still_stops_before_either_contact() {
        // a slow shape (speed 0.1) 1 mm from its wall, a fast one (speed
        // 1) 5 cm from its: contacts at s = 0.01 and s = 0.05
        let two = |per_shape: bool| {
            move |s: f64| -> Result<Gap> {
                let (slow, fast) = (1e-3 - 0.1 * s, 0.05 - s);
                let min = slow.min(fast);
                let reach = if per_shape {
                    (slow / 0.1).min(fast / 1.0)
                } else {
                    min / 1.0
                };
                Ok(Gap { min, reach })
            }
        };
        let run = |per_shape: bool| {
            let mut steps = 0;
            let gap = two(per_shape);
            let g0 = gap(0.0).unwrap();
            let a = advance_to_contact(gap, 0.0, g0, 1.0, 1.0, H, &mut steps, 10_000).unwrap();
            (a, steps)
        };
        let (a, per_shape_steps) = run(true);
        let (b, min_steps) = run(false);
        for x in [a, b] {
            assert!(x.touching);
            assert!(x.s <= 0.01 && 1e-3 - 0.1 * x.s <= H, "stopped at {}", x.s);
        }
        assert!(
            per_shape_steps < min_steps,
            "{per_shape_steps} vs {min_steps} queries"
        );
    }

    #[test]
    fn the_end_and_the_step_budget_stop_without_touching() {
        let mut steps = 0;
        let a =
            advance_to_contact(wall_at(5.0), 0.0, one(5.0), 1.0, 1.0, H, &mut steps, 200).unwrap();
        assert_eq!(
            a,
            Advanced {
                s: 1.0,
                touching: false
            }
        );
        let mut steps = 0;
        let slow = |s: f64| Ok(one(1.0 - 1e-3 * s));
        let a = advance_to_contact(slow, 0.0, one(1.0), 1e9, 1.0, H, &mut steps, 3).unwrap();
        assert!(!a.touching);
        assert_eq!(steps, 3);
    }
}
