//! Whether the contacts can hold the object's weight: the **wrench
//! resistance** of a grasp, analytically.
//!
//! # The problem
//!
//! For each of the six directions `d` of [`HOLD_DIRECTIONS`] (±x, ±y, ±z of
//! the object frame), the largest scale `s` for which contact forces exist
//! that balance `s` times the object's weight pulling along `d` at its centre
//! of mass `c`:
//!
//! ```text
//! maximise  s
//! s.t.      Σ_i [f_i; (p_i - c) × f_i] + s [m g d; 0] = 0
//!           ‖f_i,t‖ <= μ f_i,n              (the exact Coulomb cone)
//!           f_i,n >= 0,   Σ_{i ∈ P} f_i,n <= f_max   (each budget P)
//!           |Σ_i l_ij · f_i| <= τ_max                 (each hand joint j)
//! ```
//!
//! `f_i = f_i,n n_i + f_i,t` is the force contact `i` applies at its point
//! `p_i`, `n_i` the inward normal (the finger pushes into the object; the
//! negated [`ContactPoint::normal`]). A budget `P` is one contact, or the
//! points of one contact patch ([`ContactPoint::patch`]: a pad's line or
//! face contact, spread over the points that span it): a patch spreads a
//! finger's force, it does not multiply it. The cones are **second-order cones**,
//! solved as such by clarabel's interior-point method (not linearised into
//! pyramids as ε is); the torque rows are divided by the object's radius
//! ([`ObjectRef::torque_reference`]) for conditioning, which does not change
//! the solution. `s = 0` with no force is always feasible, so the optimum is
//! `>= 0`; it is finite because every force is bounded.
//!
//! The last rows are the **joint loads**, when the settings give the motors'
//! limits ([`ResistanceSettings::max_joint_torque`],
//! [`ResistanceSettings::max_joint_force`]) and the caller the joints'
//! levers ([`joint_levers`], [`hand_wrench_resistance`]): the reaction of
//! contact `i`'s force on the finger loads every joint `j` between its link
//! and the palm by `l_ij · f_i`, with `l_ij = a_j × (p_i - o_j)` for a
//! revolute joint of axis `a_j` through `o_j` (the torque about it) and
//! `l_ij = a_j` for a prismatic one (the force along it). A joint's motor
//! holds that load up to its stall torque in either direction, as the
//! physics test's position motors do ([`crate::physics`]: every joint, mimic
//! joints too, has its own motor, saturated at its stall torque). The palm
//! is fixed: a palm contact loads no joint. Without these rows the hand is
//! as strong as the contact budgets say, however long its fingers' levers.
//!
//! **`holds`** is `s >= 1` in all six directions: the contacts can resist
//! the weight however the object is turned. `lift` is `s >= 1` against `-z`
//! alone: the weight as when the hand lifts the object from the table.
//!
//! # The model's limits
//!
//! Hard point contacts (no torsional friction, as ε), the contacts given and
//! no others (a grasp whose object would slide onto another link does not
//! count that link), quasi-static: the question is whether forces *exist*
//! that hold the weight (within the joints' limits, when asked), not whether
//! the hand's motors and compliance would produce exactly them. A joint at
//! its URDF limit could hold more than its motor (the limit pushes back);
//! the joint rows do not count that, so they err toward "does not hold".
//! The physics test ([`crate::physics`]) answers the dynamic question; the
//! two can disagree and the audit reports both.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use prefgrasp_geometry::ObjectRef;
use prefgrasp_kinematics::model::{HandModel, JointKind, LimitMode};
use prefgrasp_kinematics::{HandConfiguration, Vector};
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};
use crate::mass::ObjectMass;
use crate::quality::ContactPoint;

/// The six directions the weight pulls in, object frame: `+x, -x, +y, -y,
/// +z, -z` (the last is the weight of an upright object being lifted).
pub const HOLD_DIRECTIONS: [Vector; 6] = [
    Vector::X,
    Vector::NEG_X,
    Vector::Y,
    Vector::NEG_Y,
    Vector::Z,
    Vector::NEG_Z,
];

/// The index of `-z` in [`HOLD_DIRECTIONS`] (lifting).
pub const LIFT_DIRECTION: usize = 5;

/// Settings of the wrench resistance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResistanceSettings {
    /// Coulomb friction coefficient `μ` (finite, `>= 0`; 0.5 as
    /// [`crate::QualitySettings`]).
    pub friction: f64,
    /// The largest normal force of one contact, or the largest sum over the
    /// points of one contact patch (N, finite, positive): 10 N,
    /// a plausible fingertip force of a small robot hand (about what a
    /// 0.5 N m finger joint pushes at 5 cm).
    pub max_normal_force: f64,
    /// The largest torque a revolute (or continuous) joint's motor holds,
    /// either way (N m, finite, `>= 0`), or `None` for no limit: the joint
    /// rows of the module docs, used by [`hand_wrench_resistance`] when it is
    /// given the joints' levers. [`ResistanceSettings::with_motors`] takes
    /// the physics test's stall torque.
    #[serde(default)]
    pub max_joint_torque: Option<f64>,
    /// The largest force a prismatic joint's motor holds, either way (N,
    /// finite, `>= 0`), or `None` for no limit.
    #[serde(default)]
    pub max_joint_force: Option<f64>,
}

impl Default for ResistanceSettings {
    /// `μ = 0.5`, 10 N per contact, no joint limits.
    fn default() -> Self {
        Self {
            friction: 0.5,
            max_normal_force: 10.0,
            max_joint_torque: None,
            max_joint_force: None,
        }
    }
}

impl ResistanceSettings {
    /// The settings with `hand`'s rated grip force as the force budget of
    /// a contact, when its description gives one
    /// ([`prefgrasp_kinematics::HandDescription::contact_force`]).
    pub fn for_hand(mut self, hand: &prefgrasp_kinematics::Hand) -> Self {
        if let Some(f) = hand.description.contact_force {
            self.max_normal_force = f;
        }
        self
    }

    /// The settings with the joint limits of the physics test's motors:
    /// its stall torque for revolute joints and its stall force for
    /// prismatic ones ([`crate::PhysicsSettings::stall_torque`],
    /// [`crate::PhysicsSettings::stall_force`]), so that the analytic verdict
    /// asks no more of a joint than the simulation's motor gives.
    pub fn with_motors(mut self, physics: &crate::PhysicsSettings) -> Self {
        self.max_joint_torque = Some(physics.stall_torque);
        self.max_joint_force = Some(physics.stall_force);
        self
    }

    /// Whether a joint limit is set (the joint rows are built).
    pub fn limits_joints(&self) -> bool {
        self.max_joint_torque.is_some() || self.max_joint_force.is_some()
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming `resistance.friction`,
    /// `resistance.max_normal_force`, `resistance.max_joint_torque` or
    /// `resistance.max_joint_force`.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("resistance.max_joint_torque", self.max_joint_torque),
            ("resistance.max_joint_force", self.max_joint_force),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(GraspError::InvalidSetting {
                    field,
                    reason: format!("{v} must be finite and non-negative"),
                });
            }
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "resistance.friction",
                reason: format!("{} must be finite and non-negative", self.friction),
            });
        }
        if !(self.max_normal_force.is_finite() && self.max_normal_force > 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "resistance.max_normal_force",
                reason: format!("{} N must be finite and positive", self.max_normal_force),
            });
        }
        Ok(())
    }
}

/// How one direction's problem ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ResistanceStatus {
    /// Solved (to clarabel's full or reduced accuracy): `scale` is the
    /// optimum.
    Solved,
    /// There are no contacts: nothing resists (`scale` 0).
    NoContacts,
    /// The solver did not finish (numerical trouble, iteration limit, or a
    /// certificate of infeasibility, which this problem cannot have): the
    /// scale is reported as 0 and the grasp does not hold.
    Failed {
        /// clarabel's status.
        status: String,
    },
}

/// The resistance against one direction of the weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectionResistance {
    /// The unit direction the weight pulls in (object frame).
    pub direction: Vector,
    /// The largest scale `s` of the weight resisted (`>= 0`; 0 unless
    /// solved).
    pub scale: f64,
    /// How the problem ended.
    pub status: ResistanceStatus,
    /// The contact forces at that scale (object frame, N, on the object at
    /// each contact point; empty unless solved).
    pub forces: Vec<Vector>,
    /// The largest violation of the problem's constraints by `forces` and
    /// `scale` (N; the equality's torque rows in N as well, divided by the
    /// radius): clarabel's interior point is feasible to its tolerance.
    pub violation: f64,
}

/// The wrench resistance of a grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WrenchResistance {
    /// One entry per direction of [`HOLD_DIRECTIONS`], in that order.
    pub directions: Vec<DirectionResistance>,
    /// The smallest scale over the six.
    pub min_scale: f64,
    /// Whether every direction is resisted at least once the weight
    /// (`min_scale >= 1`, every direction solved).
    pub holds: bool,
    /// The weight the scales are relative to (N).
    pub weight: f64,
}

impl WrenchResistance {
    /// Whether every direction is resisted at least once the weight (the
    /// `holds` field).
    pub fn holds(&self) -> bool {
        self.holds
    }

    /// Whether the lifted object's weight (`-z`) is resisted: the same as
    /// [`WrenchResistance::lifts`], named as `PhysicsHold::lift`.
    pub fn lift(&self) -> bool {
        self.lifts()
    }

    /// The scale against `-z`: the weight of the lifted object.
    pub fn lift_scale(&self) -> f64 {
        self.directions.get(LIFT_DIRECTION).map_or(0.0, |d| d.scale)
    }

    /// Whether the lifted object's weight (`-z`) is resisted.
    pub fn lifts(&self) -> bool {
        self.directions
            .get(LIFT_DIRECTION)
            .is_some_and(|d| d.status == ResistanceStatus::Solved && d.scale >= 1.0)
    }
}

/// How close to a URDF limit an independent revolute joint counts as
/// resting on it (rad; [`JointLever::stop`]): the physics test's object may
/// move 2 cm or turn 15° before a direction fails, and a joint this close
/// reaches its stop within about 2 mm of a 10 cm finger's travel.
pub const AT_LIMIT_ANGLE: f64 = 0.02;

/// [`AT_LIMIT_ANGLE`] for a prismatic joint (m).
pub const AT_LIMIT_DISTANCE: f64 = 0.002;

/// Which of its URDF limits a joint rests on, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, PartialOrd, Ord)]
pub enum JointStop {
    /// Neither: the motor alone holds the load, either way.
    #[default]
    Free,
    /// The lower limit: the stop holds any load pushing the joint further
    /// down, the motor only the load pushing it up.
    Lower,
    /// The upper limit: the stop holds any load pushing the joint further
    /// up.
    Upper,
}

/// How the contact forces load one hand joint: its load is
/// `Σ (contact, lever) lever · f_contact` (N m for a revolute joint, N for a
/// prismatic one; the module docs' `l_ij`). The lever is the contact
/// point's velocity per unit of the joint, so the reaction on the finger
/// pushes the joint's coordinate down by that load: a positive load is
/// held by the motor, or by the lower stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointLever {
    /// The joint (an index into [`HandModel::joints`]).
    pub joint: usize,
    /// Whether it is prismatic (bounded by
    /// [`ResistanceSettings::max_joint_force`]; otherwise by
    /// [`ResistanceSettings::max_joint_torque`]).
    pub prismatic: bool,
    /// The limit it rests on: the bound of that side is dropped (a mimic
    /// follower's own limits are not enforced, so it is always free).
    #[serde(default)]
    pub stop: JointStop,
    /// `(index into the contacts, lever)` for every contact on a link the
    /// joint moves (object frame).
    pub levers: Vec<(usize, Vector)>,
}

/// The levers of `model`'s moving joints on `contacts` (object frame), the
/// hand at `config` (its base in the object frame): every joint between a
/// contact's link ([`ContactPoint::link`]) and the root loads that contact
/// (the module docs' joint rows), and an independent joint within
/// [`AT_LIMIT_ANGLE`] ([`AT_LIMIT_DISTANCE`]) of a limit rests on it
/// ([`JointLever::stop`]). Contacts without a link, or on the root, load no
/// joint; joints that no contact loads are left out.
///
/// # Errors
/// [`GraspError::InvalidSetting`] naming `contacts.link` when a contact's
/// link does not belong to `model`; [`GraspError::NonFinitePoint`] for a
/// non-finite contact point; the kinematics errors of a configuration that
/// is not `model`'s.
pub fn joint_levers(
    model: &HandModel,
    config: &HandConfiguration,
    contacts: &[ContactPoint],
) -> Result<Vec<JointLever>> {
    let poses = model.fk_in_world(&config.base, &config.joints, LimitMode::Clamp)?;
    let (links, joints) = (model.links(), model.joints());
    let limits = model.dof_limits();
    let mut out: Vec<JointLever> = Vec::new();
    for (i, c) in contacts.iter().enumerate() {
        let Some(link) = c.link else { continue };
        if link >= links.len() {
            return Err(GraspError::InvalidSetting {
                field: "contacts.link",
                reason: format!("link {link} of a hand of {} links", links.len()),
            });
        }
        if !c.point.is_finite() {
            return Err(GraspError::NonFinitePoint {
                what: "contact point",
            });
        }
        let mut at = link;
        // walk to the root (a tree: at most one step per joint)
        for _ in 0..=joints.len() {
            let Some(j) = links[at].parent_joint else {
                break;
            };
            let joint = &joints[j];
            // the joint frame's origin and axis move with its child link
            let child = poses.poses[joint.child];
            let axis = child.rotation * joint.axis;
            let prismatic = joint.kind == JointKind::Prismatic;
            let lever = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    Some(axis.cross(c.point - child.translation))
                }
                JointKind::Prismatic => Some(axis),
                _ => None,
            };
            if let Some(l) = lever {
                match out.iter_mut().find(|e| e.joint == j) {
                    Some(e) => e.levers.push((i, l)),
                    None => {
                        let stop = match model.dof_of_joint(j) {
                            Some(k) if joint.mimic.is_none() && k < config.joints.len() => {
                                let q = config.joints[k];
                                let tol = if prismatic {
                                    AT_LIMIT_DISTANCE
                                } else {
                                    AT_LIMIT_ANGLE
                                };
                                let lim = limits[k];
                                if q <= lim.lower + tol {
                                    JointStop::Lower
                                } else if q >= lim.upper - tol {
                                    JointStop::Upper
                                } else {
                                    JointStop::Free
                                }
                            }
                            _ => JointStop::Free,
                        };
                        out.push(JointLever {
                            joint: j,
                            prismatic,
                            stop,
                            levers: vec![(i, l)],
                        });
                    }
                }
            }
            at = joint.parent;
        }
    }
    out.sort_by_key(|e| e.joint);
    Ok(out)
}

/// The inward normal and a tangent basis of a checked contact.
fn contact_frame(c: &ContactPoint) -> Result<[Vector; 3]> {
    if !c.point.is_finite() {
        return Err(GraspError::NonFinitePoint {
            what: "contact point",
        });
    }
    let len = c.normal.length();
    if !(len.is_finite() && (len - 1.0).abs() < 1e-6) {
        return Err(GraspError::NonFinitePoint {
            what: "contact normal (must be finite and unit)",
        });
    }
    let n = -c.normal / len;
    let a = if n.x.abs() < 0.9 {
        Vector::X
    } else {
        Vector::Y
    };
    let t1 = n.cross(a).normalize();
    Ok([n, t1, n.cross(t1)])
}

/// The wrench resistance of `contacts` holding an object of mass
/// properties `mass`, torques about its centre of mass (see the module docs).
/// `length` divides the torque rows (any positive length of the object's
/// size; the result does not depend on it beyond rounding).
///
/// # Errors
/// [`GraspError::InvalidSetting`] for invalid settings, mass or length;
/// [`GraspError::NonFinitePoint`] for a non-finite contact point or a
/// normal that is not unit. A solver that fails is not an error: that
/// direction reports [`ResistanceStatus::Failed`].
pub fn wrench_resistance(
    contacts: &[ContactPoint],
    mass: &ObjectMass,
    length: f64,
    settings: &ResistanceSettings,
) -> Result<WrenchResistance> {
    resistance(contacts, &[], mass, length, settings, false).map(|r| every_direction(r, mass))
}

/// The result of [`resistance`] without `stop`: every direction solved,
/// never `None`.
fn every_direction(r: Option<WrenchResistance>, mass: &ObjectMass) -> WrenchResistance {
    r.unwrap_or(WrenchResistance {
        directions: Vec::new(),
        min_scale: 0.0,
        holds: false,
        weight: mass.weight(),
    })
}

/// The six directions in turn; with `stop`, `None` at the first direction
/// that does not resist the weight.
fn resistance(
    contacts: &[ContactPoint],
    levers: &[JointLever],
    mass: &ObjectMass,
    length: f64,
    settings: &ResistanceSettings,
    stop: bool,
) -> Result<Option<WrenchResistance>> {
    settings.validate()?;
    mass.validate()?;
    if !(length.is_finite() && length > 0.0) {
        return Err(GraspError::InvalidSetting {
            field: "resistance.length",
            reason: format!("{length} must be finite and positive"),
        });
    }
    if let Some(e) = levers
        .iter()
        .flat_map(|e| &e.levers)
        .find(|(i, l)| *i >= contacts.len() || !l.is_finite())
    {
        return Err(GraspError::InvalidSetting {
            field: "levers",
            reason: format!(
                "a lever of contact {} (of {}) is out of range or not finite",
                e.0,
                contacts.len()
            ),
        });
    }
    // the joints whose motors are limited, with their limit
    let limited: Vec<(&JointLever, f64)> = levers
        .iter()
        .filter_map(|e| {
            let limit = if e.prismatic {
                settings.max_joint_force
            } else {
                settings.max_joint_torque
            };
            limit.map(|t| (e, t))
        })
        .collect();
    // the force budgets, the same for the six directions
    let budgets = budget_groups(contacts);
    let frames = contacts
        .iter()
        .map(contact_frame)
        .collect::<Result<Vec<_>>>()?;
    let weight = mass.weight();
    // with `stop`, lifting (-z) first: the direction a loose grasp fails
    // most often
    let order: [usize; 6] = if stop {
        [LIFT_DIRECTION, 4, 0, 1, 2, 3]
    } else {
        [0, 1, 2, 3, 4, 5]
    };
    let mut solved: [Option<DirectionResistance>; 6] = Default::default();
    for k in order {
        let d = HOLD_DIRECTIONS[k];
        let r = if contacts.is_empty() {
            DirectionResistance {
                direction: d,
                scale: 0.0,
                status: ResistanceStatus::NoContacts,
                forces: Vec::new(),
                violation: 0.0,
            }
        } else {
            solve_direction(
                contacts, &frames, &budgets, &limited, mass, length, settings, d,
            )
        };
        let resists = r.status == ResistanceStatus::Solved && r.scale >= 1.0;
        if stop && !resists {
            return Ok(None);
        }
        solved[k] = Some(r);
    }
    let directions: Vec<DirectionResistance> = solved.into_iter().flatten().collect();
    let min_scale = directions
        .iter()
        .map(|d| d.scale)
        .fold(f64::INFINITY, f64::min);
    let holds = directions
        .iter()
        .all(|d| d.status == ResistanceStatus::Solved && d.scale >= 1.0);
    Ok(Some(WrenchResistance {
        directions,
        min_scale,
        holds,
        weight,
    }))
}

/// [`object_wrench_resistance`] when the contacts hold the object, `None`
/// as soon as one direction does not resist its weight (the directions of
/// [`HOLD_DIRECTIONS`] in turn, so a grasp that drops usually costs one or
/// two of the six cone programs): the verdict a sampler needs. When it is
/// `Some`, it equals [`object_wrench_resistance`].
///
/// # Errors
/// As [`wrench_resistance`].
pub fn object_wrench_resistance_if_held<'a>(
    object: impl Into<ObjectRef<'a>>,
    contacts: &[ContactPoint],
    mass: &ObjectMass,
    settings: &ResistanceSettings,
) -> Result<Option<WrenchResistance>> {
    let (_, length) = object.into().torque_reference();
    resistance(contacts, &[], mass, length, settings, true)
}

/// [`object_wrench_resistance`] with the joint rows: `levers` are the
/// joints' levers on `contacts` ([`joint_levers`]), bounded by the settings'
/// [`ResistanceSettings::max_joint_torque`] and
/// [`ResistanceSettings::max_joint_force`] (a joint whose limit is `None`
/// is not bounded). With no limit set, or no levers, it equals
/// [`object_wrench_resistance`].
///
/// # Errors
/// As [`wrench_resistance`]; [`GraspError::InvalidSetting`] naming `levers`
/// for a lever of a contact that is not in `contacts`, or a non-finite one.
pub fn hand_wrench_resistance<'a>(
    object: impl Into<ObjectRef<'a>>,
    contacts: &[ContactPoint],
    levers: &[JointLever],
    mass: &ObjectMass,
    settings: &ResistanceSettings,
) -> Result<WrenchResistance> {
    let (_, length) = object.into().torque_reference();
    resistance(contacts, levers, mass, length, settings, false).map(|r| every_direction(r, mass))
}

/// [`hand_wrench_resistance`] when the contacts hold the object, `None` as
/// soon as one direction does not (as [`object_wrench_resistance_if_held`]).
///
/// # Errors
/// As [`hand_wrench_resistance`].
pub fn hand_wrench_resistance_if_held<'a>(
    object: impl Into<ObjectRef<'a>>,
    contacts: &[ContactPoint],
    levers: &[JointLever],
    mass: &ObjectMass,
    settings: &ResistanceSettings,
) -> Result<Option<WrenchResistance>> {
    let (_, length) = object.into().torque_reference();
    resistance(contacts, levers, mass, length, settings, true)
}

/// The levers [`hand_wrench_resistance`] needs under `settings`: those of
/// `model` at `config` ([`joint_levers`]) when a joint limit is set
/// ([`ResistanceSettings::limits_joints`]), none otherwise (no FK).
fn levers_if_limited(
    model: &HandModel,
    config: &HandConfiguration,
    contacts: &[ContactPoint],
    settings: &ResistanceSettings,
) -> Result<Vec<JointLever>> {
    if settings.limits_joints() {
        joint_levers(model, config, contacts)
    } else {
        Ok(Vec::new())
    }
}

/// The wrench resistance of `contacts` of `model` posed at `config`:
/// [`hand_wrench_resistance`] with the joints' levers ([`joint_levers`])
/// when `settings` set a joint limit, [`object_wrench_resistance`]
/// otherwise.
///
/// # Errors
/// As [`joint_levers`] and [`hand_wrench_resistance`].
pub fn posed_wrench_resistance<'a>(
    object: impl Into<ObjectRef<'a>>,
    model: &HandModel,
    config: &HandConfiguration,
    contacts: &[ContactPoint],
    mass: &ObjectMass,
    settings: &ResistanceSettings,
) -> Result<WrenchResistance> {
    let levers = levers_if_limited(model, config, contacts, settings)?;
    hand_wrench_resistance(object, contacts, &levers, mass, settings)
}

/// [`posed_wrench_resistance`] when the contacts hold the object, `None` as
/// soon as one direction does not (as [`object_wrench_resistance_if_held`]).
///
/// # Errors
/// As [`posed_wrench_resistance`].
pub fn posed_wrench_resistance_if_held<'a>(
    object: impl Into<ObjectRef<'a>>,
    model: &HandModel,
    config: &HandConfiguration,
    contacts: &[ContactPoint],
    mass: &ObjectMass,
    settings: &ResistanceSettings,
) -> Result<Option<WrenchResistance>> {
    let levers = levers_if_limited(model, config, contacts, settings)?;
    hand_wrench_resistance_if_held(object, contacts, &levers, mass, settings)
}

/// [`wrench_resistance`] on an object: the torque rows divided by its
/// radius ([`ObjectRef::torque_reference`]).
///
/// # Errors
/// As [`wrench_resistance`].
pub fn object_wrench_resistance<'a>(
    object: impl Into<ObjectRef<'a>>,
    contacts: &[ContactPoint],
    mass: &ObjectMass,
    settings: &ResistanceSettings,
) -> Result<WrenchResistance> {
    let (_, length) = object.into().torque_reference();
    wrench_resistance(contacts, mass, length, settings)
}

/// The force budget of each contact (an index in `0..groups`) and the
/// number of budgets: the points of one patch share one, a point without a
/// patch has its own.
fn budget_groups(contacts: &[ContactPoint]) -> (Vec<usize>, usize) {
    let mut patches: Vec<u32> = Vec::new();
    for p in contacts.iter().filter_map(|c| c.patch) {
        if !patches.contains(&p) {
            patches.push(p);
        }
    }
    let mut next = patches.len();
    let group = contacts
        .iter()
        .map(
            |c| match c.patch.and_then(|p| patches.iter().position(|&q| q == p)) {
                Some(k) => k,
                None => {
                    next += 1;
                    next - 1
                }
            },
        )
        .collect();
    (group, next)
}

/// Builds the direction's cone program in clarabel's form `A x + s = b`,
/// `s ∈ K`, minimising `-scale`, and solves it.
#[allow(clippy::too_many_arguments)]
fn solve_direction(
    contacts: &[ContactPoint],
    frames: &[[Vector; 3]],
    budgets: &(Vec<usize>, usize),
    limited: &[(&JointLever, f64)],
    mass: &ObjectMass,
    length: f64,
    settings: &ResistanceSettings,
    d: Vector,
) -> DirectionResistance {
    let n = contacts.len();
    let vars = 3 * n + 1;
    let mu = settings.friction;
    let fmax = settings.max_normal_force;
    let c = mass.centre_of_mass;
    let w = mass.weight() * d;
    // the force budget of each contact: its patch's, or its own
    let (group, groups) = (&budgets.0, budgets.1);
    // rows: 6 equalities, one upper bound per budget, n lower bounds, two
    // bounds per limited joint (the load, its negative), n cones of 3
    let (eq, up, lo) = (0, 6, 6 + groups);
    let joint_rows = lo + n;
    // each limited joint's rows: `load <= limit` unless it rests on its
    // lower stop, `-load <= limit` unless on its upper one
    let mut joint_row: Vec<[Option<usize>; 2]> = Vec::with_capacity(limited.len());
    let mut next_row = joint_rows;
    for (e, _) in limited {
        let mut r = [None, None];
        for (side, skip) in [(0, JointStop::Lower), (1, JointStop::Upper)] {
            if e.stop != skip {
                r[side] = Some(next_row);
                next_row += 1;
            }
        }
        joint_row.push(r);
    }
    let cone = next_row;
    let rows = cone + 3 * n;
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); vars];
    for (i, (ct, fr)) in contacts.iter().zip(frames).enumerate() {
        let arm = ct.point - c;
        for (k, axis) in fr.iter().enumerate() {
            let col = &mut cols[3 * i + k];
            let t = arm.cross(*axis) / length;
            for (r, v) in [axis.x, axis.y, axis.z, t.x, t.y, t.z]
                .into_iter()
                .enumerate()
            {
                if v != 0.0 {
                    col.push((eq + r, v));
                }
            }
        }
        cols[3 * i].push((up + group[i], 1.0));
        cols[3 * i].push((lo + i, -1.0));
        // (μ f_n, f_t1, f_t2) in the second-order cone
        if mu > 0.0 {
            cols[3 * i].push((cone + 3 * i, -mu));
        }
        cols[3 * i + 1].push((cone + 3 * i + 1, -1.0));
        cols[3 * i + 2].push((cone + 3 * i + 2, -1.0));
    }
    // the joint loads, in N (a torque divided by `length`, as the
    // equality's torque rows)
    for ((e, _), rows) in limited.iter().zip(&joint_row) {
        let scale = if e.prismatic { 1.0 } else { 1.0 / length };
        for &(i, l) in &e.levers {
            for (a, axis) in frames[i].iter().enumerate() {
                let v = scale * l.dot(*axis);
                if v != 0.0 {
                    for (row, sign) in rows.iter().zip([1.0, -1.0]) {
                        if let Some(r) = row {
                            cols[3 * i + a].push((*r, sign * v));
                        }
                    }
                }
            }
        }
    }
    for (r, v) in [w.x, w.y, w.z].into_iter().enumerate() {
        if v != 0.0 {
            cols[3 * n].push((eq + r, v));
        }
    }
    let mut colptr = vec![0];
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    for col in &cols {
        for &(r, v) in col {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(rows, vars, colptr, rowval, nzval);
    let p = CscMatrix::new(vars, vars, vec![0; vars + 1], Vec::new(), Vec::new());
    let mut q = vec![0.0; vars];
    q[3 * n] = -1.0;
    let mut b = vec![0.0; rows];
    b[up..up + groups].fill(fmax);
    for ((e, limit), rows) in limited.iter().zip(&joint_row) {
        let bound = if e.prismatic { *limit } else { limit / length };
        for r in rows.iter().flatten() {
            b[*r] = bound;
        }
    }
    let mut cones: Vec<SupportedConeT<f64>> = vec![
        ZeroConeT(6),
        NonnegativeConeT(groups + n + (next_row - joint_rows)),
    ];
    cones.extend((0..n).map(|_| SecondOrderConeT(3)));
    let solver_settings = DefaultSettings {
        verbose: false,
        max_iter: 200,
        ..DefaultSettings::default()
    };
    let failed = |status: String| DirectionResistance {
        direction: d,
        scale: 0.0,
        status: ResistanceStatus::Failed { status },
        forces: Vec::new(),
        violation: 0.0,
    };
    let mut solver = match DefaultSolver::new(&p, &q, &a, &b, &cones, solver_settings) {
        Ok(s) => s,
        Err(e) => return failed(e.to_string()),
    };
    solver.solve();
    let sol = &solver.solution;
    if !matches!(
        sol.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) || sol.x.len() != vars
        || sol.x.iter().any(|v| !v.is_finite())
    {
        return failed(format!("{:?}", sol.status));
    }
    let x = &sol.x;
    let forces: Vec<Vector> = frames
        .iter()
        .enumerate()
        .map(|(i, [nrm, t1, t2])| x[3 * i] * *nrm + x[3 * i + 1] * *t1 + x[3 * i + 2] * *t2)
        .collect();
    let scale = x[3 * n].max(0.0);
    let violation = constraint_violation(
        contacts, frames, budgets, limited, &forces, c, length, w, scale, settings,
    );
    DirectionResistance {
        direction: d,
        scale,
        status: ResistanceStatus::Solved,
        forces,
        violation,
    }
}

/// The largest violation of the direction's constraints by `forces` at
/// `scale`: the equality's residual (force rows in N, torque rows divided
/// by `length`), the cones' and the bounds'.
#[allow(clippy::too_many_arguments)]
fn constraint_violation(
    contacts: &[ContactPoint],
    frames: &[[Vector; 3]],
    budgets: &(Vec<usize>, usize),
    limited: &[(&JointLever, f64)],
    forces: &[Vector],
    centre: Vector,
    length: f64,
    w: Vector,
    scale: f64,
    settings: &ResistanceSettings,
) -> f64 {
    let mut force = scale * w;
    let mut torque = Vector::ZERO;
    let mut worst: f64 = 0.0;
    let mut budget = vec![0.0; budgets.1];
    for (((c, fr), f), &g) in contacts.iter().zip(frames).zip(forces).zip(&budgets.0) {
        force += *f;
        torque += (c.point - centre).cross(*f) / length;
        let fnorm = f.dot(fr[0]);
        let ft = (*f - fnorm * fr[0]).length();
        budget[g] += fnorm;
        worst = worst.max(ft - settings.friction * fnorm).max(-fnorm);
    }
    for b in budget {
        worst = worst.max(b - settings.max_normal_force);
    }
    // the joint loads, in N as their rows (a torque divided by `length`)
    for (e, limit) in limited {
        let load: f64 = e.levers.iter().map(|&(i, l)| l.dot(forces[i])).sum();
        let excess = match e.stop {
            JointStop::Free => load.abs(),
            JointStop::Lower => -load,
            JointStop::Upper => load,
        } - limit;
        worst = worst.max(if e.prismatic { excess } else { excess / length });
    }
    worst
        .max(force.abs().max_element())
        .max(torque.abs().max_element())
}
