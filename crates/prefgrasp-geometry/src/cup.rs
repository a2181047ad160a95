//! The cup as a solid: exact analytic point and ray queries, and a convex
//! decomposition for parry3d's shape-to-shape queries.
//!
//! # Shape
//!
//! * **Body**: the solid of revolution about the object z axis of the
//!   L-shaped cross-section `{0 <= r <= radius, 0 <= z <= height}` minus the
//!   cavity `{r < radius - wall, z > wall}`: a cylindrical wall of thickness
//!   `wall`, a bottom of the same thickness, open on top.
//! * **Handle**: three capsules of radius `handle_thickness` in the vertical
//!   half-plane along `handle_azimuth`: an upper and a lower bar leaving the
//!   body and a vertical bar joining them. The outermost point is
//!   `handle_reach` beyond the body's surface and the handle spans
//!   `handle_span` vertically, centred on `handle_height`. The bars start
//!   at radius `radius - wall + handle_thickness`, so their rounded ends
//!   reach the inner wall surface but never enter the cavity.
//!
//! Point queries ([`CupGeometry::signed_distance`]) and ray casts
//! ([`CupSolid::cast`]) are exact. Shape-to-shape queries (contacts of hand
//! links) use parry3d on a convex decomposition: the bottom as an exact
//! cylinder, the handle as exact capsules, and the wall as `segments`
//! convex prisms whose inner and outer faces are tangent to the true
//! cylinders at each prism's middle azimuth (one prism is centred on the
//! handle azimuth). At the prism edges the outer face thus stands out of the
//! true wall by at most `radius * (1 / cos(pi / segments) - 1)` (48 µm for
//! the default cup and 64 prisms) and the inner face recedes into it by at
//! most `inner_radius * (1 / cos(pi / segments) - 1)`; both are exact at
//! the prism middles.
//!
//! [`CupSolid::to_mesh`] (in [`crate::tessellate`]) makes the cup a closed
//! triangle mesh of four parts, within the proven
//! [`CupSolid::tessellation_error`] of [`CupSolid::sdf`].

use std::f64::consts::PI;

use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::{Capsule, ConvexPolyhedron, Cylinder, SharedShape};

use super::Cup;
use super::primitive::{closest_on_segment, ray_capsule};
use crate::error::{GeometryError, Result};
use crate::gjk::{Core, Rounded};

/// The part of the cup a surface point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CupPart {
    /// The outer side of the body's wall.
    Outside,
    /// The top of the wall, around the opening.
    Rim,
    /// The inner side of the wall (the cavity's side).
    Inside,
    /// The cavity's floor (the top of the bottom).
    Floor,
    /// The underside of the bottom.
    Bottom,
    /// The handle.
    Handle,
    /// A point of a mesh object's surface (meshes have no named parts).
    Surface,
}

impl CupPart {
    /// Whether the part belongs to the body (everything but the handle).
    pub fn is_body(self) -> bool {
        self != CupPart::Handle
    }
}

/// The closest surface point of the cup to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Signed distance from the query point to the surface (m): negative
    /// inside the material (the penetration depth, negated).
    pub distance: f64,
    /// The closest point on the surface (object frame).
    pub point: Vector,
    /// The outward unit surface normal at `point`.
    pub normal: Vector,
    /// The part `point` lies on.
    pub part: CupPart,
}

/// The analytic solid of a validated cup (cheap to copy; used by the
/// renderer and point queries).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CupSolid {
    /// Outer radius.
    pub radius: f64,
    /// Inner radius (`radius - wall`).
    pub inner_radius: f64,
    /// Height of the body (the opening's plane).
    pub height: f64,
    /// Thickness of the bottom (the cavity's floor is at `z = floor`).
    pub floor: f64,
    /// The handle's three bar segments (centre lines, object frame).
    pub handle: [(Vector, Vector); 3],
    /// The handle's bar radius.
    pub handle_radius: f64,
    /// The unit handle direction (horizontal).
    pub handle_direction: Vector,
    /// Centre of a sphere containing the cup.
    pub bounding_centre: Vector,
    /// Radius of that sphere.
    pub bounding_radius: f64,
}

/// The parts of the cross-section's edges (in the order of
/// `CupSolid::section_segments`) and their outward normals in `(r, z)`.
const SECTION: [(CupPart, [f64; 2]); 5] = [
    (CupPart::Rim, [0.0, 1.0]),
    (CupPart::Outside, [1.0, 0.0]),
    (CupPart::Inside, [-1.0, 0.0]),
    (CupPart::Floor, [0.0, 1.0]),
    (CupPart::Bottom, [0.0, -1.0]),
];

impl CupSolid {
    /// The solid of a cup.
    ///
    /// # Errors
    /// As [`Cup::validate`].
    pub fn new(cup: &Cup) -> Result<Self> {
        cup.validate()?;
        let (r, t) = (cup.radius, cup.handle_thickness);
        let dir = cup.handle_direction();
        let r0 = cup.radius - cup.wall + t;
        let r1 = cup.radius + cup.handle_reach - t;
        let zt = cup.handle_height + 0.5 * cup.handle_span - t;
        let zb = cup.handle_height - 0.5 * cup.handle_span + t;
        let at = |rad: f64, z: f64| dir * rad + Vector::Z * z;
        let handle = [
            (at(r0, zt), at(r1, zt)),
            (at(r1, zt), at(r1, zb)),
            (at(r1, zb), at(r0, zb)),
        ];
        let bounding_centre = Vector::new(0.0, 0.0, 0.5 * cup.height);
        let body = r.hypot(0.5 * cup.height);
        let reach = [at(r1, zt), at(r1, zb)]
            .iter()
            .map(|p| (*p - bounding_centre).length() + t)
            .fold(body, f64::max);
        Ok(Self {
            radius: r,
            inner_radius: cup.radius - cup.wall,
            height: cup.height,
            floor: cup.wall,
            handle,
            handle_radius: t,
            handle_direction: dir,
            bounding_centre,
            bounding_radius: reach,
        })
    }

    fn section_segments(&self) -> [([f64; 2], [f64; 2]); 5] {
        let (r, ri, h, f) = (self.radius, self.inner_radius, self.height, self.floor);
        [
            ([r, h], [ri, h]),
            ([r, 0.0], [r, h]),
            ([ri, h], [ri, f]),
            ([ri, f], [0.0, f]),
            ([0.0, 0.0], [r, 0.0]),
        ]
    }

    /// Whether `p` (object frame) is inside the body's material (closed set).
    pub fn body_contains(&self, p: Vector) -> bool {
        self.section_contains(p.x.hypot(p.y), p.z)
    }

    /// Whether `(r, z)` of the cross-section is in the body's material.
    fn section_contains(&self, r: f64, z: f64) -> bool {
        r <= self.radius
            && z >= 0.0
            && z <= self.height
            && !(r < self.inner_radius && z > self.floor)
    }

    /// The closest point of the cross-section's edges to `q = (r, z)`: its
    /// squared distance, the point and the edge's index.
    fn section_closest(&self, q: [f64; 2]) -> (f64, [f64; 2], usize) {
        let mut best = (f64::INFINITY, [0.0; 2], 0usize);
        for (k, (a, b)) in self.section_segments().into_iter().enumerate() {
            let ab = [b[0] - a[0], b[1] - a[1]];
            let l2 = ab[0] * ab[0] + ab[1] * ab[1];
            let s = (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0);
            let c = [a[0] + s * ab[0], a[1] + s * ab[1]];
            let d2 = (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2);
            if d2 < best.0 {
                best = (d2, c, k);
            }
        }
        best
    }

    /// The exact closest point of the body's surface to `p`.
    pub fn body_surface_point(&self, p: Vector) -> SurfacePoint {
        let r = p.x.hypot(p.y);
        let er = if r > 0.0 {
            Vector::new(p.x / r, p.y / r, 0.0)
        } else {
            self.handle_direction
        };
        let q = [r, p.z];
        let (d2, c, k) = self.section_closest(q);
        let dist = d2.sqrt();
        let inside = self.section_contains(r, p.z);
        let (part, n) = SECTION[k];
        let n2 = if dist > 1e-12 {
            let s = if inside { -1.0 } else { 1.0 };
            [s * (q[0] - c[0]) / dist, s * (q[1] - c[1]) / dist]
        } else {
            n
        };
        SurfacePoint {
            distance: if inside { -dist } else { dist },
            point: er * c[0] + Vector::Z * c[1],
            normal: (er * n2[0] + Vector::Z * n2[1]).normalize(),
            part,
        }
    }

    /// The exact closest point of the handle's surface to `p`.
    pub fn handle_surface_point(&self, p: Vector) -> SurfacePoint {
        let mut best = (f64::INFINITY, Vector::ZERO);
        for (a, b) in self.handle {
            let c = closest_on_segment(p, a, b);
            let d = (p - c).length();
            if d < best.0 {
                best = (d, c);
            }
        }
        let (d, c) = best;
        let n = if d > 1e-12 {
            (p - c) / d
        } else {
            self.handle_direction
        };
        SurfacePoint {
            distance: d - self.handle_radius,
            point: c + n * self.handle_radius,
            normal: n,
            part: CupPart::Handle,
        }
    }

    /// The signed distance of [`CupSolid::surface_point`] alone, without
    /// the closest point and normal: what the clearance bounds and overlap
    /// certificates ask many times per settle.
    pub fn sdf(&self, p: Vector) -> f64 {
        let r = (p.x * p.x + p.y * p.y).sqrt();
        let d = self.section_closest([r, p.z]).0.sqrt();
        let body = if self.section_contains(r, p.z) { -d } else { d };
        let mut h2 = f64::INFINITY;
        for (a, b) in self.handle {
            h2 = h2.min((p - closest_on_segment(p, a, b)).length_squared());
        }
        body.min(h2.sqrt() - self.handle_radius)
    }

    /// The closest surface point of the whole cup (body and handle) to `p`:
    /// the one of the smaller signed distance. Exact outside the cup; inside,
    /// the depth below the nearer part's surface.
    pub fn surface_point(&self, p: Vector) -> SurfacePoint {
        let b = self.body_surface_point(p);
        let h = self.handle_surface_point(p);
        if h.distance < b.distance { h } else { b }
    }

    /// The first `t >= 0` at which the ray `o + t d` (object frame, `d`
    /// not necessarily unit) enters the cup, 0 if `o` is inside; `None` if
    /// it misses. Exact: the body's five surfaces are intersected
    /// analytically, the handle's capsules too.
    pub fn cast(&self, o: Vector, d: Vector) -> Option<f64> {
        if self.body_contains(o) {
            return Some(0.0);
        }
        let mut best = f64::INFINITY;
        let (r, ri, h, f) = (self.radius, self.inner_radius, self.height, self.floor);
        let a = d.x * d.x + d.y * d.y;
        let b = o.x * d.x + o.y * d.y;
        let rho2 = o.x * o.x + o.y * o.y;
        let r2_at = |t: f64| (o.x + t * d.x).powi(2) + (o.y + t * d.y).powi(2);
        if a > 1e-300 {
            // outer side, entering from outside
            let c = rho2 - r * r;
            let disc = b * b - a * c;
            if c > 0.0 && b < 0.0 && disc >= 0.0 {
                let t = c / (-b + disc.sqrt());
                let z = o.z + t * d.z;
                if (0.0..=h).contains(&z) {
                    best = best.min(t);
                }
            }
            // inner side, leaving the cavity's cylinder into the wall
            let c = rho2 - ri * ri;
            let disc = b * b - a * c;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                let t = if b <= 0.0 {
                    (-b + sq) / a
                } else {
                    c / (-b - sq)
                };
                let z = o.z + t * d.z;
                if t >= 0.0 && z >= f && z <= h {
                    best = best.min(t);
                }
            }
        }
        if d.z < 0.0 {
            // rim from above
            if o.z > h {
                let t = (h - o.z) / d.z;
                let r2 = r2_at(t);
                if r2 >= ri * ri && r2 <= r * r {
                    best = best.min(t);
                }
            }
            // floor from above
            if o.z > f {
                let t = (f - o.z) / d.z;
                if r2_at(t) <= ri * ri {
                    best = best.min(t);
                }
            }
        } else if d.z > 0.0 && o.z < 0.0 {
            // bottom from below
            let t = -o.z / d.z;
            if r2_at(t) <= r * r {
                best = best.min(t);
            }
        }
        for (p, q) in self.handle {
            if let Some(t) = ray_capsule(o, d, p, q, self.handle_radius) {
                best = best.min(t);
            }
        }
        best.is_finite().then_some(best)
    }
}

/// One convex piece of the cup's decomposition for parry3d.
#[derive(Debug, Clone)]
pub struct CupPiece {
    /// The convex shape.
    pub shape: SharedShape,
    /// Object-from-piece pose.
    pub pose: Pose,
    /// Centre of a sphere containing the piece (object frame).
    pub centre: Vector,
    /// Radius of that sphere.
    pub radius: f64,
    /// The handle (true) or the body (false).
    pub is_handle: bool,
    /// For a wall prism: its middle azimuth and half angular width (rad).
    pub wedge: Option<(f64, f64)>,
    /// Lower corner of an axis-aligned box containing the piece.
    pub aabb_min: Vector,
    /// Upper corner of that box.
    pub aabb_max: Vector,
}

impl CupPiece {
    /// A lower bound on the distance from the piece to any point within
    /// `radius` of `centre` (object frame): bounding spheres, and for wall
    /// prisms the angular sector they occupy about the cup's axis.
    /// `f64::INFINITY` when the sector test rules the piece out.
    pub fn lower_bound(&self, centre: Vector, radius: f64) -> f64 {
        let sphere = (centre - self.centre).length() - radius - self.radius;
        let outside = (self.aabb_min - centre)
            .max(centre - self.aabb_max)
            .max(Vector::ZERO);
        // Pushing the sphere out along `outside` by `radius - |outside|`
        // separates it from the box, so that bounds the penetration depth
        // from below; with the centre inside the box it bounds nothing (a
        // shape can be deeper than its radius), and only the sphere bound
        // holds (found by the brute-force property test: a ball in the
        // bottom's corner 13.2 mm deep, radius 12 mm).
        let boxed = if outside == Vector::ZERO {
            f64::NEG_INFINITY
        } else {
            outside.length() - radius
        };
        if let Some((mid, half)) = self.wedge {
            let rho = centre.x.hypot(centre.y);
            if rho > radius {
                let az = centre.y.atan2(centre.x);
                let diff = (az - mid + PI).rem_euclid(2.0 * PI) - PI;
                if diff.abs() > half + (radius / rho).asin() {
                    return f64::INFINITY;
                }
            }
        }
        sphere.max(boxed)
    }
}

/// A validated cup with its exact solid and its convex decomposition; build
/// once and query many times.
#[derive(Debug, Clone)]
pub struct CupGeometry {
    /// The parameters.
    pub cup: Cup,
    /// The exact solid.
    pub solid: CupSolid,
    /// The convex pieces for shape-to-shape queries: the bottom, the wall
    /// prisms, then the three handle bars.
    pub pieces: Vec<CupPiece>,
    /// How far the wall prisms stick out of the true wall at most (m):
    /// `radius * (1 / cos(pi / segments) - 1)`. Every point of the pieces
    /// is within this distance of the exact solid.
    pub wall_error: f64,
    /// The clearance oracle's pieces, built by the first settle on this cup.
    oracle: std::sync::OnceLock<std::sync::Arc<CupOracleData>>,
}

impl CupGeometry {
    /// The default number of wall prisms.
    pub const DEFAULT_SEGMENTS: usize = 64;

    /// Builds the geometry with [`CupGeometry::DEFAULT_SEGMENTS`] wall prisms.
    ///
    /// # Errors
    /// As [`Cup::validate`].
    pub fn new(cup: &Cup) -> Result<Self> {
        Self::with_segments(cup, Self::DEFAULT_SEGMENTS)
    }

    /// Builds the geometry with `segments` wall prisms (at least 8).
    ///
    /// # Errors
    /// As [`Cup::validate`]; [`GeometryError::InvalidSetting`] for fewer than 8
    /// segments.
    pub fn with_segments(cup: &Cup, segments: usize) -> Result<Self> {
        let solid = CupSolid::new(cup)?;
        if segments < 8 {
            return Err(GeometryError::InvalidSetting {
                field: "cup.segments",
                reason: format!("{segments} wall prisms; at least 8 are needed"),
            });
        }
        let mut pieces = Vec::with_capacity(segments + 4);
        let half_floor = 0.5 * solid.floor;
        pieces.push(CupPiece {
            shape: SharedShape::new(Cylinder::new(half_floor, solid.radius)),
            pose: Pose::from_parts(
                Vector::new(0.0, 0.0, half_floor),
                Rotation::from_rotation_x(0.5 * PI),
            ),
            centre: Vector::new(0.0, 0.0, half_floor),
            radius: solid.radius.hypot(half_floor),
            is_handle: false,
            wedge: None,
            aabb_min: Vector::new(-solid.radius, -solid.radius, 0.0),
            aabb_max: Vector::new(solid.radius, solid.radius, solid.floor),
        });
        let alpha = PI / segments as f64;
        let (ro, ri) = (solid.radius / alpha.cos(), solid.inner_radius / alpha.cos());
        for k in 0..segments {
            let mid = cup.handle_azimuth + 2.0 * alpha * k as f64;
            let mut pts = Vec::with_capacity(8);
            for ang in [mid - alpha, mid + alpha] {
                let e = Vector::new(ang.cos(), ang.sin(), 0.0);
                for rad in [ri, ro] {
                    for z in [0.0, solid.height] {
                        pts.push(e * rad + Vector::Z * z);
                    }
                }
            }
            let centre = pts.iter().copied().sum::<Vector>() / pts.len() as f64;
            let radius = pts
                .iter()
                .map(|p| (*p - centre).length())
                .fold(0.0, f64::max);
            // local coordinates about the centre keep the hull well conditioned
            let local: Vec<Vector> = pts.iter().map(|p| *p - centre).collect();
            let hull = ConvexPolyhedron::from_convex_hull(&local).ok_or_else(|| {
                GeometryError::InvalidSetting {
                    field: "cup.segments",
                    reason: format!("wall prism {k} has no convex hull"),
                }
            })?;
            pieces.push(CupPiece {
                shape: SharedShape::new(hull),
                pose: Pose::from_translation(centre),
                centre,
                radius,
                is_handle: false,
                wedge: Some((mid, alpha)),
                aabb_min: pts.iter().copied().fold(Vector::INFINITY, Vector::min),
                aabb_max: pts.iter().copied().fold(Vector::NEG_INFINITY, Vector::max),
            });
        }
        for (a, b) in solid.handle {
            let centre = 0.5 * (a + b);
            pieces.push(CupPiece {
                shape: SharedShape::new(Capsule::new(a - centre, b - centre, solid.handle_radius)),
                pose: Pose::from_translation(centre),
                centre,
                radius: 0.5 * (b - a).length() + solid.handle_radius,
                is_handle: true,
                wedge: None,
                aabb_min: a.min(b) - Vector::splat(solid.handle_radius),
                aabb_max: a.max(b) + Vector::splat(solid.handle_radius),
            });
        }
        Ok(Self {
            cup: *cup,
            solid,
            pieces,
            wall_error: solid.radius * (1.0 / alpha.cos() - 1.0),
            oracle: std::sync::OnceLock::new(),
        })
    }

    /// The exact closest surface point of the cup to `p` (object frame)
    /// and its signed distance (negative inside the material).
    ///
    /// # Errors
    /// [`GeometryError::NonFinitePoint`] when `p` has a NaN or infinite coordinate.
    pub fn signed_distance(&self, p: Vector) -> Result<SurfacePoint> {
        if !p.is_finite() {
            return Err(GeometryError::NonFinitePoint {
                what: "cup query point",
            });
        }
        Ok(self.solid.surface_point(p))
    }

    /// The clearance oracle's pieces of this cup: built by the first call
    /// (the first settle on this cup), then shared while the cup's solid
    /// and pieces are the ones they were built from (a changed cup gets
    /// fresh pieces, not kept).
    pub(crate) fn oracle_data(&self) -> std::sync::Arc<CupOracleData> {
        match self.oracle.get() {
            Some(d) if d.fits(self) => std::sync::Arc::clone(d),
            Some(_) => std::sync::Arc::new(CupOracleData::of(self)),
            None => {
                let d = std::sync::Arc::new(CupOracleData::of(self));
                // another thread's, if it was first: the same pieces
                let _ = self.oracle.set(std::sync::Arc::clone(&d));
                d
            }
        }
    }
}

/// What a cup's oracle pieces are built from: its solid, and each piece's
/// handle flag and wedge.
type OracleKey = (CupSolid, Vec<(bool, Option<(f64, f64)>)>);

/// What the cup's oracle is made of, kept in its [`CupGeometry`] and read by the clearance (the
/// first settle on a cup builds it, the next ones reuse it while the cup's
/// solid and pieces are the ones it was built from).
#[derive(Debug)]
pub(crate) struct CupOracleData {
    /// What it was built from: the solid, and each piece's handle flag and
    /// wedge.
    pub(crate) key: OracleKey,
    /// The body's convex hull (the solid outer cylinder).
    pub(crate) hull: Rounded,
    /// The bottom disc.
    pub(crate) bottom: Rounded,
    /// Index of the bottom piece in the cup's pieces (for its bounds).
    pub(crate) bottom_piece: usize,
    /// The wall prisms containing the material, in azimuth order (each
    /// bounded by its annular sector, [`sector_distance_polar`]).
    pub(crate) prisms: Vec<Rounded>,
    /// The handle's bars with the index of their cup pieces.
    pub(crate) handle: Vec<(Rounded, usize)>,
    /// The middle azimuth of the first prism.
    pub(crate) first_azimuth: f64,
    /// Half the angular width of a prism.
    pub(crate) alpha: f64,
    /// Each prism's middle azimuth, in `prisms` order.
    pub(crate) mids: Vec<f64>,
    /// The annulus every prism lies in: `ρ ∈ [inner, outer]`, `z ∈ [0,
    /// height]` (the inner chord's nearest point, `r_i cos α`, to the
    /// outer corners' `R / cos α`).
    pub(crate) annulus: (f64, f64, f64),
}

impl CupOracleData {
    fn key(cup: &CupGeometry) -> OracleKey {
        (
            cup.solid,
            cup.pieces.iter().map(|p| (p.is_handle, p.wedge)).collect(),
        )
    }

    /// Whether it was built from `cup`'s solid and pieces.
    pub(crate) fn fits(&self, cup: &CupGeometry) -> bool {
        self.key.0 == cup.solid
            && self.key.1.len() == cup.pieces.len()
            && self
                .key
                .1
                .iter()
                .zip(&cup.pieces)
                .all(|(&(h, w), p)| h == p.is_handle && w == p.wedge)
    }

    pub(crate) fn of(cup: &CupGeometry) -> Self {
        let solid = &cup.solid;
        let h = 0.5 * solid.height;
        let wedges: Vec<(usize, f64, f64)> = (0..cup.pieces.len())
            .filter_map(|k| cup.pieces[k].wedge.map(|(m, a)| (k, m, a)))
            .collect();
        let (first_azimuth, alpha) = wedges.first().map(|&(_, m, a)| (m, a)).unwrap_or((0.0, PI));
        let bottom_piece = (0..cup.pieces.len())
            .find(|&k| !cup.pieces[k].is_handle && cup.pieces[k].wedge.is_none())
            .unwrap_or(0);
        let (ro, ri) = (solid.radius / alpha.cos(), solid.inner_radius);
        let mids = wedges.iter().map(|&(_, mid, _)| mid).collect();
        let annulus = (ri * alpha.cos(), ro, solid.height);
        let prisms = wedges
            .iter()
            .map(|&(_, mid, a)| {
                let mut pts = [Vector::ZERO; 8];
                let mut i = 0;
                for ang in [mid - a, mid + a] {
                    let e = Vector::new(ang.cos(), ang.sin(), 0.0);
                    for rad in [ri, ro] {
                        for z in [0.0, solid.height] {
                            pts[i] = e * rad + Vector::Z * z;
                            i += 1;
                        }
                    }
                }
                Rounded {
                    core: Core::Hull8(pts),
                    radius: 0.0,
                }
            })
            .collect();
        let handle = (0..cup.pieces.len())
            .filter(|&k| cup.pieces[k].is_handle)
            .zip(solid.handle)
            .map(|(k, (a, b))| {
                (
                    Rounded {
                        core: Core::Segment(a, b),
                        radius: solid.handle_radius,
                    },
                    k,
                )
            })
            .collect();
        Self {
            key: Self::key(cup),
            hull: Rounded {
                core: Core::Cylinder {
                    c: Vector::new(0.0, 0.0, h),
                    u: Vector::Z,
                    r: solid.radius,
                    h,
                },
                radius: 0.0,
            },
            bottom: Rounded {
                core: Core::Cylinder {
                    c: Vector::new(0.0, 0.0, 0.5 * solid.floor),
                    u: Vector::Z,
                    r: solid.radius,
                    h: 0.5 * solid.floor,
                },
                radius: 0.0,
            },
            bottom_piece,
            prisms,
            handle,
            first_azimuth,
            alpha,
            mids,
            annulus,
        }
    }
}
