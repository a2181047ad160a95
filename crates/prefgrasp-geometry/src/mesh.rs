//! Mesh objects: a triangle mesh in the object frame, loaded from OBJ or
//! STL (or built from a vertex and a triangle list), validated, with its
//! measures (area, volume, bounds) and exact point and ray queries.
//!
//! # Units and frame
//!
//! Vertices are in the **object frame**, in **metres**. Files in other
//! units are scaled at load ([`MeshSettings::scale`]: `0.001` for a file in
//! millimetres).
//!
//! # What loading does
//!
//! 1. Parses the file: OBJ through `tobj` (every object and group of the
//!    file merged into one mesh, polygons triangulated, points and lines
//!    ignored, materials not read), STL (binary or ASCII) through `stl_io`.
//! 2. Rejects a mesh without triangles, a vertex with a NaN or infinite
//!    coordinate (before or after scaling) and a triangle index out of
//!    range, each with its own [`GeometryError`] variant naming the vertex,
//!    the triangle or the line.
//! 3. Scales, then welds vertices closer than [`MeshSettings::weld`]
//!    (the same corner written once per face, as OBJ files with normals
//!    and STL files do, becomes one vertex) and keeps only the vertices
//!    some triangle uses.
//! 4. Drops zero-area triangles (a repeated vertex, or edges parallel to
//!    within rounding); a mesh whose triangles all have zero area is
//!    [`GeometryError::DegenerateMesh`].
//! 5. Splits the mesh into its **connected components** (triangles that
//!    share a vertex, after welding, belong to one component) and decides
//!    whether it is **closed** ([`MeshObject::is_closed`]): every component
//!    is. Each component of a closed mesh whose triangles wind inward
//!    (negative signed volume, an "inside-out" part) has its triangles
//!    flipped so that its normals point outward and its volume is positive
//!    ([`MeshObject::flipped`] says whether this happened to any).
//!
//! # Several closed parts: their union
//!
//! A closed mesh of several components (a mug's body and a handle modelled
//! as separate closed shells that pass into each other, as CAD exports and
//! [`MeshObject::union`] make them) stands for the **union** of the solids
//! its components enclose. [`MeshObject::signed_distance`] is the minimum,
//! over the components, of each component's own signed distance (each its
//! own parry3d `TriMesh`, its inside told by its own pseudo-normals):
//!
//! * **outside** the union (outside every part) this is the exact distance
//!   to the union: the nearest point of the union lies on the nearest part;
//! * **on** the union's surface it is 0, and on a part's surface embedded
//!   in another part it is negative (that surface is material);
//! * **inside** it is negative, correctly signed, and its magnitude is the
//!   depth below the surface of the part the point is deepest in: a lower
//!   bound on the true depth below the union's surface (that surface lies
//!   outside the interior of every part, so it is at least as far), equal to
//!   it except where parts overlap.
//!
//! A single pseudo-normal test over the whole mesh would be wrong there: at
//! a point inside one part, near the embedded surface of another part (the
//! handle's end inside the wall), the nearest triangle is that embedded
//! surface, whose pseudo-normal points away from the point, so the point
//! would be called outside.
//!
//! [`MeshObject::volume`] is the sum of the components' volumes: where
//! parts overlap, the overlap is counted twice (once per part).
//!
//! # Queries
//!
//! [`MeshObject::closest_point`] (any mesh), [`MeshObject::signed_distance`]
//! (closed meshes: inside and outside are told by parry3d's angle-weighted
//! pseudo-normals, exact for a closed, consistently oriented component, and
//! combined over components as above), [`MeshObject::cast_ray`] and
//! [`MeshObject::cast_ray_normal`] (any mesh) go through parry3d's
//! `TriMesh` and its bounding-volume hierarchy. [`MeshObject::to_obj`]
//! writes the mesh as OBJ text that loads back to the same vertices and
//! triangles.

use std::collections::HashMap;
#[cfg(feature = "mesh-files")]
use std::io::Cursor;
#[cfg(feature = "mesh-files")]
use std::path::Path;

use parry3d_f64::math::Vector;
use parry3d_f64::query::{PointQuery, PointQueryWithLocation, Ray, RayCast};
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use serde::{Deserialize, Serialize};

use crate::error::{GeometryError, Result};

/// Settings of mesh loading ([`MeshObject`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSettings {
    /// Factor from the file's units to metres (`0.001` for millimetres);
    /// finite and positive.
    #[serde(default = "one")]
    pub scale: f64,
    /// Vertices closer than this (m, after scaling) are merged into one;
    /// `0` merges none. Finite and non-negative.
    #[serde(default = "nano")]
    pub weld: f64,
}

fn one() -> f64 {
    1.0
}

fn nano() -> f64 {
    1e-9
}

impl Default for MeshSettings {
    /// The file is in metres; vertices closer than a nanometre are merged.
    fn default() -> Self {
        Self {
            scale: one(),
            weld: nano(),
        }
    }
}

impl MeshSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(GeometryError::InvalidSetting {
                field: "mesh.scale",
                reason: format!("{} must be finite and positive", self.scale),
            });
        }
        if !(self.weld.is_finite() && self.weld >= 0.0) {
            return Err(GeometryError::InvalidSetting {
                field: "mesh.weld",
                reason: format!("{} must be finite and non-negative", self.weld),
            });
        }
        Ok(())
    }
}

/// A triangle mesh in the object frame (m), validated at construction.
///
/// Built by [`MeshObject::from_obj`], [`MeshObject::from_stl`],
/// [`MeshObject::load`] or [`MeshObject::from_triangles`]; see the
/// [module docs](self) for what loading checks and changes.
#[derive(Debug, Clone)]
pub struct MeshObject {
    vertices: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
    dropped: usize,
    closed: bool,
    flipped: bool,
    area: f64,
    volume: Option<f64>,
    aabb: (Vector, Vector),
    sphere: (Vector, f64),
    /// One per connected component (never empty).
    parts: Vec<MeshPart>,
    /// The whole mesh for closest points and rays, when it has several
    /// components (with one, it is `parts[0].shape`).
    whole: Option<TriMesh>,
}

/// One connected component of a [`MeshObject`], for the crate's contact
/// code: its own parry3d mesh (oriented, with pseudo-normals, when the
/// mesh is closed) and its bounds.
#[derive(Debug, Clone)]
pub(crate) struct MeshPart {
    /// The component's triangles (object frame).
    pub(crate) shape: TriMesh,
    /// Its vertices' axis-aligned bounding box, `(min, max)`.
    pub(crate) aabb: (Vector, Vector),
    /// A sphere containing it, `(centre, radius)`.
    pub(crate) sphere: (Vector, f64),
}

impl MeshObject {
    /// Loads an OBJ file's bytes.
    ///
    /// Every object and group is merged into one mesh; polygons are
    /// triangulated (as a fan); points, lines and materials are ignored.
    ///
    /// # Errors
    /// [`GeometryError::MeshParse`] (format `OBJ`) for data that is not
    /// UTF-8 text or that `tobj` cannot parse;
    /// [`GeometryError::NonFiniteVertex`] with the file's vertex number
    /// (0-based) and line; [`GeometryError::EmptyMesh`] for a file without
    /// faces; the errors of [`MeshObject::from_triangles`].
    #[cfg(feature = "mesh-files")]
    pub fn from_obj(bytes: &[u8], settings: &MeshSettings) -> Result<Self> {
        settings.validate()?;
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let at = e.valid_up_to();
            let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
            GeometryError::MeshParse {
                format: "OBJ",
                message: format!("not UTF-8 text (byte {at}, line {line})"),
            }
        })?;
        check_obj_vertices(text)?;
        let options = tobj::LoadOptions {
            single_index: true,
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _materials) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .map_err(|e| GeometryError::MeshParse {
            format: "OBJ",
            message: e.to_string(),
        })?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for model in &models {
            let offset = u32::try_from(vertices.len()).map_err(|_| too_many("OBJ"))?;
            let mesh = &model.mesh;
            vertices.extend(
                mesh.positions
                    .chunks_exact(3)
                    .map(|p| Vector::new(p[0], p[1], p[2])),
            );
            for t in mesh.indices.chunks_exact(3) {
                let shifted = [t[0], t[1], t[2]].map(|i| i.checked_add(offset));
                match shifted {
                    [Some(a), Some(b), Some(c)] => triangles.push([a, b, c]),
                    _ => return Err(too_many("OBJ")),
                }
            }
        }
        if triangles.is_empty() {
            return Err(GeometryError::EmptyMesh { what: "OBJ data" });
        }
        Self::from_triangles(vertices, triangles, settings)
    }

    /// Loads an STL file's bytes, binary or ASCII.
    ///
    /// # Errors
    /// [`GeometryError::MeshParse`] (format `STL`) for data `stl_io` cannot
    /// parse (a truncated binary file says how many bytes its header
    /// announces); [`GeometryError::EmptyMesh`] for a file without facets;
    /// the errors of [`MeshObject::from_triangles`].
    #[cfg(feature = "mesh-files")]
    pub fn from_stl(bytes: &[u8], settings: &MeshSettings) -> Result<Self> {
        settings.validate()?;
        if bytes.iter().all(u8::is_ascii_whitespace) {
            return Err(GeometryError::EmptyMesh { what: "STL data" });
        }
        let mesh = stl_io::read_stl(&mut Cursor::new(bytes)).map_err(|e| {
            let mut message = e.to_string();
            if let Some(count) = bytes.get(80..84) {
                let n = u64::from(u32::from_le_bytes([count[0], count[1], count[2], count[3]]));
                let expected = 84 + 50 * n;
                if !bytes.starts_with(b"solid") && (bytes.len() as u64) < expected {
                    message = format!(
                        "binary STL truncated: its header announces {n} triangles \
                         ({expected} bytes), the data holds {} bytes ({message})",
                        bytes.len()
                    );
                }
            }
            GeometryError::MeshParse {
                format: "STL",
                message,
            }
        })?;
        if mesh.faces.is_empty() {
            return Err(GeometryError::EmptyMesh { what: "STL data" });
        }
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| Vector::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
            .collect();
        let triangles = mesh
            .faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.vertices.map(u32::try_from);
                match (a, b, c) {
                    (Ok(a), Ok(b), Ok(c)) => Ok([a, b, c]),
                    _ => Err(too_many("STL")),
                }
            })
            .collect::<Result<Vec<_>>>()?;
        Self::from_triangles(vertices, triangles, settings)
    }

    /// Loads an OBJ or STL file, the format told by its extension (`.obj`,
    /// `.stl`, in any case).
    ///
    /// # Errors
    /// [`GeometryError::UnknownMeshFormat`] for another extension (or
    /// none), [`GeometryError::MeshRead`] if the file cannot be read, and
    /// the errors of [`MeshObject::from_obj`] or [`MeshObject::from_stl`].
    #[cfg(feature = "mesh-files")]
    pub fn load(path: impl AsRef<Path>, settings: &MeshSettings) -> Result<Self> {
        let path = path.as_ref();
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let from: fn(&[u8], &MeshSettings) -> Result<Self> = match extension.as_str() {
            "obj" => Self::from_obj,
            "stl" => Self::from_stl,
            _ => {
                return Err(GeometryError::UnknownMeshFormat {
                    path: path.display().to_string(),
                    extension,
                });
            }
        };
        let bytes = std::fs::read(path).map_err(|e| GeometryError::MeshRead {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        from(&bytes, settings)
    }

    /// Builds a mesh from vertices (in the file's units, scaled by
    /// [`MeshSettings::scale`]) and triangles (indices into `vertices`,
    /// counter-clockwise seen from outside for a closed mesh, though an
    /// inside-out closed mesh is flipped).
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] for invalid settings;
    /// [`GeometryError::EmptyMesh`] without triangles;
    /// [`GeometryError::NonFiniteVertex`] naming the first vertex with a NaN
    /// or infinite coordinate, before or after scaling;
    /// [`GeometryError::TriangleIndexOutOfRange`] naming the first triangle
    /// with an index past the vertices; [`GeometryError::DegenerateMesh`]
    /// when every triangle has zero area.
    pub fn from_triangles(
        vertices: Vec<Vector>,
        triangles: Vec<[u32; 3]>,
        settings: &MeshSettings,
    ) -> Result<Self> {
        settings.validate()?;
        if triangles.is_empty() {
            return Err(GeometryError::EmptyMesh {
                what: "triangle list",
            });
        }
        for (i, v) in vertices.iter().enumerate() {
            if !(v.is_finite() && (*v * settings.scale).is_finite()) {
                return Err(GeometryError::NonFiniteVertex {
                    vertex: i,
                    line: None,
                    value: v.to_array(),
                });
            }
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(GeometryError::TriangleIndexOutOfRange {
                    triangle: t,
                    index,
                    vertices: vertices.len(),
                });
            }
        }
        let scaled: Vec<Vector> = vertices.iter().map(|v| *v * settings.scale).collect();
        let (vertices, mut triangles, dropped) = weld_and_clean(&scaled, &triangles, settings.weld);
        if triangles.is_empty() {
            return Err(GeometryError::DegenerateMesh { triangles: dropped });
        }

        let (lo, hi, centre, radius) = bounds(vertices.iter().copied());

        let corners = |t: &[u32; 3]| t.map(|i| vertices[i as usize]);
        let area = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = corners(t);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        let components = components(vertices.len(), &triangles);
        let closed = components
            .iter()
            .all(|c| is_closed(c.iter().map(|&t| &triangles[t])));
        let mut flipped = false;
        let volume = if closed {
            let mut total = 0.0;
            for component in &components {
                let used = component
                    .iter()
                    .flat_map(|&t| triangles[t])
                    .map(|i| vertices[i as usize]);
                let (_, _, middle, _) = bounds(used);
                // Relative to the component's box centre, for fewer
                // cancellation errors.
                let signed: f64 = component
                    .iter()
                    .map(|&t| {
                        let [a, b, c] = corners(&triangles[t]).map(|v| v - middle);
                        a.dot(b.cross(c)) / 6.0
                    })
                    .sum();
                if signed < 0.0 {
                    for &t in component {
                        triangles[t].swap(1, 2);
                    }
                    flipped = true;
                }
                total += signed.abs();
            }
            Some(total)
        } else {
            None
        };
        let flags = if closed {
            TriMeshFlags::ORIENTED
        } else {
            TriMeshFlags::empty()
        };
        let build = |vs: Vec<Vector>, ts: Vec<[u32; 3]>, flags| {
            TriMesh::with_flags(vs, ts, flags).map_err(|e| GeometryError::MeshBuild {
                message: e.to_string(),
            })
        };
        let (parts, whole) = if components.len() == 1 {
            let shape = build(vertices.clone(), triangles.clone(), flags)?;
            let part = MeshPart {
                shape,
                aabb: (lo, hi),
                sphere: (centre, radius),
            };
            (vec![part], None)
        } else {
            let mut parts = Vec::with_capacity(components.len());
            let mut local = vec![u32::MAX; vertices.len()];
            for component in &components {
                let mut vs = Vec::new();
                let mut ts = Vec::with_capacity(component.len());
                for &t in component {
                    ts.push(triangles[t].map(|i| {
                        let slot = &mut local[i as usize];
                        if *slot == u32::MAX {
                            // Fewer vertices than the whole mesh's u32
                            // indices address.
                            *slot = vs.len() as u32;
                            vs.push(vertices[i as usize]);
                        }
                        *slot
                    }));
                }
                let (plo, phi, pc, pr) = bounds(vs.iter().copied());
                parts.push(MeshPart {
                    shape: build(vs, ts, flags)?,
                    aabb: (plo, phi),
                    sphere: (pc, pr),
                });
            }
            let whole = build(vertices.clone(), triangles.clone(), TriMeshFlags::empty())?;
            (parts, Some(whole))
        };
        Ok(Self {
            vertices,
            triangles,
            dropped,
            closed,
            flipped,
            area,
            volume,
            aabb: (lo, hi),
            sphere: (centre, radius),
            parts,
            whole,
        })
    }

    /// The vertices (object frame, m), welded, only those a triangle uses.
    pub fn vertices(&self) -> &[Vector] {
        &self.vertices
    }

    /// The triangles, as indices into [`MeshObject::vertices`]; for a
    /// closed mesh counter-clockwise seen from outside (outward normals).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// How many zero-area triangles loading dropped.
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    /// Whether the mesh is a closed, consistently oriented 2-manifold
    /// surface: every undirected edge is shared by exactly two triangles
    /// that traverse it in opposite directions. A mesh of several
    /// components is closed when every component is; it then stands for
    /// the union of their solids (see the [module docs](self)).
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Whether loading flipped the triangles of a closed, inside-out
    /// component (of any, when there are several) so that its normals point
    /// outward.
    pub fn flipped(&self) -> bool {
        self.flipped
    }

    /// The surface area (m²).
    pub fn area(&self) -> f64 {
        self.area
    }

    /// The enclosed volume (m³) for a closed mesh (positive: inside-out
    /// components are flipped at load), `None` for an open one. With
    /// several components it is the sum of their volumes: a region where
    /// parts overlap is counted once per part.
    pub fn volume(&self) -> Option<f64> {
        self.volume
    }

    /// The axis-aligned bounding box of the vertices, `(min, max)` (object
    /// frame, m).
    pub fn aabb(&self) -> (Vector, Vector) {
        self.aabb
    }

    /// A sphere containing the mesh, `(centre, radius)` (object frame, m):
    /// centred on the bounding box, as small as the vertices allow.
    pub fn bounding_sphere(&self) -> (Vector, f64) {
        self.sphere
    }

    /// The number of connected components (sets of triangles joined
    /// through shared vertices); at least 1.
    pub fn component_count(&self) -> usize {
        self.parts.len()
    }

    /// The connected components, one parry3d mesh each, with their bounds
    /// (for the contact code).
    pub(crate) fn parts(&self) -> &[MeshPart] {
        &self.parts
    }

    /// The whole mesh as one parry3d mesh, its triangles in the order of
    /// [`MeshObject::triangles`] (also for the contact and clearance
    /// queries of [`crate::object`]).
    pub(crate) fn whole(&self) -> &TriMesh {
        match &self.whole {
            Some(whole) => whole,
            None => &self.parts[0].shape,
        }
    }

    /// The closest point of the surface to `p` and its (unsigned)
    /// distance. For any mesh, open or closed.
    ///
    /// A non-finite `p` gives `(p, NaN)`.
    pub fn closest_point(&self, p: Vector) -> (Vector, f64) {
        if !p.is_finite() {
            return (p, f64::NAN);
        }
        let proj = self.whole().project_local_point(p, false);
        (proj.point, (proj.point - p).length())
    }

    /// The signed distance of `p` to the surface (m): negative inside,
    /// positive outside, zero on it. With several components, the minimum
    /// of the components' signed distances: exact outside their union, a
    /// correctly signed bound inside it (see the [module docs](self)).
    ///
    /// # Errors
    /// [`GeometryError::MeshNotClosed`] for an open mesh (it has no
    /// inside), [`GeometryError::NonFinitePoint`] for a non-finite `p`.
    pub fn signed_distance(&self, p: Vector) -> Result<f64> {
        if !self.closed {
            return Err(GeometryError::MeshNotClosed {
                what: "signed distance",
            });
        }
        if !p.is_finite() {
            return Err(GeometryError::NonFinitePoint {
                what: "mesh signed-distance point",
            });
        }
        let mut best = f64::INFINITY;
        for part in self.parts() {
            // A lower bound on the part's signed distance: skip the part
            // when it cannot beat the best so far. Outside its box, the
            // distance to the box or to its sphere; inside the box the part
            // may hold `p`, and only the sphere bounds the depth (the part
            // is inside its sphere, so no deeper than the sphere).
            let (lo, hi) = part.aabb;
            let boxed = (lo - p).max(p - hi).max(Vector::ZERO).length();
            let (centre, radius) = part.sphere;
            let sphere = (p - centre).length() - radius;
            let bound = if boxed > 0.0 {
                boxed.max(sphere)
            } else {
                sphere
            };
            if bound >= best {
                continue;
            }
            let (proj, _) = part.shape.project_local_point_and_get_location(p, false);
            let d = (proj.point - p).length();
            best = best.min(if proj.is_inside { -d } else { d });
        }
        Ok(best)
    }

    /// The first hit of the ray `origin + t dir`, `t >= 0`, with the
    /// surface (either side of a triangle): `t` in units of `dir`. `None`
    /// when the ray misses, or for a non-finite or zero `dir` or a
    /// non-finite `origin`.
    pub fn cast_ray(&self, origin: Vector, dir: Vector) -> Option<f64> {
        if !(origin.is_finite() && dir.is_finite()) || dir == Vector::ZERO {
            return None;
        }
        self.whole()
            .cast_local_ray(&Ray::new(origin, dir), f64::MAX, false)
    }

    /// The outward normal of the triangle nearest `p` (for points on the
    /// surface, where the direction to the closest point is undefined).
    pub(crate) fn normal_near(&self, p: Vector) -> Vector {
        let (_, (tri, _)) = self.whole().project_local_point_and_get_location(p, false);
        self.winding_normal(tri).unwrap_or(Vector::Z)
    }

    /// The unit normal of triangle `t` by its winding (outward for a closed
    /// mesh); `None` for an index out of range.
    pub(crate) fn winding_normal(&self, t: u32) -> Option<Vector> {
        self.triangles
            .get(t as usize)
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .filter(|n| *n != Vector::ZERO)
    }

    /// The first hit of the ray `origin + t dir`, `t >= 0`, as
    /// [`MeshObject::cast_ray`], with the unit normal of the triangle hit:
    /// the side its winding faces, which for a closed mesh is the outward
    /// side (out of the solid, whichever side the ray came from). `None` as
    /// for [`MeshObject::cast_ray`].
    pub fn cast_ray_normal(&self, origin: Vector, dir: Vector) -> Option<(f64, Vector)> {
        if !(origin.is_finite() && dir.is_finite()) || dir == Vector::ZERO {
            return None;
        }
        let hit =
            self.whole()
                .cast_local_ray_and_get_normal(&Ray::new(origin, dir), f64::MAX, false)?;
        let normal = self
            .winding_normal(hit.subshape)
            .unwrap_or_else(|| hit.normal.normalize_or_zero());
        Some((hit.time_of_impact, normal))
    }

    /// The mesh as OBJ text: a comment line, one `v x y z` line per vertex
    /// (each coordinate written with the fewest digits that read back to the
    /// same `f64`), in the order the triangles first use them, and one
    /// `f a b c` line per triangle (1-based), in the order of
    /// [`MeshObject::triangles`].
    ///
    /// Loading it with [`MeshObject::from_obj`] at the default settings
    /// gives the same triangles with the same corners (for a mesh whose
    /// vertices are farther apart than the weld distance), numbered in that
    /// first-use order, which is how `from_obj` numbers a file's vertices;
    /// for a mesh already in that order ([`MeshObject::lathe`]'s) the
    /// vertex and triangle lists come back equal.
    pub fn to_obj(&self) -> String {
        use std::fmt::Write;
        let (vertices, triangles) = first_use_order(&self.vertices, &self.triangles);
        let mut s = format!(
            "# prefgrasp mesh: {} vertices, {} triangles (m)\n",
            vertices.len(),
            triangles.len()
        );
        for v in &vertices {
            // Writing to a String cannot fail.
            let _ = writeln!(s, "v {:?} {:?} {:?}", v.x, v.y, v.z);
        }
        for [a, b, c] in &triangles {
            let _ = writeln!(s, "f {} {} {}", a + 1, b + 1, c + 1);
        }
        s
    }
}

/// The vertices renumbered in the order the triangles first use them
/// (dropping unused ones), and the triangles with the new numbers.
pub(crate) fn first_use_order(
    vertices: &[Vector],
    triangles: &[[u32; 3]],
) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let mut new = vec![u32::MAX; vertices.len()];
    let mut out = Vec::with_capacity(vertices.len());
    let triangles = triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                let slot = &mut new[i as usize];
                if *slot == u32::MAX {
                    // No more vertices than the u32 indices address.
                    *slot = out.len() as u32;
                    out.push(vertices[i as usize]);
                }
                *slot
            })
        })
        .collect();
    (out, triangles)
}

/// The bounding box of the points, its centre and the radius of the
/// sphere about that centre containing them.
fn bounds(points: impl Iterator<Item = Vector> + Clone) -> (Vector, Vector, Vector, f64) {
    let mut lo = Vector::splat(f64::INFINITY);
    let mut hi = Vector::splat(f64::NEG_INFINITY);
    for v in points.clone() {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let centre = 0.5 * (lo + hi);
    let radius = points.map(|v| (v - centre).length()).fold(0.0, f64::max);
    (lo, hi, centre, radius)
}

/// The connected components of the triangles (through shared vertices),
/// as lists of triangle indices, in the order of their first triangle.
fn components(vertex_count: usize, triangles: &[[u32; 3]]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..vertex_count).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in triangles {
        let a = root(&mut parent, t[0] as usize);
        for &j in &t[1..] {
            let b = root(&mut parent, j as usize);
            if a != b {
                parent[b] = a;
            }
        }
    }
    let mut index: HashMap<usize, usize> = HashMap::new();
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (k, t) in triangles.iter().enumerate() {
        let r = root(&mut parent, t[0] as usize);
        let c = *index.entry(r).or_insert_with(|| {
            out.push(Vec::new());
            out.len() - 1
        });
        out[c].push(k);
    }
    out
}

#[cfg(feature = "mesh-files")]
fn too_many(format: &'static str) -> GeometryError {
    GeometryError::MeshParse {
        format,
        message: "more vertices than 32-bit indices can address".into(),
    }
}

#[cfg(feature = "mesh-files")]
/// Finds the first `v` line of an OBJ text with a NaN or infinite
/// coordinate (tobj parses them as numbers), to name its vertex and line.
fn check_obj_vertices(text: &str) -> Result<()> {
    let mut vertex = 0;
    for (l, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        let mut value = [0.0_f64; 3];
        for (slot, word) in value.iter_mut().zip(words) {
            // Unparsable words are left to tobj's own error.
            *slot = word.parse().unwrap_or(0.0);
        }
        if !value.iter().all(|c| c.is_finite()) {
            return Err(GeometryError::NonFiniteVertex {
                vertex,
                line: Some(l + 1),
                value,
            });
        }
        vertex += 1;
    }
    Ok(())
}

/// Welds vertices closer than `weld` (none when `weld` is 0), keeps only
/// the vertices a triangle uses and drops zero-area triangles. Returns the
/// vertices, the triangles and how many triangles were dropped.
fn weld_and_clean(
    vertices: &[Vector],
    triangles: &[[u32; 3]],
    weld: f64,
) -> (Vec<Vector>, Vec<[u32; 3]>, usize) {
    let mut used = vec![false; vertices.len()];
    for t in triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    // `remap[i]`: the new index of old vertex `i`.
    let mut remap = vec![0u32; vertices.len()];
    let mut kept: Vec<Vector> = Vec::new();
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let cell = |v: Vector| (v / weld).floor().to_array().map(|c| c as i64);
    for (i, v) in vertices.iter().enumerate() {
        if !used[i] {
            continue;
        }
        let mut found = None;
        if weld > 0.0 {
            let [x, y, z] = cell(*v);
            'search: for dx in -1..=1i64 {
                for dy in -1..=1i64 {
                    for dz in -1..=1i64 {
                        let key = [
                            x.saturating_add(dx),
                            y.saturating_add(dy),
                            z.saturating_add(dz),
                        ];
                        let near = grid.get(&key).and_then(|ids| {
                            ids.iter()
                                .find(|&&j| (kept[j as usize] - *v).length() < weld)
                        });
                        if let Some(&j) = near {
                            found = Some(j);
                            break 'search;
                        }
                    }
                }
            }
        }
        remap[i] = match found {
            Some(j) => j,
            None => {
                // At most `vertices.len()` entries, which the caller's u32
                // indices already address.
                let j = kept.len() as u32;
                kept.push(*v);
                if weld > 0.0 {
                    grid.entry(cell(*v)).or_default().push(j);
                }
                j
            }
        };
    }
    let mut out = Vec::with_capacity(triangles.len());
    for t in triangles {
        let t = t.map(|i| remap[i as usize]);
        let [a, b, c] = t.map(|i| kept[i as usize]);
        let (e1, e2) = (b - a, c - a);
        if e1.cross(e2).length() > f64::EPSILON * e1.length() * e2.length() {
            out.push(t);
        }
    }
    let dropped = triangles.len() - out.len();
    // Vertices only dropped triangles used are unused now: drop them too.
    let mut used = vec![false; kept.len()];
    for t in &out {
        for &i in t {
            used[i as usize] = true;
        }
    }
    if used.iter().all(|&u| u) {
        return (kept, out, dropped);
    }
    let mut renumber = vec![0u32; kept.len()];
    let mut compact = Vec::new();
    for (i, v) in kept.iter().enumerate() {
        if used[i] {
            renumber[i] = compact.len() as u32;
            compact.push(*v);
        }
    }
    for t in &mut out {
        *t = t.map(|i| renumber[i as usize]);
    }
    (compact, out, dropped)
}

/// Every undirected edge shared by exactly two triangles, traversed in
/// opposite directions.
fn is_closed<'a>(triangles: impl Iterator<Item = &'a [u32; 3]>) -> bool {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for [a, b, c] in triangles {
        for e in [(*a, *b), (*b, *c), (*c, *a)] {
            *directed.entry(e).or_insert(0) += 1;
        }
    }
    directed
        .iter()
        .all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}
