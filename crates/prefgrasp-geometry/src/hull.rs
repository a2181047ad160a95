//! Convex hulls as link shapes ([`crate::Primitive::Hull`]): the collision shape
//! of a hand link given as a mesh (issue 35).
//!
//! A [`ConvexHull`] keeps its vertices and outward triangles (for the depth
//! render's and glTF's meshes), the planes of its faces (exact ray casts,
//! normals and signed distances inside) and parry3d's `ConvexPolyhedron`
//! (shape-to-shape queries and exact distances outside). A hull is built
//! around the mean of its vertices, a point strictly inside it: the shape's
//! centre (its pose's translation) is then inside the solid, as the
//! clearance code expects of every primitive.
//!
//! Hulls are shared by reference: [`ConvexHull::leak`] gives a
//! `&'static ConvexHull`, so that [`crate::Primitive`] (and every placed shape)
//! stays `Copy`. Each one lives as long as the process; the URDF mesh
//! loader ([`crate::urdf_mesh`]) builds one per mesh file, scale and
//! setting and caches it, so a process holds one copy per mesh it loaded.

use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::ConvexPolyhedron;

use crate::error::{GeometryError, Result};

/// A convex polyhedron in its own frame (see the [module docs](self)).
pub struct ConvexHull {
    points: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
    /// Outward unit normal `n` and offset `d` of each face: the solid is
    /// `n · x <= d` for every face.
    planes: Vec<(Vector, f64)>,
    polyhedron: ConvexPolyhedron,
    radius: f64,
    volume: f64,
}

impl std::fmt::Debug for ConvexHull {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ConvexHull")
            .field("vertices", &self.points.len())
            .field("triangles", &self.triangles.len())
            .field("volume", &self.volume)
            .field("radius", &self.radius)
            .finish_non_exhaustive()
    }
}

impl PartialEq for ConvexHull {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
            || (self.points == other.points && self.triangles == other.triangles)
    }
}

/// The signed volume of a closed triangle mesh (divergence theorem),
/// positive for outward (counter-clockwise from outside) triangles.
pub(crate) fn signed_volume(points: &[Vector], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| points[i as usize]);
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0
}

impl ConvexHull {
    /// The convex hull of `points` (at least four, not all in a plane),
    /// built around their hull's vertex mean: returns the hull in that
    /// frame and the mean (add it to the hull's points to get the input's
    /// frame back).
    ///
    /// # Errors
    /// [`GeometryError::NonFiniteVertex`] for a NaN or infinite point;
    /// [`GeometryError::DegenerateHull`] for fewer than four points, points
    /// on a plane, a line or a point, or a hull parry3d cannot build.
    pub fn from_points(points: &[Vector]) -> Result<(Self, Vector)> {
        if let Some((vertex, p)) = points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(GeometryError::NonFiniteVertex {
                vertex,
                line: None,
                value: p.to_array(),
            });
        }
        let degenerate = |reason: String| GeometryError::DegenerateHull { reason };
        if points.len() < 4 {
            return Err(degenerate(format!(
                "{} points; a solid needs at least 4",
                points.len()
            )));
        }
        let lo = points.iter().copied().fold(points[0], Vector::min);
        let hi = points.iter().copied().fold(points[0], Vector::max);
        let diameter = (hi - lo).length();
        if diameter <= 0.0 {
            return Err(degenerate("every point is the same".into()));
        }
        // translate first, so that the hull is computed near the origin
        let mid = 0.5 * (lo + hi);
        let local: Vec<Vector> = points.iter().map(|p| *p - mid).collect();
        let (verts, tris) = parry3d_f64::transformation::try_convex_hull(&local)
            .map_err(|e| degenerate(format!("parry3d: {e:?}")))?;
        if verts.len() < 4 || tris.len() < 4 {
            return Err(degenerate(format!(
                "the hull has {} vertices and {} triangles: the points are on a plane or a line",
                verts.len(),
                tris.len()
            )));
        }
        let centre = verts.iter().copied().sum::<Vector>() / verts.len() as f64;
        let pts: Vec<Vector> = verts.iter().map(|v| *v - centre).collect();
        let mut triangles = Vec::with_capacity(tris.len());
        let mut planes = Vec::with_capacity(tris.len());
        let polyhedron = ConvexPolyhedron::from_convex_mesh(pts.clone(), &tris)
            .or_else(|| ConvexPolyhedron::from_convex_hull(&pts));
        for t in tris {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            let n = (b - a).cross(c - a);
            let len = n.length();
            if len <= 1e-14 * diameter * diameter {
                continue;
            }
            let mut n = n / len;
            let mut t = t;
            // outward: the centre (origin) is inside
            if n.dot(a) < 0.0 {
                n = -n;
                t.swap(1, 2);
            }
            planes.push((n, n.dot(a)));
            triangles.push(t);
        }
        let volume = signed_volume(&pts, &triangles);
        if volume.is_nan() || volume <= 1e-12 * diameter.powi(3) {
            return Err(degenerate(format!(
                "the hull's volume {volume:e} m³ is nil for its size {diameter:e} m: the points are on a plane"
            )));
        }
        if let Some(&(_, d)) = planes.iter().find(|(_, d)| d.is_nan() || *d <= 0.0) {
            return Err(degenerate(format!(
                "the hull's centre is on a face (offset {d:e} m): too thin to be a solid"
            )));
        }
        let polyhedron = polyhedron
            .ok_or_else(|| degenerate("parry3d cannot build the convex polyhedron".into()))?;
        let radius = pts.iter().map(|p| p.length()).fold(0.0, f64::max);
        Ok((
            Self {
                points: pts,
                triangles,
                planes,
                polyhedron,
                radius,
                volume,
            },
            mid + centre,
        ))
    }

    /// The hull, shared for the rest of the process (see the
    /// [module docs](self)).
    pub fn leak(self) -> &'static ConvexHull {
        Box::leak(Box::new(self))
    }

    /// The hull's vertices (its own frame).
    pub fn points(&self) -> &[Vector] {
        &self.points
    }

    /// The hull's triangles, counter-clockwise seen from outside.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Its volume (m³).
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// The radius of the sphere about the frame's origin that contains it.
    pub fn bounding_radius(&self) -> f64 {
        self.radius
    }

    /// parry3d's polyhedron of the hull.
    pub fn polyhedron(&self) -> &ConvexPolyhedron {
        &self.polyhedron
    }

    /// The vertex farthest along `d` (a support point).
    pub fn support(&self, d: Vector) -> Vector {
        let mut best = self.points[0];
        let mut bd = best.dot(d);
        for p in &self.points[1..] {
            let pd = p.dot(d);
            if pd > bd {
                bd = pd;
                best = *p;
            }
        }
        best
    }

    /// The largest `n · p - d` over the faces: the signed distance to the
    /// nearest face plane (exact inside, a lower bound outside).
    fn plane_distance(&self, p: Vector) -> (f64, Vector) {
        let mut best = (f64::NEG_INFINITY, Vector::Z);
        for &(n, d) in &self.planes {
            let s = n.dot(p) - d;
            if s > best.0 {
                best = (s, n);
            }
        }
        best
    }

    /// The first `t >= 0` at which the ray `o + t d` is in the solid (0
    /// when `o` is inside); `None` when it misses. Exact up to rounding:
    /// the ray clipped by every face's half-space.
    pub fn cast(&self, o: Vector, d: Vector) -> Option<f64> {
        let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
        for &(n, off) in &self.planes {
            let dist = n.dot(o) - off;
            let den = n.dot(d);
            if den.abs() <= 1e-300 {
                if dist > 0.0 {
                    return None;
                }
                continue;
            }
            let t = -dist / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return None;
            }
        }
        Some(t0)
    }

    /// The outward normal of the face whose plane is nearest `p` (for a
    /// point on the surface, its face's normal).
    pub fn normal(&self, p: Vector) -> Vector {
        self.plane_distance(p).1
    }

    /// The exact signed distance from `p` to the surface, negative inside:
    /// inside, the distance to the nearest face plane (exact for a convex
    /// solid); outside, parry3d's distance to the polyhedron.
    pub fn signed_distance(&self, p: Vector) -> f64 {
        let (inside, _) = self.plane_distance(p);
        if inside <= 0.0 {
            inside
        } else {
            self.polyhedron.distance_to_local_point(p, true)
        }
    }
}
