//! Convex primitives (box, cylinder, capsule, sphere, convex hull) with
//! exact ray casts and signed distances in their own frame, and their
//! parry3d counterparts for shape-to-shape queries.
//!
//! Rays are `o + t d` with `d` not necessarily unit: the returned `t` is in
//! units of `d`, which lets the renderer use `d = (x, y, 1)` so that `t` is
//! the depth along the optical axis.

use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape};

use crate::error::{GeometryError, Result};
use crate::hull::ConvexHull;

/// A convex solid in its own frame, centred on the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// A box with the given half side lengths along x, y, z.
    Box {
        /// Half side lengths.
        half_extents: Vector,
    },
    /// A cylinder along the local z axis, from `-half_length` to `half_length`.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Half of the length.
        half_length: f64,
    },
    /// A capsule: the points within `radius` of the segment from
    /// `(0, 0, -half_length)` to `(0, 0, half_length)`.
    Capsule {
        /// Radius.
        radius: f64,
        /// Half of the length of the segment (the cylindrical part).
        half_length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A convex polyhedron (a link's collision mesh, made convex), around
    /// a point inside it (see [`crate::hull`]).
    Hull {
        /// The hull, shared (a process-lifetime reference, so that the
        /// primitive stays `Copy`).
        hull: &'static ConvexHull,
    },
}

/// A primitive as a parry3d shape, with the pose adjustment parry needs
/// (parry's cylinder runs along y, ours along z).
#[derive(Debug, Clone, Copy)]
pub enum ParryPrimitive {
    /// A cuboid.
    Cuboid(Cuboid),
    /// A cylinder (along parry's y axis).
    Cylinder(Cylinder),
    /// A capsule.
    Capsule(Capsule),
    /// A ball.
    Ball(Ball),
    /// A convex polyhedron.
    Convex(&'static ConvexPolyhedron),
}

impl ParryPrimitive {
    /// The shape as a parry trait object.
    pub fn as_shape(&self) -> &dyn Shape {
        match self {
            ParryPrimitive::Cuboid(s) => s,
            ParryPrimitive::Cylinder(s) => s,
            ParryPrimitive::Capsule(s) => s,
            ParryPrimitive::Ball(s) => s,
            ParryPrimitive::Convex(s) => *s,
        }
    }
}

fn positive(what: &str, field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GeometryError::InvalidShape {
            what: what.to_owned(),
            field,
            value: v,
        })
    }
}

/// Entry parameter of a ray into the intersection of an infinite cylinder
/// (radial part `w_perp + t d_perp`, radius `r`) and a slab
/// (`s0 + t ds` in `[lo, hi]`), for `t >= 0`.
fn ray_cylinder_slab(
    w_perp: Vector,
    d_perp: Vector,
    r: f64,
    s0: f64,
    ds: f64,
    lo: f64,
    hi: f64,
) -> Option<f64> {
    let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
    // radial part
    let a = d_perp.length_squared();
    let b = w_perp.dot(d_perp);
    let c = w_perp.length_squared() - r * r;
    if a <= 1e-300 {
        if c > 0.0 {
            return None;
        }
    } else {
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        let q = -(b + b.signum() * sq);
        let (ra, rb) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
        t0 = t0.max(ra.min(rb));
        t1 = t1.min(ra.max(rb));
    }
    // axial slab
    if ds.abs() <= 1e-300 {
        if s0 < lo || s0 > hi {
            return None;
        }
    } else {
        let (a, b) = ((lo - s0) / ds, (hi - s0) / ds);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t0 <= t1).then_some(t0)
}

/// Entry parameter (`t >= 0`) of the ray `o + t d` into the ball of radius
/// `r` at the origin; 0 when `o` is inside.
pub(crate) fn ray_ball(o: Vector, d: Vector, r: f64) -> Option<f64> {
    let c = o.length_squared() - r * r;
    if c <= 0.0 {
        return Some(0.0);
    }
    let b = o.dot(d);
    if b >= 0.0 {
        return None;
    }
    let a = d.length_squared();
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    // smaller root (-b - sqrt)/a written without cancellation
    Some(c / (-b + disc.sqrt()))
}

/// Entry parameter (`t >= 0`) of the ray `o + t d` into the capsule around
/// the segment `a`-`b` of radius `r`; 0 when `o` is inside.
pub(crate) fn ray_capsule(o: Vector, d: Vector, a: Vector, b: Vector, r: f64) -> Option<f64> {
    let axis = b - a;
    let len = axis.length();
    let mut best = ray_ball(o - a, d, r);
    let mut take = |t: Option<f64>| {
        if let Some(t) = t {
            best = Some(best.map_or(t, |x: f64| x.min(t)));
        }
    };
    take(ray_ball(o - b, d, r));
    if len > 0.0 {
        let u = axis / len;
        let w = o - a;
        let (ws, dsu) = (w.dot(u), d.dot(u));
        take(ray_cylinder_slab(
            w - u * ws,
            d - u * dsu,
            r,
            ws,
            dsu,
            0.0,
            len,
        ));
    }
    best
}

/// Closest point of the segment `a`-`b` to `p`.
pub(crate) fn closest_on_segment(p: Vector, a: Vector, b: Vector) -> Vector {
    let ab = b - a;
    let l2 = ab.length_squared();
    if l2 <= 0.0 {
        return a;
    }
    let s = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    a + ab * s
}

impl Primitive {
    /// Checks that every size is finite and positive; `what` names the
    /// shape in the error.
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`].
    pub fn validate(&self, what: &str) -> Result<()> {
        match *self {
            Primitive::Box { half_extents: h } => {
                positive(what, "half_extents.x", h.x)?;
                positive(what, "half_extents.y", h.y)?;
                positive(what, "half_extents.z", h.z)
            }
            Primitive::Cylinder {
                radius,
                half_length,
            } => {
                positive(what, "radius", radius)?;
                positive(what, "half_length", half_length)
            }
            Primitive::Capsule {
                radius,
                half_length,
            } => {
                positive(what, "radius", radius)?;
                if half_length.is_finite() && half_length >= 0.0 {
                    Ok(())
                } else {
                    Err(GeometryError::InvalidShape {
                        what: what.to_owned(),
                        field: "half_length",
                        value: half_length,
                    })
                }
            }
            Primitive::Sphere { radius } => positive(what, "radius", radius),
            // checked when built (ConvexHull::from_points)
            Primitive::Hull { .. } => Ok(()),
        }
    }

    /// The radius of a sphere about the local origin that contains the shape.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Primitive::Box { half_extents } => half_extents.length(),
            Primitive::Cylinder {
                radius,
                half_length,
            } => radius.hypot(half_length),
            Primitive::Capsule {
                radius,
                half_length,
            } => radius + half_length,
            Primitive::Sphere { radius } => radius,
            Primitive::Hull { hull } => hull.bounding_radius(),
        }
    }

    /// The first `t >= 0` at which the ray `o + t d` (local frame) is in the
    /// solid: 0 when `o` is inside, `None` when the ray misses. Exact up to
    /// rounding.
    pub fn cast_local(&self, o: Vector, d: Vector) -> Option<f64> {
        match *self {
            Primitive::Box { half_extents: h } => {
                let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
                for i in 0..3 {
                    let (oi, di, hi) = (o[i], d[i], h[i]);
                    if di.abs() <= 1e-300 {
                        if oi.abs() > hi {
                            return None;
                        }
                    } else {
                        let (a, b) = ((-hi - oi) / di, (hi - oi) / di);
                        t0 = t0.max(a.min(b));
                        t1 = t1.min(a.max(b));
                        if t0 > t1 {
                            return None;
                        }
                    }
                }
                Some(t0)
            }
            Primitive::Cylinder {
                radius,
                half_length,
            } => ray_cylinder_slab(
                Vector::new(o.x, o.y, 0.0),
                Vector::new(d.x, d.y, 0.0),
                radius,
                o.z,
                d.z,
                -half_length,
                half_length,
            ),
            Primitive::Capsule {
                radius,
                half_length,
            } => ray_capsule(
                o,
                d,
                Vector::new(0.0, 0.0, -half_length),
                Vector::new(0.0, 0.0, half_length),
                radius,
            ),
            Primitive::Sphere { radius } => ray_ball(o, d, radius),
            Primitive::Hull { hull } => hull.cast(o, d),
        }
    }

    /// The outward unit surface normal at (or nearest to) the local point
    /// `p`, for a point on the surface such as a ray hit: the normal of the
    /// face whose signed distance is largest (box, cylinder caps or side),
    /// radial for spheres and capsules. Exact up to rounding on the surface
    /// away from edges; at an edge, one of the adjacent faces' normals.
    pub fn normal_local(&self, p: Vector) -> Vector {
        let axis = |i: usize, v: f64| {
            let mut n = Vector::ZERO;
            n[i] = if v < 0.0 { -1.0 } else { 1.0 };
            n
        };
        match *self {
            Primitive::Box { half_extents: h } => {
                let q = p.abs() - h;
                let i = if q.x >= q.y && q.x >= q.z {
                    0
                } else if q.y >= q.z {
                    1
                } else {
                    2
                };
                axis(i, p[i])
            }
            Primitive::Cylinder {
                radius,
                half_length,
            } => {
                let rho = p.x.hypot(p.y);
                if rho - radius >= p.z.abs() - half_length && rho > 0.0 {
                    Vector::new(p.x / rho, p.y / rho, 0.0)
                } else {
                    axis(2, p.z)
                }
            }
            Primitive::Capsule { half_length, .. } => {
                let c = Vector::new(0.0, 0.0, p.z.clamp(-half_length, half_length));
                (p - c).try_normalize().unwrap_or(Vector::Z)
            }
            Primitive::Sphere { .. } => p.try_normalize().unwrap_or(Vector::Z),
            Primitive::Hull { hull } => hull.normal(p),
        }
    }

    /// The exact signed distance from local point `p` to the surface:
    /// negative inside.
    pub fn signed_distance_local(&self, p: Vector) -> f64 {
        fn boxed(q: &[f64]) -> f64 {
            let out: f64 = q.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
            let ins = q.iter().copied().fold(f64::NEG_INFINITY, f64::max).min(0.0);
            out + ins
        }
        match *self {
            Primitive::Box { half_extents: h } => {
                let q = p.abs() - h;
                boxed(&[q.x, q.y, q.z])
            }
            Primitive::Cylinder {
                radius,
                half_length,
            } => boxed(&[p.x.hypot(p.y) - radius, p.z.abs() - half_length]),
            Primitive::Capsule {
                radius,
                half_length,
            } => {
                let c = Vector::new(0.0, 0.0, p.z.clamp(-half_length, half_length));
                (p - c).length() - radius
            }
            Primitive::Sphere { radius } => p.length() - radius,
            Primitive::Hull { hull } => hull.signed_distance(p),
        }
    }

    /// The parry3d shape and the pose correction to apply on the right of
    /// this primitive's pose (`pose * correction`).
    pub fn to_parry(&self) -> (ParryPrimitive, Option<Pose>) {
        match *self {
            Primitive::Box { half_extents } => {
                (ParryPrimitive::Cuboid(Cuboid::new(half_extents)), None)
            }
            Primitive::Cylinder {
                radius,
                half_length,
            } => (
                ParryPrimitive::Cylinder(Cylinder::new(half_length, radius)),
                // parry's y axis onto our z axis
                Some(Pose::from_rotation(Rotation::from_rotation_x(
                    std::f64::consts::FRAC_PI_2,
                ))),
            ),
            Primitive::Capsule {
                radius,
                half_length,
            } => (
                ParryPrimitive::Capsule(Capsule::new_z(half_length, radius)),
                None,
            ),
            Primitive::Sphere { radius } => (ParryPrimitive::Ball(Ball::new(radius)), None),
            Primitive::Hull { hull } => (ParryPrimitive::Convex(hull.polyhedron()), None),
        }
    }
}

impl Primitive {
    /// The hull of `points` as a primitive, with the offset of its frame
    /// (see [`ConvexHull::from_points`]); the hull is leaked
    /// ([`ConvexHull::leak`]).
    ///
    /// # Errors
    /// As [`ConvexHull::from_points`].
    pub fn hull_of(points: &[Vector]) -> Result<(Primitive, Vector)> {
        let (hull, centre) = ConvexHull::from_points(points)?;
        Ok((Primitive::Hull { hull: hull.leak() }, centre))
    }
}
