//! The object a hand grasps: the built-in parametric cup or a closed mesh.
//!
//! [`GraspObject`] is what the contact queries ([`crate::hand_cup_contacts`]),
//! settling (`crate::settle()`), grasp quality (`crate::object_grasp_quality`)
//! and both renderers ([`crate::Scene::add_object`],
//! `crate::FigureScene::add_object`) take. Every one of them also takes a
//! [`CupGeometry`] directly (through [`ObjectRef`]), as before.
//!
//! # What each object answers, and how exactly
//!
//! | query | cup | mesh |
//! |---|---|---|
//! | signed distance of a point | exact, analytic | exact outside; inside, correctly signed (the smallest over the mesh's closed parts, [`MeshObject::signed_distance`]) |
//! | contacts of a hand shape | parry3d `contact` on the cup's convex pieces (the wall's prisms stand at most [`CupGeometry::wall_error`] out) | parry3d `contact` on the triangle mesh: exact gaps; depths approximate across edges (see below) |
//! | clearance (settling) | this crate's GJK on the cup's exact pieces | this crate's GJK on the triangles near the shape (a best-first search of parry3d's tree of them), exact to the tolerance below 4 mm (a lower bound of 4 mm above); the shape's centre in or out from a grid of signed distances (certified bounds, the exact value where they cannot tell), 0 when it is inside |
//! | ray casts (rendering) | exact, analytic | exact, parry3d's triangle-mesh ray cast |
//! | torque centre, characteristic length (grasp quality) | the body's axis at half height; the body's radius | the solid's centroid; the largest distance of a vertex from it |
//!
//! A mesh object must be **closed** (every edge shared by two triangles
//! running it in opposite directions): contacts and settling must know
//! which side of the surface is material. An open mesh can still be
//! rendered on its own ([`MeshObject::cast_ray`]) but is refused here
//! ([`GeometryError::MeshNotClosed`]).
//!
//! Why no convex decomposition for meshes: the triangles are the exact
//! surface, so distances to them are exact (to parry3d's GJK gap, a few
//! micrometres: `tests/object.rs`), and so is the clearance settling asks
//! (overlap or not, and the gap). A decomposition (parry3d's V-HACD) would
//! add its concavity error to every contact and cost a second or more to
//! build for a mesh of a few thousand triangles. What the triangles do not
//! give exactly is a penetration depth: the depth reported is parry3d's
//! EPA depth against the deepest triangle, exact for a shape pressing into
//! one face (`tests/object.rs`), approximate across an edge (measured at a
//! prism's edges: 2.0 mm where parry3d's EPA on the convex solid gives 2.6,
//! and 2.4 where it gives 1.5), and at least the depth of the shape's
//! centre when that is inside the solid. Settled grasps penetrate by at
//! most the settle tolerance whichever depth is reported: the clearance,
//! exact, decides where fingers stop, not the depth.

use std::sync::Arc;

use parry3d_f64::math::Vector;

use crate::cup::{CupGeometry, CupPart, SurfacePoint};
use crate::distance_grid::DistanceGrid;
use crate::error::{GeometryError, Result};
use crate::mesh::MeshObject;

/// A closed mesh prepared for grasping: the mesh, its centroid and outer
/// radius (the torque reference of `crate::object_grasp_quality`).
#[derive(Debug, Clone)]
pub struct MeshGeometry {
    mesh: Arc<MeshObject>,
    centroid: Vector,
    outer_radius: f64,
    /// The triangles with their planes, in [`MeshObject::triangles`]
    /// order (the clearance's search, [`crate::clearance`]).
    faces: Arc<[Face]>,
    /// The signed distance on a grid, for cheap certified bounds.
    grid: Option<Arc<DistanceGrid>>,
}

/// A triangle of a mesh object with its plane: `normal · x = offset` (the
/// unit normal by the winding; zero for a degenerate triangle).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Face {
    /// The corners.
    pub(crate) corners: [Vector; 3],
    /// The unit normal (outward for the closed meshes accepted here).
    pub(crate) normal: Vector,
    /// `normal · corner` for any corner.
    pub(crate) offset: f64,
}

impl MeshGeometry {
    /// Prepares a closed mesh: its centroid, outer radius, the triangles'
    /// planes, and a grid of its exact signed distances (at most 24 000
    /// vertices, a closest-point search each: about 55 ms for a mesh of a
    /// few thousand triangles) from which settling bounds the distance of
    /// any point cheaply.
    ///
    /// # Errors
    /// [`GeometryError::MeshNotClosed`] for an open mesh.
    pub fn new(mesh: MeshObject) -> Result<Self> {
        if !mesh.is_closed() {
            return Err(GeometryError::MeshNotClosed {
                what: "grasp object (contacts and settling need an inside)",
            });
        }
        let centroid = solid_centroid(&mesh);
        let outer_radius = mesh
            .vertices()
            .iter()
            .map(|v| (*v - centroid).length())
            .fold(0.0, f64::max);
        let faces = mesh
            .triangles()
            .iter()
            .zip(0u32..)
            .map(|(t, k)| {
                let corners = t.map(|i| mesh.vertices()[i as usize]);
                let normal = mesh.winding_normal(k).unwrap_or(Vector::ZERO);
                Face {
                    corners,
                    normal,
                    offset: normal.dot(corners[0]),
                }
            })
            .collect();
        let grid = DistanceGrid::new(&mesh).map(Arc::new);
        Ok(Self {
            mesh: Arc::new(mesh),
            centroid,
            outer_radius,
            faces,
            grid,
        })
    }

    /// The mesh.
    pub fn mesh(&self) -> &MeshObject {
        &self.mesh
    }

    /// The triangles with their planes, in [`MeshObject::triangles`] order.
    pub(crate) fn faces(&self) -> &[Face] {
        &self.faces
    }

    /// The mesh, shared (for scenes that keep it).
    pub fn shared_mesh(&self) -> Arc<MeshObject> {
        Arc::clone(&self.mesh)
    }

    /// The centroid of the enclosed solid (object frame, m).
    pub fn centroid(&self) -> Vector {
        self.centroid
    }

    /// The largest distance of a vertex from the centroid (m).
    pub fn outer_radius(&self) -> f64 {
        self.outer_radius
    }

    /// A cheap lower bound on the signed distance of `p`: the distance to
    /// the nearest part's bounding box (or sphere, the larger of the two)
    /// when `p` is outside every part's box; `-∞` when it is inside one
    /// (where only the full query can tell).
    pub(crate) fn sdf_lower_bound(&self, p: Vector) -> f64 {
        let mut best = f64::INFINITY;
        for part in self.mesh.parts() {
            let (lo, hi) = part.aabb;
            let outside = (lo - p).max(p - hi).max(Vector::ZERO);
            if outside == Vector::ZERO {
                return f64::NEG_INFINITY;
            }
            let (c, r) = part.sphere;
            best = best.min(outside.length().max((p - c).length() - r));
        }
        best
    }

    /// Certified `(lower, upper)` bounds on the signed distance of a finite
    /// `p`: from the distance grid inside it (within a cell diagonal of
    /// each other), else [`MeshGeometry::sdf_lower_bound`] and `+∞`.
    pub(crate) fn sdf_bounds(&self, p: Vector) -> (f64, f64) {
        self.grid
            .as_ref()
            .and_then(|g| g.bounds(p))
            .unwrap_or_else(|| (self.sdf_lower_bound(p), f64::INFINITY))
    }

    /// The signed distance of a finite point (negative inside).
    pub(crate) fn sdf(&self, p: Vector) -> f64 {
        self.mesh.signed_distance(p).unwrap_or(f64::NAN)
    }

    /// The closest surface point, its outward normal and signed distance.
    pub(crate) fn surface_point(&self, p: Vector) -> SurfacePoint {
        let (q, d) = self.mesh.closest_point(p);
        let distance = self.sdf(p);
        let normal = if d > 1e-12 {
            let n = (p - q) / d;
            if distance < 0.0 { -n } else { n }
        } else {
            self.mesh.normal_near(p)
        };
        SurfacePoint {
            distance,
            point: q,
            normal,
            part: CupPart::Surface,
        }
    }
}

/// The centroid of the solid a closed, outward-oriented mesh encloses (the
/// signed tetrahedra from the bounding box's centre); the vertices' mean
/// for a mesh of no volume.
fn solid_centroid(mesh: &MeshObject) -> Vector {
    let (lo, hi) = mesh.aabb();
    let o = 0.5 * (lo + hi);
    let v = mesh.vertices();
    let (mut vol, mut moment) = (0.0, Vector::ZERO);
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| v[i as usize] - o);
        let w = a.dot(b.cross(c)) / 6.0;
        vol += w;
        moment += w * (a + b + c) / 4.0;
    }
    if vol.abs() > 1e-18 {
        o + moment / vol
    } else {
        v.iter().copied().sum::<Vector>() / v.len().max(1) as f64
    }
}

/// The object a hand grasps (object frame, m).
// One object per environment: boxing the cup would cost an indirection in
// every query for no memory worth saving.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum GraspObject {
    /// The built-in parametric cup.
    Cup(CupGeometry),
    /// A closed triangle mesh.
    Mesh(MeshGeometry),
}

impl GraspObject {
    /// A closed mesh as an object.
    ///
    /// # Errors
    /// As [`MeshGeometry::new`].
    pub fn mesh(mesh: MeshObject) -> Result<Self> {
        Ok(Self::Mesh(MeshGeometry::new(mesh)?))
    }

    /// The object as the queries take it.
    pub fn as_ref(&self) -> ObjectRef<'_> {
        match self {
            Self::Cup(c) => ObjectRef::Cup(c),
            Self::Mesh(m) => ObjectRef::Mesh(m),
        }
    }

    /// The cup, when the object is one.
    pub fn as_cup(&self) -> Option<&CupGeometry> {
        match self {
            Self::Cup(c) => Some(c),
            Self::Mesh(_) => None,
        }
    }

    /// `"cup"` or `"mesh"`.
    pub fn kind(&self) -> &'static str {
        self.as_ref().kind()
    }

    /// The closest surface point of `p` (object frame) and its signed
    /// distance (negative inside the material).
    ///
    /// # Errors
    /// [`GeometryError::NonFinitePoint`] for a non-finite `p`.
    pub fn signed_distance(&self, p: Vector) -> Result<SurfacePoint> {
        if !p.is_finite() {
            return Err(GeometryError::NonFinitePoint {
                what: "object query point",
            });
        }
        Ok(self.as_ref().surface_point(p))
    }

    /// A sphere containing the object, `(centre, radius)`.
    pub fn bounding_sphere(&self) -> (Vector, f64) {
        self.as_ref().bounding_sphere()
    }
}

impl From<CupGeometry> for GraspObject {
    fn from(cup: CupGeometry) -> Self {
        Self::Cup(cup)
    }
}

impl From<MeshGeometry> for GraspObject {
    fn from(mesh: MeshGeometry) -> Self {
        Self::Mesh(mesh)
    }
}

/// A borrowed [`GraspObject`]: what the queries take, so that a
/// [`CupGeometry`] is passed as before and a [`GraspObject`] beside it.
#[derive(Debug, Clone, Copy)]
pub enum ObjectRef<'a> {
    /// The cup.
    Cup(&'a CupGeometry),
    /// A closed mesh.
    Mesh(&'a MeshGeometry),
}

impl<'a> From<&'a CupGeometry> for ObjectRef<'a> {
    fn from(cup: &'a CupGeometry) -> Self {
        Self::Cup(cup)
    }
}

impl<'a> From<&'a MeshGeometry> for ObjectRef<'a> {
    fn from(mesh: &'a MeshGeometry) -> Self {
        Self::Mesh(mesh)
    }
}

impl<'a> From<&'a GraspObject> for ObjectRef<'a> {
    fn from(object: &'a GraspObject) -> Self {
        object.as_ref()
    }
}

impl ObjectRef<'_> {
    /// `"cup"` or `"mesh"`.
    pub fn kind(self) -> &'static str {
        match self {
            Self::Cup(_) => "cup",
            Self::Mesh(_) => "mesh",
        }
    }

    /// The signed distance of a finite point (negative inside): exact
    /// outside, correctly signed inside.
    pub fn sdf(self, p: Vector) -> f64 {
        match self {
            Self::Cup(c) => c.solid.sdf(p),
            Self::Mesh(m) => m.sdf(p),
        }
    }

    /// The closest surface point of a finite point, its outward normal, the
    /// signed distance and the part (meshes: [`CupPart::Surface`]).
    pub fn surface_point(self, p: Vector) -> SurfacePoint {
        match self {
            Self::Cup(c) => c.solid.surface_point(p),
            Self::Mesh(m) => m.surface_point(p),
        }
    }

    /// The first `t >= 0` at which the ray `o + t d` (object frame, `d` not
    /// necessarily unit: `t` in units of `d`) meets the object's surface:
    /// exact for the cup ([`CupSolid::cast`](crate::cup::CupSolid::cast), 0
    /// when `o` is inside its material), the first triangle hit for a mesh.
    /// `None` when the ray misses, or for a non-finite or zero `d` or a
    /// non-finite `o`.
    pub fn cast(self, o: Vector, d: Vector) -> Option<f64> {
        if !(o.is_finite() && d.is_finite()) || d == Vector::ZERO {
            return None;
        }
        match self {
            Self::Cup(c) => c.solid.cast(o, d),
            Self::Mesh(m) => m.mesh.cast_ray(o, d),
        }
    }

    /// A sphere containing the object, `(centre, radius)`.
    pub fn bounding_sphere(self) -> (Vector, f64) {
        match self {
            Self::Cup(c) => (c.solid.bounding_centre, c.solid.bounding_radius),
            Self::Mesh(m) => m.mesh.bounding_sphere(),
        }
    }

    /// The torque reference of grasp quality: `(centre, characteristic
    /// length)`.
    pub fn torque_reference(self) -> (Vector, f64) {
        match self {
            Self::Cup(c) => (Vector::new(0.0, 0.0, 0.5 * c.solid.height), c.solid.radius),
            Self::Mesh(m) => (m.centroid, m.outer_radius),
        }
    }

    /// How far the pieces contacts are measured on may stand out of the
    /// exact surface (m): the cup's [`CupGeometry::wall_error`], 0 for a
    /// mesh (its triangles are the surface).
    pub fn piece_error(self) -> f64 {
        match self {
            Self::Cup(c) => c.wall_error,
            Self::Mesh(_) => 0.0,
        }
    }
}
