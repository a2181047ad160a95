//! Meshes of solids of revolution ([`MeshObject::lathe`]), capsules
//! ([`MeshObject::capsule`]), boxes ([`MeshObject::cuboid`]), the shape
//! primitives ([`Primitive::to_mesh`]), unions of closed meshes
//! ([`MeshObject::union`]), the cup as a mesh ([`CupSolid::to_mesh`], with
//! a proven error bound [`CupSolid::tessellation_error`]) and the shipped
//! bottle ([`bottle`], `examples/objects/bottle.obj`).
//!
//! # How far a lathe mesh is from its solid
//!
//! [`MeshObject::lathe`] places the vertices of each profile point on its
//! true circle, at the azimuths `2πk/n`. Between two azimuths and two
//! profile points the mesh is a trapezoid (its two horizontal sides are
//! parallel, so the two triangles are coplanar), and at every height of a
//! profile edge the mesh's horizontal section is the regular `n`-gon
//! inscribed in the true circle. The mesh solid is therefore the image of
//! the true solid `T` under the map `S` that, in each direction `φ`, scales
//! the distance from the axis by `c(φ) = cos(π/n) / cos(φ - φ_mid)`, in
//! `[cos(π/n), 1]` (`φ_mid` the middle of the azimuth step holding `φ`).
//! `S` moves a point at radius `r` by `r (1 - c(φ)) <= r (1 - cos(π/n))`.
//!
//! * For a section every horizontal line meets in one interval that starts
//!   on the axis (a convex section with a side on the axis: a cylinder, a
//!   cone, a capsule, the bottle), `S` moves points towards the axis within
//!   the section, so the mesh solid is **inside** the true solid.
//! * In general (the cup's cavity wall) it is not, but the signed
//!   distances differ by at most `δ = r_max (1 - cos(π/n))`, `r_max` the
//!   largest profile radius, **everywhere**: for `p` in both solids or in
//!   neither, the nearest boundary point `y` of one maps to the boundary
//!   point `S(y)` (or `S⁻¹(y)`) of the other at most `δ` away, both ways;
//!   for `p` in one solid only, the radial segment from `p` to `S⁻¹(p)`
//!   crosses `∂T` at some `y` (radius `ρ_y <= r_max`), and `p`'s distances
//!   to the two boundaries add up to at most `ρ_y - ρ_p + ρ_p - c ρ_y =
//!   ρ_y (1 - c) <= δ`, so the two signed distances (of opposite signs)
//!   differ by at most `δ`.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use parry3d_f64::math::{Rotation, Vector};

use crate::cup::CupSolid;
use crate::error::{GeometryError, Result};
use crate::mesh::{MeshObject, MeshSettings, first_use_order};
use crate::primitive::Primitive;

fn invalid(field: &'static str, reason: String) -> GeometryError {
    GeometryError::InvalidSetting { field, reason }
}

impl MeshObject {
    /// The closed surface of revolution about the object z axis of a
    /// profile polyline of points `(r, z)` (in the settings' units, scaled
    /// and welded by `settings` as [`MeshObject::from_triangles`] does).
    ///
    /// The profile starts and ends on the axis (`r = 0` exactly) and stays
    /// off it in between (`r > 0`); it may run either way (the mesh is
    /// always outward-oriented, [`MeshObject::flipped`] false) and must not
    /// cross itself. Each inner profile point becomes a ring of `segments`
    /// vertices on its true circle, at the azimuths `2πk / segments`; the
    /// two end points become poles, each closed by a fan of triangles.
    ///
    /// The mesh solid is inside the true solid of revolution when every
    /// horizontal line meets the section in one interval starting on the
    /// axis (convex sections with a side on the axis), and its radial error
    /// is at most `r_max (1 - cos(π / segments))` (`r_max` the largest
    /// profile radius), which also bounds the difference of the two signed
    /// distances everywhere: see the [module docs](self).
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] with field `lathe.segments` for
    /// fewer than 3 segments or more vertices than 32-bit indices address,
    /// `lathe.profile` for fewer than 3 points, a non-finite coordinate, an
    /// end off the axis, an inner point on or across it, or a profile whose
    /// surface is not closed (one that folds back onto itself); the errors
    /// of [`MeshObject::from_triangles`].
    pub fn lathe(profile: &[[f64; 2]], segments: usize, settings: &MeshSettings) -> Result<Self> {
        let bad = |reason: String| invalid("lathe.profile", reason);
        if segments < 3 {
            return Err(invalid(
                "lathe.segments",
                format!("{segments} must be at least 3"),
            ));
        }
        if profile.len() < 3 {
            return Err(bad(format!(
                "{} points, at least 3 are needed (two on the axis and one off it)",
                profile.len()
            )));
        }
        if let Some(i) = profile
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(bad(format!("point {i} {:?} is not finite", profile[i])));
        }
        let last = profile.len() - 1;
        for i in [0, last] {
            if profile[i][0] != 0.0 {
                return Err(bad(format!(
                    "point {i} {:?} must be on the axis (r = 0)",
                    profile[i]
                )));
            }
        }
        if let Some(i) = (1..last).find(|&i| profile[i][0] <= 0.0) {
            return Err(bad(format!(
                "inner point {i} {:?} must be off the axis (r > 0)",
                profile[i]
            )));
        }
        let rings = last - 1;
        let count = rings
            .checked_mul(segments)
            .and_then(|c| c.checked_add(2))
            .filter(|&c| u32::try_from(c).is_ok())
            .ok_or_else(|| {
                invalid(
                    "lathe.segments",
                    format!("{segments} segments of {rings} rings: too many vertices"),
                )
            })?;
        let azimuths: Vec<(f64, f64)> = (0..segments)
            .map(|k| (TAU * k as f64 / segments as f64).sin_cos())
            .collect();
        let mut vertices = Vec::with_capacity(count);
        vertices.push(Vector::new(0.0, 0.0, profile[0][1]));
        for &[r, z] in &profile[1..last] {
            vertices.extend(azimuths.iter().map(|&(s, c)| Vector::new(r * c, r * s, z)));
        }
        vertices.push(Vector::new(0.0, 0.0, profile[last][1]));
        // Fewer than u32::MAX vertices (checked above).
        let top = (count - 1) as u32;
        let at = |ring: usize, k: usize| (1 + ring * segments + k % segments) as u32;
        let mut triangles = Vec::with_capacity(2 * rings * segments);
        for k in 0..segments {
            triangles.push([0, at(0, k + 1), at(0, k)]);
            for i in 0..rings - 1 {
                triangles.push([at(i, k), at(i, k + 1), at(i + 1, k)]);
                triangles.push([at(i, k + 1), at(i + 1, k + 1), at(i + 1, k)]);
            }
            triangles.push([at(rings - 1, k), at(rings - 1, k + 1), top]);
        }
        // Counter-clockwise in (r, z) winds outward; a profile running the
        // other way is reversed here, so the mesh is never "flipped".
        let signed: f64 = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                a.dot(b.cross(c))
            })
            .sum();
        if signed < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        // Vertices numbered in the order the triangles first use them, as
        // OBJ readers number them: `to_obj` then loads back equal.
        let (vertices, triangles) = first_use_order(&vertices, &triangles);
        let mesh = Self::from_triangles(vertices, triangles, settings)?;
        if !mesh.is_closed() {
            return Err(bad(
                "its surface of revolution is not closed (the profile folds back onto itself)"
                    .into(),
            ));
        }
        Ok(mesh)
    }

    /// The closed mesh of the capsule of radius `radius` about the segment
    /// from `a` to `b` (object frame, m; `a = b` gives a sphere): the
    /// [`MeshObject::lathe`] of a profile of two quarter circles joined by
    /// a straight side, about the segment's line, with `segments` azimuths
    /// and `ceil(segments / 4)` steps on each quarter circle (every profile
    /// vertex on the true capsule). The mesh is convex, inscribed in the
    /// capsule, and its signed distance is within
    /// [`capsule_tessellation_error`] of the capsule's everywhere.
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`] for a non-finite or non-positive
    /// radius; [`GeometryError::NonFinitePoint`] for a non-finite end; the
    /// errors of [`MeshObject::lathe`] (fewer than 3 segments).
    pub fn capsule(a: Vector, b: Vector, radius: f64, segments: usize) -> Result<Self> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(GeometryError::InvalidShape {
                what: "capsule mesh".into(),
                field: "radius",
                value: radius,
            });
        }
        if !(a.is_finite() && b.is_finite()) {
            return Err(GeometryError::NonFinitePoint {
                what: "capsule mesh end",
            });
        }
        if segments < 3 {
            return Err(invalid(
                "lathe.segments",
                format!("{segments} must be at least 3"),
            ));
        }
        let length = (b - a).length();
        let steps = segments.div_ceil(4);
        let mut profile = Vec::with_capacity(2 * steps + 2);
        for j in 0..=steps {
            let psi = FRAC_PI_2 * j as f64 / steps as f64;
            let (s, c) = psi.sin_cos();
            profile.push([radius * s, -radius * c]);
        }
        for j in 0..=steps {
            let psi = FRAC_PI_2 * j as f64 / steps as f64;
            let (s, c) = psi.sin_cos();
            if j == 0 && length == 0.0 {
                continue;
            }
            profile.push([radius * c, length + radius * s]);
        }
        // The poles exactly on the axis (cos(π/2) is not exactly 0).
        let last = profile.len() - 1;
        profile[0][0] = 0.0;
        profile[last][0] = 0.0;
        let local = Self::lathe(&profile, segments, &MeshSettings::default())?;
        let axis = if length > 0.0 {
            (b - a) / length
        } else {
            Vector::Z
        };
        let rotation = Rotation::from_rotation_arc(Vector::Z, axis);
        let vertices = local.vertices().iter().map(|v| a + rotation * *v).collect();
        Self::from_triangles(
            vertices,
            local.triangles().to_vec(),
            &MeshSettings::default(),
        )
    }

    /// The closed mesh of the box `|x| <= h.x, |y| <= h.y, |z| <= h.z`:
    /// its 8 corners and 12 triangles, two per face, wound outward.
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`] for a non-finite or non-positive
    /// half extent.
    pub fn cuboid(half_extents: Vector) -> Result<Self> {
        for (axis, h) in half_extents.to_array().into_iter().enumerate() {
            if !(h.is_finite() && h > 0.0) {
                return Err(GeometryError::InvalidShape {
                    what: "box mesh".into(),
                    field: ["half_extents.x", "half_extents.y", "half_extents.z"][axis],
                    value: h,
                });
            }
        }
        // corner i has the sign of bit 0 on x, bit 1 on y, bit 2 on z
        let vertices = (0..8)
            .map(|i: u32| {
                let sign = |bit: u32| if i & (1 << bit) == 0 { -1.0 } else { 1.0 };
                Vector::new(
                    sign(0) * half_extents.x,
                    sign(1) * half_extents.y,
                    sign(2) * half_extents.z,
                )
            })
            .collect();
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1], // -z
            [4, 5, 7],
            [4, 7, 6], // +z
            [0, 1, 5],
            [0, 5, 4], // -y
            [2, 6, 7],
            [2, 7, 3], // +y
            [0, 4, 6],
            [0, 6, 2], // -x
            [1, 3, 7],
            [1, 7, 5], // +x
        ];
        Self::from_triangles(vertices, triangles, &MeshSettings::default())
    }

    /// The union of closed meshes as one mesh of several components, their
    /// vertices kept apart (no welding across meshes, so parts that touch
    /// or pass into each other stay separate components); see the
    /// [`mesh` module docs](crate::mesh) for what its signed distance and
    /// volume mean.
    ///
    /// # Errors
    /// [`GeometryError::EmptyMesh`] for no meshes,
    /// [`GeometryError::MeshNotClosed`] if one is open, the errors of
    /// [`MeshObject::from_triangles`] (more vertices than 32-bit indices
    /// address).
    pub fn union(parts: &[MeshObject]) -> Result<Self> {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for part in parts {
            if !part.is_closed() {
                return Err(GeometryError::MeshNotClosed { what: "mesh union" });
            }
            let offset = u32::try_from(vertices.len()).map_err(|_| GeometryError::MeshBuild {
                message: "more vertices than 32-bit indices can address".into(),
            })?;
            vertices.extend_from_slice(part.vertices());
            for t in part.triangles() {
                match t.map(|i| i.checked_add(offset)) {
                    [Some(a), Some(b), Some(c)] => triangles.push([a, b, c]),
                    _ => {
                        return Err(GeometryError::MeshBuild {
                            message: "more vertices than 32-bit indices can address".into(),
                        });
                    }
                }
            }
        }
        let apart = MeshSettings {
            scale: 1.0,
            weld: 0.0,
        };
        Self::from_triangles(vertices, triangles, &apart)
    }
}

/// The bound on `|mesh sdf - capsule sdf|` of [`MeshObject::capsule`] with
/// `segments` azimuths, everywhere: `radius (1 - cos(π/n))` for the
/// azimuths (module docs) plus `radius (1 - cos(π/(4q)))`, `q = ceil(n/4)`,
/// for the quarter circles' chords (the revolved polygonal profile is a
/// convex solid inscribed in the capsule, whose support function, and so
/// whose signed distance, is within the chords' sagitta of the capsule's).
/// Infinite for fewer than 3 segments (there is no mesh).
pub fn capsule_tessellation_error(radius: f64, segments: usize) -> f64 {
    if segments < 3 {
        return f64::INFINITY;
    }
    let n = segments as f64;
    let q = segments.div_ceil(4) as f64;
    radius * (1.0 - (PI / n).cos()) + radius * (1.0 - (PI / (4.0 * q)).cos())
}

impl Primitive {
    /// The closed mesh of the primitive in its own frame, every vertex on
    /// its surface: a box as [`MeshObject::cuboid`], a cylinder as the
    /// [`MeshObject::lathe`] of its rectangle section with `segments`
    /// azimuths, a capsule or a sphere as [`MeshObject::capsule`].
    ///
    /// # Errors
    /// Those of [`MeshObject::cuboid`], [`MeshObject::lathe`] and
    /// [`MeshObject::capsule`] (a non-positive size, fewer than 3
    /// segments).
    pub fn to_mesh(&self, segments: usize) -> Result<MeshObject> {
        match *self {
            Primitive::Box { half_extents } => MeshObject::cuboid(half_extents),
            Primitive::Cylinder {
                radius,
                half_length,
            } => {
                for (field, value) in [("radius", radius), ("half_length", half_length)] {
                    if !(value.is_finite() && value > 0.0) {
                        return Err(GeometryError::InvalidShape {
                            what: "cylinder mesh".into(),
                            field,
                            value,
                        });
                    }
                }
                let profile = [
                    [0.0, -half_length],
                    [radius, -half_length],
                    [radius, half_length],
                    [0.0, half_length],
                ];
                MeshObject::lathe(&profile, segments, &MeshSettings::default())
            }
            Primitive::Capsule {
                radius,
                half_length,
            } => {
                let end = Vector::new(0.0, 0.0, half_length);
                MeshObject::capsule(-end, end, radius, segments)
            }
            Primitive::Sphere { radius } => {
                MeshObject::capsule(Vector::ZERO, Vector::ZERO, radius, segments)
            }
            // exact: the hull's own faces
            Primitive::Hull { hull } => MeshObject::from_triangles(
                hull.points().to_vec(),
                hull.triangles().to_vec(),
                &MeshSettings::default(),
            ),
        }
    }
}

impl CupSolid {
    /// The profile `(r, z)` of the body's cross-section for
    /// [`MeshObject::lathe`]: from the axis at the bottom out to the outer
    /// radius, up to the rim, in to the inner radius, down to the floor and
    /// in to the axis.
    pub fn body_profile(&self) -> [[f64; 2]; 6] {
        let (r, ri, h, f) = (self.radius, self.inner_radius, self.height, self.floor);
        [[0.0, 0.0], [r, 0.0], [r, h], [ri, h], [ri, f], [0.0, f]]
    }

    /// The body alone as a closed mesh: the [`MeshObject::lathe`] of
    /// [`CupSolid::body_profile`] with `segments` azimuths (one vertex
    /// column on the handle's azimuth when that is 0).
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] (`lathe.segments`) for fewer than
    /// 3 segments.
    pub fn body_mesh(&self, segments: usize) -> Result<MeshObject> {
        MeshObject::lathe(&self.body_profile(), segments, &MeshSettings::default())
    }

    /// The cup as one closed mesh of four components, whose union is the
    /// mesh solid: the body ([`CupSolid::body_mesh`]) and the three handle
    /// bars ([`MeshObject::capsule`]), each with `segments` azimuths. The
    /// bars pass into each other at the handle's corners and into the wall
    /// at their inner ends; [`MeshObject::signed_distance`] is the minimum
    /// over the four parts, as [`CupSolid::sdf`] is, and differs from it by
    /// at most [`CupSolid::tessellation_error`] everywhere.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] (`lathe.segments`) for fewer than
    /// 3 segments.
    pub fn to_mesh(&self, segments: usize) -> Result<MeshObject> {
        let mut parts = vec![self.body_mesh(segments)?];
        for (a, b) in self.handle {
            parts.push(MeshObject::capsule(a, b, self.handle_radius, segments)?);
        }
        MeshObject::union(&parts)
    }

    /// A proven bound on `|mesh.signed_distance(p) - self.sdf(p)|` for the
    /// mesh of [`CupSolid::to_mesh`] with `segments` azimuths, for **every**
    /// point `p` (in exact arithmetic; rounding adds some 1e-16 m).
    ///
    /// Both functions are the minimum over the same four parts (body, three
    /// bars) of each part's signed distance, and a minimum moves by at most
    /// the largest move of its terms, so the bound is the largest of the
    /// parts' bounds: `radius (1 - cos(π/n))` for the body (its vertices on
    /// the true circles, the module docs' argument) and
    /// [`capsule_tessellation_error`] for the bars. Outside the material
    /// [`CupSolid::sdf`] is the exact distance to the cup, so there the
    /// bound is on the mesh's error to the true distance; inside, both are
    /// correctly signed depth bounds (the depth in the deepest part), and
    /// the sign of the mesh's agrees with the cup's wherever `|sdf|`
    /// exceeds the bound. Infinite for fewer than 3 segments.
    pub fn tessellation_error(&self, segments: usize) -> f64 {
        if segments < 3 {
            return f64::INFINITY;
        }
        let body = self.radius * (1.0 - (PI / segments as f64).cos());
        body.max(capsule_tessellation_error(self.handle_radius, segments))
    }
}

/// The profile `(r, z)` (m) of the shipped bottle
/// (`examples/objects/bottle.obj`, made by [`bottle`]): 7 cm wide and 22
/// cm tall, standing on `z = 0`. A flat bottom with a rounded edge (radius
/// 5 mm), a straight body of radius 0.035 m up to `z = 0.15`, a shoulder
/// narrowing along a half cosine to a neck of radius 0.014 m at
/// `z = 0.185`, the neck up to `z = 0.22` and a flat top.
pub fn bottle_profile() -> Vec<[f64; 2]> {
    let (body, neck, fillet) = (0.035, 0.014, 0.005);
    let (shoulder, neck_start, top) = (0.15, 0.185, 0.22);
    let mut profile = vec![[0.0, 0.0]];
    let steps = 4;
    for j in 0..=steps {
        let psi = FRAC_PI_2 * j as f64 / steps as f64;
        let (s, c) = psi.sin_cos();
        profile.push([body - fillet + fillet * s, fillet - fillet * c]);
    }
    let steps = 6;
    for j in 0..=steps {
        let u = j as f64 / steps as f64;
        let r = neck + (body - neck) * 0.5 * (1.0 + (PI * u).cos());
        profile.push([r, shoulder + (neck_start - shoulder) * u]);
    }
    profile.push([neck, top]);
    profile.push([0.0, top]);
    profile
}

/// The number of azimuths of the shipped bottle mesh.
pub const BOTTLE_SEGMENTS: usize = 48;

/// The shipped bottle, `examples/objects/bottle.obj`: the
/// [`MeshObject::lathe`] of [`bottle_profile`] with [`BOTTLE_SEGMENTS`]
/// azimuths; the file is its [`MeshObject::to_obj`].
///
/// # Errors
/// None expected (the profile is valid); the errors of
/// [`MeshObject::lathe`].
pub fn bottle() -> Result<MeshObject> {
    MeshObject::lathe(&bottle_profile(), BOTTLE_SEGMENTS, &MeshSettings::default())
}
