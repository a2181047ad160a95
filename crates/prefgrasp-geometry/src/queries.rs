//! Hand-object queries: fingertip distances, contacts and penetration (any
//! [`crate::GraspObject`]); and for the cup, whether the hand covers the
//! opening and where the handle points relative to the hand.

use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use serde::{Deserialize, Serialize};

use super::cup::{CupGeometry, CupPart, CupPiece, SurfacePoint};
use super::object::{MeshGeometry, ObjectRef};
use super::primitive::ParryPrimitive;
use super::shapes::{PlacedShape, PosedHand};
use crate::clearance::Clearance;
use crate::error::{GeometryError, Result};

/// The distance of one fingertip to the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingertipDistance {
    /// Index of the finger (see [`prefgrasp_kinematics::Hand::fingers`]).
    pub finger: usize,
    /// The fingertip (object frame).
    pub point: Vector,
    /// The closest surface point and the signed distance to it.
    pub surface: SurfacePoint,
}

/// The signed distance of every fingertip to the object's surface
/// (negative inside the material), in finger order: exact for the cup,
/// and for a mesh as [`crate::MeshObject::signed_distance`].
///
/// # Errors
/// As [`PosedHand::validate`].
pub fn fingertip_distances<'a>(
    object: impl Into<ObjectRef<'a>>,
    hand: &PosedHand,
) -> Result<Vec<FingertipDistance>> {
    let object = object.into();
    hand.validate()?;
    Ok(hand
        .fingertips
        .iter()
        .enumerate()
        .map(|(finger, &p)| FingertipDistance {
            finger,
            point: p,
            surface: object.surface_point(p),
        })
        .collect())
}

/// A contact (or near contact) between one hand primitive and the object
/// (the name is the cup's, from when it was the only object).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandCupContact {
    /// Index into [`PosedHand::shapes`].
    pub shape: usize,
    /// The hand link of that shape.
    pub link: Option<usize>,
    /// The cup part touched (classified from `cup_point`);
    /// [`CupPart::Surface`] on a mesh.
    pub part: CupPart,
    /// Signed distance (m): positive gap, negative penetration depth.
    pub distance: f64,
    /// The contact point on the hand shape (object frame).
    pub hand_point: Vector,
    /// The contact point on the object (object frame).
    pub cup_point: Vector,
    /// Unit normal, out of the object toward the hand.
    pub normal: Vector,
}

/// Every contact between a posed hand and the object, and summaries.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactReport {
    /// For each hand shape within the margin of the body or of the handle,
    /// the deepest (or closest) contact with that part group: at most two
    /// per hand shape.
    pub contacts: Vec<HandCupContact>,
    /// The smallest signed distance between the hand and the cup: the gap
    /// when apart, minus the largest penetration depth when they overlap.
    pub min_distance: f64,
    /// The largest penetration depth (0 when nothing penetrates).
    pub max_penetration: f64,
}

impl ContactReport {
    /// Whether any hand shape penetrates the object.
    pub fn penetrates(&self) -> bool {
        self.max_penetration > 0.0
    }
}

/// The parry3d shape of a placed primitive and its parry pose.
pub(crate) fn parry_of(s: &PlacedShape) -> (ParryPrimitive, Pose) {
    let (p, corr) = s.primitive.to_parry();
    (p, corr.map_or(s.pose, |c| s.pose * c))
}

impl PlacedShape {
    /// The distance between this solid and `other` (m; 0 when they touch or
    /// overlap): parry3d's distance of the two primitives, exact for these
    /// convex shapes up to its GJK tolerance.
    pub fn distance_to(&self, other: &PlacedShape) -> f64 {
        let (a, pa) = parry_of(self);
        let (b, pb) = parry_of(other);
        // every pair of these primitives is supported (convex support maps)
        parry3d_f64::query::distance(&pa, a.as_shape(), &pb, b.as_shape())
            .map_or(0.0, |d| d.distance.max(0.0))
    }
}

/// Whether `piece` may come within `within` of shape `s` (cheap culling).
fn may_reach(piece: &CupPiece, s: &PlacedShape, within: f64) -> bool {
    piece.lower_bound(s.centre, s.radius + within) <= 0.0
}

/// Added to the margin before a certified clearance rules a shape out of
/// parry3d's contact queries (m): far above the round-off of either query,
/// so the shapes ruled out are exactly those parry3d finds beyond the
/// margin from every piece.
const RULED_OUT_ABOVE: f64 = 1e-7;

/// The error of a shape pair parry3d has no query for.
pub(crate) fn unsupported(e: query::Unsupported) -> GeometryError {
    GeometryError::UnsupportedQuery {
        what: format!("parry3d shape pair: {e:?}"),
    }
}

fn check_margin(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(GeometryError::InvalidSetting {
            field,
            reason: format!("{v} must be finite and non-negative"),
        })
    }
}

/// Contacts between a posed hand and the object.
///
/// **The cup**: every hand primitive against every convex piece of the cup
/// with parry3d's `contact` (penetration depth by EPA when overlapping).
/// Pairs that cannot be within `margin` are culled first (the exact
/// distance of the shape's centre to the cup, bounding spheres and boxes,
/// the wall prisms' angular sectors); pairs farther apart than `margin`
/// are not reported, but still count for [`ContactReport::min_distance`].
/// Precision: the handle and the bottom are exact shapes, the wall is the
/// prism decomposition of [`CupGeometry`] (exact at prism middles, at most
/// [`CupGeometry::wall_error`] off at prism edges); parry3d's GJK / EPA
/// add round-off of order 1e-9 m or less for curved shapes.
///
/// **A mesh**: every hand primitive within `margin` of the mesh (by the
/// signed distance of its centre, less its radius) against the triangle
/// mesh with parry3d's `contact`, one contact per shape (the deepest or
/// closest triangle). Gaps are exact; a depth is the deepest triangle's
/// (exact into one face, approximate across edges) and at least the depth
/// of the shape's centre when that is inside ([`crate::object`]).
///
/// # Errors
/// [`GeometryError::InvalidSetting`] for a negative or non-finite margin;
/// the errors of [`PosedHand::validate`];
/// [`GeometryError::UnsupportedQuery`] if parry3d cannot handle a shape pair (not
/// expected for these primitives).
pub fn hand_cup_contacts<'a>(
    object: impl Into<ObjectRef<'a>>,
    hand: &PosedHand,
    margin: f64,
) -> Result<ContactReport> {
    contacts_within(object.into(), hand, margin, true, None)
}

/// [`hand_cup_contacts`] for settling: without `clearance`, a hand with no contact
/// within the margin gets `min_distance = ∞` instead of its clearance (the
/// pass over every shape that measures it is skipped: settling only needs
/// the contacts and the penetration). With the object's clearance oracle,
/// a cup's shapes it certifies beyond the margin skip the contact queries
/// (settling's final query: the palm and the fingers that touch nothing;
/// the same report).
///
/// # Errors
/// As [`hand_cup_contacts`].
pub fn contacts_within(
    object: ObjectRef<'_>,
    hand: &PosedHand,
    margin: f64,
    clearance: bool,
    oracle: Option<&Clearance<'_>>,
) -> Result<ContactReport> {
    check_margin("contact_margin", margin)?;
    hand.validate()?;
    let (contacts, min_distance) = match object {
        ObjectRef::Cup(cup) => cup_contacts(cup, hand, margin, clearance, oracle)?,
        ObjectRef::Mesh(mesh) => mesh_contacts(mesh, hand, margin, clearance)?,
    };
    let max_penetration = contacts.iter().map(|c| -c.distance).fold(0.0_f64, f64::max);
    Ok(ContactReport {
        contacts,
        min_distance,
        max_penetration,
    })
}

/// The contacts within `margin` and the smallest signed distance on the
/// cup (the inputs checked by [`contacts_within`]).
fn cup_contacts(
    cup: &CupGeometry,
    hand: &PosedHand,
    margin: f64,
    clearance: bool,
    oracle: Option<&Clearance<'_>>,
) -> Result<(Vec<HandCupContact>, f64)> {
    // a lower bound on each shape's distance to the decomposed cup: the
    // exact distance of its centre, less its radius and the prisms' excess
    let slack = cup.wall_error + 1e-12;
    let bounds: Vec<f64> = hand
        .shapes
        .iter()
        .map(|s| cup.solid.sdf(s.centre) - s.radius - slack)
        .collect();
    let mut contacts = Vec::new();
    let mut min_distance = f64::INFINITY;
    let mut candidates: Vec<(f64, usize)> = Vec::with_capacity(cup.pieces.len());
    // beyond this from the exact solid, a shape is beyond the margin from
    // every piece (they stick out of it by at most `wall_error`), with room
    // for both queries' round-off
    let beyond = margin + slack + RULED_OUT_ABOVE;
    for (si, s) in hand.shapes.iter().enumerate() {
        if bounds[si] > margin {
            continue;
        }
        if let Some(o) = oracle
            && o.shape_until(s, beyond, beyond)? > beyond
        {
            continue;
        }
        let (hp, hpose) = parry_of(s);
        // candidate pieces, nearest first
        candidates.clear();
        candidates.extend(
            cup.pieces
                .iter()
                .enumerate()
                .filter(|(_, p)| may_reach(p, s, margin))
                .map(|(k, p)| (p.lower_bound(s.centre, s.radius), k)),
        );
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        // best per group: 0 = body, 1 = handle
        let mut best: [Option<HandCupContact>; 2] = [None, None];
        for &(lb, k) in &candidates {
            let piece = &cup.pieces[k];
            let g = usize::from(piece.is_handle);
            if best[g].is_some_and(|b| lb >= b.distance) {
                continue;
            }
            let c = query::contact(&piece.pose, &*piece.shape, &hpose, hp.as_shape(), margin)
                .map_err(unsupported)?;
            let Some(c) = c else { continue };
            if best[g].is_some_and(|b| b.distance <= c.dist) {
                continue;
            }
            let part = if piece.is_handle {
                CupPart::Handle
            } else {
                cup.solid.body_surface_point(c.point1).part
            };
            best[g] = Some(HandCupContact {
                shape: si,
                link: s.link,
                part,
                distance: c.dist,
                hand_point: c.point2,
                cup_point: c.point1,
                normal: c.normal1,
            });
        }
        for b in best.into_iter().flatten() {
            min_distance = min_distance.min(b.distance);
            contacts.push(b);
        }
    }
    // clearance of the shapes not within the margin, nearest first, each
    // against its nearest pieces first, stopping at the first piece whose
    // lower bound is above the best distance found
    if clearance && contacts.is_empty() {
        let mut order: Vec<usize> = (0..hand.shapes.len()).collect();
        order.sort_by(|&a, &b| bounds[a].total_cmp(&bounds[b]));
        for si in order {
            if bounds[si] >= min_distance {
                break;
            }
            let s = &hand.shapes[si];
            let (hp, hpose) = parry_of(s);
            candidates.clear();
            candidates.extend(
                cup.pieces
                    .iter()
                    .enumerate()
                    .map(|(k, p)| (p.lower_bound(s.centre, s.radius), k)),
            );
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
            for &(lb, k) in &candidates {
                if lb >= min_distance {
                    break;
                }
                let piece = &cup.pieces[k];
                let d = query::distance(&piece.pose, &*piece.shape, &hpose, hp.as_shape())
                    .map_err(unsupported)?;
                min_distance = min_distance.min(d.distance);
            }
        }
    }
    Ok((contacts, min_distance))
}

/// What a mesh's contact queries ask parry3d about a hand shape, and the
/// radius to take off its answer: a capsule as its segment and radius
/// (parry3d's GJK is exact on the segment, a polytope, and stops at a
/// relative gap on the rounded capsule: 0.8 % seen against a triangle's
/// edge), any other shape as itself.
fn mesh_query_shape(hp: &ParryPrimitive) -> (&dyn parry3d_f64::shape::Shape, f64) {
    match hp {
        ParryPrimitive::Capsule(cap) => (&cap.segment, cap.radius),
        _ => (hp.as_shape(), 0.0),
    }
}

/// [`cup_contacts`] on a mesh.
fn mesh_contacts(
    mesh: &MeshGeometry,
    hand: &PosedHand,
    margin: f64,
    clearance: bool,
) -> Result<(Vec<HandCupContact>, f64)> {
    let tri = mesh.mesh().whole();
    let id = Pose::IDENTITY;
    // the signed distance of each centre, or a lower bound on it above
    // the margin (a point projection saved)
    let centre_sdf: Vec<f64> = hand
        .shapes
        .iter()
        .map(|s| {
            let lb = mesh.sdf_lower_bound(s.centre);
            if lb - s.radius > margin {
                lb
            } else {
                mesh.sdf(s.centre)
            }
        })
        .collect();
    let mut contacts = Vec::new();
    let mut min_distance = f64::INFINITY;
    for (si, s) in hand.shapes.iter().enumerate() {
        let inside = centre_sdf[si] < 0.0;
        if !inside && centre_sdf[si] - s.radius > margin {
            continue;
        }
        let (hp, hpose) = parry_of(s);
        let (core, r) = mesh_query_shape(&hp);
        let c = query::contact(&id, tri, &hpose, core, margin + r)
            .map_err(unsupported)?
            .map(|mut c| {
                if r > 0.0 {
                    c.dist -= r;
                    c.point2 -= c.normal1 * r;
                }
                c
            });
        let at = |distance, hand_point, cup_point, normal| HandCupContact {
            shape: si,
            link: s.link,
            part: CupPart::Surface,
            distance,
            hand_point,
            cup_point,
            normal,
        };
        let contact = match (c, inside) {
            (Some(c), false) => Some(at(c.dist, c.point2, c.point1, c.normal1)),
            (None, false) => None,
            // the centre inside: at least as deep as the centre
            (c, true) => {
                let sp = mesh.surface_point(s.centre);
                Some(match c {
                    Some(c) if c.dist <= sp.distance => at(c.dist, c.point2, c.point1, sp.normal),
                    _ => at(sp.distance, s.centre, sp.point, sp.normal),
                })
            }
        };
        if let Some(c) = contact {
            min_distance = min_distance.min(c.distance);
            contacts.push(c);
        }
    }
    if clearance && contacts.is_empty() {
        let mut order: Vec<usize> = (0..hand.shapes.len()).collect();
        let lb = |i: usize| centre_sdf[i] - hand.shapes[i].radius;
        order.sort_by(|&a, &b| lb(a).total_cmp(&lb(b)));
        for si in order {
            if lb(si) >= min_distance {
                break;
            }
            let (hp, hpose) = parry_of(&hand.shapes[si]);
            let (core, r) = mesh_query_shape(&hp);
            let d = query::distance(&id, tri, &hpose, core)
                .map_err(unsupported)?
                .distance;
            min_distance = min_distance.min(if r > 0.0 { d - r } else { d });
        }
    }
    Ok((contacts, min_distance))
}

/// Settings of [`opening_coverage`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpeningSettings {
    /// Samples per axis of the square grid laid over the opening (only the
    /// cells whose centres lie on the opening's disc are used).
    pub grid: usize,
    /// How far above the rim a hand still covers the opening (m).
    pub max_height: f64,
    /// The covered fraction from which the opening counts as covered.
    pub covered_fraction: f64,
}

impl Default for OpeningSettings {
    /// A 9 x 9 grid (69 samples on the disc), 15 cm above the rim, covered
    /// from a quarter.
    fn default() -> Self {
        Self {
            grid: 9,
            max_height: 0.15,
            covered_fraction: 0.25,
        }
    }
}

impl OpeningSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=1000).contains(&self.grid) {
            return Err(GeometryError::InvalidSetting {
                field: "opening.grid",
                reason: format!("{} must be in 1..=1000", self.grid),
            });
        }
        if !(self.max_height.is_finite() && self.max_height > 0.0) {
            return Err(GeometryError::InvalidSetting {
                field: "opening.max_height",
                reason: format!("{} must be finite and positive", self.max_height),
            });
        }
        if !(0.0..=1.0).contains(&self.covered_fraction) {
            return Err(GeometryError::InvalidSetting {
                field: "opening.covered_fraction",
                reason: format!("{} must be in [0, 1]", self.covered_fraction),
            });
        }
        Ok(())
    }
}

/// How much of the cup's opening a hand covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpeningCoverage {
    /// The share of the opening's samples whose vertical line, from the
    /// cavity's floor up to `max_height` above the rim, meets the hand.
    pub fraction: f64,
    /// The number of samples.
    pub samples: usize,
    /// `fraction >= covered_fraction`.
    pub covered: bool,
    /// The lowest hand point found over the opening, as height above the
    /// rim (negative inside the cavity); infinite when nothing covers it.
    pub lowest: f64,
}

/// Whether the hand covers the cup's opening: vertical rays from the
/// cavity's floor through a grid of points on the opening's disc, up to
/// `max_height` above the rim, cast against the hand's primitives (exact).
///
/// # Errors
/// As [`OpeningSettings::validate`] and [`PosedHand::validate`].
pub fn opening_coverage(
    cup: &CupGeometry,
    hand: &PosedHand,
    settings: &OpeningSettings,
) -> Result<OpeningCoverage> {
    settings.validate()?;
    hand.validate()?;
    let s = &cup.solid;
    let ri = s.inner_radius;
    let top = s.height + settings.max_height;
    let n = settings.grid;
    let cell = 2.0 * ri / n as f64;
    // shapes that can reach the column above the opening
    let column: Vec<&PlacedShape> = hand
        .shapes
        .iter()
        .filter(|sh| {
            sh.centre.x.hypot(sh.centre.y) - sh.radius <= ri
                && sh.centre.z + sh.radius >= s.floor
                && sh.centre.z - sh.radius <= top
        })
        .collect();
    let (mut samples, mut hits) = (0usize, 0usize);
    let mut lowest = f64::INFINITY;
    for i in 0..n {
        for j in 0..n {
            let x = -ri + (i as f64 + 0.5) * cell;
            let y = -ri + (j as f64 + 0.5) * cell;
            if x * x + y * y > ri * ri {
                continue;
            }
            samples += 1;
            let o = Vector::new(x, y, s.floor);
            let first = column
                .iter()
                .filter_map(|sh| sh.cast(o, Vector::Z))
                .fold(f64::INFINITY, f64::min);
            if first <= top - s.floor {
                hits += 1;
                lowest = lowest.min(s.floor + first - s.height);
            }
        }
    }
    // a grid too coarse to put a centre on the disc still samples its centre
    if samples == 0 {
        samples = 1;
        let o = Vector::new(0.0, 0.0, s.floor);
        let first = column
            .iter()
            .filter_map(|sh| sh.cast(o, Vector::Z))
            .fold(f64::INFINITY, f64::min);
        if first <= top - s.floor {
            hits = 1;
            lowest = s.floor + first - s.height;
        }
    }
    let fraction = hits as f64 / samples as f64;
    Ok(OpeningCoverage {
        fraction,
        samples,
        covered: fraction >= settings.covered_fraction,
        lowest,
    })
}

/// Where the handle points relative to the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandleRelation {
    /// The handle direction expressed in the palm frame (unit; x forward,
    /// z = palm direction).
    pub direction_in_palm: Vector,
    /// The angle between the palm direction and the handle direction, in
    /// `[0, pi]`: 0 when the palm faces the way the handle points (the hand
    /// holds the body on the side opposite the handle), pi when the palm
    /// faces the handle.
    pub palm_angle: f64,
    /// The horizontal angle, about the cup's axis, between the direction
    /// from the axis to the palm centre and the handle direction, in
    /// `[0, pi]`: pi when the handle points away from the hand. `None` when
    /// the palm centre is on the axis (within 1 µm).
    pub away_angle: Option<f64>,
    /// The signed distance between the hand and the handle (m; negative
    /// when a hand shape penetrates it).
    pub clearance: f64,
    /// `clearance > free_clearance`: no hand shape is on or near the handle.
    pub free: bool,
}

/// Where the handle points relative to the hand, and whether it is free.
/// `free_clearance` is the distance from the handle a hand must keep for
/// the handle to count as free.
///
/// # Errors
/// [`GeometryError::InvalidSetting`] for a negative or non-finite `free_clearance`;
/// the errors of [`PosedHand::validate`];
/// [`GeometryError::UnsupportedQuery`] as in [`hand_cup_contacts`].
pub fn handle_relation(
    cup: &CupGeometry,
    hand: &PosedHand,
    free_clearance: f64,
) -> Result<HandleRelation> {
    check_margin("handle_free_clearance", free_clearance)?;
    hand.validate()?;
    let h = cup.solid.handle_direction;
    let palm_dir = hand.palm_direction();
    let direction_in_palm = hand.palm.rotation.inverse() * h;
    let palm_angle = palm_dir.dot(h).clamp(-1.0, 1.0).acos();
    let c = hand.palm.translation;
    let horiz = Vector::new(c.x, c.y, 0.0);
    let away_angle =
        (horiz.length() > 1e-6).then(|| (horiz.normalize().dot(h)).clamp(-1.0, 1.0).acos());
    // the exact distance from a shape's centre to the handle bounds the
    // clearance from above
    let mut clearance = hand
        .shapes
        .iter()
        .map(|s| cup.solid.handle_surface_point(s.centre).distance)
        .fold(f64::INFINITY, f64::min)
        .max(0.0);
    for s in &hand.shapes {
        let (hp, hpose) = parry_of(s);
        for piece in cup.pieces.iter().filter(|p| p.is_handle) {
            if !may_reach(piece, s, clearance) {
                continue;
            }
            let d = match query::contact(&piece.pose, &*piece.shape, &hpose, hp.as_shape(), 0.0)
                .map_err(unsupported)?
            {
                Some(c) => c.dist.min(0.0),
                None => {
                    query::distance(&piece.pose, &*piece.shape, &hpose, hp.as_shape())
                        .map_err(unsupported)?
                        .distance
                }
            };
            clearance = clearance.min(d);
        }
    }
    Ok(HandleRelation {
        direction_in_palm,
        palm_angle,
        away_angle,
        clearance,
        free: clearance > free_clearance,
    })
}

/// Settings of [`analyse_grasp`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuerySettings {
    /// Contacts are reported up to this gap (m).
    pub contact_margin: f64,
    /// The opening test.
    pub opening: OpeningSettings,
    /// The clearance from the handle for it to count as free (m).
    pub handle_free_clearance: f64,
}

impl Default for QuerySettings {
    /// 5 mm contact margin, 1 cm handle clearance, default opening test.
    fn default() -> Self {
        Self {
            contact_margin: 0.005,
            opening: OpeningSettings::default(),
            handle_free_clearance: 0.01,
        }
    }
}

/// Everything the geometry module says about one grasp of the cup.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspGeometry {
    /// Fingertip distances, in finger order.
    pub fingertips: Vec<FingertipDistance>,
    /// Contacts and penetration.
    pub contacts: ContactReport,
    /// Opening coverage.
    pub opening: OpeningCoverage,
    /// The handle relative to the hand.
    pub handle: HandleRelation,
}

/// All queries of this module for one posed hand.
///
/// # Errors
/// The errors of [`hand_cup_contacts`], [`opening_coverage`] and
/// [`handle_relation`].
pub fn analyse_grasp(
    cup: &CupGeometry,
    hand: &PosedHand,
    settings: &QuerySettings,
) -> Result<GraspGeometry> {
    Ok(GraspGeometry {
        fingertips: fingertip_distances(cup, hand)?,
        contacts: hand_cup_contacts(cup, hand, settings.contact_margin)?,
        opening: opening_coverage(cup, hand, &settings.opening)?,
        handle: handle_relation(cup, hand, settings.handle_free_clearance)?,
    })
}
