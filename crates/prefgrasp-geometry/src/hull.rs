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
    /// [`HULL_TOLERANCE`] times the points' size: a point above a face
    /// plane by no more than this is on the surface.
    tolerance: f64,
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

/// How far outside its hull (relative to the points' size, the
/// diagonal of their bounding box) a point may be found:
/// [`ConvexHull::from_points`] refuses a hull that leaves a point farther
/// out ([`GeometryError::HullMissesVertex`]).
pub const HULL_TOLERANCE: f64 = 1e-9;

fn degenerate(reason: String) -> GeometryError {
    GeometryError::DegenerateHull { reason }
}

/// parry3d's hull of `points` (a panic inside it is an error, as a last
/// guard: it has asserts on its own numerics).
fn parry_hull(points: &[Vector]) -> Result<(Vec<Vector>, Vec<[u32; 3]>)> {
    std::panic::catch_unwind(|| parry3d_f64::transformation::try_convex_hull(points))
        .map_err(|_| degenerate("parry3d's convex hull failed on these points".into()))?
        .map_err(|e| degenerate(format!("parry3d: {e:?}")))
}

/// parry3d's hull of `local` mapped onto the points' principal axes, each
/// scaled to unit spread; its vertices are given back as the points of
/// `local` they came from. An affine map keeps which points are the hull's
/// vertices and which triangles its faces (their orientation is set again
/// by [`ConvexHull::from_hull_mesh`]'s caller through the planes).
fn whitened_hull(local: &[Vector], diameter: f64) -> Result<(Vec<Vector>, Vec<[u32; 3]>)> {
    let (mean, cov) = parry3d_f64::utils::center_cov(local);
    let eigen = parry3d_f64::utils::SymmetricEigen3::new(cov);
    let axes = [
        eigen.eigenvectors.x_axis,
        eigen.eigenvectors.y_axis,
        eigen.eigenvectors.z_axis,
    ];
    let mut scaled = [Vector::ZERO; 3];
    for (axis, out) in axes.iter().zip(&mut scaled) {
        let length = axis.length();
        if !(length > 0.5 && length.is_finite()) {
            return Err(degenerate("no principal axes".into()));
        }
        let axis = *axis / length;
        let spread = (local
            .iter()
            .map(|p| (axis.dot(*p - mean)).powi(2))
            .sum::<f64>()
            / local.len() as f64)
            .sqrt();
        if spread.is_nan() || spread <= 1e-12 * diameter {
            return Err(degenerate(format!(
                "the points spread {spread:e} m along an axis: flat"
            )));
        }
        *out = axis / spread;
    }
    let white: Vec<Vector> = local
        .iter()
        .map(|p| {
            let q = *p - mean;
            Vector::new(scaled[0].dot(q), scaled[1].dot(q), scaled[2].dot(q))
        })
        .collect();
    let back: std::collections::HashMap<[u64; 3], usize> = white
        .iter()
        .enumerate()
        .map(|(i, w)| (w.to_array().map(f64::to_bits), i))
        .collect();
    let (verts, tris) = parry_hull(&white)?;
    let verts = verts
        .iter()
        .map(|w| {
            back.get(&w.to_array().map(f64::to_bits))
                .map(|&i| local[i])
                .ok_or_else(|| degenerate("parry3d's hull moved a vertex".into()))
        })
        .collect::<Result<Vec<_>>>()?;
    // outward in the input's frame: the map mirrors when its determinant
    // is negative, and then every triangle turns (all of them, never one
    // by one: a sliver's own orientation is rounding, and parry3d's
    // polyhedron asserts on a mesh whose triangles disagree)
    let mirrored = scaled[0].dot(scaled[1].cross(scaled[2])) < 0.0;
    let tris = if mirrored {
        tris.into_iter().map(|t| [t[0], t[2], t[1]]).collect()
    } else {
        tris
    };
    Ok((verts, tris))
}

impl ConvexHull {
    /// The convex hull of `points` (at least four, not all in a plane),
    /// built around their hull's vertex mean: returns the hull in that
    /// frame and the mean (add it to the hull's points to get the input's
    /// frame back).
    ///
    /// The hull is checked before it is returned: every point must be
    /// inside it to [`HULL_TOLERANCE`] of the points' size (the diagonal of
    /// their bounding box). parry3d's hull can miss points of
    /// near-degenerate input (a sliver, a nearly flat cloud: its
    /// tolerances are absolute, after scaling the points into a unit box);
    /// such a hull is built again from the points mapped onto their
    /// principal axes, each scaled to unit spread (an affine map keeps the
    /// hull's vertices and faces, and the slivers are gone), its vertices
    /// taken back as the input points they came from, and checked again.
    ///
    /// # Errors
    /// [`GeometryError::NonFiniteVertex`] for a NaN or infinite point;
    /// [`GeometryError::DegenerateHull`] for fewer than four points, points
    /// on a plane, a line or a point, or a hull parry3d cannot build;
    /// [`GeometryError::HullMissesVertex`] when neither hull holds every
    /// point (never a hull that leaves a point out).
    pub fn from_points(points: &[Vector]) -> Result<(Self, Vector)> {
        if let Some((vertex, p)) = points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(GeometryError::NonFiniteVertex {
                vertex,
                line: None,
                value: p.to_array(),
            });
        }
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
        let first = parry_hull(&local)
            .and_then(|(verts, tris)| Self::from_hull_mesh(verts, tris, diameter, false))
            .and_then(|(hull, centre)| hull.check_holds(&local, centre, diameter, points));
        let err = match first {
            Ok((hull, centre)) => return Ok((hull, mid + centre)),
            Err(e) => e,
        };
        // the points on their principal axes at unit spread; an error
        // there leaves the first attempt's error
        match whitened_hull(&local, diameter)
            .and_then(|(verts, tris)| Self::from_hull_mesh(verts, tris, diameter, true))
            .and_then(|(hull, centre)| hull.check_holds(&local, centre, diameter, points))
        {
            Ok((hull, centre)) => Ok((hull, mid + centre)),
            Err(_) => Err(err),
        }
    }

    /// The hull of a convex mesh (parry3d's output: vertices and
    /// triangles) in the frame of its vertex mean, and that mean.
    /// `strict`: no fallback to parry3d's own hull for the polyhedron
    /// (the second attempt, whose input parry3d's hull already failed).
    fn from_hull_mesh(
        verts: Vec<Vector>,
        tris: Vec<[u32; 3]>,
        diameter: f64,
        strict: bool,
    ) -> Result<(Self, Vector)> {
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
        let polyhedron = ConvexPolyhedron::from_convex_mesh(pts.clone(), &tris);
        let polyhedron = if strict {
            polyhedron
        } else {
            polyhedron.or_else(|| ConvexPolyhedron::from_convex_hull(&pts))
        };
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
        // Each face plane made supporting: its offset is the largest of
        // every hull vertex's (it is the face's own, to rounding, where the
        // normal is well determined; a sliver face's normal carries the
        // rounding of its short edges, and a far vertex could otherwise be
        // above its plane — the solid is then still convex and holds every
        // vertex by construction).
        for (n, d) in &mut planes {
            *d = pts.iter().map(|p| n.dot(*p)).fold(*d, f64::max);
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
                tolerance: HULL_TOLERANCE * diameter,
            },
            centre,
        ))
    }

    /// The hull if it holds every point of `local` (the input less its
    /// bounding box's centre; `input` for the error) to
    /// [`HULL_TOLERANCE`] `× diameter`. A point that is not one of the
    /// hull's vertices is checked against every face plane, then, when it
    /// is above one by more than rounding, against parry3d's polyhedron
    /// (the shape the contact queries use); the hull's own vertices are
    /// checked by the hull's local convexity: at every edge, the far
    /// vertex of each neighbouring face is below the face's plane.
    fn check_holds(
        self,
        local: &[Vector],
        centre: Vector,
        diameter: f64,
        input: &[Vector],
    ) -> Result<(Self, Vector)> {
        let tolerance = HULL_TOLERANCE * diameter;
        let rounding = 1e-12 * diameter;
        let key = |p: Vector| p.to_array().map(f64::to_bits);
        let mut seen: std::collections::HashSet<[u64; 3]> =
            self.points.iter().map(|p| key(*p)).collect();
        for (vertex, p) in local.iter().enumerate() {
            let q = *p - centre;
            if !seen.insert(key(q)) {
                // a hull vertex, or a point already checked
                continue;
            }
            let (above, _) = self.plane_distance(q);
            let distance = if above <= rounding || above > tolerance {
                above
            } else {
                above.max(self.polyhedron.distance_to_local_point(q, true))
            };
            if distance > tolerance || distance.is_nan() {
                return Err(GeometryError::HullMissesVertex {
                    vertex,
                    value: input[vertex].to_array(),
                    distance,
                    tolerance,
                });
            }
        }
        // local convexity: each face's neighbours across its edges
        let mut faces_of_edge: std::collections::HashMap<(u32, u32), Vec<usize>> =
            std::collections::HashMap::with_capacity(3 * self.triangles.len());
        for (f, t) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                faces_of_edge
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push(f);
            }
        }
        for faces in faces_of_edge.values() {
            for &f in faces {
                let (n, d) = self.planes[f];
                for &g in faces {
                    for &v in &self.triangles[g] {
                        let above = n.dot(self.points[v as usize]) - d;
                        if above > tolerance || above.is_nan() {
                            return Err(GeometryError::HullMissesVertex {
                                vertex: v as usize,
                                value: (self.points[v as usize] + centre).to_array(),
                                distance: above,
                                tolerance,
                            });
                        }
                    }
                }
            }
        }
        // the polyhedron (contacts) holds the hull's own vertices too
        if self.polyhedron.points().len() != self.points.len() {
            for (vertex, q) in self.points.iter().enumerate() {
                let d = self.polyhedron.distance_to_local_point(*q, true);
                if d > tolerance {
                    return Err(GeometryError::HullMissesVertex {
                        vertex,
                        value: (*q + centre).to_array(),
                        distance: d,
                        tolerance,
                    });
                }
            }
        }
        Ok((self, centre))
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
    /// solid); outside, parry3d's distance to the polyhedron. A point above
    /// a face plane by at most [`HULL_TOLERANCE`] of the hull's size (a
    /// vertex, to rounding) is on the surface: its distance is that of the
    /// plane, not GJK's, which on a thin hull can be off by a fraction of
    /// its size (the link_mesh_stl fuzz target found 5e-3 of it).
    pub fn signed_distance(&self, p: Vector) -> f64 {
        let (inside, _) = self.plane_distance(p);
        if inside <= self.tolerance {
            inside
        } else {
            self.polyhedron.distance_to_local_point(p, true)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The points of the link_mesh_obj fuzz input (issue 35): a base of
    /// 1-2 m in y = 0 under an apex 1017 m away.
    fn sliver() -> Vec<Vector> {
        [
            [1.0, 0.0, 0.0],
            [1.0, 0.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.0, 1017.0, 8.0],
            [2.0, 0.0, 0.0],
        ]
        .map(Vector::from_array)
        .to_vec()
    }

    #[test]
    fn parry3d_alone_misses_a_sliver_vertex_and_the_check_catches_it() {
        let points = sliver();
        let diameter = (Vector::new(2.0, 1017.0, 8.0) - Vector::ZERO).length();
        let (verts, tris) = parry_hull(&points).expect("parry3d gives a hull");
        let (hull, centre) =
            ConvexHull::from_hull_mesh(verts, tris, diameter, false).expect("a solid");
        match hull.check_holds(&points, centre, diameter, &points) {
            Err(GeometryError::HullMissesVertex {
                vertex, distance, ..
            }) => {
                assert_eq!(vertex, 1, "the corner (1, 0, 1)");
                // 0.447 m: about 1/√5, its distance to the base edge (2, 0, 0)-(0, 0, 1)
                assert!((distance - 0.447).abs() < 1e-3, "{distance}");
            }
            other => panic!("expected the miss, got {other:?}"),
        }
    }

    #[test]
    fn the_principal_axes_retry_gives_the_sliver_its_exact_hull() {
        let points = sliver();
        let (hull, centre) = ConvexHull::from_points(&points).expect("a hull");
        // every point is a vertex of this hull, given back exactly
        assert_eq!(hull.points().len(), 5);
        for p in &points {
            assert!(
                hull.points().iter().any(|q| *q + centre == *p),
                "{p:?} is a vertex"
            );
            assert!(hull.signed_distance(*p - centre) <= 1e-9);
        }
        // the pyramid's volume: base area × height / 3 (apex height 1017)
        let base = 0.5 * 1.0 + 0.5 * 1.0; // (1,0,0) (2,0,0) (1,0,1) (0,0,1)
        approx::assert_relative_eq!(hull.volume(), base * 1017.0 / 3.0, max_relative = 1e-9);
    }

    #[test]
    fn a_box_takes_the_first_attempt_unchanged() {
        // the ordinary path: the same hull as parry3d's, no retry
        let points: Vec<Vector> = (0..8)
            .map(|i| {
                Vector::new(
                    (i & 1) as f64,
                    ((i >> 1) & 1) as f64,
                    2.0 * ((i >> 2) & 1) as f64,
                )
            })
            .collect();
        let (hull, centre) = ConvexHull::from_points(&points).expect("a box");
        let (verts, _) = parry_hull(
            &points
                .iter()
                .map(|p| *p - Vector::new(0.5, 0.5, 1.0))
                .collect::<Vec<_>>(),
        )
        .expect("parry3d");
        assert_eq!(hull.points().len(), verts.len());
        approx::assert_relative_eq!(hull.volume(), 2.0, max_relative = 1e-12);
        assert_eq!(centre, Vector::new(0.5, 0.5, 1.0));
    }
}
