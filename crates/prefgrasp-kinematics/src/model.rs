//! Kinematic trees loaded from URDF, and their forward kinematics.
//!
//! A [`HandModel`] is the validated kinematic tree of one URDF: links,
//! joints (revolute, continuous, prismatic, fixed, with `<mimic>`), limits
//! and the collision primitives of each link. Forward kinematics gives the
//! pose of every link in the frame of the root link ("world from link" when
//! the root is placed at the world origin); [`HandModel::fk_in_world`] puts
//! the root at any pose.
//!
//! # Configurations
//!
//! The model's *joint order* is the order of its **independent** movable
//! joints (revolute, continuous and prismatic joints without `<mimic>`) in
//! the order the URDF lists them. A configuration is one value per
//! independent joint in that order ([`HandModel::joint_names`]); mimic joints
//! follow their leader as `multiplier * q_leader + offset` (defaults 1 and
//! 0). [`HandModel::configuration_by_name`] builds a configuration from
//! names. [`HandModel::fk_all_joints`] instead takes one value for *every*
//! movable joint, mimic joints included, ignoring the `<mimic>` tags: that is
//! what other tools call an "independent" configuration.
//!
//! Limits are checked on independent joints only (strict mode), or the
//! values are clamped and the clamps reported ([`LimitMode`]). Mimic joints
//! are not checked against their own limits: closed linkages modelled with
//! `<mimic>` routinely leave them numerically, and pinocchio and ROS do not
//! enforce them either.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use parry3d_f64::math::{Pose, Rotation, Vector};

use crate::error::{Error, Result};

/// The kind of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis, within limits.
    Prismatic,
    /// No motion.
    Fixed,
}

impl JointKind {
    /// Whether the joint moves.
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// A `<mimic>` relation: `q = multiplier * q_leader + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Index (into [`HandModel::joints`]) of the joint followed.
    pub leader: usize,
    /// Multiplier (URDF default 1).
    pub multiplier: f64,
    /// Offset (URDF default 0).
    pub offset: f64,
}

/// Lower and upper limit of a joint (radians or metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lower limit (may be `-inf` for URDF 1.2 unlimited joints).
    pub lower: f64,
    /// Upper limit (may be `+inf`).
    pub upper: f64,
}

impl Limits {
    /// Unlimited.
    pub const UNLIMITED: Limits = Limits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    };

    /// Whether `v` lies within the limits.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.lower && v <= self.upper
    }

    /// `v` clamped into the limits.
    pub fn clamp(&self, v: f64) -> f64 {
        v.max(self.lower).min(self.upper)
    }
}

/// One joint of the tree.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The joint's name.
    pub name: String,
    /// Its kind.
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Parent-link-from-joint pose (the URDF `<origin>`).
    pub origin: Pose,
    /// Unit axis in the joint frame (normalised at load).
    pub axis: Vector,
    /// Limits (unlimited for continuous and fixed joints).
    pub limits: Limits,
    /// The joint this one follows, if any.
    pub mimic: Option<Mimic>,
}

/// A collision primitive of a link, from the URDF `<collision>` tags.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Geometry {
    /// A box of the given full side lengths, centred on its frame.
    Box {
        /// Side lengths along x, y, z.
        size: Vector,
    },
    /// A cylinder along the frame's z axis, centred on its frame.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Full length.
        length: f64,
    },
    /// A capsule along the frame's z axis (cylinder part of `length`).
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the cylindrical part.
        length: f64,
    },
    /// A sphere centred on its frame.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A mesh file, loaded by the geometry crate (`prefgrasp-geometry`'s
    /// `HandShapes`: a convex hull, a convex decomposition or stand-in
    /// capsules). Relative names are relative to the URDF's folder
    /// ([`HandModel::urdf_dir`]); `package://PKG/...` names go through
    /// package search directories.
    Mesh {
        /// The file name as written in the URDF.
        filename: String,
        /// The scale (1, 1, 1 when absent).
        scale: Vector,
    },
}

/// A collision element of a link: a primitive at a pose in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Link-from-geometry pose.
    pub origin: Pose,
    /// The primitive.
    pub geometry: Geometry,
}

/// One link of the tree.
#[derive(Debug, Clone)]
pub struct Link {
    /// The link's name.
    pub name: String,
    /// Index of the joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
    /// Indices of the joints whose parent this link is.
    pub child_joints: Vec<usize>,
    /// Collision primitives.
    pub collisions: Vec<Collision>,
}

/// What to do with an independent joint value outside its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LimitMode {
    /// An out-of-limit value is an error.
    #[default]
    Strict,
    /// Out-of-limit values are clamped; each clamp is reported.
    Clamp,
}

/// One value that [`LimitMode::Clamp`] moved into the limits.
#[derive(Debug, Clone, PartialEq)]
pub struct ClampedJoint {
    /// Index in the configuration (the model's joint order).
    pub index: usize,
    /// The joint's name.
    pub joint: String,
    /// The value given.
    pub requested: f64,
    /// The value used.
    pub applied: f64,
}

/// The result of forward kinematics: a pose per link, and the clamps made.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPoses {
    /// `poses[i]` is the pose of link `i` (see [`HandModel::links`]) in the
    /// frame FK was computed in (the root frame, or the world frame of
    /// [`HandModel::fk_in_world`]).
    pub poses: Vec<Pose>,
    /// Values clamped into their limits (empty in strict mode).
    pub clamped: Vec<ClampedJoint>,
}

/// A validated kinematic tree loaded from URDF.
#[derive(Debug, Clone)]
pub struct HandModel {
    name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    root: usize,
    /// Joint indices in parent-before-child order.
    order: Vec<usize>,
    /// Independent movable joints (the configuration order).
    dofs: Vec<usize>,
    /// For each joint: its index in the configuration, if independent.
    dof_of_joint: Vec<Option<usize>>,
    /// Movable joints (the order of [`HandModel::fk_all_joints`]).
    movable: Vec<usize>,
    /// For each joint: the dof it finally depends on, with the composed
    /// multiplier and offset (`q = m * q_dof + o`). `None` for fixed joints.
    drive: Vec<Option<(usize, f64, f64)>>,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
    /// The folder of the URDF file it was loaded from (relative mesh
    /// names are relative to it); `None` for a model parsed from text.
    urdf_dir: Option<PathBuf>,
    /// Package search directories of its `package://` mesh names, searched
    /// before the environment's ([`HandModel::with_package_dirs`]).
    package_dirs: Vec<PathBuf>,
    /// The released mimic joints with their relation before the release.
    released: Vec<(usize, Mimic)>,
}

fn finite3(joint: &str, field: &'static str, v: [f64; 3]) -> Result<Vector> {
    for x in v {
        if !x.is_finite() {
            return Err(Error::NonFiniteJointValue {
                joint: joint.to_owned(),
                field,
                value: x,
            });
        }
    }
    Ok(Vector::new(v[0], v[1], v[2]))
}

/// The configuration order and the mimic resolution of a joint list: the
/// movable joints, the independent ones (configuration order), each joint's
/// configuration index, and each joint's drive `(dof, multiplier, offset)`.
type Drives = (
    Vec<usize>,
    Vec<usize>,
    Vec<Option<usize>>,
    Vec<Option<(usize, f64, f64)>>,
);

fn resolve_drives(joints: &[Joint]) -> Result<Drives> {
    let movable: Vec<usize> = (0..joints.len())
        .filter(|&j| joints[j].kind.is_movable())
        .collect();
    let dofs: Vec<usize> = movable
        .iter()
        .copied()
        .filter(|&j| joints[j].mimic.is_none())
        .collect();
    let mut dof_of_joint = vec![None; joints.len()];
    for (d, &j) in dofs.iter().enumerate() {
        dof_of_joint[j] = Some(d);
    }
    let mut drive = vec![None; joints.len()];
    for &j in &movable {
        let (mut m, mut o, mut cur) = (1.0, 0.0, j);
        let mut steps = 0;
        while let Some(mm) = joints[cur].mimic {
            // q_cur = mm.m * q_leader + mm.o ; q_j = m * q_cur + o
            o += m * mm.offset;
            m *= mm.multiplier;
            cur = mm.leader;
            steps += 1;
            if steps > joints.len() {
                return Err(Error::InvalidMimic {
                    joint: joints[j].name.clone(),
                    leader: joints[cur].name.clone(),
                    reason: "mimic relations form a cycle",
                });
            }
        }
        let d = dof_of_joint[cur].ok_or_else(|| Error::InvalidMimic {
            joint: joints[j].name.clone(),
            leader: joints[cur].name.clone(),
            reason: "the leader is not an independent joint",
        })?;
        drive[j] = Some((d, m, o));
    }
    Ok((movable, dofs, dof_of_joint, drive))
}

/// The URDF `rpy` convention: fixed-axis roll about x, then pitch about y,
/// then yaw about z, i.e. `R = Rz(yaw) * Ry(pitch) * Rx(roll)`.
pub fn rotation_from_rpy(roll: f64, pitch: f64, yaw: f64) -> Rotation {
    Rotation::from_rotation_z(yaw)
        * Rotation::from_rotation_y(pitch)
        * Rotation::from_rotation_x(roll)
}

fn pose_from_urdf(joint: &str, p: &urdf_rs::Pose) -> Result<Pose> {
    let t = finite3(joint, "origin.xyz", p.xyz.0)?;
    let r = finite3(joint, "origin.rpy", p.rpy.0)?;
    Ok(Pose::from_parts(t, rotation_from_rpy(r.x, r.y, r.z)))
}

fn geometry_from_urdf(link: &str, g: &urdf_rs::Geometry) -> Result<Geometry> {
    let check = |field: &'static str, v: f64| -> Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(Error::InvalidGeometry {
                link: link.to_owned(),
                field,
                value: v,
            })
        }
    };
    Ok(match g {
        urdf_rs::Geometry::Box { size } => Geometry::Box {
            size: Vector::new(
                check("box.size", size.0[0])?,
                check("box.size", size.0[1])?,
                check("box.size", size.0[2])?,
            ),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius: check("cylinder.radius", *radius)?,
            length: check("cylinder.length", *length)?,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
            radius: check("capsule.radius", *radius)?,
            length: check("capsule.length", *length)?,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
            radius: check("sphere.radius", *radius)?,
        },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let s = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
            Geometry::Mesh {
                filename: filename.clone(),
                scale: Vector::new(
                    check("mesh.scale", s[0].abs())?,
                    check("mesh.scale", s[1].abs())?,
                    check("mesh.scale", s[2].abs())?,
                ),
            }
        }
    })
}

impl HandModel {
    /// Loads and validates a URDF file.
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read, and every error of
    /// [`HandModel::from_urdf_str`].
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(Self::from_urdf_str(&crate::error::read_text(path)?)?.with_urdf_dir(dir))
    }

    /// The folder of the URDF file the model was loaded from
    /// ([`HandModel::from_urdf_file`] keeps it): the base of the relative
    /// mesh file names of [`Geometry::Mesh`]. `None` for a model parsed
    /// from text, unless given with [`HandModel::with_urdf_dir`].
    pub fn urdf_dir(&self) -> Option<&Path> {
        self.urdf_dir.as_deref()
    }

    /// The same model with `dir` as the folder its relative mesh file
    /// names are relative to (for a URDF parsed from text).
    pub fn with_urdf_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.urdf_dir = Some(dir.into());
        self
    }

    /// The package search directories of the model's `package://PKG/...`
    /// mesh names ([`HandModel::with_package_dirs`]); the geometry crate
    /// searches them in order, then those of the environment variable
    /// `PREFGRASP_PACKAGE_PATH`.
    pub fn package_dirs(&self) -> &[PathBuf] {
        &self.package_dirs
    }

    /// The same model with these package search directories (as ROS's
    /// `ROS_PACKAGE_PATH`: a directory named like a package is its root).
    pub fn with_package_dirs<P: Into<PathBuf>>(
        mut self,
        dirs: impl IntoIterator<Item = P>,
    ) -> Self {
        self.package_dirs = dirs.into_iter().map(Into::into).collect();
        self
    }

    /// The same model with the mimic joint `joint` made independent: a jaw
    /// that follows another through a gear or a linkage on the real gripper,
    /// driven on its own so that it can close until it touches (a hand
    /// description's `released_mimics`). Each joint of `followers` must
    /// follow the same leader as `joint`; it is re-attached to `joint` with
    /// the same relation to the old leader's value
    /// (`q_f = m_f * q_l + o_f`, `q_l = (q_j - o_j) / m_j`), so the linkage
    /// of the released side stays as the URDF closes it. The new
    /// independent joint takes its place in the configuration order (the
    /// URDF order of the independent joints).
    ///
    /// # Errors
    /// [`Error::UnknownJoint`]; [`Error::InvalidMimic`] when `joint` is not
    /// a mimic joint, its multiplier is 0, or a follower does not follow
    /// the same leader (or is `joint` itself).
    pub fn with_released_mimic(mut self, joint: &str, followers: &[&str]) -> Result<Self> {
        let j = self.joint_index(joint)?;
        let Some(mj) = self.joints[j].mimic else {
            return Err(Error::InvalidMimic {
                joint: joint.to_owned(),
                leader: String::new(),
                reason: "only a mimic joint can be released",
            });
        };
        if mj.multiplier == 0.0 {
            return Err(Error::InvalidMimic {
                joint: joint.to_owned(),
                leader: self.joints[mj.leader].name.clone(),
                reason: "a joint with multiplier 0 cannot be released",
            });
        }
        let mut reattached = Vec::with_capacity(followers.len());
        for &f in followers {
            let fi = self.joint_index(f)?;
            match self.joints[fi].mimic {
                Some(mf) if fi != j && mf.leader == mj.leader => reattached.push((fi, mf)),
                _ => {
                    return Err(Error::InvalidMimic {
                        joint: f.to_owned(),
                        leader: self.joints[mj.leader].name.clone(),
                        reason: "a follower of a released joint must follow the same leader",
                    });
                }
            }
        }
        self.joints[j].mimic = None;
        self.released.push((j, mj));
        for (fi, mf) in reattached {
            let multiplier = mf.multiplier / mj.multiplier;
            self.joints[fi].mimic = Some(Mimic {
                leader: j,
                multiplier,
                offset: mf.offset - multiplier * mj.offset,
            });
        }
        let (movable, dofs, dof_of_joint, drive) = resolve_drives(&self.joints)?;
        self.movable = movable;
        self.dofs = dofs;
        self.dof_of_joint = dof_of_joint;
        self.drive = drive;
        Ok(self)
    }

    /// The mimic joints released by [`HandModel::with_released_mimic`], in
    /// the order released, each with the `<mimic>` relation it had.
    pub fn released_mimics(&self) -> &[(usize, Mimic)] {
        &self.released
    }

    /// Parses and validates URDF text.
    ///
    /// # Errors
    /// [`Error::UrdfParse`] for malformed XML or URDF; the validation errors
    /// ([`Error::LinkWithTwoParents`], [`Error::MissingLink`],
    /// [`Error::Cycle`], [`Error::MultipleRoots`], [`Error::ZeroAxis`],
    /// [`Error::JointLimitInverted`], [`Error::NonFiniteJointValue`],
    /// [`Error::InvalidMimic`], ...) name the joint or link at fault.
    pub fn from_urdf_str(text: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| Error::UrdfParse {
            message: e.to_string(),
        })?;
        Self::from_urdf_robot(&robot)
    }

    /// Builds and validates a model from an already parsed urdf-rs robot.
    ///
    /// # Errors
    /// As [`HandModel::from_urdf_str`], without the parse errors.
    pub fn from_urdf_robot(robot: &urdf_rs::Robot) -> Result<Self> {
        if robot.links.is_empty() {
            return Err(Error::NoLinks);
        }
        let mut link_index = HashMap::new();
        let mut links = Vec::with_capacity(robot.links.len());
        for l in &robot.links {
            if link_index.insert(l.name.clone(), links.len()).is_some() {
                return Err(Error::DuplicateLink {
                    link: l.name.clone(),
                });
            }
            let mut collisions = Vec::with_capacity(l.collision.len());
            for c in &l.collision {
                let origin =
                    pose_from_urdf(&l.name, &c.origin).map_err(|_| Error::InvalidGeometry {
                        link: l.name.clone(),
                        field: "collision.origin",
                        value: f64::NAN,
                    })?;
                collisions.push(Collision {
                    origin,
                    geometry: geometry_from_urdf(&l.name, &c.geometry)?,
                });
            }
            links.push(Link {
                name: l.name.clone(),
                parent_joint: None,
                child_joints: Vec::new(),
                collisions,
            });
        }

        let mut joint_index = HashMap::new();
        let mut joints = Vec::with_capacity(robot.joints.len());
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_index.insert(j.name.clone(), ji).is_some() {
                return Err(Error::DuplicateJoint {
                    joint: j.name.clone(),
                });
            }
            let find = |role: &'static str, name: &str| {
                link_index
                    .get(name)
                    .copied()
                    .ok_or_else(|| Error::MissingLink {
                        joint: j.name.clone(),
                        role,
                        link: name.to_owned(),
                    })
            };
            let parent = find("parent", &j.parent.link)?;
            let child = find("child", &j.child.link)?;
            if parent == child {
                return Err(Error::SelfLoop {
                    joint: j.name.clone(),
                    link: j.child.link.clone(),
                });
            }
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                ref other => {
                    return Err(Error::UnsupportedJointType {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    });
                }
            };
            let origin = pose_from_urdf(&j.name, &j.origin)?;
            let raw_axis = finite3(&j.name, "axis", j.axis.xyz.0)?;
            let axis = if kind.is_movable() {
                let n = raw_axis.length();
                if n == 0.0 {
                    return Err(Error::ZeroAxis {
                        joint: j.name.clone(),
                    });
                }
                raw_axis / n
            } else if raw_axis.length() > 0.0 {
                raw_axis.normalize()
            } else {
                Vector::X
            };
            let limits = match kind {
                JointKind::Revolute | JointKind::Prismatic => {
                    let (lo, hi) = (j.limit.lower, j.limit.upper);
                    if lo.is_nan() {
                        return Err(Error::NonFiniteJointValue {
                            joint: j.name.clone(),
                            field: "limit.lower",
                            value: lo,
                        });
                    }
                    if hi.is_nan() {
                        return Err(Error::NonFiniteJointValue {
                            joint: j.name.clone(),
                            field: "limit.upper",
                            value: hi,
                        });
                    }
                    if lo > hi {
                        return Err(Error::JointLimitInverted {
                            joint: j.name.clone(),
                            lower: lo,
                            upper: hi,
                        });
                    }
                    Limits {
                        lower: lo,
                        upper: hi,
                    }
                }
                _ => Limits::UNLIMITED,
            };
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                parent,
                child,
                origin,
                axis,
                limits,
                mimic: None,
            });
        }

        // Mimic relations (resolved after every joint is known).
        for (ji, j) in robot.joints.iter().enumerate() {
            let Some(m) = &j.mimic else { continue };
            if !joints[ji].kind.is_movable() {
                continue; // a mimic tag on a fixed joint has no effect
            }
            let leader = *joint_index
                .get(&m.joint)
                .ok_or_else(|| Error::InvalidMimic {
                    joint: j.name.clone(),
                    leader: m.joint.clone(),
                    reason: "no joint of that name",
                })?;
            if leader == ji {
                return Err(Error::InvalidMimic {
                    joint: j.name.clone(),
                    leader: m.joint.clone(),
                    reason: "a joint cannot mimic itself",
                });
            }
            if !joints[leader].kind.is_movable() {
                return Err(Error::InvalidMimic {
                    joint: j.name.clone(),
                    leader: m.joint.clone(),
                    reason: "the leader is a fixed joint",
                });
            }
            let multiplier = m.multiplier.unwrap_or(1.0);
            let offset = m.offset.unwrap_or(0.0);
            if !multiplier.is_finite() {
                return Err(Error::NonFiniteJointValue {
                    joint: j.name.clone(),
                    field: "mimic.multiplier",
                    value: multiplier,
                });
            }
            if !offset.is_finite() {
                return Err(Error::NonFiniteJointValue {
                    joint: j.name.clone(),
                    field: "mimic.offset",
                    value: offset,
                });
            }
            joints[ji].mimic = Some(Mimic {
                leader,
                multiplier,
                offset,
            });
        }

        // Tree structure: one parent per link.
        for (ji, j) in joints.iter().enumerate() {
            let child = &mut links[j.child];
            if let Some(first) = child.parent_joint {
                return Err(Error::LinkWithTwoParents {
                    link: child.name.clone(),
                    first_joint: joints[first].name.clone(),
                    second_joint: j.name.clone(),
                });
            }
            child.parent_joint = Some(ji);
            links[j.parent].child_joints.push(ji);
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| links[i].parent_joint.is_none())
            .collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(Error::Cycle {
                    link: links[0].name.clone(),
                });
            }
            [r] => *r,
            [a, b, ..] => {
                return Err(Error::MultipleRoots {
                    count: roots.len(),
                    first: links[*a].name.clone(),
                    second: links[*b].name.clone(),
                });
            }
        };
        // Breadth-first from the root; unreached links lie on a cycle.
        let mut order = Vec::with_capacity(joints.len());
        let mut reached = vec![false; links.len()];
        reached[root] = true;
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(l) = queue.pop_front() {
            for &ji in &links[l].child_joints {
                order.push(ji);
                let c = joints[ji].child;
                reached[c] = true;
                queue.push_back(c);
            }
        }
        if let Some(l) = reached.iter().position(|r| !r) {
            return Err(Error::Cycle {
                link: links[l].name.clone(),
            });
        }

        let (movable, dofs, dof_of_joint, drive) = resolve_drives(&joints)?;

        Ok(Self {
            name: robot.name.clone(),
            links,
            joints,
            root,
            order,
            dofs,
            dof_of_joint,
            movable,
            drive,
            link_index,
            joint_index,
            urdf_dir: None,
            package_dirs: Vec::new(),
            released: Vec::new(),
        })
    }

    /// The robot's name from the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// All links, in URDF order.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All joints, in URDF order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Index of the root link.
    pub fn root(&self) -> usize {
        self.root
    }

    /// Index of a link by name.
    ///
    /// # Errors
    /// [`Error::UnknownLink`].
    pub fn link_index(&self, name: &str) -> Result<usize> {
        self.link_index
            .get(name)
            .copied()
            .ok_or_else(|| Error::UnknownLink {
                link: name.to_owned(),
            })
    }

    /// Index (into [`HandModel::joints`]) of a joint by name.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`].
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joint_index
            .get(name)
            .copied()
            .ok_or_else(|| Error::UnknownJoint {
                joint: name.to_owned(),
            })
    }

    /// Number of independent joints (the length of a configuration).
    pub fn dof(&self) -> usize {
        self.dofs.len()
    }

    /// Indices (into [`HandModel::joints`]) of the independent joints, in
    /// configuration order.
    pub fn dof_joints(&self) -> &[usize] {
        &self.dofs
    }

    /// The configuration index of a joint, if it is independent.
    pub fn dof_of_joint(&self, joint: usize) -> Option<usize> {
        self.dof_of_joint.get(joint).copied().flatten()
    }

    /// The independent joint that drives `joint` and how:
    /// `q_joint = multiplier * q[dof] + offset` as `(dof, multiplier,
    /// offset)`; `None` for fixed joints.
    pub fn drive_of_joint(&self, joint: usize) -> Option<(usize, f64, f64)> {
        self.drive.get(joint).copied().flatten()
    }

    /// Names of the independent joints, in configuration order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.dofs
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// Limits of the independent joints, in configuration order.
    pub fn dof_limits(&self) -> Vec<Limits> {
        self.dofs.iter().map(|&j| self.joints[j].limits).collect()
    }

    /// Indices of every movable joint (mimic joints included), in URDF order:
    /// the order of [`HandModel::fk_all_joints`].
    pub fn movable_joints(&self) -> &[usize] {
        &self.movable
    }

    /// The neutral configuration: every independent joint at 0, clamped into
    /// its limits.
    pub fn neutral_configuration(&self) -> Vec<f64> {
        self.dofs
            .iter()
            .map(|&j| self.joints[j].limits.clamp(0.0))
            .collect()
    }

    /// Every independent joint at the middle of its limits (0 for unlimited
    /// joints).
    pub fn mid_configuration(&self) -> Vec<f64> {
        self.dofs
            .iter()
            .map(|&j| {
                let l = self.joints[j].limits;
                if l.lower.is_finite() && l.upper.is_finite() {
                    0.5 * (l.lower + l.upper)
                } else {
                    l.clamp(0.0)
                }
            })
            .collect()
    }

    /// A configuration from `(joint name, value)` pairs; joints not named
    /// keep their [neutral](HandModel::neutral_configuration) value.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`], [`Error::MimicJointSet`] for a joint that
    /// follows another, [`Error::JointGivenTwice`]; values are checked later,
    /// by FK.
    pub fn configuration_by_name<'a>(
        &self,
        values: impl IntoIterator<Item = (&'a str, f64)>,
    ) -> Result<Vec<f64>> {
        let mut q = self.neutral_configuration();
        let mut seen = vec![false; q.len()];
        for (name, v) in values {
            let j = self.joint_index(name)?;
            if let Some(m) = self.joints[j].mimic {
                return Err(Error::MimicJointSet {
                    joint: name.to_owned(),
                    leader: self.joints[m.leader].name.clone(),
                });
            }
            let Some(d) = self.dof_of_joint[j] else {
                continue; // a fixed joint has no value; ignore it
            };
            if std::mem::replace(&mut seen[d], true) {
                return Err(Error::JointGivenTwice {
                    joint: name.to_owned(),
                });
            }
            q[d] = v;
        }
        Ok(q)
    }

    /// Checks a configuration (length, finiteness, limits) and returns the
    /// values to use, clamped in [`LimitMode::Clamp`].
    ///
    /// # Errors
    /// [`Error::ConfigurationLength`], [`Error::NonFiniteJoint`],
    /// [`Error::OutOfLimits`] (strict mode).
    pub fn check_configuration(
        &self,
        q: &[f64],
        mode: LimitMode,
        clamped: &mut Vec<ClampedJoint>,
    ) -> Result<()> {
        if q.len() != self.dofs.len() {
            return Err(Error::ConfigurationLength {
                expected: self.dofs.len(),
                got: q.len(),
            });
        }
        for (d, (&j, &v)) in self.dofs.iter().zip(q).enumerate() {
            let joint = &self.joints[j];
            if !v.is_finite() {
                return Err(Error::NonFiniteJoint {
                    joint: joint.name.clone(),
                    value: v,
                });
            }
            if !joint.limits.contains(v) {
                match mode {
                    LimitMode::Strict => {
                        return Err(Error::OutOfLimits {
                            joint: joint.name.clone(),
                            value: v,
                            lower: joint.limits.lower,
                            upper: joint.limits.upper,
                        });
                    }
                    LimitMode::Clamp => clamped.push(ClampedJoint {
                        index: d,
                        joint: joint.name.clone(),
                        requested: v,
                        applied: joint.limits.clamp(v),
                    }),
                }
            }
        }
        Ok(())
    }

    /// The value of every joint (fixed joints 0) for configuration `q`,
    /// without checks. `q` must have [`HandModel::dof`] values.
    fn joint_values_unchecked(&self, q: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.drive.iter().map(|d| match d {
            Some((dof, m, o)) => m * q[*dof] + o,
            None => 0.0,
        }));
    }

    /// The value of every joint of [`HandModel::joints`] (0 for fixed
    /// joints) for a configuration, mimic joints following their leaders.
    ///
    /// # Errors
    /// As [`HandModel::fk`].
    pub fn joint_values(
        &self,
        q: &[f64],
        mode: LimitMode,
    ) -> Result<(Vec<f64>, Vec<ClampedJoint>)> {
        let mut clamped = Vec::new();
        self.check_configuration(q, mode, &mut clamped)?;
        let mut q = q.to_vec();
        for c in &clamped {
            q[c.index] = c.applied;
        }
        let mut values = Vec::new();
        self.joint_values_unchecked(&q, &mut values);
        Ok((values, clamped))
    }

    /// Forward kinematics in the root frame: the pose of every link for a
    /// configuration in the model's joint order.
    ///
    /// # Errors
    /// [`Error::ConfigurationLength`], [`Error::NonFiniteJoint`], and in
    /// strict mode [`Error::OutOfLimits`].
    pub fn fk(&self, q: &[f64], mode: LimitMode) -> Result<LinkPoses> {
        self.fk_in_world(&Pose::IDENTITY, q, mode)
    }

    /// Forward kinematics with the root link placed at `base` (world from
    /// root).
    ///
    /// # Errors
    /// As [`HandModel::fk`], and [`Error::InvalidPose`] for a non-finite or
    /// non-unit-quaternion base.
    pub fn fk_in_world(&self, base: &Pose, q: &[f64], mode: LimitMode) -> Result<LinkPoses> {
        let mut out = LinkPoses {
            poses: Vec::new(),
            clamped: Vec::new(),
        };
        let mut scratch = Vec::new();
        self.fk_into(base, q, mode, &mut scratch, &mut out)?;
        Ok(out)
    }

    /// Forward kinematics into caller-owned buffers (no allocation once the
    /// buffers have grown): the streaming form of [`HandModel::fk_in_world`].
    /// `scratch` holds the joint values.
    ///
    /// # Errors
    /// As [`HandModel::fk_in_world`]; on error `out` is unspecified.
    pub fn fk_into(
        &self,
        base: &Pose,
        q: &[f64],
        mode: LimitMode,
        scratch: &mut Vec<f64>,
        out: &mut LinkPoses,
    ) -> Result<()> {
        check_pose("base", base)?;
        self.checked_joint_values(q, mode, scratch, &mut out.clamped)?;
        self.propagate(base, scratch, &mut out.poses);
        Ok(())
    }

    /// The joints whose motion places `links`: those on the paths from the
    /// root to each, in parent-before-child order (the input of
    /// [`HandModel::fk_links_into`]). Unknown link indices place nothing.
    pub fn joints_placing(&self, links: &[usize]) -> Vec<usize> {
        let mut needed = vec![false; self.joints.len()];
        for &l in links {
            let mut cur = l;
            while let Some(j) = self.links.get(cur).and_then(|l| l.parent_joint) {
                if std::mem::replace(&mut needed[j], true) {
                    break;
                }
                cur = self.joints[j].parent;
            }
        }
        self.order.iter().copied().filter(|&j| needed[j]).collect()
    }

    /// [`HandModel::fk_into`] for some links only: the poses of the root
    /// and of the children of `joints` (from [`HandModel::joints_placing`]),
    /// each the same to the bit as [`HandModel::fk_into`]'s; every other
    /// link's pose is left at the identity. A finger's links cost a finger's
    /// chain instead of the whole hand (settling places one finger at a
    /// time). The configuration is checked as a whole, as by
    /// [`HandModel::fk_into`].
    ///
    /// # Errors
    /// As [`HandModel::fk_in_world`]; [`Error::UnknownLink`] for a joint
    /// index out of range; on error `out` is unspecified.
    pub fn fk_links_into(
        &self,
        base: &Pose,
        q: &[f64],
        mode: LimitMode,
        joints: &[usize],
        scratch: &mut Vec<f64>,
        out: &mut LinkPoses,
    ) -> Result<()> {
        check_pose("base", base)?;
        if let Some(&bad) = joints.iter().find(|&&j| j >= self.joints.len()) {
            return Err(Error::UnknownLink {
                link: format!("(the child of joint #{bad})"),
            });
        }
        self.checked_joint_values(q, mode, scratch, &mut out.clamped)?;
        let poses = &mut out.poses;
        poses.clear();
        poses.resize(self.links.len(), Pose::IDENTITY);
        poses[self.root] = *base;
        for &ji in joints {
            let j = &self.joints[ji];
            let motion = joint_motion(j, scratch[ji]);
            poses[j.child] = poses[j.parent] * j.origin * motion;
        }
        Ok(())
    }

    /// Checks `q` (recording the values clamped into `clamped`) and writes
    /// every joint's value, the clamped ones applied, into `values`: the
    /// first step of [`HandModel::fk_into`] and
    /// [`HandModel::fk_links_into`].
    fn checked_joint_values(
        &self,
        q: &[f64],
        mode: LimitMode,
        values: &mut Vec<f64>,
        clamped: &mut Vec<ClampedJoint>,
    ) -> Result<()> {
        clamped.clear();
        self.check_configuration(q, mode, clamped)?;
        if clamped.is_empty() {
            self.joint_values_unchecked(q, values);
        } else {
            let mut qc = q.to_vec();
            for c in clamped.iter() {
                qc[c.index] = c.applied;
            }
            self.joint_values_unchecked(&qc, values);
        }
        Ok(())
    }

    /// Forward kinematics from one value per *movable* joint (mimic joints
    /// included, in the order of [`HandModel::movable_joints`]), ignoring
    /// `<mimic>` tags and limits. This is the "independent" configuration of
    /// tools such as pinocchio.
    ///
    /// # Errors
    /// [`Error::ConfigurationLength`], [`Error::NonFiniteJoint`].
    pub fn fk_all_joints(&self, values: &[f64]) -> Result<LinkPoses> {
        if values.len() != self.movable.len() {
            return Err(Error::ConfigurationLength {
                expected: self.movable.len(),
                got: values.len(),
            });
        }
        let mut all = vec![0.0; self.joints.len()];
        for (&j, &v) in self.movable.iter().zip(values) {
            if !v.is_finite() {
                return Err(Error::NonFiniteJoint {
                    joint: self.joints[j].name.clone(),
                    value: v,
                });
            }
            all[j] = v;
        }
        let mut poses = Vec::new();
        self.propagate(&Pose::IDENTITY, &all, &mut poses);
        Ok(LinkPoses {
            poses,
            clamped: Vec::new(),
        })
    }

    /// Link poses from one value per joint of [`HandModel::joints`].
    fn propagate(&self, base: &Pose, values: &[f64], poses: &mut Vec<Pose>) {
        poses.clear();
        poses.resize(self.links.len(), Pose::IDENTITY);
        poses[self.root] = *base;
        for &ji in &self.order {
            let j = &self.joints[ji];
            let motion = joint_motion(j, values[ji]);
            poses[j.child] = poses[j.parent] * j.origin * motion;
        }
    }

    /// The pose of link `link` relative to link `from` for a configuration
    /// (`from`-from-`link`).
    ///
    /// # Errors
    /// As [`HandModel::fk`].
    pub fn relative_pose(
        &self,
        from: usize,
        link: usize,
        q: &[f64],
        mode: LimitMode,
    ) -> Result<Pose> {
        let fk = self.fk(q, mode)?;
        let (a, b) = (
            fk.poses.get(from).ok_or_else(|| Error::UnknownLink {
                link: format!("#{from}"),
            })?,
            fk.poses.get(link).ok_or_else(|| Error::UnknownLink {
                link: format!("#{link}"),
            })?,
        );
        Ok(a.inv_mul(b))
    }

    /// Joint indices on the path from the root to `link`, root first.
    pub fn chain_to(&self, link: usize) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut cur = link;
        while let Some(j) = self.links.get(cur).and_then(|l| l.parent_joint) {
            chain.push(j);
            cur = self.joints[j].parent;
        }
        chain.reverse();
        chain
    }
}

/// The motion of a joint at value `q` (joint frame from child frame).
fn joint_motion(j: &Joint, q: f64) -> Pose {
    match j.kind {
        JointKind::Revolute | JointKind::Continuous => {
            Pose::from_rotation(Rotation::from_axis_angle(j.axis, q))
        }
        JointKind::Prismatic => Pose::from_translation(j.axis * q),
        JointKind::Fixed => Pose::IDENTITY,
    }
}

/// Checks that a pose is finite and its rotation a unit quaternion.
///
/// # Errors
/// [`Error::InvalidPose`].
pub fn check_pose(what: &'static str, p: &Pose) -> Result<()> {
    if !p.is_finite() {
        return Err(Error::InvalidPose {
            what,
            reason: "non-finite entries",
        });
    }
    if (p.rotation.length() - 1.0).abs() > 1e-6 {
        return Err(Error::InvalidPose {
            what,
            reason: "rotation is not a unit quaternion",
        });
    }
    Ok(())
}
