//! Fast clearance of hand primitives to the object: what settling a grasp
//! (the `prefgrasp-grasp` crate) asks hundreds of times per grasp,
//! answered without contact manifolds.
//!
//! A clearance is a *certified lower bound* on the distance between a hand
//! primitive and the exact cup (the solid of [`crate::cup::CupSolid`]),
//! exact to within [`Clearance::tolerance`] where it matters:
//!
//! - far from the cup (the exact distance of the primitive's bounding
//!   centre, less its bounding radius, above a cut the caller chooses) the
//!   cheap bound itself is returned — a lower bound is all conservative
//!   advancement needs;
//! - near it, the separation: against the handle's three capsules, and
//!   against the body through its convex hull (the solid outer cylinder,
//!   exact) whenever the closest point of that hull lies on the body's
//!   material (outer side, bottom, rim annulus); otherwise (a shape over
//!   the opening or in the cavity) against convex pieces that *contain* the
//!   body's material: the bottom, and wall prisms whose outer faces touch
//!   the outer cylinder at their edges' circumscribed radius and whose inner
//!   faces are the chords of the inner circle (so they are lower bounds,
//!   within [`CupGeometry::wall_error`] of the wall);
//! - overlapping shapes (or shapes within the tolerance) get `0` (no
//!   penetration depth: the callers only need to know that they overlap).
//!
//! Separations come from this crate's GJK (`crate::gjk`), which stops
//! when its duality gap is below the tolerance and returns the certified
//! lower bound of its last support plane: no margin is needed to stay
//! below the true distance.

use std::f64::consts::PI;

use parry3d_f64::math::Vector;

use parry3d_f64::partitioning::BvhNode;

use crate::cup::{CupGeometry, CupOracleData};
use crate::error::Result;
use crate::gjk::{self, Core, Rounded};
use crate::object::{MeshGeometry, ObjectRef};
use crate::primitive::Primitive;
use crate::shapes::PlacedShape;
use crate::triangle::{self, ClosedForm};

/// The default gap at which a separation counts as converged (m).
pub(crate) const DEFAULT_TOLERANCE: f64 = 5e-6;

/// Relative part of the convergence test: far separations (only lower
/// bounds for the advancement) stop at this share of the distance.
const RELATIVE: f64 = 0.02;

/// How far from the rim's inner edge a hull point must be to count as on
/// the material (m): the GJK witness is an estimate.
const WITNESS_MARGIN: f64 = 5e-4;

/// Clearance queries against one object: certified lower bounds on the
/// separation of hand shapes from it (see the [module docs](self)).
///
/// Built once per object and query run ([`Clearance::new`]); a cup's
/// convex pieces are built by the first oracle on that cup and shared.
pub struct Clearance<'a> {
    object: ObjectRef<'a>,
    /// The cup's pieces, for a cup.
    cup: Option<CupOracle<'a>>,
    /// The convergence gap of the separations (m).
    tol: f64,
}

/// The cup's side of [`Clearance`]: the cup and its oracle's pieces (built
/// once per cup, [`CupOracleData::of`]).
struct CupOracle<'a> {
    cup: &'a CupGeometry,
    data: std::sync::Arc<CupOracleData>,
}

impl std::ops::Deref for CupOracle<'_> {
    type Target = CupOracleData;
    fn deref(&self) -> &CupOracleData {
        &self.data
    }
}

/// What [`sector_distance`] leaves for the round-off of the prisms'
/// corners and of itself (m).
const SECTOR_SLACK: f64 = 1e-9;

/// The core and radius of a placed primitive (object frame).
pub(crate) fn rounded(s: &PlacedShape) -> Rounded {
    let rot = s.pose.rotation;
    let c = s.pose.translation;
    match s.primitive {
        Primitive::Box { half_extents } => Rounded {
            core: Core::Box {
                c,
                axes: [rot * Vector::X, rot * Vector::Y, rot * Vector::Z],
                half: half_extents,
            },
            radius: 0.0,
        },
        Primitive::Cylinder {
            radius,
            half_length,
        } => Rounded {
            core: Core::Cylinder {
                c,
                u: rot * Vector::Z,
                r: radius,
                h: half_length,
            },
            radius: 0.0,
        },
        Primitive::Capsule {
            radius,
            half_length,
        } => {
            let e = rot * Vector::new(0.0, 0.0, half_length);
            Rounded {
                core: Core::Segment(c - e, c + e),
                radius,
            }
        }
        Primitive::Sphere { radius } => Rounded {
            core: Core::Point(c),
            radius,
        },
        Primitive::Hull { hull } => Rounded {
            core: Core::Hull {
                c,
                rot,
                points: hull.points(),
            },
            radius: 0.0,
        },
    }
}

impl<'a> Clearance<'a> {
    /// The oracle of `object` with the default tolerance (5 µm).
    pub fn new(object: impl Into<ObjectRef<'a>>) -> Self {
        let object = object.into();
        Self {
            object,
            cup: match object {
                ObjectRef::Cup(c) => Some(CupOracle::new(c)),
                ObjectRef::Mesh(_) => None,
            },
            tol: DEFAULT_TOLERANCE,
        }
    }

    /// The same oracle with another convergence gap (m, positive).
    pub fn with_tolerance(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }

    /// The convergence gap of the separations (m): a separation returned is
    /// below the true one by at most this (plus 2 % of it when it is
    /// large).
    pub fn tolerance(&self) -> f64 {
        self.tol
    }

    /// A lower bound on the separation of `s` from the object; the
    /// separation to within the tolerance (0 when overlapping or within
    /// the tolerance) whenever the cheap bound is at most `cut`.
    pub fn shape(&self, s: &PlacedShape, cut: f64) -> Result<f64> {
        self.shape_until(s, cut, f64::INFINITY)
    }

    /// [`Clearance::shape`], but any lower bound of at least `enough` may be
    /// returned as soon as it is found (for callers that only ask whether
    /// the clearance exceeds `enough`).
    pub fn shape_until(&self, s: &PlacedShape, cut: f64, enough: f64) -> Result<f64> {
        match (&self.cup, self.object) {
            (Some(c), _) => c.shape_until(s, cut, enough, self.tol),
            (None, ObjectRef::Mesh(m)) => mesh_separation(m, s, cut, enough, self.tol),
            (None, ObjectRef::Cup(c)) => CupOracle::new(c).shape_until(s, cut, enough, self.tol),
        }
    }
}

/// Separations from a mesh are exact (to the tolerance) below this (m),
/// lower bounds of this above: the triangles searched are those within
/// the margin, and conservative advancement needs exactness only near
/// contact.
const MESH_EXACT_BELOW: f64 = 4e-3;

/// The separation of `s` from a closed mesh: the cheap bound above `cut`
/// (or at least `enough`), 0 when its centre is inside (a convex shape
/// containing a point inside overlaps the solid), else the smallest
/// separation from the triangles ([`triangle_separation`]; a convex shape
/// with its centre outside overlaps the solid exactly when it crosses the
/// surface).
fn mesh_separation(
    mesh: &MeshGeometry,
    s: &PlacedShape,
    cut: f64,
    enough: f64,
    tol: f64,
) -> Result<f64> {
    let (lower, upper) = mesh.sdf_bounds(s.centre);
    let lb = lower - s.radius;
    if lb > cut || lb >= enough {
        return Ok(lb);
    }
    if upper < 0.0 {
        return Ok(0.0);
    }
    // the centre's sign, exactly where the grid cannot tell it
    let c = if lower >= 0.0 {
        lower
    } else {
        let c = mesh.sdf(s.centre);
        if c - s.radius > cut || c - s.radius >= enough {
            return Ok(c - s.radius);
        }
        if c < 0.0 {
            return Ok(0.0);
        }
        c
    };
    // exact only below `cut` (and `enough`): triangles farther than that
    // are pruned from the search, and then the margin is a lower bound
    let margin = cut.min(enough).clamp(0.0, MESH_EXACT_BELOW);
    Ok(match triangle_separation(mesh, &rounded(s), margin, tol) {
        Some(d) => d.max(0.0),
        None => margin.max(lb).max(c - s.radius),
    })
}

/// The smallest separation of `q` from the mesh's triangles, when some
/// triangle is nearer than `margin`: a certified lower bound within `tol`
/// (plus [`RELATIVE`] of it) of the exact distance, `<= 0` when `q` crosses
/// a triangle. `None` when every triangle is at least `margin` away.
///
/// A best-first search of the mesh's bounding-volume tree (parry3d's):
/// a node is bounded by the larger of the distance between its box and
/// `q`'s box and the distance from its box to `q`'s bounding sphere; a
/// triangle first by its plane (`q` wholly on one side of it is at least
/// that far from it), then in closed form for capsules, spheres and
/// cylinders on their side ([`triangle::separation`]), else by this
/// crate's certified GJK, stopped as soon as it cannot beat the best so
/// far.
pub(crate) fn triangle_separation(
    mesh: &MeshGeometry,
    q: &Rounded,
    margin: f64,
    tol: f64,
) -> Option<f64> {
    let (lo, hi) = rounded_aabb(q);
    let centre = 0.5 * (lo + hi);
    let radius = 0.5 * (hi - lo).length();
    let faces = mesh.faces();
    let (_, d) = mesh.mesh().whole().bvh().find_best(
        margin,
        |node: &BvhNode, _| {
            let boxes = (node.mins() - hi).max(lo - node.maxs()).max(Vector::ZERO);
            let sphere = (node.mins() - centre)
                .max(centre - node.maxs())
                .max(Vector::ZERO);
            boxes.length().max(sphere.length() - radius)
        },
        |t, best| {
            let face = faces.get(t as usize)?;
            let n = face.normal;
            let (low, high) = (q.core.support(-n), q.core.support(n));
            let below = n.dot(low) - q.radius;
            let above = n.dot(high) + q.radius;
            let plane = (below - face.offset).max(face.offset - above);
            if plane >= best {
                return None;
            }
            // the shape's point nearest the face's plane over the face: the
            // plane's bound is the distance
            if plane > 0.0 {
                let nearest = if below > face.offset { low } else { high };
                if triangle::projects_inside(nearest, face.corners, n) {
                    return Some(plane);
                }
            }
            let start = match triangle::separation(q, face.corners, tol, RELATIVE) {
                ClosedForm::Certified(d) => {
                    let d = d.max(plane);
                    return (d < best).then_some(d);
                }
                ClosedForm::Hint(lower, _) if lower.max(plane) >= best => return None,
                ClosedForm::Hint(_, v) => v,
                ClosedForm::Unknown => q.core.centre() - face.corners[0],
            };
            let triangle = Rounded {
                core: Core::Triangle(face.corners),
                radius: 0.0,
            };
            let sep = gjk::distance_from(q, &triangle, start, tol, RELATIVE, best);
            if sep.upper <= 0.0 {
                // crossing: below every box's bound, which ends the search
                return Some(-1.0);
            }
            let d = sep.lower.max(plane);
            (d < best).then_some(d)
        },
    )?;
    Some(d)
}

/// The axis-aligned box of a rounded shape, `(min, max)`.
fn rounded_aabb(q: &Rounded) -> (Vector, Vector) {
    let (c, half) = match q.core {
        Core::Point(p) => (p, Vector::ZERO),
        Core::Segment(a, b) => (0.5 * (a + b), 0.5 * (b - a).abs()),
        Core::Box { c, axes, half } => (
            c,
            axes[0].abs() * half.x + axes[1].abs() * half.y + axes[2].abs() * half.z,
        ),
        Core::Cylinder { c, u, r, h } => {
            let side = (Vector::ONE - u * u).max(Vector::ZERO);
            (
                c,
                u.abs() * h + Vector::new(side.x.sqrt(), side.y.sqrt(), side.z.sqrt()) * r,
            )
        }
        Core::Triangle([a, b, c]) => {
            let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
            (0.5 * (lo + hi), 0.5 * (hi - lo))
        }
        Core::Hull8(ref pts) => {
            let lo = pts.iter().copied().fold(pts[0], Vector::min);
            let hi = pts.iter().copied().fold(pts[0], Vector::max);
            (0.5 * (lo + hi), 0.5 * (hi - lo))
        }
        Core::Hull { c, rot, points } => {
            let first = c + rot * points[0];
            let (lo, hi) = points.iter().fold((first, first), |(lo, hi), p| {
                let w = c + rot * *p;
                (lo.min(w), hi.max(w))
            });
            (0.5 * (lo + hi), 0.5 * (hi - lo))
        }
    };
    let r = Vector::splat(q.radius);
    (c - half - r, c + half + r)
}

impl<'a> CupOracle<'a> {
    fn new(cup: &'a CupGeometry) -> Self {
        Self {
            cup,
            data: cup.oracle_data(),
        }
    }
}

/// The distance from the point at radius `rho`, azimuth `phi` and height
/// `z` to the annular sector `ρ ∈ [r1, r2]`, azimuth within `half` of
/// `mid` (`half < π / 2`), `z ∈ [0, h]` (m): exact for that set (a planar
/// annular sector times an interval), so a lower bound on the distance to
/// anything inside it, such as a wall prism (its corners lie on the
/// sector's bounding half-planes, within its radii and heights; the hull
/// of the corners, a convex set within the wedge of angle `2 half`, stays
/// in the sector). It grows with the angle between `phi` and `mid` beyond
/// `half` (the nearest point is then on the nearer edge's radial segment).
fn sector_distance_polar(
    rho: f64,
    phi: f64,
    z: f64,
    mid: f64,
    half: f64,
    (r1, r2, h): (f64, f64, f64),
) -> f64 {
    let dz = (-z).max(z - h).max(0.0);
    // the angle from the sector's middle, in [0, π]
    let mut off = (phi - mid).abs();
    while off > PI {
        off = (off - 2.0 * PI).abs();
    }
    let planar = if off <= half {
        (r1 - rho).max(rho - r2).max(0.0)
    } else {
        // the nearest point is on the nearer edge's radial segment
        let c = (off - half).cos();
        let t = (rho * c).clamp(r1, r2);
        (rho * rho + t * t - 2.0 * rho * t * c).max(0.0).sqrt()
    };
    planar.hypot(dz)
}

impl CupOracle<'_> {
    /// [`Clearance::shape_until`] on the cup.
    fn shape_until(&self, s: &PlacedShape, cut: f64, enough: f64, tol: f64) -> Result<f64> {
        let separation = |piece: &Rounded, q: &Rounded, stop_above: f64| {
            gjk::distance(piece, q, tol, RELATIVE, stop_above)
        };
        let solid = &self.cup.solid;
        let lb = solid.sdf(s.centre) - s.radius;
        if lb > cut {
            return Ok(lb);
        }
        let q = rounded(s);
        let mut best = f64::INFINITY;
        let pieces = &self.cup.pieces;
        // the handle's bars
        for (bar, k) in &self.handle {
            if pieces[*k].lower_bound(s.centre, s.radius) >= best {
                continue;
            }
            let d = separation(bar, &q, best.min(enough)).lower;
            if d <= 0.0 {
                return Ok(0.0);
            }
            best = best.min(d);
        }
        // the body through its convex hull, when that is exact (the hull
        // contains the body: its separation is a lower bound in any case)
        let sep = separation(&self.hull, &q, best.min(enough));
        if sep.lower >= best.min(enough) {
            return Ok(best.min(sep.lower));
        }
        let a = sep.witness_a;
        let on_material = a.z < solid.height - WITNESS_MARGIN
            || a.x.hypot(a.y) >= solid.inner_radius + WITNESS_MARGIN;
        if sep.upper > 0.0 && on_material {
            return Ok(best.min(sep.lower.max(0.0)));
        }
        // over the opening or overlapping the hull: the bottom, then the
        // wall prisms outward from the shape's azimuth, each side until a
        // prism's sector is no nearer than the best separation so far (the
        // sector bound grows with the angle from the shape on either side,
        // so the rest of that side is no nearer either)
        if pieces[self.bottom_piece].lower_bound(s.centre, s.radius) < best {
            let d = separation(&self.bottom, &q, best.min(enough)).lower;
            if d <= 0.0 {
                return Ok(0.0);
            }
            best = best.min(d);
        }
        let n = self.prisms.len();
        if n == 0 {
            return Ok(best);
        }
        let rho = s.centre.x.hypot(s.centre.y);
        let phi = s.centre.y.atan2(s.centre.x);
        let step = 2.0 * self.alpha;
        let nearest = ((phi - self.first_azimuth) / step).round() as i64;
        let mut open = [true, true];
        for k in 0..=n / 2 {
            for (side, sign) in [(0, 1_i64), (1, -1_i64)] {
                // the nearest prism once; the opposite one once
                if !open[side] || (k == 0 && side == 1) || (side == 1 && 2 * k == n) {
                    continue;
                }
                let i = (nearest + sign * k as i64).rem_euclid(n as i64) as usize;
                let lb = sector_distance_polar(
                    rho,
                    phi,
                    s.centre.z,
                    self.mids[i],
                    self.alpha,
                    self.annulus,
                ) - SECTOR_SLACK
                    - s.radius;
                if lb >= best {
                    if k > 0 {
                        open[side] = false;
                    }
                    continue;
                }
                let d = separation(&self.prisms[i], &q, best.min(enough)).lower;
                if d <= 0.0 {
                    return Ok(0.0);
                }
                best = best.min(d);
            }
            if open == [false, false] {
                break;
            }
        }
        Ok(best)
    }
}

/// The balls inside a shape along its core: centres `c + u e` for `u` in
/// `[-1, 1]`, radius `ρ` (`e = 0` for a point core); `None` for a hull.
fn core_balls(q: &Rounded) -> Option<(Vector, Vector, f64)> {
    match q.core {
        Core::Point(c) => Some((c, Vector::ZERO, q.radius)),
        Core::Segment(a, b) => Some((0.5 * (a + b), 0.5 * (b - a), q.radius)),
        Core::Box { c, axes, half } => {
            let h = [half.x, half.y, half.z];
            let m = h[0].min(h[1]).min(h[2]);
            let k = (0..3).max_by(|&i, &j| h[i].total_cmp(&h[j])).unwrap_or(0);
            Some((c, axes[k] * (h[k] - m), m))
        }
        Core::Cylinder { c, u, r, h } => {
            let m = r.min(h);
            Some((c, u * (h - m), m))
        }
        Core::Hull8(_) | Core::Triangle(_) | Core::Hull { .. } => None,
    }
}

/// The deepest reach of the balls inside `q` along its core (five where
/// it has a length, [`core_balls`]) into an object, 0 when none reaches
/// in: `reach(x, ρ)` is how far the ball of centre `x` and radius `ρ`
/// reaches in (`ρ` less the signed distance of `x`, or a smaller bound).
fn ball_overlap(q: &Rounded, reach: impl Fn(Vector, f64) -> f64) -> f64 {
    match core_balls(q) {
        None => 0.0,
        Some((c, e, rho)) if e == Vector::ZERO => reach(c, rho).max(0.0),
        Some((c, e, rho)) => (0..5)
            .map(|k| reach(c + e * (0.5 * k as f64 - 1.0), rho))
            .fold(0.0_f64, f64::max),
    }
}

impl Clearance<'_> {
    /// The smallest [`Clearance::shape`] over `idx` of `shapes`; stops at
    /// the first overlap (0).
    pub fn group(&self, shapes: &[PlacedShape], idx: &[usize], cut: f64) -> Result<f64> {
        self.group_until(shapes, idx, cut, f64::INFINITY)
    }

    fn group_until(
        &self,
        shapes: &[PlacedShape],
        idx: &[usize],
        cut: f64,
        enough: f64,
    ) -> Result<f64> {
        let mut best = f64::INFINITY;
        for &i in idx {
            best = best.min(self.shape_until(&shapes[i], cut.min(best), enough)?);
            if best <= 0.0 {
                return Ok(0.0);
            }
        }
        Ok(best)
    }

    /// A lower bound on the smallest separation over `idx` of `shapes`
    /// (0 at the first overlap), exact to the tolerance below `enough` and
    /// any certified bound of at least `enough` above it: what a caller
    /// needs to know that the shapes stay clear under any motion of less
    /// than the bound (separations are 1-Lipschitz in translation).
    pub fn bound(&self, shapes: &[PlacedShape], idx: &[usize], enough: f64) -> Result<f64> {
        self.group_until(shapes, idx, enough, enough)
    }

    /// A certified overlap of `s` with the cup: a radius `o > 0` such that
    /// `s` overlaps the cup's solid under every translation shorter than
    /// `o`, or 0 when none is found. Probes are balls inside the shape
    /// (its core's points with the radius that fits): a ball of radius `ρ`
    /// whose centre `x` lies at signed distance `δ(x) < ρ` from the cup
    /// reaches into it, and stays so under translations shorter than
    /// `ρ - δ(x)`, the signed distance being 1-Lipschitz. When no ball
    /// reaches in, the shape's point deepest toward the object (its
    /// support opposite the outward normal at the surface point nearest
    /// its centre) is tried as a ball of radius 0. Inside the
    /// cup, `crate::cup::CupSolid::signed_distance` gives the depth below
    /// the nearer part, at most the true depth: the radius is
    /// conservative.
    pub fn overlap_radius(&self, s: &PlacedShape) -> f64 {
        let object = self.object;
        if let ObjectRef::Mesh(m) = object {
            // the balls along the core as for the cup, each bounded by the
            // mesh's distance grid first (its upper bound gives a smaller
            // radius where the ball certainly reaches in: still
            // certified), the exact signed distance only where the grid
            // cannot tell
            let (lower, _) = m.sdf_bounds(s.centre);
            if lower >= s.radius {
                return 0.0;
            }
            return ball_overlap(&rounded(s), |x, rho| {
                let (lower, upper) = m.sdf_bounds(x);
                if lower >= rho {
                    0.0
                } else if upper < rho {
                    rho - upper
                } else {
                    rho - m.sdf(x)
                }
            });
        }
        if object.sdf(s.centre) >= s.radius {
            return 0.0;
        }
        let q = rounded(s);
        let balls = ball_overlap(&q, |x, rho| rho - object.sdf(x));
        if balls > 0.0 {
            return balls;
        }
        // The balls miss what only a box's or cylinder's edges reach (a
        // finger's end over the rim): the shape's point deepest toward the
        // object, its support opposite the outward normal at the surface
        // point nearest its centre. A point of the shape `δ` inside the
        // solid stays inside under any motion shorter than `δ`.
        let n = object.surface_point(s.centre).normal;
        let deepest = q.core.support(-n) - n * q.radius;
        (-object.sdf(deepest)).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Cup, hand_cup_contacts, shapes::PosedHand};
    use parry3d_f64::math::{Pose, Rotation};
    use proptest::prelude::*;

    /// The sector bound of a point in Cartesian coordinates.
    fn sector_distance(p: Vector, mid: f64, half: f64, annulus: (f64, f64, f64)) -> f64 {
        sector_distance_polar(p.x.hypot(p.y), p.y.atan2(p.x), p.z, mid, half, annulus)
    }

    /// The wall prisms' outward walk assumes them evenly spaced all around.
    #[test]
    fn wall_prisms_are_evenly_spaced_all_around() {
        let cup = CupGeometry::new(&Cup::default()).expect("cup");
        let d = CupOracleData::of(&cup);
        let n = d.prisms.len();
        assert!(n >= 8, "{n} prisms");
        assert!((n as f64 * 2.0 * d.alpha - 2.0 * PI).abs() < 1e-12);
        for (i, m) in d.mids.iter().enumerate() {
            assert!((m - (d.first_azimuth + 2.0 * d.alpha * i as f64)).abs() < 1e-12);
        }
    }

    /// Points on the surface of a placed cylinder, `n` per unit of each
    /// parameter: the sides, both caps (rings to the axis).
    fn cylinder_points(s: &PlacedShape, r: f64, h: f64, n: usize) -> Vec<Vector> {
        let mut out = Vec::new();
        for i in 0..=n {
            let z = -h + 2.0 * h * i as f64 / n as f64;
            for k in 0..4 * n {
                let a = 2.0 * PI * k as f64 / (4 * n) as f64;
                out.push(s.pose * Vector::new(r * a.cos(), r * a.sin(), z));
            }
        }
        for z in [-h, h] {
            for i in 0..n {
                let rr = r * i as f64 / n as f64;
                for k in 0..4 * n {
                    let a = 2.0 * PI * k as f64 / (4 * n) as f64;
                    out.push(s.pose * Vector::new(rr * a.cos(), rr * a.sin(), z));
                }
            }
        }
        out
    }

    /// Points on the surface of any placed primitive: the projections of
    /// far points in `2 n²` directions (exact surface points, not evenly
    /// spread).
    fn surface_points(s: &PlacedShape, n: usize) -> Vec<Vector> {
        let (p, pose) = crate::queries::parry_of(s);
        let shape = p.as_shape();
        let mut out = Vec::with_capacity(2 * n * n);
        for i in 0..n {
            let th = PI * (i as f64 + 0.5) / n as f64;
            for k in 0..2 * n {
                let ph = PI * k as f64 / n as f64;
                let dir = Vector::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                out.push(shape.project_point(&pose, s.centre + dir, true).point);
            }
        }
        out
    }

    fn placed(centre: [f64; 3], axis: [f64; 3], primitive: Primitive) -> PlacedShape {
        let a = Vector::from(axis).normalize();
        PlacedShape::new(
            Pose::from_parts(
                Vector::from(centre),
                Rotation::from_rotation_arc(Vector::Z, a),
            ),
            primitive,
            None,
        )
    }

    fn primitive(kind: u8, r: f64, h: f64) -> Primitive {
        match kind {
            0 => Primitive::Cylinder {
                radius: r,
                half_length: h,
            },
            1 => Primitive::Box {
                half_extents: Vector::new(r, 0.7 * r + 0.1 * h, h),
            },
            2 => Primitive::Capsule {
                radius: r,
                half_length: h,
            },
            _ => Primitive::Sphere { radius: r },
        }
    }

    /// The smallest exact cup distance over the points (an upper bound on
    /// the shape's true separation; 0 when a point is inside).
    fn sampled(cup: &CupGeometry, pts: &[Vector]) -> f64 {
        pts.iter()
            .map(|p| cup.solid.surface_point(*p).distance)
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// The sector bound of a wall prism is never above the prism's own
        /// distance (GJK to 1e-12, from points all around the cup: beside
        /// the prism, across the axis, above, below, inside the wall), and
        /// is that distance where the nearest point of the prism is its
        /// outer corner edge or a radial face (the sector and the prism
        /// share those).
        #[test]
        fn the_sector_bound_is_below_every_prism_distance(
            x in -0.09..0.09f64, y in -0.09..0.09f64, z in -0.05..0.16f64,
            pick in 0usize..1000,
        ) {
            let cup = CupGeometry::new(&Cup::default()).expect("cup");
            let d = CupOracleData::of(&cup);
            let i = pick % d.prisms.len();
            let p = Vector::new(x, y, z);
            let point = Rounded { core: Core::Segment(p, p), radius: 0.0 };
            let exact = gjk::distance(&d.prisms[i], &point, 1e-12, 1e-12, f64::INFINITY);
            let bound = sector_distance(p, d.mids[i], d.alpha, d.annulus);
            prop_assert!(
                bound - SECTOR_SLACK <= exact.upper,
                "prism {i} at {p:?}: bound {bound} above the distance {}", exact.upper
            );
            // tight along the radial face's outward normal, off the sector
            // (on the bisector of the edge's outside, at its mid height)
            let (r1, r2, h) = d.annulus;
            let edge = d.mids[i] + d.alpha;
            let out = Vector::new(-edge.sin(), edge.cos(), 0.0);
            let on = Vector::new(edge.cos(), edge.sin(), 0.0) * (0.5 * (r1 + r2))
                + Vector::Z * (0.5 * h);
            let q = on + out * (0.001 + 0.02 * (pick as f64 / 1000.0));
            let qe = gjk::distance(
                &d.prisms[i],
                &Rounded { core: Core::Segment(q, q), radius: 0.0 },
                1e-12,
                1e-12,
                f64::INFINITY,
            );
            let qb = sector_distance(q, d.mids[i], d.alpha, d.annulus);
            prop_assert!((qb - qe.upper).abs() <= 1e-9, "{qb} vs {}", qe.upper);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(600))]

        /// Against three references: the smallest exact cup distance over
        /// points sampled on the shape's surface (an upper bound on the
        /// true separation: the oracle is never above it, and for
        /// cylinders, sampled evenly, within the sampling's covering radius
        /// of it), and the contact query's separation or overlap on the
        /// decomposed cup.
        #[test]
        fn clearance_matches_references(
            x in -0.09..0.09f64, y in -0.09..0.09f64, z in -0.03..0.16f64,
            ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64,
            r in 0.006..0.012f64, h in 0.01..0.03f64, kind in 0u8..4,
        ) {
            prop_assume!(ax.hypot(ay).hypot(az) > 0.1);
            let cup = CupGeometry::new(&Cup::default()).expect("cup");
            let c = Clearance::new(&cup);
            let tol = c.tolerance();
            let s = placed([x, y, z], [ax, ay, az], primitive(kind, r, h));
            let exact = c.shape(&s, f64::INFINITY).expect("clearance");
            let bound = c.shape(&s, f64::NEG_INFINITY).expect("bound");
            prop_assert!(exact >= 0.0);
            // the cheap bound is a lower bound, the separation within the
            // tolerance (and 2 % when far, and the prisms' wall error) of
            // the truth
            let slack = cup.wall_error + 1e-9;
            prop_assert!(bound <= exact + tol + RELATIVE * exact + slack, "{} vs {}", bound, exact);
            // a lower bound on the true separation, with no slack
            let up = sampled(&cup, &surface_points(&s, 40));
            prop_assert!(exact <= up + 1e-9, "{} vs sampled {}", exact, up);
            prop_assert!(bound <= up + 1e-9, "{} vs sampled {}", bound, up);
            let hand = PosedHand { shapes: vec![s], palm: Pose::IDENTITY, fingertips: vec![] };
            let report = hand_cup_contacts(&cup, &hand, 0.0).expect("contacts");
            // the decomposed cup is within wall_error of the true one, and
            // the oracle's pieces are too
            if report.max_penetration > slack {
                prop_assert_eq!(exact, 0.0);
            } else if report.min_distance > 0.0 {
                let d = report.min_distance;
                prop_assert!(exact >= d - RELATIVE * d - tol - 2.0 * slack, "{} vs {}", exact, d);
            }
            if kind == 3 {
                // a sphere's separation is its centre's distance less its radius
                let truth = cup.solid.surface_point(s.centre).distance - r;
                if truth > 0.0 {
                    prop_assert!(exact <= truth + 1e-9, "{} vs {}", exact, truth);
                    prop_assert!(
                        exact >= truth - tol - RELATIVE * truth - slack,
                        "{} vs {}", exact, truth
                    );
                } else {
                    prop_assert_eq!(exact, 0.0);
                }
            }
            if kind == 0 && exact > 0.0 {
                // evenly sampled: spacing ≤ 2 h / 24 along the axis,
                // 2 π r / 96 around it
                let even = sampled(&cup, &cylinder_points(&s, r, h, 24));
                let cover = (h / 24.0).hypot(PI * r / 96.0).max(r / 24.0);
                prop_assert!(exact <= even + 1e-9, "{} vs sampled {}", exact, even);
                prop_assert!(
                    exact >= even - cover - tol - RELATIVE * even - slack,
                    "{} vs sampled {}", exact, even
                );
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// The contact query with the oracle ruling shapes out gives the
        /// report without it, to the bit: random shapes near and in the
        /// cup, three margins.
        #[test]
        fn ruled_out_shapes_have_no_contacts(
            shapes in prop::collection::vec(
                (
                    (-0.06..0.06f64, -0.06..0.06f64, -0.01..0.12f64),
                    (-1.0..1.0f64, -1.0..1.0f64, 0.1..1.0f64),
                    (0.004..0.012f64, 0.005..0.03f64, 0u8..4),
                ),
                1..6,
            ),
        ) {
            let cup = CupGeometry::new(&Cup::default()).expect("cup");
            let c = Clearance::new(&cup);
            let hand = PosedHand {
                shapes: shapes
                    .iter()
                    .map(|&((x, y, z), (ax, ay, az), (r, h, kind))| {
                        placed([x, y, z], [ax, ay, az], primitive(kind, r, h))
                    })
                    .collect(),
                palm: Pose::IDENTITY,
                fingertips: vec![],
            };
            for margin in [0.0, 1e-4, 2e-3] {
                for clearance in [false, true] {
                    let plain = crate::queries::contacts_within(
                        (&cup).into(), &hand, margin, clearance, None,
                    ).expect("contacts");
                    let ruled = crate::queries::contacts_within(
                        (&cup).into(), &hand, margin, clearance, Some(&c),
                    ).expect("contacts");
                    prop_assert_eq!(plain, ruled);
                }
            }
        }

        /// An overlap radius is sound: the shape moved by less than it in
        /// any direction still overlaps the cup, by the clearance oracle
        /// (0) and by the contact query on the decomposed cup (within its
        /// wall error of touching). Shapes are drawn across the wall, rim,
        /// floor and handle, so that many overlap.
        #[test]
        fn overlap_radius_is_sound(
            x in -0.06..0.06f64, y in -0.06..0.06f64, z in -0.01..0.12f64,
            ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64,
            r in 0.004..0.012f64, h in 0.005..0.03f64, kind in 0u8..4,
            dx in -1.0..1.0f64, dy in -1.0..1.0f64, dz in -1.0..1.0f64, share in 0.0..0.999f64,
        ) {
            prop_assume!(ax.hypot(ay).hypot(az) > 0.1 && dx.hypot(dy).hypot(dz) > 0.1);
            let cup = CupGeometry::new(&Cup::default()).expect("cup");
            let c = Clearance::new(&cup);
            let s = placed([x, y, z], [ax, ay, az], primitive(kind, r, h));
            let o = c.overlap_radius(&s);
            prop_assert!(o >= 0.0);
            if o > 0.0 {
                let mut moved = s;
                let off = Vector::new(dx, dy, dz).normalize() * (share * o);
                moved.pose.translation += off;
                moved.centre += off;
                prop_assert_eq!(c.shape(&moved, f64::INFINITY).expect("clearance"), 0.0);
                let hand = PosedHand { shapes: vec![moved], palm: Pose::IDENTITY, fingertips: vec![] };
                let report = hand_cup_contacts(&cup, &hand, 0.0).expect("contacts");
                prop_assert!(
                    report.max_penetration > 0.0 || report.min_distance <= cup.wall_error + 1e-9,
                    "moved {} of {}: distance {}", share * o, o, report.min_distance
                );
            }
        }
    }

    /// The oracle's pieces are built once per cup and reused; a cup whose
    /// solid was changed after (its fields are public) gets pieces of its
    /// own, which answer as a cup built with that solid does.
    /// How far above the truth parry3d's GJK distance may stop (m), as in
    /// [`crate::gjk`]'s tests.
    const PARRY_ERROR: f64 = 5e-5;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// A mesh object's clearance (the triangle search and the distance
        /// grid's bounds) against parry3d's distance from the shape to the
        /// triangles and the mesh's exact signed distance: 0 when the shape
        /// crosses the surface or its centre is inside; else a lower bound
        /// on the distance, within the tolerance (and 2 % of it) below it
        /// up to the exact margin, at least the margin above it.
        #[test]
        fn mesh_clearance_matches_references(
            x in -0.09..0.09f64, y in -0.09..0.09f64, z in -0.03..0.16f64,
            ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64,
            r in 0.006..0.012f64, h in 0.01..0.03f64, kind in 0u8..4,
        ) {
            prop_assume!(ax.hypot(ay).hypot(az) > 0.1);
            let mesh = mesh_cup();
            let c = Clearance::new(mesh);
            let tol = c.tolerance();
            let s = placed([x, y, z], [ax, ay, az], primitive(kind, r, h));
            let exact = c.shape(&s, f64::INFINITY).expect("clearance");
            let bound = c.shape(&s, f64::NEG_INFINITY).expect("bound");
            prop_assert!(exact >= 0.0);
            prop_assert!(bound <= exact + tol + RELATIVE * exact, "{} vs {}", bound, exact);
            let (shape, pose) = crate::queries::parry_of(&s);
            let whole = mesh.mesh().whole();
            let crossing = parry3d_f64::query::intersection_test(
                &Pose::IDENTITY, whole, &pose, shape.as_shape(),
            ).expect("supported").intersecting;
            let inside = mesh.mesh().signed_distance(s.centre).expect("finite") < 0.0;
            if crossing || inside {
                prop_assert_eq!(exact, 0.0);
            } else {
                let d = parry3d_f64::query::distance(
                    &Pose::IDENTITY, whole, &pose, shape.as_shape(),
                ).expect("supported").distance;
                prop_assert!(exact <= d + 1e-9, "{} vs parry {}", exact, d);
                prop_assert!(bound <= d + 1e-9, "{} vs parry {}", bound, d);
                let floor = d.min(MESH_EXACT_BELOW);
                prop_assert!(
                    exact >= floor - tol - RELATIVE * d - PARRY_ERROR,
                    "{} vs parry {}", exact, d
                );
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        /// A mesh's overlap radius is certified: the shape moved by less
        /// than it in any direction still crosses the mesh's surface or
        /// lies inside it (parry3d's intersection test and the mesh's
        /// exact signed distance), and some shapes get one.
        #[test]
        fn mesh_overlap_radius_is_sound(
            x in -0.07..0.07f64, y in -0.07..0.07f64, z in -0.02..0.13f64,
            ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64,
            r in 0.004..0.012f64, h in 0.005..0.03f64, kind in 0u8..4,
            dx in -1.0..1.0f64, dy in -1.0..1.0f64, dz in -1.0..1.0f64, share in 0.0..0.999f64,
            outward in any::<bool>(),
        ) {
            prop_assume!(ax.hypot(ay).hypot(az) > 0.1 && dx.hypot(dy).hypot(dz) > 0.1);
            let mesh = mesh_cup();
            let c = Clearance::new(mesh);
            let s = placed([x, y, z], [ax, ay, az], primitive(kind, r, h));
            let o = c.overlap_radius(&s);
            prop_assert!(o >= 0.0);
            if o > 0.0 {
                let mut moved = s;
                // a random direction, or the way out: up the signed
                // distance's gradient at the centre (central differences)
                let sdf = |p: Vector| mesh.mesh().signed_distance(p).expect("finite");
                let e = 1e-6;
                let grad = Vector::new(
                    sdf(s.centre + Vector::X * e) - sdf(s.centre - Vector::X * e),
                    sdf(s.centre + Vector::Y * e) - sdf(s.centre - Vector::Y * e),
                    sdf(s.centre + Vector::Z * e) - sdf(s.centre - Vector::Z * e),
                );
                let dir = if outward && grad.length() > 0.0 {
                    grad.normalize()
                } else {
                    Vector::new(dx, dy, dz).normalize()
                };
                let off = dir * (share * o);
                moved.pose.translation += off;
                moved.centre += off;
                let (shape, pose) = crate::queries::parry_of(&moved);
                let crossing = parry3d_f64::query::intersection_test(
                    &Pose::IDENTITY, mesh.mesh().whole(), &pose, shape.as_shape(),
                ).expect("supported").intersecting;
                let inside = mesh.mesh().signed_distance(moved.centre).expect("finite") < 0.0;
                prop_assert!(crossing || inside, "moved {} of {}", share * o, o);
            }
        }
    }

    /// Shapes straddling the surface with their centres outside get an
    /// overlap radius from the balls along their cores (the centre's
    /// ball alone gives none).
    #[test]
    fn a_mesh_overlap_is_found_off_the_centre() {
        let mesh = mesh_cup();
        let c = Clearance::new(mesh);
        // a radial capsule through the wall, away from the handle: its
        // centre 6 mm outside the outer surface, its inner end 2 mm in
        let solid = CupGeometry::new(&Cup::default()).expect("cup").solid;
        let out = -solid.handle_direction;
        let c0 = out * (solid.radius + 0.006) + Vector::new(0.0, 0.0, 0.05);
        let s = placed(
            [c0.x, c0.y, c0.z],
            [out.x, out.y, out.z],
            Primitive::Capsule {
                radius: 0.002,
                half_length: 0.008,
            },
        );
        assert!(mesh.mesh().signed_distance(s.centre).expect("finite") > 0.003);
        let o = c.overlap_radius(&s);
        assert!(o > 0.001, "overlap radius {o}");
    }

    /// The default cup tessellated at 24 azimuths, as a mesh object (built
    /// once: its distance grid costs a closest-point search per vertex).
    fn mesh_cup() -> &'static MeshGeometry {
        static MESH: std::sync::OnceLock<MeshGeometry> = std::sync::OnceLock::new();
        MESH.get_or_init(|| {
            let cup = CupGeometry::new(&Cup::default()).expect("cup");
            MeshGeometry::new(cup.solid.to_mesh(24).expect("tessellates")).expect("closed")
        })
    }

    #[test]
    fn oracle_pieces_are_kept_per_cup_and_rebuilt_for_a_changed_one() {
        let cup = CupGeometry::new(&Cup::default()).expect("cup");
        let (a, b) = (CupOracle::new(&cup), CupOracle::new(&cup));
        assert!(std::sync::Arc::ptr_eq(&a.data, &b.data));
        let taller = Cup {
            height: Cup::default().height + 0.02,
            ..Cup::default()
        };
        let fresh = CupGeometry::new(&taller).expect("taller cup");
        // the default cup's geometry, its solid replaced (the cache cloned
        // with it)
        let mut changed = cup.clone();
        changed.solid = fresh.solid;
        let c = CupOracle::new(&changed);
        assert!(!std::sync::Arc::ptr_eq(&a.data, &c.data));
        assert!(c.fits(&changed) && !c.fits(&cup));
        let d = CupOracle::new(&fresh);
        let mut compared = 0;
        for k in 0..40 {
            let t = k as f64 / 40.0;
            let s = placed(
                [0.03 + 0.03 * t, -0.02, 0.02 + 0.13 * t],
                [1.0, t, 0.3],
                Primitive::Capsule {
                    radius: 0.008,
                    half_length: 0.02,
                },
            );
            let (x, y) = (
                c.shape_until(&s, 0.01, f64::INFINITY, DEFAULT_TOLERANCE)
                    .unwrap(),
                d.shape_until(&s, 0.01, f64::INFINITY, DEFAULT_TOLERANCE)
                    .unwrap(),
            );
            assert_eq!(x, y, "pose {k}");
            compared += usize::from(x < 0.01);
        }
        // some near the taller rim, where the two cups differ
        assert!(compared > 5, "{compared}");
        // over the default cup's opening: clear of its rim, inside the
        // taller cup's cavity
        let above = placed(
            [0.0, 0.0, Cup::default().height + 0.015],
            [0.0, 0.0, 1.0],
            Primitive::Sphere { radius: 0.008 },
        );
        let old = a.shape_until(&above, 0.01, f64::INFINITY, DEFAULT_TOLERANCE);
        let new = c.shape_until(&above, 0.01, f64::INFINITY, DEFAULT_TOLERANCE);
        assert_ne!(old.unwrap(), new.unwrap());
    }

    /// Shapes fully inside the wall get a radius, shapes clear of the cup
    /// get none, and a sphere's radius is its depth plus its radius.
    #[test]
    fn overlap_radius_cases() {
        let cup = CupGeometry::new(&Cup::default()).expect("cup");
        let c = Clearance::new(&cup);
        let solid = cup.solid;
        let away = -solid.handle_direction;
        let mid_wall = 0.5 * (solid.radius + solid.inner_radius);
        let ball = |p: Vector, r: f64| {
            placed(
                p.to_array(),
                [0.0, 0.0, 1.0],
                Primitive::Sphere { radius: r },
            )
        };
        // a ball centred in the wall: its radius plus its centre's depth
        let s = ball(away * mid_wall + Vector::Z * 0.05, 0.004);
        let depth = -solid.surface_point(s.centre).distance;
        assert!(depth > 0.0);
        assert!((c.overlap_radius(&s) - (0.004 + depth)).abs() < 1e-12);
        // clear of the cup, and in the cavity's middle: none
        assert_eq!(c.overlap_radius(&ball(away * 0.2, 0.01)), 0.0);
        assert_eq!(c.overlap_radius(&ball(Vector::Z * 0.06, 0.01)), 0.0);
        // a finger's end over the rim: a standing cylinder outside the
        // body whose bottom cap's edge is 0.5 mm into the rim. No ball
        // along its axis reaches the wall (the lowest one passes 4 mm
        // above the rim's outer edge); the cap's point deepest toward the
        // rim's outer edge (its support opposite the normal there) is
        // 0.5 mm under the rim, 2 mm from both sides of the wall.
        let (r, h) = (0.011, 0.0275);
        let centre = away * (solid.radius + r - 0.002) + Vector::Z * (solid.height + h - 5e-4);
        let finger = placed(
            centre.to_array(),
            [0.0, 0.0, 1.0],
            Primitive::Cylinder {
                radius: r,
                half_length: h,
            },
        );
        assert!((c.overlap_radius(&finger) - 5e-4).abs() < 1e-12);
        // and it overlaps when moved by less than that
        let mut moved = finger;
        moved.pose.translation += Vector::new(0.3, -0.2, 0.4).normalize() * 4.9e-4;
        moved.centre = moved.pose.translation;
        let hand = PosedHand {
            shapes: vec![moved],
            palm: Pose::IDENTITY,
            fingertips: vec![],
        };
        assert!(
            hand_cup_contacts(&cup, &hand, 0.0)
                .expect("contacts")
                .max_penetration
                > 0.0
        );
    }

    /// Shapes touching the cup from outside, over the rim, inside the
    /// cavity, and on the handle: the clearance is within the tolerance
    /// (and the wall error where prisms answer) below the true gap.
    #[test]
    fn near_contacts_are_exact() {
        let cup = CupGeometry::new(&Cup::default()).expect("cup");
        let c = Clearance::new(&cup);
        let solid = cup.solid;
        let ball = |p: Vector, r: f64| {
            placed(
                p.to_array(),
                [0.0, 0.0, 1.0],
                Primitive::Sphere { radius: r },
            )
        };
        let away = -solid.handle_direction;
        for gap in [2e-5, 1e-4, 1e-3] {
            let cases = [
                // beside the outer wall, opposite the handle
                (
                    ball(away * (solid.radius + 0.01 + gap) + Vector::Z * 0.05, 0.01),
                    1e-5,
                ),
                // above the rim annulus
                (
                    ball(
                        away * (solid.radius - 0.002) + Vector::Z * (solid.height + 0.01 + gap),
                        0.01,
                    ),
                    1e-5,
                ),
                // in the cavity, beside the inner wall
                (
                    ball(
                        away * (solid.inner_radius - 0.01 - gap) + Vector::Z * 0.05,
                        0.01,
                    ),
                    cup.wall_error + 1e-5,
                ),
                // on the cavity's floor
                (ball(Vector::Z * (solid.floor + 0.01 + gap), 0.01), 1e-5),
            ];
            for (k, (s, err)) in cases.iter().enumerate() {
                let d = c.shape(s, f64::INFINITY).expect("clearance");
                let truth = solid.surface_point(s.centre).distance - 0.01;
                assert!((truth - gap).abs() < 1e-12);
                assert!(
                    d <= truth + 1e-12 && d >= truth - err,
                    "case {k} gap {gap}: {d}"
                );
            }
        }
        // a capsule parallel to the outer wall, 50 µm off it
        let s = placed(
            (away * (solid.radius + 0.005 + 5e-5) + Vector::Z * 0.05).to_array(),
            [0.0, 0.0, 1.0],
            Primitive::Capsule {
                radius: 0.005,
                half_length: 0.02,
            },
        );
        let d = c.shape(&s, f64::INFINITY).expect("clearance");
        assert!((5e-5 - 1e-5..=5e-5 + 1e-12).contains(&d), "{d}");
        // a tighter tolerance is tighter
        let fine = Clearance::new(&cup).with_tolerance(1e-8);
        let d = fine.shape(&s, f64::INFINITY).expect("clearance");
        assert!((5e-5 - 1e-7..=5e-5 + 1e-12).contains(&d), "{d}");
    }

    /// The cost of one clearance near contact, and of one parry3d GJK
    /// distance of the same cylinder to the body's hull (what the previous
    /// oracle asked at least once per clearance): `cargo test -p
    /// prefgrasp-geometry --lib clearance_cost -- --ignored --nocapture`.
    #[test]
    #[ignore = "a timing, not a check"]
    fn clearance_cost() {
        use parry3d_f64::query;
        use parry3d_f64::shape::Cylinder;
        use std::time::Instant;
        let cup = CupGeometry::new(&Cup::default()).expect("cup");
        let c = Clearance::new(&cup);
        let solid = cup.solid;
        // finger-sized cylinders 0-3 mm off the outer wall, tilted
        let away = solid.handle_direction.y.atan2(solid.handle_direction.x) + PI;
        let shapes: Vec<PlacedShape> = (0..2000)
            .map(|k| {
                // within 60° of the side opposite the handle
                let a = away + (0.37 * k as f64).sin() * PI / 3.0;
                let gap = 3e-3 * ((k * 7919) % 1000) as f64 / 1000.0;
                let e = Vector::new(a.cos(), a.sin(), 0.0);
                let tilt = Vector::new(-a.sin(), a.cos(), 0.0) * 0.3 + Vector::Z;
                placed(
                    (e * (solid.radius + 0.008 + gap) + Vector::Z * 0.03).to_array(),
                    tilt.to_array(),
                    Primitive::Cylinder {
                        radius: 0.008,
                        half_length: 0.02,
                    },
                )
            })
            .collect();
        let t = Instant::now();
        let mut sum = 0.0;
        for s in &shapes {
            sum += c.shape(s, f64::INFINITY).expect("clearance");
        }
        let ours = t.elapsed().as_secs_f64() / shapes.len() as f64;
        let iterations = crate::gjk::ITERATIONS.with(|c| c.get()) as f64 / shapes.len() as f64;
        let hull = Cylinder::new(0.5 * solid.height, solid.radius);
        let hull_pose = Pose::from_parts(
            Vector::new(0.0, 0.0, 0.5 * solid.height),
            Rotation::from_rotation_x(0.5 * PI),
        );
        let t = Instant::now();
        let mut psum = 0.0;
        for s in &shapes {
            let (p, pose) = crate::queries::parry_of(s);
            psum += query::distance(&hull_pose, &hull, &pose, p.as_shape())
                .expect("distance")
                .distance;
        }
        let parry = t.elapsed().as_secs_f64() / shapes.len() as f64;
        eprintln!(
            "clearance {:.2} µs per query ({iterations:.1} GJK iterations), parry GJK to the hull {:.2} µs (mean distances {:.3} / {:.3} mm)",
            ours * 1e6,
            parry * 1e6,
            sum / shapes.len() as f64 * 1e3,
            psum / shapes.len() as f64 * 1e3
        );
        assert!((sum - psum).abs() / (shapes.len() as f64) < 1e-4);
    }
}
