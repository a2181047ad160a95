//! A 3-D scene file of posed hands and the cup: glTF 2.0 binary (`.glb`).
//!
//! # What the file holds
//!
//! - One root node, `prefgrasp`, that turns the object frame (z up) into
//!   glTF's y-up convention (a -90° rotation about x); lengths stay in
//!   metres.
//! - Under it, one node per hand, named as the caller says (e.g. the
//!   strategy: `mimic`), at the identity; under that, **one node per link
//!   of the hand, named after the link** (the URDF link name) and placed at
//!   the link's pose in the object frame. A link with collision shapes
//!   carries a mesh: its primitives tessellated in the link frame (boxes
//!   exactly, cylinders, capsules and spheres with
//!   [`ExportSettings::segments`] facets around and
//!   [`ExportSettings::rings`] rings from pole to pole). Meshes are not
//!   loaded: links whose collisions are meshes are exported as the capsules
//!   that stand in for them ([`prefgrasp_geometry::shapes`]).
//! - A node `cup` with the cup tessellated: the body as a surface of
//!   revolution of its cross-section (outer side, rim, inner side, floor,
//!   bottom) and the handle's three bars as capsules.
//! - One material per hand (per strategy) and one for the cup:
//!   metallic-roughness with a base colour.
//!
//! Every mesh has positions, unit normals and `u32` triangle indices
//! (counter-clockwise seen from outside), one binary buffer, and exact
//! position bounds; the Khronos glTF validator reports no error on it
//! (checked by `.ci/run`).

use std::path::Path;

use parry3d_f64::math::{Pose, Rotation, Vector};
use prefgrasp_kinematics::Hand;
use prefgrasp_kinematics::model::LinkPoses;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::error::{Result, VizError};
use crate::picture::Rgb;
use prefgrasp_geometry::CupGeometry;
use prefgrasp_geometry::HandShapes;
use prefgrasp_geometry::MeshObject;
use prefgrasp_geometry::ObjectRef;
use prefgrasp_geometry::Primitive;
use prefgrasp_geometry::check_pose;

/// Tessellation settings of the export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportSettings {
    /// Facets around round shapes (at least 3).
    pub segments: usize,
    /// Rings from pole to pole of spheres and capsules (even, at least 2).
    pub rings: usize,
}

impl Default for ExportSettings {
    /// 32 facets around, 16 rings.
    fn default() -> Self {
        Self {
            segments: 32,
            rings: 16,
        }
    }
}

impl ExportSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] (`export.segments`, `export.rings`).
    pub fn validate(&self) -> Result<()> {
        if !(3..=1024).contains(&self.segments) {
            return Err(VizError::InvalidSetting {
                field: "export.segments",
                reason: format!("{} must be in 3..=1024", self.segments),
            });
        }
        if !(2..=1024).contains(&self.rings) || !self.rings.is_multiple_of(2) {
            return Err(VizError::InvalidSetting {
                field: "export.rings",
                reason: format!("{} must be even and in 2..=1024", self.rings),
            });
        }
        Ok(())
    }
}

/// A material of the scene file (glTF metallic-roughness).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportMaterial {
    /// The material's name.
    pub name: String,
    /// Base colour, linear RGBA in `[0, 1]`.
    pub base_colour: [f32; 4],
    /// Metalness in `[0, 1]`.
    pub metallic: f32,
    /// Roughness in `[0, 1]`.
    pub roughness: f32,
}

impl ExportMaterial {
    /// A dielectric material of an sRGB colour (converted to linear), 0.6
    /// roughness.
    pub fn from_rgb(name: impl Into<String>, colour: Rgb) -> Self {
        let lin = |c: u8| {
            let c = c as f32 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        Self {
            name: name.into(),
            base_colour: [lin(colour.0[0]), lin(colour.0[1]), lin(colour.0[2]), 1.0],
            metallic: 0.0,
            roughness: 0.6,
        }
    }

    fn validate(&self) -> Result<()> {
        let ok = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        if !(self.base_colour.iter().all(|&c| ok(c)) && ok(self.metallic) && ok(self.roughness)) {
            return Err(VizError::InvalidSetting {
                field: "export.material",
                reason: format!(
                    "material `{}`: colour, metallic and roughness must be in [0, 1]",
                    self.name
                ),
            });
        }
        Ok(())
    }
}

/// A triangle mesh: positions, unit normals, counter-clockwise triangles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vector>,
    /// Unit vertex normals.
    pub normals: Vec<Vector>,
    /// Triangles (indices into the vertices).
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Appends a grid of rows of `(position, normal)`: quads between
    /// consecutive rows, each split into two triangles; triangles of zero
    /// area (at poles and axis points) are left out and the others wound
    /// counter-clockwise around the vertices' normals.
    fn grid(&mut self, rows: &[Vec<(Vector, Vector)>]) {
        let base = self.positions.len() as u32;
        let cols = rows.first().map_or(0, Vec::len);
        for row in rows {
            for &(p, n) in row {
                self.positions.push(p);
                self.normals.push(n);
            }
        }
        let at = |r: usize, c: usize| base + (r * cols + c) as u32;
        for r in 0..rows.len().saturating_sub(1) {
            for c in 0..cols.saturating_sub(1) {
                let q = [at(r, c), at(r + 1, c), at(r + 1, c + 1), at(r, c + 1)];
                self.triangle([q[0], q[1], q[2]]);
                self.triangle([q[0], q[2], q[3]]);
            }
        }
    }

    fn triangle(&mut self, mut t: [u32; 3]) {
        let p = t.map(|i| self.positions[i as usize]);
        let g = (p[1] - p[0]).cross(p[2] - p[0]);
        let scale = (p[1] - p[0])
            .length_squared()
            .max((p[2] - p[0]).length_squared());
        if g.length_squared() <= 1e-18 * scale * scale || scale == 0.0 {
            return;
        }
        let n: Vector = t.iter().map(|&i| self.normals[i as usize]).sum();
        if g.dot(n) < 0.0 {
            t.swap(1, 2);
        }
        self.triangles.push(t);
    }

    /// Appends another mesh moved by `pose`.
    pub fn append(&mut self, other: &TriangleMesh, pose: &Pose) {
        let base = self.positions.len() as u32;
        self.positions
            .extend(other.positions.iter().map(|p| pose.transform_point(*p)));
        self.normals.extend(
            other
                .normals
                .iter()
                .map(|n| (pose.rotation * *n).normalize()),
        );
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
    }

    /// The tessellation of a primitive in its own frame.
    pub fn primitive(p: &Primitive, settings: &ExportSettings) -> Self {
        let mut m = Self::default();
        let seg = settings.segments;
        let around = |k: usize| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / seg as f64;
            (a.cos(), a.sin())
        };
        match *p {
            Primitive::Box { half_extents: h } => {
                for axis in 0..3 {
                    for sign in [-1.0, 1.0] {
                        let mut n = Vector::ZERO;
                        n[axis] = sign;
                        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                        let corner = |a: f64, b: f64| {
                            let mut q = n * h[axis];
                            q[u] = a * h[u];
                            q[v] = b * h[v];
                            (q, n)
                        };
                        m.grid(&[
                            vec![corner(-1.0, -1.0), corner(1.0, -1.0)],
                            vec![corner(-1.0, 1.0), corner(1.0, 1.0)],
                        ]);
                    }
                }
            }
            Primitive::Cylinder {
                radius,
                half_length,
            } => {
                let ring = |z: f64| -> Vec<(Vector, Vector)> {
                    (0..=seg)
                        .map(|k| {
                            let (c, s) = around(k);
                            (
                                Vector::new(radius * c, radius * s, z),
                                Vector::new(c, s, 0.0),
                            )
                        })
                        .collect()
                };
                m.grid(&[ring(-half_length), ring(half_length)]);
                for sign in [-1.0, 1.0] {
                    let n = Vector::Z * sign;
                    let z = sign * half_length;
                    let rim: Vec<(Vector, Vector)> = (0..=seg)
                        .map(|k| {
                            let (c, s) = around(k);
                            (Vector::new(radius * c, radius * s, z), n)
                        })
                        .collect();
                    let centre = vec![(Vector::new(0.0, 0.0, z), n); seg + 1];
                    m.grid(&[centre, rim]);
                }
            }
            Primitive::Sphere { radius } => {
                m.rounded(radius, 0.0, settings);
            }
            Primitive::Capsule {
                radius,
                half_length,
            } => {
                m.rounded(radius, half_length, settings);
            }
        }
        m
    }

    /// A capsule along z (a sphere for `half_length` 0).
    fn rounded(&mut self, radius: f64, half_length: f64, settings: &ExportSettings) {
        let (seg, rings) = (settings.segments, settings.rings);
        let mut rows = Vec::with_capacity(rings + 2);
        let row = |polar: f64, offset: f64| {
            let (sp, cp) = polar.sin_cos();
            (0..=seg)
                .map(|k| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / seg as f64;
                    let n = Vector::new(sp * a.cos(), sp * a.sin(), cp);
                    (n * radius + Vector::Z * offset, n)
                })
                .collect::<Vec<_>>()
        };
        let half = rings / 2;
        for k in 0..=half {
            rows.push(row(
                std::f64::consts::PI * k as f64 / rings as f64,
                half_length,
            ));
        }
        for k in half..=rings {
            if k == half && half_length == 0.0 {
                continue;
            }
            rows.push(row(
                std::f64::consts::PI * k as f64 / rings as f64,
                -half_length,
            ));
        }
        self.grid(&rows);
    }

    /// The tessellation of the cup (object frame).
    /// A mesh object as it is: its triangles, each with its own three
    /// vertices and the face normal (flat shading, sharp edges kept).
    pub fn mesh(mesh: &MeshObject) -> Self {
        let v = mesh.vertices();
        let mut m = Self::default();
        for t in mesh.triangles() {
            let [a, b, c] = t.map(|i| v[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let base = m.positions.len() as u32;
            m.positions.extend([a, b, c]);
            m.normals.extend([n; 3]);
            m.triangles.push([base, base + 1, base + 2]);
        }
        m
    }

    /// The cup, tessellated with [`ExportSettings::segments`].
    pub fn cup(cup: &CupGeometry, settings: &ExportSettings) -> Self {
        let s = &cup.solid;
        let seg = settings.segments.max(8) * 2;
        let mut m = Self::default();
        let (r, ri, h, f) = (s.radius, s.inner_radius, s.height, s.floor);
        // the cross-section's edges in (r, z) with their outward normals
        let section: [([f64; 2], [f64; 2], [f64; 2]); 5] = [
            ([r, 0.0], [r, h], [1.0, 0.0]),
            ([r, h], [ri, h], [0.0, 1.0]),
            ([ri, h], [ri, f], [-1.0, 0.0]),
            ([ri, f], [0.0, f], [0.0, 1.0]),
            ([0.0, 0.0], [r, 0.0], [0.0, -1.0]),
        ];
        let az0 = cup.cup.handle_azimuth;
        for (a, b, n) in section {
            let ring = |q: [f64; 2]| -> Vec<(Vector, Vector)> {
                (0..=seg)
                    .map(|k| {
                        let az = az0 + 2.0 * std::f64::consts::PI * k as f64 / seg as f64;
                        let e = Vector::new(az.cos(), az.sin(), 0.0);
                        (e * q[0] + Vector::Z * q[1], e * n[0] + Vector::Z * n[1])
                    })
                    .collect()
            };
            m.grid(&[ring(a), ring(b)]);
        }
        for (a, b) in s.handle {
            let axis = b - a;
            let len = axis.length();
            let rot = if len > 0.0 {
                Rotation::from_rotation_arc(Vector::Z, axis / len)
            } else {
                Rotation::IDENTITY
            };
            let bar = Self::primitive(
                &Primitive::Capsule {
                    radius: s.handle_radius,
                    half_length: 0.5 * len,
                },
                settings,
            );
            m.append(&bar, &Pose::from_parts(0.5 * (a + b), rot));
        }
        m
    }
}

struct MeshEntry {
    name: String,
    mesh: TriangleMesh,
    material: usize,
}

struct NodeEntry {
    name: String,
    pose: Option<Pose>,
    mesh: Option<usize>,
    children: Vec<usize>,
}

/// A scene file under construction: add hands and the cup, then write it.
pub struct SceneExport {
    settings: ExportSettings,
    materials: Vec<ExportMaterial>,
    meshes: Vec<MeshEntry>,
    nodes: Vec<NodeEntry>,
    roots: Vec<usize>,
}

impl std::fmt::Debug for SceneExport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneExport")
            .field("settings", &self.settings)
            .field("materials", &self.materials.len())
            .field("meshes", &self.meshes.len())
            .field("nodes", &self.nodes.len())
            .finish()
    }
}

/// The name of the root node of every exported scene.
pub const ROOT_NODE: &str = "prefgrasp";

impl SceneExport {
    /// An empty scene with the given tessellation.
    ///
    /// # Errors
    /// As [`ExportSettings::validate`].
    pub fn new(settings: ExportSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            settings,
            materials: Vec::new(),
            meshes: Vec::new(),
            nodes: Vec::new(),
            roots: Vec::new(),
        })
    }

    fn material(&mut self, m: ExportMaterial) -> Result<usize> {
        m.validate()?;
        if let Some(i) = self.materials.iter().position(|x| *x == m) {
            return Ok(i);
        }
        self.materials.push(m);
        Ok(self.materials.len() - 1)
    }

    /// Adds a hand posed by `poses` (object frame) as a node `name` with
    /// one child node per link, named after the link, carrying the link's
    /// shapes in `material`.
    ///
    /// # Errors
    /// [`VizError::LinkPoseCount`] when `poses` has not one pose per
    /// link of `hand`; [`VizError::InvalidPose`] (`link`) for a NaN,
    /// infinite or non-unit link pose; [`VizError::NoShapes`] when
    /// `shapes` belong to another hand; [`VizError::InvalidSetting`]
    /// for a material outside `[0, 1]`. Nothing is added then.
    pub fn add_hand(
        &mut self,
        name: &str,
        hand: &Hand,
        shapes: &HandShapes,
        poses: &LinkPoses,
        material: ExportMaterial,
    ) -> Result<&mut Self> {
        let links = hand.model.links();
        if poses.poses.len() != links.len() {
            return Err(VizError::LinkPoseCount {
                expected: links.len(),
                got: poses.poses.len(),
            });
        }
        for p in &poses.poses {
            check_pose("link", p)?;
        }
        if shapes.shapes.iter().any(|s| s.link >= links.len()) {
            return Err(VizError::NoShapes {
                hand: format!("{} (the shapes belong to another hand)", hand.name()),
            });
        }
        let mat = self.material(material)?;
        let mut children = Vec::with_capacity(links.len());
        for (i, link) in links.iter().enumerate() {
            let mut mesh = TriangleMesh::default();
            for s in shapes.shapes.iter().filter(|s| s.link == i) {
                mesh.append(
                    &TriangleMesh::primitive(&s.primitive, &self.settings),
                    &s.origin,
                );
            }
            let mesh = if mesh.triangles.is_empty() {
                None
            } else {
                self.meshes.push(MeshEntry {
                    name: format!("{name}/{}", link.name),
                    mesh,
                    material: mat,
                });
                Some(self.meshes.len() - 1)
            };
            self.nodes.push(NodeEntry {
                name: link.name.clone(),
                pose: Some(poses.poses[i]),
                mesh,
                children: Vec::new(),
            });
            children.push(self.nodes.len() - 1);
        }
        self.nodes.push(NodeEntry {
            name: name.to_owned(),
            pose: None,
            mesh: None,
            children,
        });
        self.roots.push(self.nodes.len() - 1);
        Ok(self)
    }

    /// Adds the cup as a node `cup` at the object-frame origin.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] for a material outside `[0, 1]`.
    pub fn add_cup(&mut self, cup: &CupGeometry, material: ExportMaterial) -> Result<&mut Self> {
        let mat = self.material(material)?;
        self.meshes.push(MeshEntry {
            name: "cup".into(),
            mesh: TriangleMesh::cup(cup, &self.settings),
            material: mat,
        });
        self.nodes.push(NodeEntry {
            name: "cup".into(),
            pose: None,
            mesh: Some(self.meshes.len() - 1),
            children: Vec::new(),
        });
        self.roots.push(self.nodes.len() - 1);
        Ok(self)
    }

    /// Adds the object at the origin, named `cup` or `object`
    /// ([`SceneExport::add_cup`] for the cup, [`TriangleMesh::mesh`] for a
    /// mesh).
    ///
    /// # Errors
    /// As [`SceneExport::add_cup`].
    pub fn add_object<'a>(
        &mut self,
        object: impl Into<ObjectRef<'a>>,
        material: ExportMaterial,
    ) -> Result<&mut Self> {
        let m = match object.into() {
            ObjectRef::Cup(c) => return self.add_cup(c, material),
            ObjectRef::Mesh(m) => m,
        };
        let mat = self.material(material)?;
        self.meshes.push(MeshEntry {
            name: "object".into(),
            mesh: TriangleMesh::mesh(m.mesh()),
            material: mat,
        });
        self.nodes.push(NodeEntry {
            name: "object".into(),
            pose: None,
            mesh: Some(self.meshes.len() - 1),
            children: Vec::new(),
        });
        self.roots.push(self.nodes.len() - 1);
        Ok(self)
    }

    /// The number of nodes the file will have (the root included).
    pub fn node_count(&self) -> usize {
        self.nodes.len() + 1
    }

    /// The scene as a glTF 2.0 binary (`.glb`).
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] (`export`) for an empty scene or
    /// one whose buffer would exceed 4 GiB.
    pub fn to_glb(&self) -> Result<Vec<u8>> {
        if self.roots.is_empty() {
            return Err(VizError::InvalidSetting {
                field: "export",
                reason: "the scene is empty: add a hand or the cup".into(),
            });
        }
        let mut bin: Vec<u8> = Vec::new();
        let mut views: Vec<Value> = Vec::new();
        let mut accessors: Vec<Value> = Vec::new();
        let mut meshes: Vec<Value> = Vec::new();
        for m in &self.meshes {
            let mesh = &m.mesh;
            let mut view = |bytes: &[u8], target: u32| {
                let offset = bin.len();
                bin.extend_from_slice(bytes);
                views.push(json!({
                    "buffer": 0,
                    "byteOffset": offset,
                    "byteLength": bytes.len(),
                    "target": target,
                }));
                views.len() - 1
            };
            let pos: Vec<[f32; 3]> = mesh
                .positions
                .iter()
                .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect();
            let nor: Vec<[f32; 3]> = mesh
                .normals
                .iter()
                .map(|n| {
                    let n = n.normalize();
                    [n.x as f32, n.y as f32, n.z as f32]
                })
                .collect();
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for p in &pos {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let f32_bytes = |v: &[[f32; 3]]| -> Vec<u8> {
                v.iter()
                    .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
                    .collect()
            };
            let pv = view(&f32_bytes(&pos), 34962);
            let nv = view(&f32_bytes(&nor), 34962);
            let idx: Vec<u8> = mesh
                .triangles
                .iter()
                .flat_map(|t| t.iter().flat_map(|i| i.to_le_bytes()))
                .collect();
            let iv = view(&idx, 34963);
            let n = pos.len();
            accessors.push(json!({
                "bufferView": pv, "componentType": 5126, "count": n, "type": "VEC3",
                "min": lo, "max": hi,
            }));
            accessors.push(json!({
                "bufferView": nv, "componentType": 5126, "count": n, "type": "VEC3",
            }));
            accessors.push(json!({
                "bufferView": iv, "componentType": 5125,
                "count": mesh.triangles.len() * 3, "type": "SCALAR",
            }));
            let a = accessors.len();
            meshes.push(json!({
                "name": m.name,
                "primitives": [{
                    "attributes": {"POSITION": a - 3, "NORMAL": a - 2},
                    "indices": a - 1,
                    "material": m.material,
                    "mode": 4,
                }],
            }));
        }
        if bin.len() > u32::MAX as usize - 1024 {
            return Err(VizError::InvalidSetting {
                field: "export",
                reason: format!("{} bytes of geometry exceed a .glb's 4 GiB", bin.len()),
            });
        }
        let mut nodes: Vec<Value> = self
            .nodes
            .iter()
            .map(|n| {
                let mut v = json!({ "name": n.name });
                if let Some(p) = n.pose {
                    let t = p.translation;
                    let q = p.rotation.normalize();
                    v["translation"] = json!([t.x as f32, t.y as f32, t.z as f32]);
                    let qf = [q.x as f32, q.y as f32, q.z as f32, q.w as f32];
                    let len = qf.iter().map(|c| c * c).sum::<f32>().sqrt();
                    v["rotation"] = json!(qf.map(|c| c / len));
                }
                if let Some(m) = n.mesh {
                    v["mesh"] = json!(m);
                }
                if !n.children.is_empty() {
                    v["children"] = json!(n.children);
                }
                v
            })
            .collect();
        let h = std::f32::consts::FRAC_1_SQRT_2;
        nodes.push(json!({
            "name": ROOT_NODE,
            "rotation": [-h, 0.0, 0.0, h],
            "children": self.roots,
        }));
        let root = nodes.len() - 1;
        let materials: Vec<Value> = self
            .materials
            .iter()
            .map(|m| {
                json!({
                    "name": m.name,
                    "pbrMetallicRoughness": {
                        "baseColorFactor": m.base_colour,
                        "metallicFactor": m.metallic,
                        "roughnessFactor": m.roughness,
                    },
                })
            })
            .collect();
        let doc = json!({
            "asset": {"version": "2.0", "generator": concat!("prefgrasp-geometry ", env!("CARGO_PKG_VERSION"))},
            "scene": 0,
            "scenes": [{"name": "grasps", "nodes": [root]}],
            "nodes": nodes,
            "meshes": meshes,
            "materials": materials,
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{"byteLength": bin.len()}],
        });
        let mut text = serde_json::to_vec(&doc).map_err(|e| VizError::InvalidSetting {
            field: "export",
            reason: format!("JSON: {e}"),
        })?;
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let bin_len = bin.len();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + text.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&text);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        debug_assert!(bin_len <= bin.len());
        Ok(out)
    }

    /// Writes the scene to `path` as a `.glb`.
    ///
    /// # Errors
    /// As [`SceneExport::to_glb`]; [`VizError::Io`] naming the path
    /// when the file cannot be written.
    pub fn write_glb(&self, path: impl AsRef<Path>) -> Result<()> {
        let bytes = self.to_glb()?;
        std::fs::write(path.as_ref(), bytes).map_err(|e| VizError::Io {
            path: path.as_ref().display().to_string(),
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn closed_and_outward(m: &TriangleMesh, centre: Vector) {
        assert!(!m.triangles.is_empty());
        for t in &m.triangles {
            let p = t.map(|i| m.positions[i as usize]);
            let g = (p[1] - p[0]).cross(p[2] - p[0]);
            let mid = (p[0] + p[1] + p[2]) / 3.0;
            assert!(g.dot(mid - centre) > 0.0, "inward triangle {t:?}");
        }
        for n in &m.normals {
            assert!((n.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn primitives_tessellate_outward_on_their_surface() {
        let s = ExportSettings::default();
        for p in [
            Primitive::Sphere { radius: 0.02 },
            Primitive::Capsule {
                radius: 0.01,
                half_length: 0.03,
            },
            Primitive::Cylinder {
                radius: 0.01,
                half_length: 0.02,
            },
            Primitive::Box {
                half_extents: Vector::new(0.01, 0.02, 0.03),
            },
        ] {
            let m = TriangleMesh::primitive(&p, &s);
            closed_and_outward(&m, Vector::ZERO);
            for v in &m.positions {
                assert!(p.signed_distance_local(*v).abs() < 1e-12, "{p:?}: {v:?}");
            }
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let e = SceneExport::new(ExportSettings {
            segments: 2,
            rings: 4,
        })
        .expect_err("segments");
        assert!(e.to_string().contains("export.segments"), "{e}");
        let e = SceneExport::new(ExportSettings {
            segments: 8,
            rings: 5,
        })
        .expect_err("rings");
        assert!(e.to_string().contains("export.rings"), "{e}");
        let empty = SceneExport::new(ExportSettings::default()).expect("scene");
        assert!(empty.to_glb().is_err());
    }
}
