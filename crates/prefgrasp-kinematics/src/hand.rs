//! A hand: a URDF model together with its description, placed in the
//! object frame; grasp attributes from configurations and back.
//!
//! # Frames
//!
//! * **Object frame**: the frame of the grasped object (the cup stands at
//!   its origin, z up). Grasp attributes and [`HandConfiguration::base`]
//!   are expressed in it.
//! * **Root frame**: the URDF root link (the wrist for the human hand, the
//!   wrist mount / palm base for the robot hands). `base` is object-from-root.
//! * **Palm frame**: origin at the palm centre, z along the palm normal
//!   (out of the palm, toward the object), x forward (wrist -> fingertips,
//!   thumb -> opposing fingers), y = z x x. It is fixed in the palm link by
//!   the description.
//!
//! See `docs/frames.md` for a diagram.

use parry3d_f64::math::{Mat3, Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

use crate::attributes::{
    ATTRIBUTE_COUNT, AttributeBounds, CLOSURES, GraspAttributes, PALM_CENTRE, PALM_DIRECTION,
    WorkspaceBox,
};
use crate::description::{FingerRole, HandDescription};
use crate::error::{Error, Result};
use crate::model::{HandModel, JointKind, LimitMode, LinkPoses, check_pose};

/// A hand's pose in the object frame and its joint configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandConfiguration {
    /// Object-from-root pose of the hand's root link.
    pub base: Pose,
    /// One value per independent joint, in the model's joint order.
    pub joints: Vec<f64>,
}

/// One joint driven by a finger's closure: `q = open + c * (closed - open)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerJoint {
    /// Index into [`HandModel::joints`].
    pub joint: usize,
    /// Index in the configuration.
    pub dof: usize,
    /// Value at closure 0.
    pub open: f64,
    /// Value at closure 1.
    pub closed: f64,
}

impl FingerJoint {
    /// The joint value at closure `c`.
    pub fn value(&self, c: f64) -> f64 {
        self.open + c * (self.closed - self.open)
    }
}

/// A resolved finger of a [`Hand`].
#[derive(Debug, Clone, PartialEq)]
pub struct Finger {
    /// The finger's name.
    pub name: String,
    /// The roles it serves.
    pub roles: Vec<FingerRole>,
    /// Index of the fingertip link.
    pub tip_link: usize,
    /// The fingertip point in the tip link frame.
    pub tip_offset: Vector,
    /// The closure-driven joints, proximal first.
    pub joints: Vec<FingerJoint>,
    /// Every joint on the chain from the root to the tip link, root first.
    pub chain: Vec<usize>,
    /// The closure interval within `[0, 1]` that keeps every driven joint
    /// inside its limits.
    pub closure_limits: (f64, f64),
}

impl Finger {
    /// The least-squares closure of this finger in configuration `q`:
    /// the `c` minimising `sum_j (q_j - open_j - c (closed_j - open_j))^2`.
    /// Not clamped: a hyper-extended human finger gives `c < 0`.
    pub fn closure(&self, q: &[f64]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for j in &self.joints {
            let span = j.closed - j.open;
            num += (q[j.dof] - j.open) * span;
            den += span * span;
        }
        num / den
    }

    /// Whether the finger serves `role`.
    pub fn serves(&self, role: FingerRole) -> bool {
        self.roles.contains(&role)
    }
}

/// A hand model with its description, validated together.
#[derive(Debug, Clone)]
pub struct Hand {
    /// The kinematic tree.
    pub model: HandModel,
    /// The description it was built from.
    pub description: HandDescription,
    /// The fingers, in description order.
    pub fingers: Vec<Finger>,
    palm_link: usize,
    palm_frame: Pose,
    rest: Vec<f64>,
}

fn vec3(field: impl Fn() -> String, v: [f64; 3]) -> Result<Vector> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector::from_array(v))
    } else {
        Err(Error::InvalidDescription {
            field: field(),
            reason: format!("{v:?} is not finite"),
        })
    }
}

/// The rotation whose z axis is `normal` and whose x axis is the part of
/// `forward` orthogonal to it. `None` if they are (nearly) parallel or zero.
pub fn frame_from_normal_forward(normal: Vector, forward: Vector) -> Option<Rotation> {
    let z = normal.try_normalize()?;
    let proj = forward - z * forward.dot(z);
    if !proj.is_finite() || proj.length() <= 1e-9 * forward.length() {
        return None;
    }
    let x = proj.normalize();
    let y = z.cross(x);
    Some(Rotation::from_mat3(&Mat3::from_cols(x, y, z)).normalize())
}

impl Hand {
    /// Combines a model and a description and checks them against each other.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] naming the field: unknown palm or tip
    /// link, zero or parallel palm normal and forward, a finger joint that is
    /// unknown, fixed, a mimic joint, listed twice or off the finger's chain,
    /// `open == closed`, a closure interval that leaves the joint limits
    /// everywhere in `[0, 1]`, a role (thumb, index, middle) no finger
    /// serves, a rest value that is unknown, driven, non-finite or out of
    /// limits.
    pub fn new(model: HandModel, description: HandDescription) -> Result<Self> {
        let d = &description;
        let invalid = |field: String, reason: String| Error::InvalidDescription { field, reason };
        if let Some(f) = d.contact_force
            && !(f.is_finite() && f > 0.0)
        {
            return Err(invalid(
                "contact_force".into(),
                format!("{f} N must be finite and positive"),
            ));
        }
        let mut model = model;
        for (joint, followers) in &d.released_mimics {
            let followers: Vec<&str> = followers.iter().map(String::as_str).collect();
            model = model
                .with_released_mimic(joint, &followers)
                .map_err(|e| invalid(format!("released_mimics.{joint}"), e.to_string()))?;
        }
        let palm_link = model.link_index(&d.palm.link).map_err(|_| {
            invalid(
                "palm.link".into(),
                format!("no link `{}` in the URDF", d.palm.link),
            )
        })?;
        let centre = vec3(|| "palm.centre".into(), d.palm.centre)?;
        let normal = vec3(|| "palm.normal".into(), d.palm.normal)?;
        let forward = vec3(|| "palm.forward".into(), d.palm.forward)?;
        let rot = frame_from_normal_forward(normal, forward).ok_or_else(|| {
            invalid(
                "palm.normal/palm.forward".into(),
                "the normal must be non-zero and the forward direction not parallel to it".into(),
            )
        })?;
        let palm_frame = Pose::from_parts(centre, rot);

        if d.fingers.is_empty() {
            return Err(invalid(
                "fingers".into(),
                "a hand needs at least one finger".into(),
            ));
        }
        let mut driven = vec![false; model.dof()];
        let mut fingers = Vec::with_capacity(d.fingers.len());
        for (fi, f) in d.fingers.iter().enumerate() {
            let field = |s: &str| format!("fingers[{fi}] ({}).{s}", f.name);
            if f.name.is_empty() || d.fingers[..fi].iter().any(|g| g.name == f.name) {
                return Err(invalid(
                    field("name"),
                    "finger names must be non-empty and unique".into(),
                ));
            }
            if f.roles.is_empty() {
                return Err(invalid(
                    field("roles"),
                    "a finger must serve at least one role".into(),
                ));
            }
            let tip_link = model.link_index(&f.tip_link).map_err(|_| {
                invalid(
                    field("tip_link"),
                    format!("no link `{}` in the URDF", f.tip_link),
                )
            })?;
            let tip_offset = vec3(|| field("tip_offset"), f.tip_offset)?;
            let chain = model.chain_to(tip_link);
            if f.joints.is_empty() {
                return Err(invalid(
                    field("joints"),
                    "a finger needs at least one closure joint".into(),
                ));
            }
            let mut joints = Vec::with_capacity(f.joints.len());
            let (mut lo_c, mut hi_c) = (0.0_f64, 1.0_f64);
            for cj in &f.joints {
                let jf = || field(&format!("joints.{}", cj.joint));
                let j = model
                    .joint_index(&cj.joint)
                    .map_err(|_| invalid(jf(), "no joint of that name in the URDF".into()))?;
                let joint = &model.joints()[j];
                if joint.kind == JointKind::Fixed {
                    return Err(invalid(jf(), "a fixed joint cannot be driven".into()));
                }
                if joint.mimic.is_some() {
                    return Err(invalid(
                        jf(),
                        "a mimic joint follows its leader; list the leader instead".into(),
                    ));
                }
                if !chain.contains(&j) {
                    return Err(invalid(
                        jf(),
                        format!(
                            "the joint is not on the chain from the root to `{}`",
                            f.tip_link
                        ),
                    ));
                }
                let dof = model
                    .dof_of_joint(j)
                    .ok_or_else(|| invalid(jf(), "not an independent joint".into()))?;
                if std::mem::replace(&mut driven[dof], true) {
                    return Err(invalid(
                        jf(),
                        "the joint is driven by more than one finger entry".into(),
                    ));
                }
                if !(cj.open.is_finite() && cj.closed.is_finite()) {
                    return Err(invalid(
                        jf(),
                        format!("open {} / closed {} must be finite", cj.open, cj.closed),
                    ));
                }
                if cj.open == cj.closed {
                    return Err(invalid(jf(), "open and closed values must differ".into()));
                }
                let span = cj.closed - cj.open;
                let (a, b) = (
                    (joint.limits.lower - cj.open) / span,
                    (joint.limits.upper - cj.open) / span,
                );
                lo_c = lo_c.max(a.min(b));
                hi_c = hi_c.min(a.max(b));
                joints.push(FingerJoint {
                    joint: j,
                    dof,
                    open: cj.open,
                    closed: cj.closed,
                });
            }
            if lo_c > hi_c {
                return Err(invalid(
                    field("joints"),
                    "no closure in [0, 1] keeps every driven joint inside its limits".into(),
                ));
            }
            fingers.push(Finger {
                name: f.name.clone(),
                roles: f.roles.clone(),
                tip_link,
                tip_offset,
                joints,
                chain,
                closure_limits: (lo_c, hi_c),
            });
        }
        for role in FingerRole::ATTRIBUTE_ROLES {
            if !fingers.iter().any(|f| f.serves(role)) {
                return Err(invalid(
                    "fingers".into(),
                    format!("no finger serves the {} role", role.name()),
                ));
            }
        }

        let mut rest = model.neutral_configuration();
        for (name, &v) in &d.rest {
            let field = format!("rest.{name}");
            let j = model
                .joint_index(name)
                .map_err(|_| invalid(field.clone(), "no joint of that name".into()))?;
            let dof = model.dof_of_joint(j).ok_or_else(|| {
                invalid(
                    field.clone(),
                    "only independent joints have rest values".into(),
                )
            })?;
            if driven[dof] {
                return Err(invalid(
                    field,
                    "the joint is driven by a finger closure".into(),
                ));
            }
            if !model.joints()[j].limits.contains(v) {
                return Err(invalid(
                    field,
                    format!("{v} is not finite or outside the joint limits"),
                ));
            }
            rest[dof] = v;
        }

        Ok(Self {
            model,
            description,
            fingers,
            palm_link,
            palm_frame,
            rest,
        })
    }

    /// Loads a hand from URDF text and description TOML text.
    ///
    /// # Errors
    /// The errors of [`HandModel::from_urdf_str`],
    /// [`HandDescription::from_toml_str`] and [`Hand::new`].
    pub fn from_strs(urdf: &str, description_toml: &str) -> Result<Self> {
        Self::new(
            HandModel::from_urdf_str(urdf)?,
            HandDescription::from_toml_str(description_toml)?,
        )
    }

    /// Loads a hand from a URDF file and a description file.
    ///
    /// # Errors
    /// As [`Hand::from_strs`], and [`Error::Io`].
    pub fn from_files(
        urdf: impl AsRef<std::path::Path>,
        description: impl AsRef<std::path::Path>,
    ) -> Result<Self> {
        Self::new(
            HandModel::from_urdf_file(urdf)?,
            HandDescription::from_toml_file(description)?,
        )
    }

    /// The same hand with these package search directories for its
    /// `package://` meshes ([`HandModel::with_package_dirs`]): every link
    /// shape built from it (settling, contacts, pictures, physics) finds
    /// them there first, then through `PREFGRASP_PACKAGE_PATH`.
    pub fn with_package_dirs<P: Into<std::path::PathBuf>>(
        mut self,
        dirs: impl IntoIterator<Item = P>,
    ) -> Self {
        self.model = self.model.with_package_dirs(dirs);
        self
    }

    /// The hand's name (from the description).
    pub fn name(&self) -> &str {
        &self.description.name
    }

    /// Index of the palm link.
    pub fn palm_link(&self) -> usize {
        self.palm_link
    }

    /// Palm-link-from-palm-frame pose.
    pub fn palm_frame(&self) -> Pose {
        self.palm_frame
    }
    /// For each joint of the model, the finger whose closure moves it:
    /// directly (a driven joint of the finger) or through `<mimic>` (a
    /// follower of a driven joint, chains of followers included); `None`
    /// for joints no finger moves (the palm's, or free joints).
    pub fn joint_owners(&self) -> Vec<Option<usize>> {
        let joints = self.model.joints();
        let mut owner = vec![None; joints.len()];
        for (fi, f) in self.fingers.iter().enumerate() {
            for j in &f.joints {
                owner[j.joint] = Some(fi);
            }
        }
        // mimic chains (followers of followers): a few passes suffice
        for _ in 0..joints.len() {
            let mut changed = false;
            for (k, j) in joints.iter().enumerate() {
                if owner[k].is_none()
                    && let Some(m) = j.mimic
                    && let Some(o) = owner[m.leader]
                {
                    owner[k] = Some(o);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        owner
    }

    /// The configuration with every closure at 0 (open hand) and the rest
    /// values of the description.
    pub fn rest_configuration(&self) -> Vec<f64> {
        let mut q = self.rest.clone();
        for f in &self.fingers {
            for j in &f.joints {
                q[j.dof] = j.value(f.closure_limits.0.max(0.0));
            }
        }
        q
    }

    /// The closure of each attribute role (thumb, index, middle) in
    /// configuration `q`: the mean of the closures of the fingers serving
    /// the role. `q` must have [`HandModel::dof`] values.
    ///
    /// # Errors
    /// [`Error::ConfigurationLength`].
    pub fn role_closures(&self, q: &[f64]) -> Result<[f64; 3]> {
        if q.len() != self.model.dof() {
            return Err(Error::ConfigurationLength {
                expected: self.model.dof(),
                got: q.len(),
            });
        }
        let mut out = [0.0; 3];
        for (slot, role) in FingerRole::ATTRIBUTE_ROLES.iter().enumerate() {
            let (mut s, mut n) = (0.0, 0.0);
            for f in self.fingers.iter().filter(|f| f.serves(*role)) {
                s += f.closure(q);
                n += 1.0;
            }
            out[slot] = s / n;
        }
        Ok(out)
    }

    /// The closure each finger takes for role closures `(thumb, index,
    /// middle)`: the mean over the attribute roles it serves; ring and little
    /// fingers that serve no attribute role follow the middle closure.
    pub fn finger_closures(&self, role_closures: [f64; 3]) -> Vec<f64> {
        self.fingers
            .iter()
            .map(|f| {
                let slots: Vec<usize> = f.roles.iter().filter_map(|r| r.attribute_slot()).collect();
                if slots.is_empty() {
                    role_closures[2]
                } else {
                    slots.iter().map(|&s| role_closures[s]).sum::<f64>() / slots.len() as f64
                }
            })
            .collect()
    }

    /// The joint configuration for role closures `(thumb, index, middle)`:
    /// rest values for joints no closure drives. Not checked against limits
    /// (FK does that).
    pub fn joints_from_closures(&self, role_closures: [f64; 3]) -> Vec<f64> {
        let mut q = self.rest.clone();
        for (f, c) in self.fingers.iter().zip(self.finger_closures(role_closures)) {
            for j in &f.joints {
                q[j.dof] = j.value(c);
            }
        }
        q
    }

    /// Link poses in the object frame.
    ///
    /// # Errors
    /// As [`HandModel::fk_in_world`].
    pub fn link_poses(&self, config: &HandConfiguration, mode: LimitMode) -> Result<LinkPoses> {
        self.model.fk_in_world(&config.base, &config.joints, mode)
    }

    /// The palm frame (object-from-palm) given link poses in the object frame.
    pub fn palm_pose(&self, poses: &LinkPoses) -> Pose {
        poses.poses[self.palm_link] * self.palm_frame
    }

    /// The fingertip of every finger (object frame), in finger order.
    pub fn fingertips_from_poses(&self, poses: &LinkPoses) -> Vec<Vector> {
        self.fingers
            .iter()
            .map(|f| poses.poses[f.tip_link].transform_point(f.tip_offset))
            .collect()
    }

    /// The fingertip of every finger (object frame), in finger order.
    ///
    /// # Errors
    /// As [`HandModel::fk_in_world`] (strict limits).
    pub fn fingertips(&self, config: &HandConfiguration) -> Result<Vec<Vector>> {
        Ok(self.fingertips_from_poses(&self.link_poses(config, LimitMode::Strict)?))
    }

    /// The fingertip of each attribute role (thumb, index, middle): the mean
    /// of the tips of the fingers serving it (object frame). This is what the
    /// finger mapping compares between hands of different finger counts.
    ///
    /// # Errors
    /// As [`Hand::fingertips`].
    pub fn role_fingertips(&self, config: &HandConfiguration) -> Result<[Vector; 3]> {
        let tips = self.fingertips(config)?;
        let mut out = [Vector::ZERO; 3];
        for (slot, role) in FingerRole::ATTRIBUTE_ROLES.iter().enumerate() {
            let mut n = 0.0;
            for (f, t) in self.fingers.iter().zip(&tips) {
                if f.serves(*role) {
                    out[slot] += *t;
                    n += 1.0;
                }
            }
            out[slot] /= n;
        }
        Ok(out)
    }

    /// The grasp attributes of a configuration (strict joint limits).
    ///
    /// # Errors
    /// As [`Hand::attributes_with`].
    pub fn attributes(&self, config: &HandConfiguration) -> Result<GraspAttributes> {
        self.attributes_with(config, LimitMode::Strict)
    }

    /// The grasp attributes of a configuration: palm direction and centre
    /// from the palm frame in the object frame, one closure per role.
    ///
    /// # Errors
    /// [`Error::InvalidPose`] for a bad base pose, the configuration errors
    /// of [`HandModel::fk`].
    pub fn attributes_with(
        &self,
        config: &HandConfiguration,
        mode: LimitMode,
    ) -> Result<GraspAttributes> {
        let poses = self.link_poses(config, mode)?;
        let palm = self.palm_pose(&poses);
        let mut q = config.joints.clone();
        for c in &poses.clamped {
            q[c.index] = c.applied;
        }
        let closures = self.role_closures(&q)?;
        let dir = (palm.rotation * Vector::Z).normalize();
        GraspAttributes::new(dir, palm.translation, closures)
    }

    /// The root-from-palm pose at joint configuration `q`.
    ///
    /// # Errors
    /// As [`HandModel::fk`].
    pub fn root_from_palm(&self, q: &[f64], mode: LimitMode) -> Result<Pose> {
        let fk = self.model.fk(q, mode)?;
        Ok(fk.poses[self.palm_link] * self.palm_frame)
    }

    /// A configuration realising grasp attributes: closures -> joints, then
    /// the base pose that puts the palm centre and normal where the
    /// attributes say. The roll about the palm normal, which the attributes
    /// leave free, turns the palm's forward axis toward `forward_hint`
    /// (object frame; e.g. the operator's palm forward direction). If the
    /// hint is parallel to the palm direction, the object z axis is used,
    /// then the x axis.
    ///
    /// # Errors
    /// [`Error::InvalidAttribute`] for a non-finite hint; in strict mode
    /// [`Error::OutOfLimits`] when a closure leaves its finger's limits
    /// (clamped and realised in [`LimitMode::Clamp`]).
    pub fn configuration_from_attributes(
        &self,
        attributes: &GraspAttributes,
        forward_hint: Vector,
        mode: LimitMode,
    ) -> Result<HandConfiguration> {
        if !forward_hint.is_finite() {
            return Err(Error::InvalidAttribute {
                attribute: "forward_hint",
                reason: "not finite".into(),
            });
        }
        let mut joints = self.joints_from_closures(attributes.closures());
        let mut clamped = Vec::new();
        self.model
            .check_configuration(&joints, mode, &mut clamped)?;
        for c in &clamped {
            joints[c.index] = c.applied;
        }
        let dir = attributes.palm_direction();
        let rot = [forward_hint, Vector::Z, Vector::X]
            .into_iter()
            .find_map(|h| frame_from_normal_forward(dir, h))
            .ok_or_else(|| Error::InvalidAttribute {
                attribute: "palm_direction",
                reason: "cannot build a palm frame".into(),
            })?;
        let object_from_palm = Pose::from_parts(attributes.palm_centre(), rot);
        let root_from_palm = self.root_from_palm(&joints, LimitMode::Clamp)?;
        let base = object_from_palm * root_from_palm.inverse();
        Ok(HandConfiguration { base, joints })
    }

    /// The palm forward direction (object frame) of a configuration: the
    /// hint that makes [`Hand::configuration_from_attributes`] reproduce it.
    ///
    /// # Errors
    /// As [`Hand::link_poses`].
    pub fn palm_forward(&self, config: &HandConfiguration) -> Result<Vector> {
        let poses = self.link_poses(config, LimitMode::Clamp)?;
        Ok(self.palm_pose(&poses).rotation * Vector::X)
    }

    /// The closure interval of each attribute role (thumb, index, middle):
    /// the intersection of the intervals of the fingers serving it (and, for
    /// the middle role, of ring and little fingers that follow it).
    pub fn role_closure_limits(&self) -> [(f64, f64); 3] {
        let mut out = [(0.0_f64, 1.0_f64); 3];
        for f in &self.fingers {
            let slots: Vec<usize> = f.roles.iter().filter_map(|r| r.attribute_slot()).collect();
            let slots = if slots.is_empty() { vec![2] } else { slots };
            for s in slots {
                out[s].0 = out[s].0.max(f.closure_limits.0);
                out[s].1 = out[s].1.min(f.closure_limits.1);
            }
        }
        out
    }

    /// The bounds `L_a`, `U_a` of eq. 9, 11 and 14: the palm direction in
    /// `[-1, 1]^3` (its norm is a separate constraint), the palm centre in
    /// the workspace box, each closure in the interval its fingers' joint
    /// limits allow.
    ///
    /// # Errors
    /// [`Error::InvalidBounds`] for an invalid box, or when the fingers
    /// serving one role have disjoint closure intervals.
    pub fn attribute_bounds(&self, workspace: &WorkspaceBox) -> Result<AttributeBounds> {
        workspace.validate()?;
        let mut lower = [0.0; ATTRIBUTE_COUNT];
        let mut upper = [0.0; ATTRIBUTE_COUNT];
        for i in PALM_DIRECTION {
            lower[i] = -1.0;
            upper[i] = 1.0;
        }
        for (k, i) in PALM_CENTRE.enumerate() {
            lower[i] = workspace.min[k];
            upper[i] = workspace.max[k];
        }
        for ((lo, hi), i) in self.role_closure_limits().into_iter().zip(CLOSURES) {
            if lo > hi {
                return Err(Error::InvalidBounds {
                    field: crate::attributes::ATTRIBUTE_NAMES[i].to_owned(),
                    reason: "the fingers serving this role have no common closure interval".into(),
                });
            }
            lower[i] = lo;
            upper[i] = hi;
        }
        Ok(AttributeBounds { lower, upper })
    }

    /// The coupled gripper's command equivalent to `config` of a gripper
    /// whose second jaw the description released from its mimic
    /// (`[released_mimics]`): every released prismatic jaw `j` that followed
    /// a prismatic leader `l` on the same parent link along the opposite
    /// axis (the Franka hand's jaws) is put back on its relation
    /// `q_j = m q_l + o`, the leader at `q_l' = (q_l + q_j - o) / (1 + m)`,
    /// and the base moved along the leader's axis by `q_l - q_l'`: both
    /// jaws end where `config` has them (the centring close, docs/frames.md).
    /// The leader's value is what the real gripper is commanded to, the
    /// base what the arm is. A model without released jaws returns
    /// `config`.
    ///
    /// # Errors
    /// The errors of [`Hand::check_configuration`]; [`Error::InvalidMimic`]
    /// naming a released jaw that is not such a pair (a revolute linkage,
    /// as the Robotiq 2F-85's: its pads' height differs along the arc, so
    /// no base motion makes them coincide), or whose coupled command would
    /// leave the leader's limits.
    pub fn coupled_equivalent(&self, config: &HandConfiguration) -> Result<HandConfiguration> {
        self.check_configuration(config)?;
        let mut out = config.clone();
        let joints = self.model.joints();
        for &(j, m) in self.model.released_mimics() {
            let (jj, jl) = (&joints[j], &joints[m.leader]);
            let bad = |reason: &'static str| Error::InvalidMimic {
                joint: jj.name.clone(),
                leader: jl.name.clone(),
                reason,
            };
            if jj.kind != JointKind::Prismatic || jl.kind != JointKind::Prismatic {
                return Err(bad("only prismatic jaws have a coupled equivalent"));
            }
            if jj.parent != jl.parent {
                return Err(bad("the jaws must share their parent link"));
            }
            let (Some(dj), Some(dl)) = (
                self.model.dof_of_joint(j),
                self.model.dof_of_joint(m.leader),
            ) else {
                return Err(bad("the jaws must be independent joints"));
            };
            let axis_l = jl.origin.rotation * jl.axis;
            let axis_j = jj.origin.rotation * jj.axis;
            if (axis_l + axis_j).length() > 1e-9 || (1.0 + m.multiplier).abs() < 1e-12 {
                return Err(bad(
                    "the jaws must move along opposite directions of one axis",
                ));
            }
            let (ql, qj) = (out.joints[dl], out.joints[dj]);
            let lead = (ql + qj - m.offset) / (1.0 + m.multiplier);
            if !jl.limits.contains(lead) {
                return Err(bad("the coupled command leaves the leader's limits"));
            }
            // the shift, in the parent link's frame, then in the object's
            let poses = self
                .model
                .fk_in_world(&out.base, &out.joints, LimitMode::Clamp)?;
            let shift = poses.poses[jl.parent].rotation * (axis_l * (ql - lead));
            out.base = Pose::from_translation(shift) * out.base;
            out.joints[dl] = lead;
            out.joints[dj] = m.multiplier * lead + m.offset;
        }
        Ok(out)
    }

    /// Checks that a configuration has the right length, finite values and a
    /// valid base pose.
    ///
    /// # Errors
    /// [`Error::InvalidPose`], [`Error::ConfigurationLength`],
    /// [`Error::NonFiniteJoint`].
    pub fn check_configuration(&self, config: &HandConfiguration) -> Result<()> {
        check_pose("base", &config.base)?;
        let mut c = Vec::new();
        self.model
            .check_configuration(&config.joints, LimitMode::Clamp, &mut c)
    }
}
