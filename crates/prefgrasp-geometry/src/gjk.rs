//! A GJK distance with a certified lower bound, over the few convex shapes
//! the clearance oracle needs (object frame, no trait objects).
//!
//! Every iteration has an upper bound `|v|` on the distance between the
//! shapes' cores (`v` the point of the current simplex of the Minkowski
//! difference nearest the origin) and a lower bound `(w · v) / |v|` from the
//! support point `w` in `-v` (no point of the difference lies beyond that
//! plane). The iteration stops when the gap is below the tolerance and
//! returns the best lower bound seen: *certified* whatever the simplex
//! arithmetic did, since it rests only on exact support points. Spheres and
//! capsules are a point or a segment plus a radius (their cores converge in
//! a few iterations; the radii are subtracted at the end).

use parry3d_f64::math::{Rotation, Vector};

/// A convex core shape, object frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Core {
    /// A point.
    Point(Vector),
    /// A segment between two points.
    Segment(Vector, Vector),
    /// A box: centre, unit axes, half extents along them.
    Box {
        /// Centre.
        c: Vector,
        /// Unit axes.
        axes: [Vector; 3],
        /// Half extents.
        half: Vector,
    },
    /// A cylinder: centre, unit axis, radius, half length.
    Cylinder {
        /// Centre.
        c: Vector,
        /// Unit axis.
        u: Vector,
        /// Radius.
        r: f64,
        /// Half length.
        h: f64,
    },
    /// The convex hull of eight points.
    Hull8([Vector; 8]),
    /// A triangle (a mesh object's face).
    Triangle([Vector; 3]),
    /// A convex hull placed at `c` rotated by `rot` (its points in its
    /// own frame, around a point inside it).
    Hull {
        /// Where the hull's frame origin is.
        c: Vector,
        /// Object-from-hull rotation.
        rot: Rotation,
        /// The hull's vertices in its frame.
        points: &'static [Vector],
    },
}

/// A core and a radius around it (the points within `radius` of the core).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rounded {
    /// The core.
    pub core: Core,
    /// The radius around it (`>= 0`).
    pub radius: f64,
}

impl Core {
    /// A point of the core farthest along `d` (`d` need not be unit).
    #[inline]
    pub(crate) fn support(&self, d: Vector) -> Vector {
        match *self {
            Core::Point(p) => p,
            Core::Segment(a, b) => {
                if d.dot(b - a) > 0.0 {
                    b
                } else {
                    a
                }
            }
            Core::Box { c, axes, half } => {
                let mut p = c;
                for (k, ax) in axes.iter().enumerate() {
                    let s = if d.dot(*ax) >= 0.0 { 1.0 } else { -1.0 };
                    p += *ax * (s * half[k]);
                }
                p
            }
            Core::Cylinder { c, u, r, h } => {
                let du = d.dot(u);
                let perp = d - u * du;
                let l = perp.length();
                // a direction along the axis (to round-off) takes the cap's
                // centre: the round-off direction of `perp` is no direction
                let side = if l > 1e-9 * d.length() {
                    perp * (r / l)
                } else {
                    Vector::ZERO
                };
                let along = if du >= 0.0 { h } else { -h };
                c + u * along + side
            }
            Core::Triangle([a, b, c]) => {
                let (da, db, dc) = (a.dot(d), b.dot(d), c.dot(d));
                if da >= db && da >= dc {
                    a
                } else if db >= dc {
                    b
                } else {
                    c
                }
            }
            Core::Hull8(ref pts) => {
                let mut best = pts[0];
                let mut bd = best.dot(d);
                for p in &pts[1..] {
                    let pd = p.dot(d);
                    if pd > bd {
                        bd = pd;
                        best = *p;
                    }
                }
                best
            }
            Core::Hull { c, rot, points } => {
                let dl = rot.inverse() * d;
                let mut best = points[0];
                let mut bd = best.dot(dl);
                for p in &points[1..] {
                    let pd = p.dot(dl);
                    if pd > bd {
                        bd = pd;
                        best = *p;
                    }
                }
                c + rot * best
            }
        }
    }

    /// A point inside the core.
    pub(crate) fn centre(&self) -> Vector {
        match *self {
            Core::Point(p) => p,
            Core::Segment(a, b) => 0.5 * (a + b),
            Core::Box { c, .. } | Core::Cylinder { c, .. } | Core::Hull { c, .. } => c,
            Core::Hull8(ref pts) => pts.iter().copied().sum::<Vector>() / 8.0,
            Core::Triangle([a, b, c]) => (a + b + c) / 3.0,
        }
    }
}

/// What [`distance`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Separation {
    /// A certified lower bound on the distance between the rounded shapes
    /// (may be negative or `-inf` when they overlap).
    pub lower: f64,
    /// The upper bound reached (`|v|` less the radii; `<= 0` when the
    /// cores overlap).
    pub upper: f64,
    /// An estimate of the nearest point of `a`'s core.
    pub witness_a: Vector,
}

#[derive(Clone, Copy)]
struct Vert {
    w: Vector,
    a: Vector,
}

/// The point of the simplex nearest the origin; reduces the simplex to the
/// vertices that support it. `None` when the origin is inside a
/// tetrahedron.
fn nearest(s: &mut [Vert; 4], n: &mut usize, lambda: &mut [f64; 4]) -> Option<Vector> {
    match *n {
        1 => {
            lambda[0] = 1.0;
            Some(s[0].w)
        }
        2 => {
            let (a, b) = (s[0].w, s[1].w);
            let ab = b - a;
            let l2 = ab.length_squared();
            let t = if l2 > 0.0 {
                (-a.dot(ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            if t <= 0.0 {
                *n = 1;
                lambda[0] = 1.0;
                Some(a)
            } else if t >= 1.0 {
                s[0] = s[1];
                *n = 1;
                lambda[0] = 1.0;
                Some(b)
            } else {
                lambda[0] = 1.0 - t;
                lambda[1] = t;
                Some(a + ab * t)
            }
        }
        3 => {
            let (p, l) = triangle(s[0].w, s[1].w, s[2].w);
            compact(s, n, lambda, &[l[0], l[1], l[2], 0.0], 3);
            Some(p)
        }
        _ => {
            let w = [s[0].w, s[1].w, s[2].w, s[3].w];
            // faces with the opposite vertex
            const FACES: [([usize; 3], usize); 4] = [
                ([0, 1, 2], 3),
                ([0, 2, 3], 1),
                ([0, 3, 1], 2),
                ([1, 3, 2], 0),
            ];
            let mut best: Option<(f64, Vector, [f64; 4])> = None;
            let mut any_outside = false;
            for (f, o) in FACES {
                let (a, b, c) = (w[f[0]], w[f[1]], w[f[2]]);
                let nrm = (b - a).cross(c - a);
                let sp = -a.dot(nrm);
                let so = (w[o] - a).dot(nrm);
                // the origin is on the far side of the face from the
                // opposite vertex (or the tetrahedron is flat)
                if sp * so < 0.0 || so == 0.0 {
                    any_outside = true;
                    let (p, l) = triangle(a, b, c);
                    let d2 = p.length_squared();
                    if best.is_none_or(|(bd, _, _)| d2 < bd) {
                        let mut lam = [0.0; 4];
                        lam[f[0]] = l[0];
                        lam[f[1]] = l[1];
                        lam[f[2]] = l[2];
                        best = Some((d2, p, lam));
                    }
                }
            }
            if !any_outside {
                return None;
            }
            let (_, p, lam) = best?;
            compact(s, n, lambda, &lam, 4);
            Some(p)
        }
    }
}

/// Keeps the vertices with a positive weight.
fn compact(s: &mut [Vert; 4], n: &mut usize, lambda: &mut [f64; 4], lam: &[f64; 4], m: usize) {
    let mut k = 0;
    for i in 0..m {
        if lam[i] > 0.0 {
            s[k] = s[i];
            lambda[k] = lam[i];
            k += 1;
        }
    }
    if k == 0 {
        lambda[0] = 1.0;
        k = 1;
    }
    *n = k;
}

/// The point of triangle `abc` nearest the origin and its barycentric
/// weights (Ericson, Real-Time Collision Detection, 5.1.5).
fn triangle(a: Vector, b: Vector, c: Vector) -> (Vector, [f64; 3]) {
    let ab = b - a;
    let ac = c - a;
    let d1 = -ab.dot(a);
    let d2 = -ac.dot(a);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let d3 = -ab.dot(b);
    let d4 = -ac.dot(b);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let d5 = -ab.dot(c);
    let d6 = -ac.dot(c);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = va + vb + vc;
    if denom.abs() <= 1e-300 {
        // degenerate: the nearest vertex
        let (da, db, dc) = (a.length_squared(), b.length_squared(), c.length_squared());
        return if da <= db && da <= dc {
            (a, [1.0, 0.0, 0.0])
        } else if db <= dc {
            (b, [0.0, 1.0, 0.0])
        } else {
            (c, [0.0, 0.0, 1.0])
        };
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

#[cfg(test)]
thread_local! {
    /// Iterations run by [`distance`] on this thread (for the cost test).
    pub(crate) static ITERATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// The most iterations of [`distance`].
const MAX_ITERATIONS: usize = 64;

/// The distance between `a` and `b` to within `tol` (absolute, m) plus
/// `rel` times the distance; stops early once the lower bound reaches
/// `stop_above` (the caller needs nothing more precise).
pub(crate) fn distance(
    a: &Rounded,
    b: &Rounded,
    tol: f64,
    rel: f64,
    stop_above: f64,
) -> Separation {
    distance_from(
        a,
        b,
        a.core.centre() - b.core.centre(),
        tol,
        rel,
        stop_above,
    )
}

/// [`distance`], searching first along `start` (a guess of the direction
/// from `b`'s nearest point to `a`'s: a good one certifies in an iteration
/// or two).
pub(crate) fn distance_from(
    a: &Rounded,
    b: &Rounded,
    start: Vector,
    tol: f64,
    rel: f64,
    stop_above: f64,
) -> Separation {
    let radii = a.radius + b.radius;
    let mut s = [Vert {
        w: Vector::ZERO,
        a: Vector::ZERO,
    }; 4];
    let mut lambda = [0.0; 4];
    let mut n = 0usize;
    let mut v = start;
    if v.length_squared() == 0.0 || !v.is_finite() {
        v = Vector::X * 1e-12;
    }
    let mut lower = f64::NEG_INFINITY;
    // The witness is the simplex's point of `a` nearest the origin (or
    // `a`'s centre before the first simplex), formed only when returned:
    // `m` is how many of the simplex's vertices it weighs (0: the centre).
    let centre = a.core.centre();
    let witness = |s: &[Vert; 4], lambda: &[f64; 4], m: usize| -> Vector {
        if m == 0 {
            centre
        } else {
            (0..m).map(|k| s[k].a * lambda[k]).sum()
        }
    };
    let mut m = 0usize;
    for it in 0..MAX_ITERATIONS {
        #[cfg(test)]
        ITERATIONS.with(|c| c.set(c.get() + 1));
        let vv = v.length_squared();
        let vn = vv.sqrt();
        let pa = a.core.support(-v);
        let w = pa - b.core.support(v);
        lower = lower.max(w.dot(v) / vn - radii);
        let upper = vn - radii;
        // converged, enough for the caller, or certainly overlapping (the
        // separation is at most `upper <= 0`: no bound can be positive)
        if upper - lower <= tol + rel * upper.max(0.0) || lower >= stop_above || upper <= 0.0 {
            return Separation {
                lower,
                upper,
                witness_a: witness(&s, &lambda, m),
            };
        }
        // a support point already in the simplex: no progress possible
        if s[..n].iter().any(|x| (x.w - w).length_squared() <= 1e-28) {
            break;
        }
        s[n] = Vert { w, a: pa };
        n += 1;
        match nearest(&mut s, &mut n, &mut lambda) {
            None => {
                // the origin is inside: the cores overlap (the simplex is
                // the last one's and the new vertex, the weights the last
                // one's)
                return Separation {
                    lower: lower.min(-radii),
                    upper: -radii,
                    witness_a: witness(&s, &lambda, m),
                };
            }
            Some(p) => {
                let pp = p.length_squared();
                m = n;
                if pp <= 1e-30 {
                    return Separation {
                        lower: lower.min(-radii),
                        upper: -radii,
                        witness_a: witness(&s, &lambda, m),
                    };
                }
                if it > 0 && pp >= vv {
                    // no progress (round-off)
                    v = p;
                    break;
                }
                v = p;
            }
        }
    }
    Separation {
        lower,
        upper: v.length() - radii,
        witness_a: witness(&s, &lambda, m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::math::{Pose, Rotation};
    use parry3d_f64::query;
    use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape, Triangle};
    use proptest::prelude::*;

    /// A shape as both a [`Rounded`] and a parry3d shape with its pose.
    struct Pair {
        ours: Rounded,
        parry: Box<dyn Shape>,
        pose: Pose,
    }

    fn rot(ax: f64, ay: f64, az: f64, angle: f64) -> Rotation {
        let axis = Vector::new(ax, ay, az);
        if axis.length() < 1e-3 {
            Rotation::IDENTITY
        } else {
            Rotation::from_axis_angle(axis.normalize(), angle)
        }
    }

    /// Kind 0 box, 1 cylinder, 2 capsule, 3 sphere, 4 prism (eight
    /// points), 5 segment (a bare capsule core with a radius), 6 triangle
    /// (a mesh face).
    fn make(kind: u8, c: Vector, r: Rotation, a: f64, b: f64, e: f64) -> Pair {
        match kind {
            0 => {
                let half = Vector::new(a, b, e);
                Pair {
                    ours: Rounded {
                        core: Core::Box {
                            c,
                            axes: [r * Vector::X, r * Vector::Y, r * Vector::Z],
                            half,
                        },
                        radius: 0.0,
                    },
                    parry: Box::new(Cuboid::new(half)),
                    pose: Pose::from_parts(c, r),
                }
            }
            1 => Pair {
                ours: Rounded {
                    core: Core::Cylinder {
                        c,
                        u: r * Vector::Y,
                        r: a,
                        h: b,
                    },
                    radius: 0.0,
                },
                parry: Box::new(Cylinder::new(b, a)),
                pose: Pose::from_parts(c, r),
            },
            2 | 5 => {
                let d = r * Vector::new(0.0, b, 0.0);
                let rad = if kind == 2 { a } else { 0.3 * e };
                Pair {
                    ours: Rounded {
                        core: Core::Segment(c - d, c + d),
                        radius: rad,
                    },
                    parry: Box::new(Capsule::new(-d, d, rad)),
                    pose: Pose::from_translation(c),
                }
            }
            3 => Pair {
                ours: Rounded {
                    core: Core::Point(c),
                    radius: a,
                },
                parry: Box::new(Ball::new(a)),
                pose: Pose::from_translation(c),
            },
            6 => {
                let local = [
                    r * Vector::new(a, 0.0, 0.0),
                    r * Vector::new(-b, e, 0.0),
                    r * Vector::new(0.0, -e, 0.5 * b),
                ];
                Pair {
                    ours: Rounded {
                        core: Core::Triangle(local.map(|p| p + c)),
                        radius: 0.0,
                    },
                    parry: Box::new(Triangle::new(local[0], local[1], local[2])),
                    pose: Pose::from_translation(c),
                }
            }
            _ => {
                // a wall prism like the cup's: an annular sector's corners
                let half = 0.05 + 0.3 * a / 0.02;
                let mut pts = [Vector::ZERO; 8];
                let mut i = 0;
                for ang in [-half, half] {
                    let dir = Vector::new(ang.cos(), ang.sin(), 0.0);
                    for rad in [0.02, 0.02 + b] {
                        for z in [-e, e] {
                            pts[i] = r * (dir * rad + Vector::Z * z);
                            i += 1;
                        }
                    }
                }
                let centre = pts.iter().copied().sum::<Vector>() / 8.0;
                let local: Vec<Vector> = pts.iter().map(|p| *p - centre).collect();
                let world = pts.map(|p| p - centre + c);
                Pair {
                    ours: Rounded {
                        core: Core::Hull8(world),
                        radius: 0.0,
                    },
                    parry: Box::new(ConvexPolyhedron::from_convex_hull(&local).expect("hull")),
                    pose: Pose::from_translation(c),
                }
            }
        }
    }

    /// Points on the surface of a parry shape: rays from inside in many
    /// directions, projected onto the surface (exact for convex shapes).
    fn surface_samples(p: &Pair, n: usize) -> Vec<Vector> {
        let mut out = Vec::with_capacity(n * n);
        let centre = p.pose.translation;
        for i in 0..n {
            let th = PI * (i as f64 + 0.5) / n as f64;
            for k in 0..2 * n {
                let ph = PI * k as f64 / n as f64;
                let dir = Vector::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                // a point far out along dir, projected onto the shape
                let far = centre + dir * 1.0;
                let proj = p.parry.project_point(&p.pose, far, true);
                out.push(proj.point);
            }
        }
        out
    }

    use std::f64::consts::PI;

    fn shape_strategy() -> impl Strategy<Value = (u8, [f64; 3], [f64; 4], [f64; 3])> {
        (
            0u8..7,
            [-0.03..0.03f64, -0.03..0.03f64, -0.03..0.03f64],
            [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -PI..PI],
            [0.003..0.02f64, 0.003..0.02f64, 0.003..0.02f64],
        )
    }

    fn build(s: &(u8, [f64; 3], [f64; 4], [f64; 3])) -> Pair {
        let (k, c, r, d) = s;
        make(
            *k,
            Vector::from(*c),
            rot(r[0], r[1], r[2], r[3]),
            d[0],
            d[1],
            d[2],
        )
    }

    /// How far above the truth parry3d's GJK distance may stop (m).
    const PARRY_ERROR: f64 = 5e-5;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// Against parry3d's distance (an upper bound within a few µm of
        /// the truth), and against a sampled reference: the smallest exact
        /// distance from points sampled on one shape's surface to the
        /// other (an upper bound on the true distance).
        #[test]
        fn lower_bound_matches_references(a in shape_strategy(), b in shape_strategy()) {
            let (pa, pb) = (build(&a), build(&b));
            let tol = 5e-6;
            let sep = distance(&pa.ours, &pb.ours, tol, 0.0, f64::INFINITY);
            let reference = query::distance(&pa.pose, &*pa.parry, &pb.pose, &*pb.parry)
                .expect("supported")
                .distance;
            let overlapping = query::intersection_test(&pa.pose, &*pa.parry, &pb.pose, &*pb.parry)
                .expect("supported")
                .intersecting;
            prop_assert!(sep.lower <= sep.upper + 1e-12);
            if overlapping {
                prop_assert!(sep.lower <= 1e-9, "overlapping but lower {}", sep.lower);
            } else {
                // parry's GJK stops short, above the truth: seen 26 µm on a
                // pair of segments whose nearest points are two endpoints
                // (where this GJK's bounds meet exactly)
                prop_assert!(sep.lower <= reference + 1e-9, "{} vs parry {}", sep.lower, reference);
                prop_assert!(sep.lower >= reference - tol - PARRY_ERROR, "{} vs parry {}", sep.lower, reference);
            }
            // sampled upper bound on the true distance
            let sampled = surface_samples(&pb, 12)
                .into_iter()
                .map(|p| {
                    let pr = pa.parry.project_point(&pa.pose, p, true);
                    if pr.is_inside { 0.0 } else { (pr.point - p).length() }
                })
                .fold(f64::INFINITY, f64::min);
            prop_assert!(sep.lower <= sampled + 1e-9, "{} vs sampled {}", sep.lower, sampled);
        }

        /// Touching pairs: `b` moved along the separating direction to a
        /// distance of `gap` (0 to 50 µm) from `a`; the bound is within the
        /// tolerance below it and never above it.
        #[test]
        fn touching_pairs(a in shape_strategy(), b in shape_strategy(), gap in 0.0..5e-5f64) {
            let (pa, pb) = (build(&a), build(&b));
            let Ok(Some(cp)) = query::closest_points(&pa.pose, &*pa.parry, &pb.pose, &*pb.parry, 1.0)
                .map(|c| match c {
                    query::ClosestPoints::WithinMargin(x, y) => Some((x, y)),
                    _ => None,
                }) else {
                return Ok(());
            };
            let (x, y) = cp;
            let d = (y - x).length();
            prop_assume!(d > 1e-4);
            // slide b so that its closest point sits `gap` from a's
            let shift = (y - x) / d * (gap - d);
            let b2 = (b.0, [b.1[0] + shift.x, b.1[1] + shift.y, b.1[2] + shift.z], b.2, b.3);
            let pb2 = build(&b2);
            let sep = distance(&pa.ours, &pb2.ours, 5e-6, 0.0, f64::INFINITY);
            // the true distance is at most gap (the two points are `gap`
            // apart); parry's closest points are themselves within µm
            prop_assert!(sep.lower <= gap + 1e-9, "{} vs gap {}", sep.lower, gap);
            let reference = query::distance(&pa.pose, &*pa.parry, &pb2.pose, &*pb2.parry)
                .expect("supported")
                .distance;
            // parry's GJK reports 0 (touching) for gaps of a few µm (seen:
            // 0 at 3.7 µm, box against cylinder), so its distance bounds
            // the truth from above only when positive; `gap` always does
            if reference > 0.0 {
                prop_assert!(sep.lower <= reference + 1e-9, "lower {} parry {} gap {}", sep.lower, reference, gap);
            }
            prop_assert!(sep.lower >= reference - 5e-6 - PARRY_ERROR, "{} vs {}", sep.lower, reference);
        }
    }

    /// Parallel cylinders side by side and end to end (degenerate
    /// supports: whole edges and faces are nearest), and coaxial overlap.
    #[test]
    fn parallel_cylinders() {
        let cyl = |c: Vector| Rounded {
            core: Core::Cylinder {
                c,
                u: Vector::Z,
                r: 0.01,
                h: 0.02,
            },
            radius: 0.0,
        };
        for (c, want) in [
            (Vector::new(0.025, 0.0, 0.0), 0.005),
            (Vector::new(0.0, 0.0, 0.041), 0.001),
            (Vector::new(0.02, 0.0, 0.04), 0.0),
            (Vector::new(0.02 + 3e-5, 0.0, 0.01), 3e-5),
        ] {
            let s = distance(&cyl(Vector::ZERO), &cyl(c), 1e-7, 0.0, f64::INFINITY);
            assert!(
                s.lower <= want + 1e-9 && s.lower >= want - 2e-7,
                "{c:?}: {s:?} vs {want}"
            );
        }
        let s = distance(
            &cyl(Vector::ZERO),
            &cyl(Vector::new(0.0, 0.0, 0.01)),
            1e-7,
            0.0,
            f64::INFINITY,
        );
        assert!(s.lower <= 0.0 && s.upper <= 0.0, "{s:?}");
        // a segment parallel to a box face
        let bx = Rounded {
            core: Core::Box {
                c: Vector::ZERO,
                axes: [Vector::X, Vector::Y, Vector::Z],
                half: Vector::splat(0.01),
            },
            radius: 0.0,
        };
        let seg = Rounded {
            core: Core::Segment(
                Vector::new(0.013, -0.005, 0.0),
                Vector::new(0.013, 0.005, 0.0),
            ),
            radius: 0.002,
        };
        let s = distance(&bx, &seg, 1e-8, 0.0, f64::INFINITY);
        assert!((s.lower - 0.001).abs() < 1e-7, "{s:?}");
    }

    /// The early stop returns a bound at least `stop_above` (and still a
    /// lower bound).
    #[test]
    fn early_stop_is_a_lower_bound() {
        let p = Rounded {
            core: Core::Point(Vector::ZERO),
            radius: 0.0,
        };
        let c = Rounded {
            core: Core::Cylinder {
                c: Vector::new(0.1, 0.0, 0.0),
                u: Vector::new(0.0, 0.6, 0.8),
                r: 0.01,
                h: 0.02,
            },
            radius: 0.0,
        };
        let exact = distance(&p, &c, 1e-9, 0.0, f64::INFINITY).lower;
        let early = distance(&p, &c, 1e-9, 0.0, 0.05);
        assert!((exact - 0.09).abs() < 1e-8, "{exact}");
        assert!(
            early.lower >= 0.05 && early.lower <= exact + 1e-12,
            "{early:?}"
        );
    }
}
