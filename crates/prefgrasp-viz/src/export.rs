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
//!   carries a mesh: its primitives tessellated in the link frame by
//!   [`Primitive::to_mesh`] (boxes exactly; cylinders, capsules and
//!   spheres with [`ExportSettings::segments`] facets around). Meshes are
//!   not loaded: links whose collisions are meshes are exported as the
//!   capsules that stand in for them ([`prefgrasp_geometry::shapes`]).
//! - A node `cup` with the cup tessellated by
//!   [`CupSolid::to_mesh`](prefgrasp_geometry::CupSolid::to_mesh): the body
//!   as the surface of revolution of its cross-section and the handle's
//!   three bars as capsules.
//! - A node `object` for a mesh object, its triangles as they are.
//! - One material per hand (per strategy) and one for the cup:
//!   metallic-roughness with a base colour.
//!
//! Every mesh has positions, unit normals and `u32` triangle indices
//! (counter-clockwise seen from outside), one binary buffer, and exact
//! position bounds; the Khronos glTF validator reports no error on it
//! (checked by `.ci/run`). The hands' and the cup's normals are smooth
//! across edges whose triangles turn less than [`CREASE_DEGREES`] and
//! sharp at the others ([`TriangleMesh::smooth`]); a mesh object's are its
//! faces' ([`TriangleMesh::mesh`]).

use std::path::Path;

use gltf::binary::Glb;
use gltf::json;
use gltf::json::accessor::{ComponentType, GenericComponentType, Type};
use gltf::json::buffer::Target;
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::scene::UnitQuaternion;
use gltf::json::validation::Checked::Valid;
use parry3d_f64::math::{Pose, Vector};
use prefgrasp_kinematics::Hand;
use prefgrasp_kinematics::model::LinkPoses;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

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
    /// Facets around round shapes (at least 3); a capsule's or a sphere's
    /// quarter circles have `ceil(segments / 4)` steps
    /// ([`MeshObject::capsule`]).
    pub segments: usize,
}

impl Default for ExportSettings {
    /// 32 facets around (8 steps on a quarter circle).
    fn default() -> Self {
        Self { segments: 32 }
    }
}

impl ExportSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] (`export.segments`).
    pub fn validate(&self) -> Result<()> {
        if !(3..=1024).contains(&self.segments) {
            return Err(VizError::InvalidSetting {
                field: "export.segments",
                reason: format!("{} must be in 3..=1024", self.segments),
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
    /// The triangles of a closed mesh with a normal at each corner: the
    /// mean of the unit normals of the triangles around the corner's vertex
    /// that turn less than [`CREASE_DEGREES`] from the corner's own
    /// triangle, each weighted by its angle at the vertex (so that how a
    /// surface is cut into triangles does not tilt the normal: a
    /// cylinder's side normals are radial). Round surfaces come out smooth,
    /// box edges and the cup's rim sharp. Corners of one vertex with the
    /// same normal share one vertex of the result.
    pub fn smooth(mesh: &MeshObject) -> Self {
        let v = mesh.vertices();
        let faces: Vec<Vector> = mesh
            .triangles()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| v[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        // (triangle, its angle there) around each vertex
        let mut around: Vec<Vec<(usize, f64)>> = vec![Vec::new(); v.len()];
        for (f, t) in mesh.triangles().iter().enumerate() {
            for j in 0..3 {
                let p = v[t[j] as usize];
                let (a, b) = (
                    v[t[(j + 1) % 3] as usize] - p,
                    v[t[(j + 2) % 3] as usize] - p,
                );
                around[t[j] as usize].push((f, a.angle_between(b)));
            }
        }
        let crease = CREASE_DEGREES.to_radians().cos();
        let mut m = Self::default();
        let mut made: std::collections::HashMap<(u32, [u64; 3]), u32> =
            std::collections::HashMap::new();
        for (f, t) in mesh.triangles().iter().enumerate() {
            let own = faces[f];
            let corner = t.map(|i| {
                let n: Vector = around[i as usize]
                    .iter()
                    .filter(|&&(g, _)| faces[g].dot(own) >= crease)
                    .map(|&(g, angle)| faces[g] * angle)
                    .sum();
                let n = n.normalize_or(own);
                let key = (i, n.to_array().map(f64::to_bits));
                *made.entry(key).or_insert_with(|| {
                    m.positions.push(v[i as usize]);
                    m.normals.push(n);
                    (m.positions.len() - 1) as u32
                })
            });
            m.triangles.push(corner);
        }
        m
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

    /// A primitive in its own frame: [`Primitive::to_mesh`] with
    /// [`ExportSettings::segments`], shaded by [`TriangleMesh::smooth`].
    ///
    /// # Errors
    /// [`VizError::Geometry`] for a primitive [`Primitive::to_mesh`]
    /// rejects (a non-positive or non-finite size).
    pub fn primitive(p: &Primitive, settings: &ExportSettings) -> Result<Self> {
        Ok(Self::smooth(&p.to_mesh(settings.segments)?))
    }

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

    /// The cup (object frame): [`CupSolid::to_mesh`](prefgrasp_geometry::CupSolid::to_mesh) with
    /// [`ExportSettings::segments`], shaded by [`TriangleMesh::smooth`].
    ///
    /// # Errors
    /// [`VizError::Geometry`] from [`CupSolid::to_mesh`](prefgrasp_geometry::CupSolid::to_mesh) (none expected
    /// for valid settings).
    pub fn cup(cup: &CupGeometry, settings: &ExportSettings) -> Result<Self> {
        Ok(Self::smooth(&cup.solid.to_mesh(settings.segments)?))
    }
}

/// Edges whose two triangles turn more than this (degrees) are shaded
/// sharp by [`TriangleMesh::smooth`]: a 90° box edge or cup rim is, the
/// 11.25° steps of 32 facets are not.
pub const CREASE_DEGREES: f64 = 30.0;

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

/// The glTF index of an entry of the scene (fewer than `u32::MAX`
/// entries: [`SceneExport::to_glb`] checks the size first).
fn index<T>(i: &usize) -> json::Index<T> {
    json::Index::new(*i as u32)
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
    /// for a material outside `[0, 1]`; [`VizError::Geometry`] for a shape
    /// [`Primitive::to_mesh`] rejects. Nothing is added then.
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
        // every link's mesh first, so that nothing is added on an error
        let mut link_meshes = Vec::with_capacity(links.len());
        for i in 0..links.len() {
            let mut mesh = TriangleMesh::default();
            for s in shapes.shapes.iter().filter(|s| s.link == i) {
                mesh.append(
                    &TriangleMesh::primitive(&s.primitive, &self.settings)?,
                    &s.origin,
                );
            }
            link_meshes.push(mesh);
        }
        let mat = self.material(material)?;
        let mut children = Vec::with_capacity(links.len());
        for ((i, link), mesh) in links.iter().enumerate().zip(link_meshes) {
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
    /// [`VizError::InvalidSetting`] for a material outside `[0, 1]`;
    /// [`VizError::Geometry`] from [`CupSolid::to_mesh`](prefgrasp_geometry::CupSolid::to_mesh).
    pub fn add_cup(&mut self, cup: &CupGeometry, material: ExportMaterial) -> Result<&mut Self> {
        let mesh = TriangleMesh::cup(cup, &self.settings)?;
        let mat = self.material(material)?;
        self.meshes.push(MeshEntry {
            name: "cup".into(),
            mesh,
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

    /// The scene as a glTF 2.0 binary (`.glb`): the document built from
    /// `gltf-json`'s typed structures, framed by `gltf`'s [`Glb`].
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
        let too_big = |bytes: usize| VizError::InvalidSetting {
            field: "export",
            reason: format!("{bytes} bytes of geometry exceed a .glb's 4 GiB"),
        };
        // The buffer's size first: every index below fits in a u32 then
        // (`Root::push` would panic past u32::MAX entries).
        let bytes: usize = self
            .meshes
            .iter()
            .map(|m| 2 * 12 * m.mesh.positions.len() + 12 * m.mesh.triangles.len())
            .sum();
        if bytes > u32::MAX as usize - 1024 {
            return Err(too_big(bytes));
        }
        let mut root = json::Root {
            asset: json::Asset {
                generator: Some(concat!("prefgrasp-geometry ", env!("CARGO_PKG_VERSION")).into()),
                ..Default::default()
            },
            ..Default::default()
        };
        let buffer = json::Index::new(0);
        let mut bin: Vec<u8> = Vec::with_capacity(bytes);
        for material in &self.materials {
            root.push(json::Material {
                name: Some(material.name.clone()),
                pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                    base_color_factor: json::material::PbrBaseColorFactor(material.base_colour),
                    metallic_factor: json::material::StrengthFactor(material.metallic),
                    roughness_factor: json::material::StrengthFactor(material.roughness),
                    ..Default::default()
                },
                ..Default::default()
            });
        }
        for m in &self.meshes {
            let mesh = &m.mesh;
            let mut view = |root: &mut json::Root, data: &[u8], target: Target| {
                let offset = bin.len();
                bin.extend_from_slice(data);
                root.push(json::buffer::View {
                    buffer,
                    byte_length: data.len().into(),
                    byte_offset: Some(offset.into()),
                    byte_stride: None,
                    name: None,
                    target: Some(Valid(target)),
                    extensions: None,
                    extras: Default::default(),
                })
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
            let idx: Vec<u8> = mesh
                .triangles
                .iter()
                .flat_map(|t| t.iter().flat_map(|i| i.to_le_bytes()))
                .collect();
            let pv = view(&mut root, &f32_bytes(&pos), Target::ArrayBuffer);
            let nv = view(&mut root, &f32_bytes(&nor), Target::ArrayBuffer);
            let iv = view(&mut root, &idx, Target::ElementArrayBuffer);
            let accessor = |view, count: usize, kind, component, bounds: Option<_>| {
                let (min, max) = match bounds {
                    Some((lo, hi)) => (Some(json::Value::from(lo)), Some(json::Value::from(hi))),
                    None => (None, None),
                };
                json::Accessor {
                    buffer_view: Some(view),
                    byte_offset: None,
                    count: count.into(),
                    component_type: Valid(GenericComponentType(component)),
                    extensions: None,
                    extras: Default::default(),
                    type_: Valid(kind),
                    min,
                    max,
                    name: None,
                    normalized: false,
                    sparse: None,
                }
            };
            let n = pos.len();
            let positions = root.push(accessor(
                pv,
                n,
                Type::Vec3,
                ComponentType::F32,
                Some((lo.to_vec(), hi.to_vec())),
            ));
            let normals = root.push(accessor(nv, n, Type::Vec3, ComponentType::F32, None));
            let indices = root.push(accessor(
                iv,
                mesh.triangles.len() * 3,
                Type::Scalar,
                ComponentType::U32,
                None,
            ));
            root.push(json::Mesh {
                extensions: None,
                extras: Default::default(),
                name: Some(m.name.clone()),
                primitives: vec![json::mesh::Primitive {
                    attributes: [
                        (Valid(Semantic::Positions), positions),
                        (Valid(Semantic::Normals), normals),
                    ]
                    .into(),
                    extensions: None,
                    extras: Default::default(),
                    indices: Some(indices),
                    material: Some(index(&m.material)),
                    mode: Valid(Mode::Triangles),
                    targets: None,
                }],
                weights: None,
            });
        }
        for n in &self.nodes {
            let mut node = json::Node {
                name: Some(n.name.clone()),
                mesh: n.mesh.as_ref().map(index),
                children: (!n.children.is_empty()).then(|| n.children.iter().map(index).collect()),
                ..Default::default()
            };
            if let Some(p) = n.pose {
                let t = p.translation;
                let q = p.rotation.normalize();
                node.translation = Some([t.x as f32, t.y as f32, t.z as f32]);
                let qf = [q.x as f32, q.y as f32, q.z as f32, q.w as f32];
                let len = qf.iter().map(|c| c * c).sum::<f32>().sqrt();
                node.rotation = Some(UnitQuaternion(qf.map(|c| c / len)));
            }
            root.push(node);
        }
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let top = root.push(json::Node {
            name: Some(ROOT_NODE.into()),
            rotation: Some(UnitQuaternion([-h, 0.0, 0.0, h])),
            children: Some(self.roots.iter().map(index).collect()),
            ..Default::default()
        });
        let scene = root.push(json::Scene {
            extensions: None,
            extras: Default::default(),
            name: Some("grasps".into()),
            nodes: vec![top],
        });
        root.scene = Some(scene);
        root.push(json::Buffer {
            byte_length: bin.len().into(),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        let text = root.to_vec().map_err(|e| VizError::InvalidSetting {
            field: "export",
            reason: format!("JSON: {e}"),
        })?;
        Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                // `to_vec` writes the length it computes.
                length: 0,
            },
            json: Cow::Owned(text),
            bin: Some(Cow::Owned(bin)),
        }
        .to_vec()
        .map_err(|e| VizError::InvalidSetting {
            field: "export",
            reason: format!("GLB: {e}"),
        })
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
            let m = TriangleMesh::primitive(&p, &s).expect("mesh");
            closed_and_outward(&m, Vector::ZERO);
            for v in &m.positions {
                assert!(p.signed_distance_local(*v).abs() < 1e-12, "{p:?}: {v:?}");
            }
        }
    }

    /// The `.glb` holds each mesh as it was built (positions and normals
    /// as `f32`, the triangles' indices, exact bounds) and each material's
    /// colour: what the typed writer must keep from the hand-built one.
    #[test]
    fn the_glb_holds_the_meshes_and_materials_as_built() {
        let cup = CupGeometry::new(&prefgrasp_geometry::Cup::default()).expect("cup");
        let bottle = prefgrasp_geometry::MeshGeometry::new(
            prefgrasp_geometry::tessellate::bottle().expect("bottle"),
        )
        .expect("mesh");
        let mut scene = SceneExport::new(ExportSettings::default()).expect("scene");
        scene
            .add_cup(
                &cup,
                ExportMaterial::from_rgb("cup", Rgb::new(230, 230, 220)),
            )
            .expect("cup");
        scene
            .add_object(
                &bottle,
                ExportMaterial::from_rgb("bottle", Rgb::new(40, 90, 200)),
            )
            .expect("bottle");
        let bytes = scene.to_glb().expect("glb");
        assert_eq!(&bytes[..4], b"glTF");
        assert_eq!(bytes.len() % 4, 0);
        let u32_at =
            |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        assert_eq!(u32_at(8) as usize, bytes.len());
        let gltf = gltf::Gltf::from_slice(&bytes).expect("a glb");
        let blob = gltf.blob.as_ref().expect("binary chunk");
        let read = |a: &gltf::Accessor| -> Vec<u8> {
            let v = a.view().expect("view");
            blob[v.offset()..v.offset() + v.length()].to_vec()
        };
        let floats = |b: Vec<u8>| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let meshes: Vec<_> = gltf.meshes().collect();
        assert_eq!(meshes.len(), scene.meshes.len());
        // the cup: the body's 4 rings of 32 azimuths, each on a 90° edge
        // (two normals), and its 2 poles; 3 bars of 16 rings (8 steps a
        // quarter circle) of 32, smooth, and 2 poles each
        assert_eq!(
            scene.meshes[0].mesh.positions.len(),
            2 * 4 * 32 + 2 + 3 * (16 * 32 + 2)
        );
        // the bottle: three vertices per triangle
        assert_eq!(
            scene.meshes[1].mesh.positions.len(),
            3 * bottle.mesh().triangles().len()
        );
        for (g, built) in meshes.iter().zip(&scene.meshes) {
            assert_eq!(g.name(), Some(built.name.as_str()));
            let p = g.primitives().next().expect("primitive");
            assert_eq!(p.mode(), gltf::mesh::Mode::Triangles);
            let pos = p.get(&gltf::Semantic::Positions).expect("positions");
            let nor = p.get(&gltf::Semantic::Normals).expect("normals");
            let idx = p.indices().expect("indices");
            let m = &built.mesh;
            assert_eq!(
                (pos.count(), nor.count()),
                (m.positions.len(), m.normals.len())
            );
            assert_eq!(idx.count(), 3 * m.triangles.len());
            let want: Vec<f32> = m
                .positions
                .iter()
                .flat_map(|v| [v.x as f32, v.y as f32, v.z as f32])
                .collect();
            let got = floats(read(&pos));
            assert_eq!(got, want);
            for (k, c) in ["min", "max"].iter().enumerate() {
                let bound = if k == 0 { pos.min() } else { pos.max() }.expect("bounds");
                let bound: Vec<f32> = bound
                    .as_array()
                    .expect("array")
                    .iter()
                    .map(|v| v.as_f64().expect("number") as f32)
                    .collect();
                for (axis, &b) in bound.iter().enumerate() {
                    let column = got.iter().skip(axis).step_by(3).copied();
                    let exact = if k == 0 {
                        column.fold(f32::INFINITY, f32::min)
                    } else {
                        column.fold(f32::NEG_INFINITY, f32::max)
                    };
                    assert_eq!(b, exact, "{c} {axis}");
                }
            }
            let normals = floats(read(&nor));
            for n in normals.chunks_exact(3) {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-6, "{n:?}");
            }
            let indices: Vec<u32> = read(&idx)
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            assert_eq!(indices, m.triangles.concat());
            let material = p.material();
            let ours = &scene.materials[built.material];
            assert_eq!(material.name(), Some(ours.name.as_str()));
            let pbr = material.pbr_metallic_roughness();
            assert_eq!(pbr.base_color_factor(), ours.base_colour);
            assert_eq!(pbr.metallic_factor(), ours.metallic);
            assert_eq!(pbr.roughness_factor(), ours.roughness);
        }
        // the root turns z up into y up
        let root = gltf
            .nodes()
            .find(|n| n.name() == Some(ROOT_NODE))
            .expect("root");
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert_eq!(root.transform().decomposed().1, [-h, 0.0, 0.0, h]);
        assert_eq!(root.children().count(), 2);
    }

    /// A box keeps its edges sharp (3 vertices a corner, each with its
    /// face's normal); a cylinder's side is smooth (its normals radial).
    #[test]
    fn smooth_normals_keep_creases() {
        let s = ExportSettings::default();
        let b = TriangleMesh::primitive(
            &Primitive::Box {
                half_extents: Vector::new(0.01, 0.02, 0.03),
            },
            &s,
        )
        .expect("box");
        assert_eq!((b.positions.len(), b.triangles.len()), (24, 12));
        for n in &b.normals {
            let a = n.abs();
            assert_eq!(a.x + a.y + a.z, 1.0, "{n:?}");
        }
        let (r, hl) = (0.01, 0.02);
        let c = TriangleMesh::primitive(
            &Primitive::Cylinder {
                radius: r,
                half_length: hl,
            },
            &s,
        )
        .expect("cylinder");
        // the side's 2 rings and the caps' 2 rings of 32, and the 2 poles
        assert_eq!(c.positions.len(), 4 * 32 + 2);
        for (p, n) in c.positions.iter().zip(&c.normals) {
            if n.z.abs() < 0.5 {
                let radial = Vector::new(p.x, p.y, 0.0) / r;
                assert!((*n - radial).length() < 1e-9, "{p:?} {n:?}");
            } else {
                assert_eq!(n.z.abs(), 1.0, "{p:?} {n:?}");
            }
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let e = SceneExport::new(ExportSettings { segments: 2 }).expect_err("segments");
        assert!(e.to_string().contains("export.segments"), "{e}");
        let empty = SceneExport::new(ExportSettings::default()).expect("scene");
        assert!(empty.to_glb().is_err());
    }
}
