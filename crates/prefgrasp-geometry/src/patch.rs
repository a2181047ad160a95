//! Contact patches: where a hand shape touches the object along a line or
//! over a face, the points that span the touching region, not one point.
//!
//! [`crate::queries::contacts_within`] reports one contact per hand shape
//! and part group (the deepest or closest point). That is exact for a
//! fingertip sphere on a wall, but a flat jaw pad pressed on the cup's side
//! touches along a vertical line, and a pad on a flat face over an area:
//! one point cannot resist a torque about its normal, and two such points
//! (a parallel gripper's pinch) cannot resist a turn about the line between
//! them, whatever the friction. A real pad does both, with the friction
//! spread over its contact region. The patch of a contact is that region's
//! extreme points: parry3d's contact manifold between the shape and the
//! object's pieces (the clipped polygon of the two touching features,
//! as the physics engine builds its contacts), kept within the tolerance.
//!
//! The points of one patch share the contact's force budget (the hold
//! test's `patch` of a contact point): the region spreads the finger's
//! force, it does not multiply it.

use parry3d_f64::query::{
    ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher, PersistentQueryDispatcher,
};
use prefgrasp_kinematics::{Pose, Vector};

use crate::cup::CupPart;
use crate::error::Result;
use crate::object::ObjectRef;
use crate::queries::{HandCupContact, parry_of, unsupported};
use crate::shapes::PosedHand;

/// Points of a patch closer than this to a kept one are dropped (m).
pub const PATCH_MIN_SEPARATION: f64 = 1e-3;

/// One point of a contact patch (object frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchPoint {
    /// The point on the object's surface.
    pub point: Vector,
    /// The object's outward normal there, unit.
    pub normal: Vector,
    /// The signed distance of the hand shape there (m).
    pub distance: f64,
}

/// The patch of each contact of `contacts` (one entry per contact, in
/// order): the contact's own point first, then the points of the contact
/// manifolds between its hand shape and the object's part (the cup's body
/// or handle pieces, the whole mesh) within `tolerance`, at least
/// [`PATCH_MIN_SEPARATION`] apart, at most `max_points` (the first point
/// and the farthest from those kept, in turn). A contact farther than
/// `tolerance` gets an empty patch.
///
/// # Errors
/// [`crate::GeometryError::UnsupportedQuery`] if parry3d has no manifold
/// for a shape pair (not expected for these primitives).
pub fn contact_patches<'a>(
    object: impl Into<ObjectRef<'a>>,
    hand: &PosedHand,
    contacts: &[HandCupContact],
    tolerance: f64,
    max_points: usize,
) -> Result<Vec<Vec<PatchPoint>>> {
    let object = object.into();
    let dispatcher = DefaultQueryDispatcher;
    let mut manifolds: Vec<ContactManifold<(), ()>> = Vec::new();
    let mut out = Vec::with_capacity(contacts.len());
    for c in contacts {
        if c.distance > tolerance {
            out.push(Vec::new());
            continue;
        }
        let s = &hand.shapes[c.shape];
        let (hp, hpose) = parry_of(s);
        let mut found = vec![PatchPoint {
            point: c.cup_point,
            normal: c.normal,
            distance: c.distance,
        }];
        let mut collect = |pose: &Pose, manifolds: &[ContactManifold<(), ()>]| {
            for m in manifolds {
                let n = pose.rotation * m.local_n1;
                for p in &m.points {
                    if p.dist <= tolerance {
                        let local = m.subshape_pos1().map_or(p.local_p1, |sp| sp * p.local_p1);
                        found.push(PatchPoint {
                            point: *pose * local,
                            normal: n,
                            distance: p.dist,
                        });
                    }
                }
            }
        };
        match object {
            ObjectRef::Cup(cup) => {
                let handle = c.part == CupPart::Handle;
                for piece in cup.pieces.iter().filter(|p| p.is_handle == handle) {
                    if piece.lower_bound(s.centre, s.radius + tolerance) > 0.0 {
                        continue;
                    }
                    manifolds.clear();
                    let mut workspace: Option<ContactManifoldsWorkspace> = None;
                    let pos12 = piece.pose.inverse() * hpose;
                    dispatcher
                        .contact_manifolds(
                            &pos12,
                            &*piece.shape,
                            hp.as_shape(),
                            tolerance,
                            &mut manifolds,
                            &mut workspace,
                        )
                        .map_err(unsupported)?;
                    collect(&piece.pose, &manifolds);
                }
            }
            ObjectRef::Mesh(mesh) => {
                manifolds.clear();
                let mut workspace: Option<ContactManifoldsWorkspace> = None;
                dispatcher
                    .contact_manifolds(
                        &hpose,
                        mesh.mesh().whole(),
                        hp.as_shape(),
                        tolerance,
                        &mut manifolds,
                        &mut workspace,
                    )
                    .map_err(unsupported)?;
                collect(&Pose::IDENTITY, &manifolds);
            }
        }
        out.push(spread(found, max_points.max(1)));
    }
    Ok(out)
}

/// The first point, then in turn the point farthest from those kept, while
/// it is at least [`PATCH_MIN_SEPARATION`] away and fewer than `max` are
/// kept.
fn spread(found: Vec<PatchPoint>, max: usize) -> Vec<PatchPoint> {
    let mut kept = vec![found[0]];
    let mut gap: Vec<f64> = found
        .iter()
        .map(|p| (p.point - found[0].point).length())
        .collect();
    while kept.len() < max {
        let Some((i, &g)) = gap.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else {
            break;
        };
        if g < PATCH_MIN_SEPARATION {
            break;
        }
        let p = found[i];
        kept.push(p);
        for (k, q) in found.iter().enumerate() {
            gap[k] = gap[k].min((q.point - p.point).length());
        }
    }
    kept
}
