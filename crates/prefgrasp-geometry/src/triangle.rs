//! Closed-form distances to a triangle (a mesh object's face): from a
//! point, from a segment, and from the segment-cored hand shapes (capsules
//! and cylinders), in place of GJK where the closed form is certified.
//!
//! The closest points follow Ericson, *Real-Time Collision Detection*
//! (2005): point–triangle by Voronoi regions (§5.1.5), segment–segment by
//! the clamped line parameters (§5.1.9). A segment that does not cross the
//! triangle is nearest to it at one of its endpoints or against one of the
//! triangle's edges, so the segment–triangle distance is the smallest of
//! those five, or 0 when the segment crosses the triangle.

use parry3d_f64::math::Vector;

use crate::gjk::{Core, Rounded};

/// The point of triangle `abc` nearest `p`.
pub(crate) fn closest_on_triangle(p: Vector, [a, b, c]: [Vector; 3]) -> Vector {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() <= f64::MIN_POSITIVE {
        // a degenerate triangle whose regions all failed: its corners
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| {
                (p - *x)
                    .length_squared()
                    .total_cmp(&(p - *y).length_squared())
            })
            .unwrap_or(a);
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

/// Whether `p` projects along the normal `n` of triangle `tri` (any
/// length, the winding's direction) into the triangle, its boundary
/// included: the same side of every edge as the normal.
pub(crate) fn projects_inside(p: Vector, [a, b, c]: [Vector; 3], n: Vector) -> bool {
    n != Vector::ZERO
        && [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| (v - u).cross(p - u).dot(n) >= 0.0)
}

/// The closest points `(on pq, on rs)` of segments `pq` and `rs`.
pub(crate) fn closest_segments(p: Vector, q: Vector, r: Vector, s: Vector) -> (Vector, Vector) {
    let (d1, d2, w) = (q - p, s - r, p - r);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(w));
    let tiny = 1e-30;
    let (sc, tc) = if a <= tiny && e <= tiny {
        (0.0, 0.0)
    } else if a <= tiny {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(w);
        if e <= tiny {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut sc = if denom > tiny * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut tc = (b * sc + f) / e;
            if tc < 0.0 {
                tc = 0.0;
                sc = (-c / a).clamp(0.0, 1.0);
            } else if tc > 1.0 {
                tc = 1.0;
                sc = ((b - c) / a).clamp(0.0, 1.0);
            }
            (sc, tc)
        }
    };
    (p + d1 * sc, r + d2 * tc)
}

/// The closest points `(on the segment, on the triangle)` of segment `pq`
/// and triangle `tri` (the same point twice where the segment crosses it).
pub(crate) fn closest_segment_triangle(p: Vector, q: Vector, tri: [Vector; 3]) -> (Vector, Vector) {
    let [a, b, c] = tri;
    let n = (b - a).cross(c - a);
    let (sp, sq) = (n.dot(p - a), n.dot(q - a));
    if (sp <= 0.0 && sq >= 0.0) || (sp >= 0.0 && sq <= 0.0) {
        let denom = sp - sq;
        if denom != 0.0 {
            let x = p + (q - p) * (sp / denom);
            if projects_inside(x, tri, n) {
                return (x, x);
            }
        }
    }
    let mut best = (p, closest_on_triangle(p, tri));
    let mut bd = (best.0 - best.1).length_squared();
    let mut consider = |pair: (Vector, Vector)| {
        let d = (pair.0 - pair.1).length_squared();
        if d < bd {
            bd = d;
            best = pair;
        }
    };
    consider((q, closest_on_triangle(q, tri)));
    for (u, v) in [(a, b), (b, c), (c, a)] {
        consider(closest_segments(p, q, u, v));
    }
    best
}

/// What the closed form says of a shape and a triangle ([`separation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ClosedForm {
    /// A certified lower bound on the distance, within the tolerance of
    /// it.
    Certified(f64),
    /// Not certified: a certified lower bound on the distance (the
    /// capsule's, for a cylinder), and the direction from the triangle's
    /// nearest point to the shape's core, a start for GJK.
    Hint(f64, Vector),
    /// Not a segment-cored shape, or its core crossing the triangle: no
    /// hint.
    Unknown,
}

/// The distance from `shape` to triangle `tri` in closed form, when it is
/// certified to within `tol` (plus `rel` of it): capsules and spheres, and
/// cylinders nearest the triangle on their side; else a hint for GJK.
///
/// A capsule's distance is its core segment's less its radius, exactly. A
/// cylinder lies in the capsule of its axis and radius, so that distance
/// is a lower bound; the point of the cylinder's side toward the
/// triangle's nearest point gives an upper bound, and the two meet
/// wherever the nearest points are on the cylinder's side.
pub(crate) fn separation(shape: &Rounded, tri: [Vector; 3], tol: f64, rel: f64) -> ClosedForm {
    let (p, q, r, axis) = match shape.core {
        Core::Segment(p, q) => (p, q, 0.0, None),
        Core::Cylinder { c, u, r, h } => (c - u * h, c + u * h, r, Some(u)),
        Core::Point(p) => (p, p, 0.0, None),
        _ => return ClosedForm::Unknown,
    };
    let (x, y) = closest_segment_triangle(p, q, tri);
    let e = y - x;
    let gap = e.length();
    let lower = gap - r - shape.radius;
    if gap <= r || lower <= 0.0 {
        // the capsule overlaps: the cylinder may not, toward the core
        return if gap > 0.0 {
            ClosedForm::Hint(lower, -e)
        } else {
            ClosedForm::Unknown
        };
    }
    let Some(u) = axis else {
        return ClosedForm::Certified(lower);
    };
    // the side's point toward `y`: `x` moved by `r` across the axis
    let across = e - u * e.dot(u);
    let l = across.length();
    if l <= 1e-12 * gap {
        return ClosedForm::Hint(lower, -e);
    }
    let side = x + across * (r / l);
    let upper = (y - side).length() - shape.radius;
    if upper - lower <= tol + rel * upper.max(0.0) {
        ClosedForm::Certified(lower)
    } else {
        ClosedForm::Hint(lower, side - y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::math::Pose;
    use parry3d_f64::query::{self, PointQuery};
    use parry3d_f64::shape::{Capsule, Cylinder, Segment, Triangle};
    use proptest::prelude::*;

    fn v(a: [f64; 3]) -> Vector {
        Vector::from(a)
    }

    fn point() -> impl Strategy<Value = [f64; 3]> {
        [-0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(500))]

        /// Point–triangle and segment–triangle closest points against
        /// parry3d's distances (exact for these pairs to round-off): the
        /// distances agree, and the points returned lie on their shapes.
        #[test]
        fn closest_points_match_parry(
            a in point(), b in point(), c in point(), p in point(), q in point(),
        ) {
            let tri = [v(a), v(b), v(c)];
            prop_assume!((tri[1] - tri[0]).cross(tri[2] - tri[0]).length() > 1e-6);
            let t = Triangle::new(tri[0], tri[1], tri[2]);
            let (p, q) = (v(p), v(q));
            let y = closest_on_triangle(p, tri);
            let reference = t.distance_to_local_point(p, true);
            prop_assert!(((p - y).length() - reference).abs() < 1e-12, "{} vs {}", (p - y).length(), reference);
            let (x, y) = closest_segment_triangle(p, q, tri);
            let reference = query::distance(
                &Pose::IDENTITY, &Segment::new(p, q), &Pose::IDENTITY, &t,
            ).expect("supported").distance;
            let d = (x - y).length();
            // parry3d's GJK stops within micrometres above the truth
            prop_assert!(d <= reference + 1e-9, "{d} vs parry {reference}");
            prop_assert!(d >= reference - 5e-5, "{d} vs parry {reference}");
            // x on the segment, y on the triangle
            let along = (x - p).dot(q - p) / (q - p).length_squared().max(1e-300);
            prop_assert!((p + (q - p) * along.clamp(0.0, 1.0) - x).length() < 1e-12);
            prop_assert!((closest_on_triangle(y, tri) - y).length() < 1e-12);
        }

        /// Capsules and cylinders: a certified bound within the tolerance
        /// of parry3d's distance whenever the closed form answers, and an
        /// answer for a cylinder whose axis is parallel to the triangle
        /// above its middle (side contact).
        #[test]
        fn rounded_separations_match_parry(
            a in point(), b in point(), c in point(), centre in point(),
            dir in [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64],
            r in 0.002..0.012f64, h in 0.005..0.03f64, kind in 0u8..2,
        ) {
            let tri = [v(a), v(b), v(c)];
            prop_assume!((tri[1] - tri[0]).cross(tri[2] - tri[0]).length() > 1e-6);
            let u = v(dir);
            prop_assume!(u.length() > 0.1);
            let u = u.normalize();
            let centre = v(centre);
            let (tol, rel) = (5e-6, 0.02);
            let (ours, parry): (Rounded, Box<dyn parry3d_f64::shape::Shape>, ) = if kind == 0 {
                (
                    Rounded { core: Core::Segment(centre - u * h, centre + u * h), radius: r },
                    Box::new(Capsule::new(centre - u * h, centre + u * h, r)),
                )
            } else {
                (
                    Rounded { core: Core::Cylinder { c: centre, u, r, h }, radius: 0.0 },
                    Box::new(Cylinder::new(h, r)),
                )
            };
            let pose = if kind == 0 {
                Pose::IDENTITY
            } else {
                Pose::from_parts(centre, parry3d_f64::math::Rotation::from_rotation_arc(Vector::Y, u))
            };
            let t = Triangle::new(tri[0], tri[1], tri[2]);
            let reference = query::distance(&pose, &*parry, &Pose::IDENTITY, &t)
                .expect("supported").distance;
            if let ClosedForm::Certified(lower) = separation(&ours, tri, tol, rel) {
                prop_assert!(lower <= reference + 1e-9, "{lower} vs parry {reference}");
                prop_assert!(
                    lower >= reference - tol - rel * reference - 5e-5,
                    "{lower} vs parry {reference}"
                );
                if kind == 0 {
                    prop_assert!((lower - reference).abs() < 5e-5);
                }
            } else if kind == 0 {
                // a capsule is answered unless it overlaps
                prop_assert!(reference <= 1e-9, "capsule at {reference} not answered");
            }
        }
    }

    /// A cylinder lying over a triangle's middle, parallel to it, at a
    /// gap of 1 mm: answered exactly (the side's line is nearest).
    #[test]
    fn a_cylinder_on_its_side_is_answered_exactly() {
        let tri = [
            Vector::new(-0.1, -0.1, 0.0),
            Vector::new(0.1, -0.1, 0.0),
            Vector::new(0.0, 0.1, 0.0),
        ];
        let r = 0.01;
        let shape = Rounded {
            core: Core::Cylinder {
                c: Vector::new(0.0, -0.02, r + 1e-3),
                u: Vector::X,
                r,
                h: 0.02,
            },
            radius: 0.0,
        };
        let ClosedForm::Certified(d) = separation(&shape, tri, 5e-6, 0.02) else {
            panic!("not answered");
        };
        assert!((d - 1e-3).abs() < 1e-12, "{d}");
        // standing on its cap over the face: the cap's edge is not the
        // side, so the closed form leaves it to GJK unless it is exact
        let standing = Rounded {
            core: Core::Cylinder {
                c: Vector::new(0.0, -0.02, 0.02 + 1e-3),
                u: Vector::Z,
                r,
                h: 0.02,
            },
            radius: 0.0,
        };
        assert!(matches!(
            separation(&standing, tri, 5e-6, 0.02),
            ClosedForm::Hint(..)
        ));
    }
}
