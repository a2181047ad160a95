//! Fast clearance of hand primitives to the cup: what [`crate::settle`]
//! asks thousands of times per grasp, answered without contact manifolds.
//!
//! A clearance is a *lower bound* on the signed distance between a hand
//! primitive and the cup, exact where it matters:
//!
//! - far from the cup (the exact distance of the primitive's bounding
//!   centre, less its bounding radius, above a cut the caller chooses) the
//!   cheap bound itself is returned — a lower bound is all conservative
//!   advancement needs;
//! - near it, the exact separation: against the handle's three capsules,
//!   and against the body through its convex hull (the solid outer
//!   cylinder, exact) whenever the closest point of that hull lies on the
//!   body's material (outer side, bottom, rim annulus); otherwise (a shape
//!   over the opening or in the cavity) against the body's convex pieces
//!   (exact up to [`CupGeometry::wall_error`]);
//! - overlapping shapes get `0` (no penetration depth: the callers only
//!   need to know that they overlap).
//!
//! Separations come from parry3d's GJK (`query::distance`,
//! `query::closest_points`), never from EPA. GJK between two curved shapes
//! stops a few micrometres short of convergence (seen: 6.3 µm over a
//! 2 cm separation of two cylinders): every separation is lowered by
//! [`GJK_MARGIN`] to stay a lower bound, and one within it counts as an
//! overlap.

use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{self, ClosestPoints};
use parry3d_f64::shape::Cylinder;

use crate::cup::CupGeometry;
use crate::error::{GeometryError, Result};
use crate::shapes::PlacedShape;

/// What every GJK separation is lowered by (m).
pub(crate) const GJK_MARGIN: f64 = 1e-5;

fn lowered(d: f64) -> f64 {
    (d - GJK_MARGIN).max(0.0)
}

/// Clearance queries against one cup.
pub(crate) struct Clearance<'a> {
    cup: &'a CupGeometry,
    hull: Cylinder,
    hull_pose: Pose,
    slack: f64,
    /// Index of the bottom piece.
    bottom: usize,
    /// Indices of the wall prisms, in azimuth order.
    prisms: Vec<usize>,
    /// The middle azimuth of the first prism.
    first_azimuth: f64,
    /// Half the angular width of a prism.
    alpha: f64,
}

fn unsupported(e: query::Unsupported) -> GeometryError {
    GeometryError::UnsupportedQuery {
        what: format!("parry3d shape pair: {e:?}"),
    }
}

impl<'a> Clearance<'a> {
    pub(crate) fn new(cup: &'a CupGeometry) -> Self {
        let h = 0.5 * cup.solid.height;
        let prisms: Vec<usize> = (0..cup.pieces.len())
            .filter(|&k| cup.pieces[k].wedge.is_some())
            .collect();
        let (first_azimuth, alpha) = prisms
            .first()
            .and_then(|&k| cup.pieces[k].wedge)
            .unwrap_or((0.0, std::f64::consts::PI));
        let bottom = (0..cup.pieces.len())
            .find(|&k| !cup.pieces[k].is_handle && cup.pieces[k].wedge.is_none())
            .unwrap_or(0);
        Self {
            bottom,
            prisms,
            first_azimuth,
            alpha,
            cup,
            hull: Cylinder::new(h, cup.solid.radius),
            // parry's cylinder runs along y: turn it onto the cup's z axis
            hull_pose: Pose::from_parts(
                Vector::new(0.0, 0.0, h),
                Rotation::from_rotation_x(0.5 * std::f64::consts::PI),
            ),
            slack: cup.wall_error + 1e-12,
        }
    }

    /// A lower bound on the separation of `s` from the cup; the exact
    /// separation (0 when overlapping) whenever the cheap bound is at most
    /// `cut`.
    pub(crate) fn shape(&self, s: &PlacedShape, cut: f64) -> Result<f64> {
        let solid = &self.cup.solid;
        let lb = solid.surface_point(s.centre).distance - s.radius - self.slack;
        if lb > cut {
            return Ok(lb);
        }
        let (p, corr) = s.primitive.to_parry();
        let pose = corr.map_or(s.pose, |c| s.pose * c);
        let shape = p.as_shape();
        let mut best = f64::INFINITY;
        let pieces = &self.cup.pieces;
        // the handle's bars (the last pieces)
        for piece in pieces.iter().filter(|p| p.is_handle) {
            if piece.lower_bound(s.centre, s.radius) >= best {
                continue;
            }
            let d = lowered(
                query::distance(&piece.pose, &*piece.shape, &pose, shape)
                    .map_err(unsupported)?
                    .distance,
            );
            best = best.min(d);
            if best <= 0.0 {
                return Ok(0.0);
            }
        }
        // the body through its convex hull, when that is exact
        match query::closest_points(&self.hull_pose, &self.hull, &pose, shape, best)
            .map_err(unsupported)?
        {
            ClosestPoints::Disjoint => return Ok(best),
            ClosestPoints::WithinMargin(a, b) => {
                let on_material =
                    a.z < solid.height - 1e-9 || a.x.hypot(a.y) >= solid.inner_radius - 1e-12;
                if on_material {
                    return Ok(best.min(lowered((b - a).length())));
                }
            }
            ClosestPoints::Intersecting => {}
        }
        // over the opening or overlapping the hull: the body's pieces,
        // nearest first (the bottom, and the wall prisms whose angular
        // sector the shape's bounding sphere reaches)
        let mut order: Vec<(f64, usize)> = Vec::with_capacity(16);
        let mut consider = |k: usize| {
            let lb = pieces[k].lower_bound(s.centre, s.radius);
            if lb < best {
                order.push((lb, k));
            }
        };
        consider(self.bottom);
        let rho = s.centre.x.hypot(s.centre.y);
        let n = self.prisms.len();
        if rho > s.radius {
            let window = (s.radius / rho).asin() + self.alpha;
            let az = s.centre.y.atan2(s.centre.x) - self.first_azimuth;
            let step = 2.0 * self.alpha;
            let mid = (az / step).round() as i64;
            let reach = (window / step).ceil() as i64 + 1;
            if 2 * reach + 1 >= n as i64 {
                self.prisms.iter().for_each(|&k| consider(k));
            } else {
                for i in mid - reach..=mid + reach {
                    consider(self.prisms[i.rem_euclid(n as i64) as usize]);
                }
            }
        } else {
            self.prisms.iter().for_each(|&k| consider(k));
        }
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for (lb, k) in order {
            if lb >= best {
                break;
            }
            let piece = &pieces[k];
            let d = lowered(
                query::distance(&piece.pose, &*piece.shape, &pose, shape)
                    .map_err(unsupported)?
                    .distance,
            );
            best = best.min(d);
            if best <= 0.0 {
                return Ok(0.0);
            }
        }
        Ok(best)
    }

    /// The smallest [`Clearance::shape`] over `idx` of `shapes`; stops at
    /// the first overlap (0).
    pub(crate) fn group(&self, shapes: &[PlacedShape], idx: &[usize], cut: f64) -> Result<f64> {
        let mut best = f64::INFINITY;
        for &i in idx {
            best = best.min(self.shape(&shapes[i], cut.min(best))?);
            if best <= 0.0 {
                return Ok(0.0);
            }
        }
        Ok(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitive::Primitive;
    use crate::{Cup, hand_cup_contacts, shapes::PosedHand};
    use proptest::prelude::*;

    /// Points on the surface of a placed cylinder, `n` per unit of each
    /// parameter: the sides, both caps (rings to the axis).
    fn cylinder_points(s: &PlacedShape, r: f64, h: f64, n: usize) -> Vec<Vector> {
        let mut out = Vec::new();
        for i in 0..=n {
            let z = -h + 2.0 * h * i as f64 / n as f64;
            for k in 0..4 * n {
                let a = 2.0 * std::f64::consts::PI * k as f64 / (4 * n) as f64;
                out.push(s.pose * Vector::new(r * a.cos(), r * a.sin(), z));
            }
        }
        for z in [-h, h] {
            for i in 0..n {
                let rr = r * i as f64 / n as f64;
                for k in 0..4 * n {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / (4 * n) as f64;
                    out.push(s.pose * Vector::new(rr * a.cos(), rr * a.sin(), z));
                }
            }
        }
        out
    }

    fn placed(centre: [f64; 3], axis: [f64; 3], r: f64, h: f64) -> PlacedShape {
        let a = Vector::from(axis).normalize();
        PlacedShape::new(
            Pose::from_parts(
                Vector::from(centre),
                Rotation::from_rotation_arc(Vector::Z, a),
            ),
            Primitive::Cylinder {
                radius: r,
                half_length: h,
            },
            None,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Against two independent references: the smallest exact cup
        /// distance over points sampled on the cylinder's surface (an upper
        /// bound on the true separation, within the sampling's covering
        /// radius of it), and the contact query's separation or overlap.
        #[test]
        fn clearance_matches_references(
            x in -0.09..0.09f64, y in -0.09..0.09f64, z in -0.03..0.16f64,
            ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64,
            r in 0.006..0.012f64, h in 0.01..0.03f64,
        ) {
            prop_assume!(ax.hypot(ay).hypot(az) > 0.1);
            let cup = CupGeometry::new(&Cup::default()).expect("cup");
            let c = Clearance::new(&cup);
            let s = placed([x, y, z], [ax, ay, az], r, h);
            let exact = c.shape(&s, f64::INFINITY).expect("clearance");
            let bound = c.shape(&s, f64::NEG_INFINITY).expect("bound");
            prop_assert!(bound <= exact + 1e-12);
            let hand = PosedHand { shapes: vec![s], palm: Pose::IDENTITY, fingertips: vec![] };
            let report = hand_cup_contacts(&cup, &hand, 0.0).expect("contacts");
            // the pieces stick out of the true wall by at most wall_error
            let slack = cup.wall_error + 1e-9;
            let gjk = 2.0 * GJK_MARGIN;
            if report.max_penetration > slack {
                prop_assert_eq!(exact, 0.0);
            } else if report.min_distance > 0.0 {
                prop_assert!(exact >= report.min_distance - gjk - slack, "{} vs {}", exact, report.min_distance);
                prop_assert!(exact <= report.min_distance + slack, "{} vs {}", exact, report.min_distance);
            }
            if exact > 0.0 {
                // sampled upper bound: spacing ≤ 2 h / 24 along the axis,
                // 2 π r / 96 around it
                let pts = cylinder_points(&s, r, h, 24);
                let sampled = pts
                    .iter()
                    .map(|p| cup.solid.surface_point(*p).distance)
                    .fold(f64::INFINITY, f64::min);
                let cover = (h / 24.0).hypot(std::f64::consts::PI * r / 96.0).max(r / 24.0);
                // the body's pieces (used over the opening) are off the true
                // inner wall by up to wall_error
                prop_assert!(exact <= sampled + slack, "{} vs sampled {}", exact, sampled);
                prop_assert!(exact >= sampled - cover - gjk, "{} vs sampled {}", exact, sampled);
            }
        }
    }
}
