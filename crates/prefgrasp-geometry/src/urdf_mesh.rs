//! Collision meshes named by a URDF (issue 35): where the file is, how it
//! is read, and the convex shapes it becomes.
//!
//! # Where the file is
//!
//! [`PackagePath::resolve`] takes a `<mesh filename=...>` as written:
//!
//! - `package://PKG/REST` is `<dir>/PKG/REST` for the first package search
//!   directory `<dir>` that has a folder `PKG` (as ROS's
//!   `ROS_PACKAGE_PATH`): the directories given to [`PackagePath::new`]
//!   first, then those of the environment variable
//!   [`PACKAGE_PATH_VAR`] (`PREFGRASP_PACKAGE_PATH`, `:`-separated);
//! - `file:///abs/path` and absolute paths are taken as they are;
//! - any other name is relative to the URDF's folder
//!   ([`prefgrasp_kinematics::HandModel::urdf_dir`]; the current directory
//!   for a URDF parsed from text).
//!
//! # How it is read
//!
//! OBJ, STL (binary or ASCII) and Collada (`.dae`) by `mesh-loader` (the
//! `mesh-files` feature), the format told by the extension in any case.
//! Collada's `<unit meter=...>` is applied by `mesh-loader` (to the
//! geometry instanced in the visual scene, in `f32`), then the URDF's
//! `scale`, per axis. Collada's `<up_axis>` is not applied (as in
//! urdf-viz, which reads meshes with the same crate): the Robotiq 2F-85's
//! `Y_UP` meshes line up with its joints read as they are (its outer
//! knuckle reaches +y to 38.8 mm, its child joint is at y = 31.5 mm). Every object, group or geometry of a file is one mesh; materials
//! are not read (an OBJ's `mtllib` is never opened). Positions are read
//! as `f32` by `mesh-loader`, then widened.
//!
//! Collada text is checked before `mesh-loader` reads it: its reader
//! (0.1.13) panics, aborts or hangs on some malformed documents (an
//! accessor longer than its `<float_array>`, an index past its source, a
//! `VERTEX` input naming another mesh's `<vertices>`, a non-empty
//! `<Name_array>`, ...). Such a document is
//! [`GeometryError::ColladaInvalid`], naming the element and its line, and
//! never reaches `mesh-loader`; text that is not XML is
//! [`GeometryError::MeshParse`]. A panic left inside `mesh-loader` is
//! still caught and named [`GeometryError::MeshParse`], as a last guard.
//!
//! # Bounds
//!
//! Every vertex, after the URDF's scale, must be within
//! ±[`MAX_MESH_COORDINATE`] (1e6 m) on each axis
//! ([`GeometryError::MeshVertexOutOfRange`]) and finite
//! ([`GeometryError::NonFiniteVertex`]), checked by [`make_convex`].
//!
//! # The shapes it becomes
//!
//! [`MeshMode::Hull`] (the default): the convex hull of the mesh's
//! vertices, one [`crate::Primitive::Hull`]. It contains the mesh: contacts are
//! conservative, by the hull's overfill. Every vertex is checked to be
//! inside it, to [`crate::hull::HULL_TOLERANCE`] of the vertices' size
//! ([`ConvexHull::from_points`], which builds a sliver's hull again on its
//! principal axes when parry3d's misses a vertex); a mesh no hull can be
//! built to hold is [`GeometryError::DegenerateLinkMesh`]. [`MeshMode::Decompose`]: the hull
//! where its volume exceeds the mesh's by at most
//! [`crate::ShapeSettings::hull_overfill`] (relative), else parry3d's V-HACD
//! convex decomposition at [`crate::ShapeSettings::decomposition_resolution`]
//! (pieces whose hulls, added up, overfill the mesh by the figure
//! [`crate::LoadedMesh::overfill`] reports). [`MeshMode::Capsule`]: the stand-in
//! capsules of [`crate::shapes`], no file read.
//!
//! Each file is read and made convex once per process for a given
//! (resolved path, scale, mode, tolerance, resolution): later hands that
//! name it take the cached hulls ([`load_link_mesh`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
#[cfg(feature = "mesh-files")]
use std::sync::{Arc, Mutex};

use parry3d_f64::math::Vector;
use serde::{Deserialize, Serialize};

use crate::error::{GeometryError, Result};
use crate::hull::{ConvexHull, signed_volume};

/// The environment variable of package search directories for
/// `package://` mesh names: `:`-separated, each holding one folder per
/// package (as ROS's `ROS_PACKAGE_PATH`).
pub const PACKAGE_PATH_VAR: &str = "PREFGRASP_PACKAGE_PATH";

/// The largest coordinate (m, after the URDF's scale, on any axis) a
/// link mesh vertex may have: a hand is well under a metre, so a vertex a
/// thousand kilometres out is a unit or scale gone wrong or a corrupt
/// file, and coordinates that large lose the precision a hull needs.
/// [`make_convex`] refuses such a mesh ([`GeometryError::MeshVertexOutOfRange`]).
pub const MAX_MESH_COORDINATE: f64 = 1e6;

/// What a link's mesh collision elements become ([`crate::ShapeSettings::mesh_mode`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshMode {
    /// Each mesh is its convex hull.
    #[default]
    Hull,
    /// Each mesh is its convex hull, or a convex decomposition where the
    /// hull overfills it by more than [`crate::ShapeSettings::hull_overfill`].
    Decompose,
    /// Meshes are not read: a link whose collision elements are all
    /// meshes gets stand-in capsules (see [`crate::shapes`]).
    Capsule,
}

/// How a mesh becomes convex: the mesh fields of
/// [`crate::ShapeSettings`] (which converts into it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvexSettings {
    /// [`crate::ShapeSettings::mesh_mode`].
    pub mode: MeshMode,
    /// [`crate::ShapeSettings::hull_overfill`].
    pub hull_overfill: f64,
    /// [`crate::ShapeSettings::decomposition_resolution`].
    pub decomposition_resolution: u32,
}

impl ConvexSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GeometryError::InvalidSetting`] naming a bad overfill (negative or
    /// not finite) or resolution (below 8).
    pub fn validate(&self) -> Result<()> {
        if !(self.hull_overfill.is_finite() && self.hull_overfill >= 0.0) {
            return Err(GeometryError::InvalidSetting {
                field: "hull_overfill",
                reason: format!("{} must be finite and non-negative", self.hull_overfill),
            });
        }
        if self.decomposition_resolution < 8 {
            return Err(GeometryError::InvalidSetting {
                field: "decomposition_resolution",
                reason: format!("{} is below 8", self.decomposition_resolution),
            });
        }
        Ok(())
    }
}

/// The package search directories for `package://` mesh names (see the
/// [module docs](self)).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PackagePath {
    dirs: Vec<PathBuf>,
}

impl PackagePath {
    /// These directories, in this order, and no others (not the
    /// environment's; see [`PackagePath::and_env`]).
    pub fn new<P: Into<PathBuf>>(dirs: impl IntoIterator<Item = P>) -> Self {
        Self {
            dirs: dirs.into_iter().map(Into::into).collect(),
        }
    }

    /// The directories of [`PACKAGE_PATH_VAR`] (none when it is unset or
    /// empty; empty entries are skipped).
    pub fn from_env() -> Self {
        Self::new(env_dirs())
    }

    /// These directories followed by those of [`PACKAGE_PATH_VAR`].
    pub fn and_env(mut self) -> Self {
        self.dirs.extend(env_dirs());
        self
    }

    /// The search directories, in search order.
    pub fn dirs(&self) -> &[PathBuf] {
        &self.dirs
    }

    /// The file a URDF mesh name refers to (see the [module docs](self)):
    /// relative names are relative to `base` (the URDF's folder; the
    /// current directory when `None`). The file need not exist.
    ///
    /// # Errors
    /// [`GeometryError::UnknownPackage`] when no search directory has the
    /// package's folder, with the directories searched;
    /// [`GeometryError::InvalidMeshName`] for a `package://` name without
    /// a package or a path in it.
    pub fn resolve(&self, filename: &str, base: Option<&Path>) -> Result<PathBuf> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, path) = rest.split_once('/').unwrap_or((rest, ""));
            if package.is_empty() || path.is_empty() {
                return Err(GeometryError::InvalidMeshName {
                    filename: filename.to_owned(),
                    reason: "expected package://PACKAGE/PATH",
                });
            }
            return self
                .dirs
                .iter()
                .map(|d| d.join(package))
                .find(|root| root.is_dir())
                .map(|root| root.join(path))
                .ok_or_else(|| GeometryError::UnknownPackage {
                    package: package.to_owned(),
                    filename: filename.to_owned(),
                    searched: self.dirs.clone(),
                });
        }
        let name = filename.strip_prefix("file://").unwrap_or(filename);
        let path = Path::new(name);
        Ok(if path.is_absolute() {
            path.to_path_buf()
        } else {
            base.unwrap_or(Path::new(".")).join(path)
        })
    }
}

fn env_dirs() -> Vec<PathBuf> {
    std::env::var_os(PACKAGE_PATH_VAR)
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default()
}

/// A mesh file format this module reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// STL, binary or ASCII.
    Stl,
    /// Collada (`.dae`).
    Collada,
}

impl MeshFormat {
    /// The format of a file by its extension (`.obj`, `.stl`, `.dae`, in
    /// any case).
    ///
    /// # Errors
    /// [`GeometryError::UnsupportedMeshFormat`] for another extension or none.
    pub fn of_path(path: &Path) -> Result<Self> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match extension.as_str() {
            "obj" => Ok(Self::Obj),
            "stl" => Ok(Self::Stl),
            "dae" => Ok(Self::Collada),
            _ => Err(GeometryError::UnsupportedMeshFormat {
                path: path.to_path_buf(),
                extension,
            }),
        }
    }

    /// The format's name (`OBJ`, `STL`, `Collada`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Obj => "OBJ",
            Self::Stl => "STL",
            Self::Collada => "Collada",
        }
    }
}

/// A mesh as read from a file: vertices in metres (Collada's unit
/// applied, not yet the URDF's scale) and triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshData {
    /// The vertices.
    pub vertices: Vec<Vector>,
    /// Triangles, indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

impl MeshData {
    /// The data scaled per axis (the URDF's `scale`).
    pub fn scaled(mut self, scale: Vector) -> Self {
        for v in &mut self.vertices {
            *v *= scale;
        }
        self
    }

    /// The mesh's enclosed volume when it is closed (every edge in two
    /// triangles, once each way, after merging vertices at equal
    /// positions), else `None`.
    pub fn closed_volume(&self) -> Option<f64> {
        let mut index: HashMap<[u64; 3], u32> = HashMap::new();
        let ids: Vec<u32> = self
            .vertices
            .iter()
            .map(|v| {
                let n = index.len() as u32;
                *index.entry(v.to_array().map(f64::to_bits)).or_insert(n)
            })
            .collect();
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &self.triangles {
            let t = t.map(|i| ids[i as usize]);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (key, s) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
                let e = edges.entry(key).or_insert(0);
                // count each direction: +1 for a->b, +100 for b->a
                *e += if s > 0 { 1 } else { 100 };
            }
        }
        if edges.is_empty() || edges.values().any(|&c| c != 101) {
            return None;
        }
        Some(signed_volume(&self.vertices, &self.triangles).abs())
    }
}

/// Reads mesh bytes of a format.
///
/// # Errors
/// [`GeometryError::ColladaInvalid`] for Collada text refused before it is
/// parsed (see the [module docs](self));
/// [`GeometryError::MeshParse`] for bytes `mesh-loader` cannot read;
/// [`GeometryError::EmptyMesh`] for a file without triangles;
/// [`GeometryError::NonFiniteVertex`] for a NaN or infinite vertex;
/// [`GeometryError::TriangleIndexOutOfRange`] for a face past the vertices.
#[cfg(feature = "mesh-files")]
pub fn parse_mesh(bytes: &[u8], format: MeshFormat) -> Result<MeshData> {
    let parse_error = |e: std::io::Error| GeometryError::MeshParse {
        format: format.name(),
        message: e.to_string(),
    };
    if format == MeshFormat::Collada {
        // mesh-loader's Collada reader panics, aborts or hangs on some
        // malformed documents: those are refused first, named
        crate::collada_check::check(bytes)?;
    }
    // mesh-loader 0.1 can panic on malformed input (the link_mesh_dae fuzz
    // target found a Collada accessor check that does; collada_check now
    // refuses what reaches it): a panic left in the parser is still caught
    // and named, as a last guard
    let parsed = std::panic::catch_unwind(|| match format {
        MeshFormat::Obj => mesh_loader::obj::from_slice(bytes, None, |_| {
            Err::<Vec<u8>, _>(std::io::Error::other("materials are not read"))
        }),
        MeshFormat::Stl => mesh_loader::stl::from_slice(bytes),
        MeshFormat::Collada => mesh_loader::collada::from_slice(bytes),
    })
    .map_err(|_| GeometryError::MeshParse {
        format: format.name(),
        message: "the parser (mesh-loader) failed on malformed input".into(),
    })?;
    let scene = parsed.map_err(parse_error)?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for mesh in &scene.meshes {
        let base = vertices.len();
        for (i, f) in mesh.faces.iter().enumerate() {
            let mut t = [0u32; 3];
            for (slot, &k) in t.iter_mut().zip(f) {
                if k as usize >= mesh.vertices.len() {
                    return Err(GeometryError::TriangleIndexOutOfRange {
                        triangle: triangles.len() + i,
                        index: k,
                        vertices: mesh.vertices.len(),
                    });
                }
                *slot = u32::try_from(base + k as usize).map_err(|_| GeometryError::MeshParse {
                    format: format.name(),
                    message: "more vertices than 32-bit indices can address".into(),
                })?;
            }
            triangles.push(t);
        }
        for v in &mesh.vertices {
            let w = Vector::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
            if !w.is_finite() {
                return Err(GeometryError::NonFiniteVertex {
                    vertex: vertices.len(),
                    line: None,
                    value: w.to_array(),
                });
            }
            vertices.push(w);
        }
    }
    if triangles.is_empty() {
        return Err(GeometryError::EmptyMesh {
            what: match format {
                MeshFormat::Obj => "OBJ data",
                MeshFormat::Stl => "STL data",
                MeshFormat::Collada => "Collada data",
            },
        });
    }
    Ok(MeshData {
        vertices,
        triangles,
    })
}

/// Reads a mesh file (format by extension).
///
/// # Errors
/// [`GeometryError::UnsupportedMeshFormat`]; [`GeometryError::MeshFileMissing`]
/// (with the path) when there is no such file; [`GeometryError::MeshRead`]
/// when it cannot be read; the errors of [`parse_mesh`].
#[cfg(feature = "mesh-files")]
pub fn read_mesh_file(path: &Path) -> Result<MeshData> {
    let format = MeshFormat::of_path(path)?;
    let bytes = std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            GeometryError::MeshFileMissing {
                path: path.to_path_buf(),
            }
        } else {
            GeometryError::MeshRead {
                path: path.display().to_string(),
                message: e.to_string(),
            }
        }
    })?;
    parse_mesh(&bytes, format)
}

/// One convex piece of a loaded mesh: a hull and where its frame is in
/// the mesh's frame (a translation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshPiece {
    /// The hull, around a point inside it.
    pub hull: &'static ConvexHull,
    /// The hull frame's origin in the mesh's frame.
    pub offset: Vector,
}

/// A mesh file made convex: its pieces and how much they overfill it.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMesh {
    /// The file read.
    pub path: PathBuf,
    /// The convex pieces (one for a hull).
    pub pieces: Vec<MeshPiece>,
    /// The mesh's volume when it is closed (m³).
    pub mesh_volume: Option<f64>,
    /// `(volume of the pieces, added up) / (mesh volume) - 1` when the
    /// mesh is closed: the share of the shapes' volume that is not the
    /// mesh's (overlaps of pieces counted twice).
    pub overfill: Option<f64>,
    /// Whether the pieces are a convex decomposition (else the hull).
    pub decomposed: bool,
}

#[cfg(feature = "mesh-files")]
type CacheKey = (PathBuf, [u64; 3], MeshMode, u64, u32);

#[cfg(feature = "mesh-files")]
fn cache() -> &'static Mutex<HashMap<CacheKey, Arc<LinkMesh>>> {
    static CACHE: std::sync::OnceLock<Mutex<HashMap<CacheKey, Arc<LinkMesh>>>> =
        std::sync::OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The convex pieces of the mesh file at `path`, scaled per axis by
/// `scale`, as `settings` asks ([`MeshMode::Hull`] or
/// [`MeshMode::Decompose`]; see the [module docs](self)); cached per
/// (path, scale, settings).
///
/// # Errors
/// The errors of [`read_mesh_file`]; [`GeometryError::DegenerateLinkMesh`]
/// (with the path) for a mesh whose vertices span no solid;
/// [`GeometryError::InvalidSetting`] for [`MeshMode::Capsule`] or
/// settings [`ConvexSettings::validate`] refuses.
#[cfg(feature = "mesh-files")]
pub fn load_link_mesh(
    path: &Path,
    scale: Vector,
    settings: impl Into<ConvexSettings>,
) -> Result<Arc<LinkMesh>> {
    let settings = settings.into();
    if settings.mode == MeshMode::Capsule {
        return Err(GeometryError::InvalidSetting {
            field: "mesh_mode",
            reason: "capsule mode reads no mesh file".into(),
        });
    }
    settings.validate()?;
    let key: CacheKey = (
        path.to_path_buf(),
        scale.to_array().map(f64::to_bits),
        settings.mode,
        settings.hull_overfill.to_bits(),
        settings.decomposition_resolution,
    );
    if let Some(hit) = cache().lock().ok().and_then(|c| c.get(&key).cloned()) {
        return Ok(hit);
    }
    let data = read_mesh_file(path)?.scaled(scale);
    let loaded = Arc::new(make_convex(path, &data, settings)?);
    if let Ok(mut c) = cache().lock() {
        c.insert(key, Arc::clone(&loaded));
    }
    Ok(loaded)
}

/// The convex hull of `data`'s vertices (already scaled), after the
/// bounds of the [module docs](self), and where its frame is (as
/// [`ConvexHull::from_points`]): what [`make_convex`] builds in
/// [`MeshMode::Hull`], before it leaks the hull (`&'static`, see
/// [`ConvexHull::leak`]). This one is owned and freed when dropped (the
/// fuzz targets call it a million times).
///
/// # Errors
/// [`GeometryError::NonFiniteVertex`] for a NaN or infinite vertex;
/// [`GeometryError::MeshVertexOutOfRange`] for a vertex beyond
/// [`MAX_MESH_COORDINATE`] on an axis; [`GeometryError::DegenerateLinkMesh`]
/// naming `path` for a mesh with no solid hull, or one whose hull cannot be
/// built to hold every vertex (see [`ConvexHull::from_points`]).
pub fn mesh_hull(path: &Path, data: &MeshData) -> Result<(ConvexHull, Vector)> {
    for (vertex, v) in data.vertices.iter().enumerate() {
        if !v.is_finite() {
            return Err(GeometryError::NonFiniteVertex {
                vertex,
                line: None,
                value: v.to_array(),
            });
        }
        if v.abs().max_element() > MAX_MESH_COORDINATE {
            return Err(GeometryError::MeshVertexOutOfRange {
                path: path.to_path_buf(),
                vertex,
                value: v.to_array(),
                bound: MAX_MESH_COORDINATE,
            });
        }
    }
    ConvexHull::from_points(&data.vertices).map_err(|e| GeometryError::DegenerateLinkMesh {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// The convex pieces of `data` (already scaled), as `settings` asks.
///
/// # Errors
/// The errors of [`mesh_hull`].
pub fn make_convex(
    path: &Path,
    data: &MeshData,
    settings: impl Into<ConvexSettings>,
) -> Result<LinkMesh> {
    let settings = settings.into();
    let (hull, offset) = mesh_hull(path, data)?;
    let mesh_volume = data.closed_volume().filter(|v| *v > 0.0);
    let hull_overfill = mesh_volume.map(|m| hull.volume() / m - 1.0);
    let decompose = settings.mode == MeshMode::Decompose
        && hull_overfill.is_some_and(|o| o > settings.hull_overfill);
    if decompose && let Some(m) = mesh_volume {
        let params = parry3d_f64::transformation::vhacd::VHACDParameters {
            resolution: settings.decomposition_resolution,
            ..Default::default()
        };
        let vhacd = parry3d_f64::transformation::vhacd::VHACD::decompose(
            &params,
            &data.vertices,
            &data.triangles,
            true,
        );
        let mut pieces = Vec::new();
        let mut volume = 0.0;
        for (pts, _) in vhacd.compute_exact_convex_hulls(&data.vertices, &data.triangles) {
            // pieces too thin to be solids are left out (V-HACD's slivers)
            if let Ok((h, off)) = ConvexHull::from_points(&pts) {
                volume += h.volume();
                pieces.push(MeshPiece {
                    hull: h.leak(),
                    offset: off,
                });
            }
        }
        if !pieces.is_empty() {
            return Ok(LinkMesh {
                path: path.to_path_buf(),
                pieces,
                mesh_volume,
                overfill: Some(volume / m - 1.0),
                decomposed: true,
            });
        }
    }
    Ok(LinkMesh {
        path: path.to_path_buf(),
        pieces: vec![MeshPiece {
            hull: hull.leak(),
            offset,
        }],
        mesh_volume,
        overfill: hull_overfill,
        decomposed: false,
    })
}
