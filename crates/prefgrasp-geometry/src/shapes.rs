//! Hand collision shapes from the URDF primitives, and a hand posed in the
//! object frame.
//!
//! # Links that only have meshes
//!
//! Meshes are not loaded. A link whose collision elements are all meshes is
//! approximated by capsules of radius [`ShapeSettings::mesh_capsule_radius`]:
//! one from the link's origin to the origin of each child joint, and one to
//! the fingertip point of each finger whose tip link it is. A mesh-only link
//! with none of these (a leaf, or all targets at its origin) becomes a
//! sphere of that radius at its origin. Links without any collision element
//! (knuckle frames) get no shape.

use parry3d_f64::math::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

use super::primitive::Primitive;
use crate::check_pose;
use crate::error::{GeometryError, Result};
use prefgrasp_kinematics::model::{Geometry, HandModel, LimitMode, LinkPoses};
use prefgrasp_kinematics::{Hand, HandConfiguration};

/// Settings of the hand's collision shapes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSettings {
    /// Radius of the capsules that stand in for mesh-only links (m).
    pub mesh_capsule_radius: f64,
}

impl Default for ShapeSettings {
    /// 1 cm capsules.
    fn default() -> Self {
        Self {
            mesh_capsule_radius: 0.01,
        }
    }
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
    /// come from the hand's fingers).
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`] for a non-positive or non-finite capsule radius.
    pub fn new(hand: &Hand, settings: &ShapeSettings) -> Result<Self> {
        let tips: Vec<(usize, Vector)> = hand
            .fingers
            .iter()
            .map(|f| (f.tip_link, f.tip_offset))
            .collect();
        Self::from_model(&hand.model, &tips, settings)
    }

    /// The collision shapes of a model; `tips` lists `(link, point in link
    /// frame)` fingertip targets for mesh-only links.
    ///
    /// # Errors
    /// [`GeometryError::InvalidShape`] for a non-positive or non-finite capsule radius.
    pub fn from_model(
        model: &HandModel,
        tips: &[(usize, Vector)],
        settings: &ShapeSettings,
    ) -> Result<Self> {
        let radius = settings.mesh_capsule_radius;
        Primitive::Sphere { radius }.validate("mesh capsule")?;
        let mut shapes = Vec::new();
        for (i, link) in model.links().iter().enumerate() {
            let mut primitives = 0;
            let mut meshes = 0;
            for c in &link.collisions {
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
        })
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
