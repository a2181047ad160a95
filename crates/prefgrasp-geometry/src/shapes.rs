//! Hand collision shapes from the URDF primitives, and a hand posed in the
//! object frame.
//!
//! # Mesh collision elements
//!
//! By default ([`MeshMode::Hull`]) each mesh collision element is read and
//! becomes its convex hull ([`Primitive::Hull`]), or with
//! [`MeshMode::Decompose`] a convex decomposition where the hull overfills
//! it (see [`crate::urdf_mesh`]: file names, `package://` search
//! directories, formats, units, caching).
//!
//! With [`MeshMode::Capsule`] (the fallback) meshes are not loaded: a
//! link whose collision elements are all meshes is approximated by
//! capsules of radius [`ShapeSettings::mesh_capsule_radius`]:
//! one from the link's origin to the origin of each child joint, and one to
//! the fingertip point of each finger whose tip link it is. A mesh-only link
//! with none of these (a leaf, or all targets at its origin) becomes a
//! sphere of that radius at its origin. Links without any collision element
//! (knuckle frames) get no shape.

use std::path::PathBuf;

use parry3d_f64::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

use super::primitive::Primitive;
use crate::check_pose;
use crate::error::{GeometryError, Result};
use crate::urdf_mesh::{ConvexSettings, MeshMode, PackagePath};
use prefgrasp_kinematics::model::{Geometry, HandModel, LimitMode, LinkPoses};
use prefgrasp_kinematics::{Hand, HandConfiguration};

/// Settings of the hand's collision shapes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSettings {
    /// Radius of the capsules that stand in for mesh-only links (m), with
    /// [`MeshMode::Capsule`].
    pub mesh_capsule_radius: f64,
    /// What mesh collision elements become (default: their convex hulls).
    #[serde(default)]
    pub mesh_mode: MeshMode,
    /// With [`MeshMode::Decompose`]: the largest relative volume excess
    /// of a mesh's hull over the mesh (`hull / mesh - 1`) kept as the
    /// hull; above it the mesh is decomposed. Finite, non-negative.
    #[serde(default = "default_overfill")]
    pub hull_overfill: f64,
    /// With [`MeshMode::Decompose`]: the voxel resolution of parry3d's
    /// V-HACD along the mesh's longest side (at least 8).
    #[serde(default = "default_resolution")]
    pub decomposition_resolution: u32,
}

fn default_overfill() -> f64 {
    0.25
}

fn default_resolution() -> u32 {
    64
}

impl Default for ShapeSettings {
    /// Convex hulls of the meshes (1 cm capsules in capsule mode; in
    /// decompose mode, meshes whose hull overfills them by over 25 % are
    /// decomposed at V-HACD resolution 64).
    fn default() -> Self {
        Self {
            mesh_capsule_radius: 0.01,
            mesh_mode: MeshMode::Hull,
            hull_overfill: default_overfill(),
            decomposition_resolution: default_resolution(),
        }
    }
}

impl ShapeSettings {
    /// The defaults with [`MeshMode::Capsule`]: stand-in capsules for
    /// mesh-only links, no mesh read.
    pub fn capsules() -> Self {
        Self {
            mesh_mode: MeshMode::Capsule,
            ..Self::default()
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`] for a non-positive or non-finite
    /// capsule radius; [`GeometryError::InvalidSetting`] naming a bad
    /// overfill or resolution.
    pub fn validate(&self) -> Result<()> {
        Primitive::Sphere {
            radius: self.mesh_capsule_radius,
        }
        .validate("mesh capsule")?;
        ConvexSettings::from(self).validate()
    }
}

impl From<&ShapeSettings> for ConvexSettings {
    fn from(s: &ShapeSettings) -> Self {
        Self {
            mode: s.mesh_mode,
            hull_overfill: s.hull_overfill,
            decomposition_resolution: s.decomposition_resolution,
        }
    }
}

/// A mesh collision element as loaded ([`HandShapes::meshes`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// Index of the link.
    pub link: usize,
    /// The name written in the URDF.
    pub filename: String,
    /// The file read.
    pub path: PathBuf,
    /// How many convex pieces it became.
    pub pieces: usize,
    /// Whether they are a convex decomposition (else its hull).
    pub decomposed: bool,
    /// The pieces' volume excess over the mesh's (relative, overlaps
    /// counted twice); `None` for an open mesh.
    pub overfill: Option<f64>,
}

/// One collision primitive of a link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkShape {
    /// Index of the link (see [`HandModel::links`]).
    pub link: usize,
    /// Link-from-primitive pose.
    pub origin: Pose,
    /// The primitive.
    pub primitive: Primitive,
    /// Whether it is a capsule standing in for meshes.
    pub approximated: bool,
}

/// The collision primitives of a hand, in link order.
#[derive(Debug, Clone, PartialEq)]
pub struct HandShapes {
    /// Every primitive.
    pub shapes: Vec<LinkShape>,
    links: usize,
    meshes: Vec<LoadedMesh>,
}

fn capsule_between(link: usize, to: Vector, radius: f64) -> Option<LinkShape> {
    let len = to.length();
    if len <= 1e-9 {
        return None;
    }
    Some(LinkShape {
        link,
        origin: Pose::from_parts(0.5 * to, Rotation::from_rotation_arc(Vector::Z, to / len)),
        primitive: Primitive::Capsule {
            radius,
            half_length: 0.5 * len,
        },
        approximated: true,
    })
}

impl HandShapes {
    /// The collision shapes of a hand (fingertips of mesh-only tip links
    /// come from the hand's fingers), `package://` meshes found through
    /// the model's own package directories
    /// ([`prefgrasp_kinematics::HandModel::with_package_dirs`]), then
    /// [`PackagePath::from_env`].
    ///
    /// # Errors
    /// As [`HandShapes::from_model_in`].
    pub fn new(hand: &Hand, settings: &ShapeSettings) -> Result<Self> {
        Self::with_packages(
            hand,
            settings,
            &PackagePath::new(hand.model.package_dirs().iter().cloned()).and_env(),
        )
    }

    /// [`HandShapes::new`] with these package search directories.
    ///
    /// # Errors
    /// As [`HandShapes::from_model_in`].
    pub fn with_packages(
        hand: &Hand,
        settings: &ShapeSettings,
        packages: &PackagePath,
    ) -> Result<Self> {
        let tips: Vec<(usize, Vector)> = hand
            .fingers
            .iter()
            .map(|f| (f.tip_link, f.tip_offset))
            .collect();
        Self::from_model_in(&hand.model, &tips, settings, packages)
    }

    /// The collision shapes of a model; `tips` lists `(link, point in link
    /// frame)` fingertip targets for mesh-only links in capsule mode;
    /// `package://` meshes found through [`PackagePath::from_env`].
    ///
    /// # Errors
    /// As [`HandShapes::from_model_in`].
    pub fn from_model(
        model: &HandModel,
        tips: &[(usize, Vector)],
        settings: &ShapeSettings,
    ) -> Result<Self> {
        Self::from_model_in(
            model,
            tips,
            settings,
            &PackagePath::new(model.package_dirs().iter().cloned()).and_env(),
        )
    }

    /// The collision shapes of a model, `package://` meshes found in
    /// `packages` (see [`crate::urdf_mesh`]; relative mesh names are
    /// relative to [`HandModel::urdf_dir`]).
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`] for a non-positive or non-finite
    /// capsule radius, or an invalid URDF primitive; the other errors of
    /// [`ShapeSettings::validate`]; for a mesh element (not in capsule
    /// mode): [`GeometryError::UnknownPackage`],
    /// [`GeometryError::InvalidMeshName`], [`GeometryError::MeshFileMissing`],
    /// [`GeometryError::UnsupportedMeshFormat`], the parse errors of
    /// [`crate::urdf_mesh::parse_mesh`], [`GeometryError::DegenerateLinkMesh`],
    /// and [`GeometryError::MeshFilesDisabled`] without the `mesh-files`
    /// feature.
    pub fn from_model_in(
        model: &HandModel,
        tips: &[(usize, Vector)],
        settings: &ShapeSettings,
        packages: &PackagePath,
    ) -> Result<Self> {
        settings.validate()?;
        let radius = settings.mesh_capsule_radius;
        let read_meshes = settings.mesh_mode != MeshMode::Capsule;
        let mut shapes = Vec::new();
        let mut loaded = Vec::new();
        for (i, link) in model.links().iter().enumerate() {
            let mut primitives = 0;
            let mut meshes = 0;
            for c in &link.collisions {
                if read_meshes && let Geometry::Mesh { filename, scale } = &c.geometry {
                    let path = packages.resolve(filename, model.urdf_dir())?;
                    let mesh = load_mesh(&link.name, filename, &path, *scale, settings)?;
                    for piece in &mesh.pieces {
                        shapes.push(LinkShape {
                            link: i,
                            origin: c.origin * Pose::from_translation(piece.offset),
                            primitive: Primitive::Hull { hull: piece.hull },
                            approximated: false,
                        });
                    }
                    loaded.push(LoadedMesh {
                        link: i,
                        filename: filename.clone(),
                        path,
                        pieces: mesh.pieces.len(),
                        decomposed: mesh.decomposed,
                        overfill: mesh.overfill,
                    });
                    primitives += 1;
                    continue;
                }
                let p = match c.geometry {
                    Geometry::Box { size } => Primitive::Box {
                        half_extents: 0.5 * size,
                    },
                    Geometry::Cylinder { radius, length } => Primitive::Cylinder {
                        radius,
                        half_length: 0.5 * length,
                    },
                    Geometry::Capsule { radius, length } => Primitive::Capsule {
                        radius,
                        half_length: 0.5 * length,
                    },
                    Geometry::Sphere { radius } => Primitive::Sphere { radius },
                    // Meshes (and any geometry kind added to the
                    // kinematics crate later) are approximated below.
                    _ => {
                        meshes += 1;
                        continue;
                    }
                };
                p.validate(&format!("link `{}` collision", link.name))?;
                primitives += 1;
                shapes.push(LinkShape {
                    link: i,
                    origin: c.origin,
                    primitive: p,
                    approximated: false,
                });
            }
            if primitives == 0 && meshes > 0 {
                let targets = link
                    .child_joints
                    .iter()
                    .map(|&j| model.joints()[j].origin.translation)
                    .chain(tips.iter().filter(|t| t.0 == i).map(|t| t.1));
                let before = shapes.len();
                shapes.extend(targets.filter_map(|to| capsule_between(i, to, radius)));
                if shapes.len() == before {
                    shapes.push(LinkShape {
                        link: i,
                        origin: Pose::IDENTITY,
                        primitive: Primitive::Sphere { radius },
                        approximated: true,
                    });
                }
            }
        }
        Ok(Self {
            shapes,
            links: model.links().len(),
            meshes: loaded,
        })
    }

    /// The mesh collision elements read (none in capsule mode), in link
    /// order.
    pub fn meshes(&self) -> &[LoadedMesh] {
        &self.meshes
    }

    /// The primitives placed by link poses (object frame).
    ///
    /// # Errors
    /// [`GeometryError::LinkPoseCount`] when `poses` has not one pose per
    /// link; [`GeometryError::InvalidPose`] for a non-finite pose.
    pub fn place(&self, poses: &LinkPoses) -> Result<Vec<PlacedShape>> {
        if poses.poses.len() != self.links {
            return Err(GeometryError::LinkPoseCount {
                expected: self.links,
                got: poses.poses.len(),
            });
        }
        for p in &poses.poses {
            check_pose("link", p)?;
        }
        Ok(self
            .shapes
            .iter()
            .map(|s| PlacedShape::new(poses.poses[s.link] * s.origin, s.primitive, Some(s.link)))
            .collect())
    }
}

#[cfg(feature = "mesh-files")]
fn load_mesh(
    _link: &str,
    _filename: &str,
    path: &std::path::Path,
    scale: Vector,
    settings: &ShapeSettings,
) -> Result<std::sync::Arc<crate::urdf_mesh::LinkMesh>> {
    crate::urdf_mesh::load_link_mesh(path, scale, settings)
}

#[cfg(not(feature = "mesh-files"))]
fn load_mesh(
    link: &str,
    filename: &str,
    _path: &std::path::Path,
    _scale: Vector,
    _settings: &ShapeSettings,
) -> Result<std::sync::Arc<crate::urdf_mesh::LinkMesh>> {
    Err(GeometryError::MeshFilesDisabled {
        link: link.to_owned(),
        filename: filename.to_owned(),
    })
}

/// A primitive placed in the object frame, with a bounding sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedShape {
    /// Object-from-primitive pose.
    pub pose: Pose,
    /// The primitive.
    pub primitive: Primitive,
    /// The hand link it belongs to, if any.
    pub link: Option<usize>,
    /// Centre of the bounding sphere (object frame).
    pub centre: Vector,
    /// Radius of the bounding sphere.
    pub radius: f64,
}

impl PlacedShape {
    /// Places a primitive (not validated; see [`Primitive::validate`]).
    pub fn new(pose: Pose, primitive: Primitive, link: Option<usize>) -> Self {
        Self {
            pose,
            primitive,
            link,
            centre: pose.translation,
            radius: primitive.bounding_radius(),
        }
    }

    /// The exact signed distance from `p` (object frame) to the surface.
    pub fn signed_distance(&self, p: Vector) -> f64 {
        self.primitive
            .signed_distance_local(self.pose.inverse_transform_point(p))
    }

    /// The first `t >= 0` at which the ray `o + t d` (object frame) is in
    /// the solid.
    pub fn cast(&self, o: Vector, d: Vector) -> Option<f64> {
        self.primitive.cast_local(
            self.pose.inverse_transform_point(o),
            self.pose.inverse_transform_vector(d),
        )
    }
}

/// A hand placed in the object frame: its collision primitives, palm frame
/// and fingertips. The input of every hand-cup query and of the renderer.
#[derive(Debug, Clone, PartialEq)]
pub struct PosedHand {
    /// The collision primitives.
    pub shapes: Vec<PlacedShape>,
    /// Object-from-palm pose (z = palm direction, toward the object).
    pub palm: Pose,
    /// The fingertips (object frame), in finger order.
    pub fingertips: Vec<Vector>,
}

impl PosedHand {
    /// A hand placed by link poses (object frame).
    ///
    /// # Errors
    /// As [`HandShapes::place`].
    pub fn new(hand: &Hand, shapes: &HandShapes, poses: &LinkPoses) -> Result<Self> {
        let placed = shapes.place(poses)?;
        Ok(Self {
            shapes: placed,
            palm: hand.palm_pose(poses),
            fingertips: hand.fingertips_from_poses(poses),
        })
    }

    /// A hand placed by a configuration (forward kinematics in `mode`).
    ///
    /// # Errors
    /// As [`Hand::link_poses`] and [`HandShapes::place`].
    pub fn from_configuration(
        hand: &Hand,
        shapes: &HandShapes,
        config: &HandConfiguration,
        mode: LimitMode,
    ) -> Result<Self> {
        Self::new(hand, shapes, &hand.link_poses(config, mode)?)
    }

    /// The palm direction (palm-frame z in the object frame).
    pub fn palm_direction(&self) -> Vector {
        self.palm.rotation * Vector::Z
    }

    /// Checks what a caller may have filled in by hand: finite poses with
    /// unit rotations, valid primitives, finite fingertips. The
    /// constructors produce valid hands; the queries call this.
    ///
    /// # Errors
    /// [`GeometryError::InvalidPose`], [`GeometryError::InvalidShape`],
    /// [`GeometryError::NonFinitePoint`].
    pub fn validate(&self) -> Result<()> {
        check_pose("palm", &self.palm)?;
        for s in &self.shapes {
            check_pose("hand shape", &s.pose)?;
            s.primitive.validate("hand shape")?;
            if !(s.centre.is_finite() && s.radius.is_finite()) {
                return Err(GeometryError::NonFinitePoint {
                    what: "hand shape bounding sphere",
                });
            }
        }
        if self.fingertips.iter().any(|t| !t.is_finite()) {
            return Err(GeometryError::NonFinitePoint { what: "fingertip" });
        }
        Ok(())
    }
}
