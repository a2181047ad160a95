//! Whether an executed grasp holds in a physics simulation: the
//! six-direction **hold test** in rapier3d-f64 (the f64 build, on the same
//! parry3d-f64 as the rest of the workspace).
//!
//! An offline audit, not a per-cycle computation: measured with
//! `cargo run --release -p prefgrasp-grasp --example physics_timing` at 8
//! substeps, a grasp of the cup by a built-in hand took about 0.03-0.1 s
//! when every direction fails early and 0.6-1.2 s at full length (0.5 s
//! squeeze plus 6 × 2 s, 2 990 steps), the 3-link paddles holding a box
//! 0.11 s; at the default 16 substeps about twice that (`grasp_audit
//! --physics`: 0.7-1.9 s at the median per hand and strategy).
//!
//! # The scene (object frame; the world is the object's frame at the start)
//!
//! * **The hand** is one rapier multibody (reduced coordinates): the URDF
//!   root link a fixed body at the executed base pose; every URDF joint a
//!   multibody joint (revolute and continuous about the joint axis,
//!   prismatic along it, fixed joints fixed), each link a dynamic body at
//!   its executed pose. Each revolute / prismatic joint keeps its URDF
//!   limits (mimic joints' own limits are not enforced, as in the
//!   kinematics crate) and has a **position motor** aiming at the squeeze
//!   target: a PD law in force units (rapier's force-based motor model),
//!   stiffness `stall / 0.05 rad` (or `stall / 5 mm`), damping 20 ms of
//!   it, saturated at the **stall torque**
//!   ([`PhysicsSettings::stall_torque`], or [`PhysicsSettings::stall_force`]
//!   for prismatic joints). So a joint stopped by the object squeezes it with
//!   its stall torque once the target is 0.05 rad past contact. A mimic
//!   joint's motor aims at `multiplier * leader target + offset`, with its
//!   own stall torque (each joint is driven, like the breakaway of coupled
//!   fingers; a rigid coupling would be rapier's `MultibodyDofCoupling`).
//! * **Link collision shapes** are the hand's primitives
//!   ([`prefgrasp_geometry::HandShapes`]: box, capsule, cylinder, sphere) at
//!   their link-frame offsets. **Link masses** come from those shapes at
//!   [`PhysicsSettings::link_density`] (1000 kg/m³, a plastic finger: a
//!   1.2 cm × 4 cm phalanx weighs about 5 g); a link without a shape (a
//!   knuckle frame) is a 10 g, 1 cm ball of inertia. Links never collide with
//!   each other (as in settling), only with the object.
//! * **The object** is one dynamic body: the cup's exact convex pieces
//!   ([`prefgrasp_geometry::CupGeometry::pieces`]: the bottom cylinder, the
//!   wall prisms, the handle's capsules), or a mesh's convex decomposition
//!   (parry3d's V-HACD, [`SharedShape::convex_decomposition`]), as a compound
//!   collider; its mass, centre of mass and inertia from
//!   [`crate::mass::ObjectMass`] (the colliders carry no density).
//! * Friction `μ` ([`PhysicsSettings::friction`], 0.5) on every collider,
//!   no restitution, Coulomb friction per contact point (rapier's multibody
//!   contacts always are).
//!
//! # The test
//!
//! 1. **Squeeze**, without gravity: the motors drive the joints to the
//!    squeeze target for [`PhysicsSettings::squeeze_time`] (0.5 s). The
//!    object is free and is pushed wherever the fingers push it.
//! 2. From that **same** post-squeeze state (the world cloned, so the six
//!    runs are independent), a force of the object's weight (`m g`, g =
//!    9.81) acts at its centre of mass along each of ±x, ±y, ±z (object
//!    frame) in turn, for [`PhysicsSettings::test_time`] (2 s).
//! 3. A direction **fails** as soon as the object's centre of mass has moved
//!    [`PhysicsSettings::max_displacement`] (2 cm) or the object has turned
//!    [`PhysicsSettings::max_rotation`] (15°) **relative to the palm**
//!    (the fixed root link) since the end of the squeeze.
//!
//! [`PhysicsHold::holds`] is all six held; [`PhysicsHold::lift`] is `-z`
//! held (the weight as when the hand lifts the upright object).
//!
//! # Numbers
//!
//! Steps of [`PhysicsSettings::dt`] (1/240 s) with
//! [`PhysicsSettings::solver_iterations`] (16) substeps, rapier's tolerances
//! scaled to a 1 cm length unit (a linear slop of 0.05 mm, contacts
//! predicted 0.2 mm ahead), bodies never sleep. The simulation is
//! deterministic: the same inputs give the same verdict.
//!
//! **Converged, not tuned.** The verdicts must not depend on the step: 16
//! substeps is the smallest count at which they stop changing. Measured on
//! the 60 commands of seed 31 (`grasp_audit`'s command draw), the 2-finger
//! hand's executed intent proposals held in 23 of 60 at 8 substeps, 56 at
//! 16, 56 at 32 and 56 at 8 substeps of half the step (1/480 s); its hybrid
//! proposals 49, 50, 51 and 52. The 3-finger hand's were the same at 8, 16
//! and 32 (intent 60 of 60, hybrid 58). With 8 the contact solver did not
//! converge on the 2-finger hand's two-link wraps: the cup turned 15° in
//! the fingers in a quarter of a second under its own weight.

use parry3d_f64::shape::SharedShape;
use prefgrasp_geometry::{HandShapes, ObjectRef, Primitive};
use prefgrasp_kinematics::model::{HandModel, JointKind, LimitMode};
use prefgrasp_kinematics::{HandConfiguration, Pose, Rotation, Vector};
use rapier3d_f64::prelude::{
    ColliderBuilder, ColliderHandle, CollisionPipeline, FrictionModel, GenericJointBuilder, Group,
    IntegrationParameters, InteractionGroups, InteractionTestMode, JointAxesMask, JointAxis,
    MassProperties, MotorModel, PhysicsPipeline, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};
use crate::hold::{HOLD_DIRECTIONS, LIFT_DIRECTION};
use crate::mass::ObjectMass;

/// The joint error at which a motor reaches its stall torque (rad for
/// revolute joints; [`MOTOR_SATURATION_LENGTH`] for prismatic ones).
pub const MOTOR_SATURATION_ANGLE: f64 = 0.05;
/// The joint error at which a prismatic joint's motor reaches its stall
/// force (m).
pub const MOTOR_SATURATION_LENGTH: f64 = 0.005;
/// The motors' damping over their stiffness (s).
pub const MOTOR_DAMPING_TIME: f64 = 0.02;

/// The hand's collision group and the object's.
const HAND: Group = Group::GROUP_1;
const OBJECT: Group = Group::GROUP_2;

/// Settings of the physics hold test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSettings {
    /// The time step (s; finite, in `(0, 0.05]`).
    pub dt: f64,
    /// How long the hand squeezes, without gravity, before the tests (s;
    /// finite, `>= 0`).
    pub squeeze_time: f64,
    /// How long the weight pulls in each direction (s; finite, positive).
    pub test_time: f64,
    /// The stall torque of every revolute joint's motor (N m; finite,
    /// `>= 0`): 0.5 N m, a small hand's finger joint (10 N at 5 cm).
    pub stall_torque: f64,
    /// The stall force of every prismatic joint's motor (N; finite, `>= 0`):
    /// 10 N, the analytic test's largest normal force.
    pub stall_force: f64,
    /// Coulomb friction between the hand and the object (finite, `>= 0`).
    pub friction: f64,
    /// The displacement of the object's centre of mass relative to the
    /// palm at which a direction fails (m; finite, positive).
    pub max_displacement: f64,
    /// The rotation of the object relative to the palm at which a direction
    /// fails (rad; finite, positive).
    pub max_rotation: f64,
    /// The density of the hand's links (kg/m³; finite, positive).
    pub link_density: f64,
    /// rapier's solver iterations (substeps) per step (1..=64).
    pub solver_iterations: usize,
    /// rapier's length unit (m; finite, positive): its contact tolerances
    /// scale with it.
    pub length_unit: f64,
}

impl Default for PhysicsSettings {
    /// 1/240 s steps, a 0.5 s squeeze, 2 s per direction, 0.5 N m / 10 N
    /// stall, μ = 0.5, 2 cm / 15°, 1000 kg/m³ links, 16 substeps, 1 cm unit.
    fn default() -> Self {
        Self {
            dt: 1.0 / 240.0,
            squeeze_time: 0.5,
            test_time: 2.0,
            stall_torque: 0.5,
            stall_force: 10.0,
            friction: 0.5,
            max_displacement: 0.02,
            max_rotation: 15f64.to_radians(),
            link_density: 1000.0,
            solver_iterations: 16,
            length_unit: 0.01,
        }
    }
}

impl PhysicsSettings {
    /// The settings with `hand`'s rated grip force as the stall force of
    /// its prismatic motors, when its description gives one
    /// ([`prefgrasp_kinematics::HandDescription::contact_force`]; a
    /// revolute joint's torque depends on its lever: set
    /// [`PhysicsSettings::stall_torque`] for such a hand).
    pub fn for_hand(mut self, hand: &prefgrasp_kinematics::Hand) -> Self {
        if let Some(f) = hand.description.contact_force {
            self.stall_force = f;
        }
        self
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming the field
    /// (`physics.dt`, `physics.squeeze_time`, ...).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, v: f64, what: &str| GraspError::InvalidSetting {
            field,
            reason: format!("{v} must be {what}"),
        };
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.05) {
            return Err(bad("physics.dt", self.dt, "finite and in (0, 0.05] s"));
        }
        for (field, v) in [
            ("physics.squeeze_time", self.squeeze_time),
            ("physics.stall_torque", self.stall_torque),
            ("physics.stall_force", self.stall_force),
            ("physics.friction", self.friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, v, "finite and non-negative"));
            }
        }
        for (field, v) in [
            ("physics.test_time", self.test_time),
            ("physics.max_displacement", self.max_displacement),
            ("physics.max_rotation", self.max_rotation),
            ("physics.link_density", self.link_density),
            ("physics.length_unit", self.length_unit),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, v, "finite and positive"));
            }
        }
        if !(1..=64).contains(&self.solver_iterations) {
            return Err(GraspError::InvalidSetting {
                field: "physics.solver_iterations",
                reason: format!("{} must be in 1..=64", self.solver_iterations),
            });
        }
        Ok(())
    }

    /// The number of steps covering `time`.
    fn steps(&self, time: f64) -> usize {
        (time / self.dt).round() as usize
    }
}

/// The object as the simulation takes it: its collision shape (a compound
/// of convex pieces) and mass properties. Build once per object (a mesh's
/// V-HACD decomposition takes a while), test many grasps.
#[derive(Debug, Clone)]
pub struct PhysicsObject {
    shape: SharedShape,
    pieces: usize,
    mass: ObjectMass,
}

impl PhysicsObject {
    /// The cup's exact convex pieces, or a mesh's V-HACD decomposition
    /// (parry3d's default parameters), with `mass`.
    ///
    /// # Errors
    /// As [`ObjectMass::validate`]; [`GraspError::InvalidSetting`] naming
    /// `physics.object` when a mesh decomposes into nothing.
    pub fn new<'a>(object: impl Into<ObjectRef<'a>>, mass: ObjectMass) -> Result<Self> {
        mass.validate()?;
        let (shape, pieces) = match object.into() {
            ObjectRef::Cup(cup) => {
                let parts: Vec<(Pose, SharedShape)> = cup
                    .pieces
                    .iter()
                    .map(|p| (p.pose, p.shape.clone()))
                    .collect();
                let n = parts.len();
                (SharedShape::compound(parts), n)
            }
            ObjectRef::Mesh(mesh) => {
                let m = mesh.mesh();
                let shape = SharedShape::convex_decomposition(m.vertices(), m.triangles());
                let n = shape.as_compound().map_or(1, |c| c.shapes().len());
                if n == 0 {
                    return Err(GraspError::InvalidSetting {
                        field: "physics.object",
                        reason: "the mesh's convex decomposition is empty".into(),
                    });
                }
                (shape, n)
            }
        };
        Ok(Self {
            shape,
            pieces,
            mass,
        })
    }

    /// A caller's own collision shape (object frame; convex pieces, a
    /// compound of them, or any shape rapier collides) with `mass`.
    ///
    /// # Errors
    /// As [`ObjectMass::validate`].
    pub fn from_shape(shape: SharedShape, mass: ObjectMass) -> Result<Self> {
        mass.validate()?;
        let pieces = shape.as_compound().map_or(1, |c| c.shapes().len());
        Ok(Self {
            shape,
            pieces,
            mass,
        })
    }

    /// The number of convex pieces of the collision shape.
    pub fn pieces(&self) -> usize {
        self.pieces
    }

    /// The mass properties.
    pub fn mass(&self) -> &ObjectMass {
        &self.mass
    }

    /// The collision shape.
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }
}

/// What the squeeze did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqueezeReport {
    /// How far the object's centre of mass moved during the squeeze (m).
    pub displacement: f64,
    /// How far it turned (rad).
    pub rotation: f64,
    /// The links (indices into [`HandModel::links`]) touching the object at
    /// the end of the squeeze, ascending.
    pub links_touching: Vec<usize>,
    /// The object's speed at the end of the squeeze (m/s): a grasp that
    /// pushes the object away leaves it moving.
    pub speed: f64,
}

/// The outcome of one direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectionHold {
    /// The unit direction the weight pulled in (object frame).
    pub direction: Vector,
    /// Whether the object stayed within both thresholds for the whole test.
    pub held: bool,
    /// The largest displacement of the object's centre of mass relative to
    /// the palm (m); the test of a direction stops once it fails, so a
    /// failed direction reports at least the threshold.
    pub displacement: f64,
    /// The largest rotation of the object relative to the palm (rad).
    pub rotation: f64,
    /// The simulated time until the direction failed, or the test time
    /// (s).
    pub time: f64,
}

/// The physics hold test's verdict on one grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicsHold {
    /// The squeeze.
    pub squeeze: SqueezeReport,
    /// One entry per direction of [`HOLD_DIRECTIONS`], in that order.
    pub directions: Vec<DirectionHold>,
    /// Every direction held.
    pub holds: bool,
    /// `-z` held: the object lifted.
    pub lift: bool,
}

impl PhysicsHold {
    /// Every direction held (the `holds` field).
    pub fn holds(&self) -> bool {
        self.holds
    }

    /// `-z` held: the object lifted (the `lift` field).
    pub fn lift(&self) -> bool {
        self.lift
    }

    /// The share of the six directions held (0 to 1).
    pub fn held_share(&self) -> f64 {
        if self.directions.is_empty() {
            return 0.0;
        }
        self.directions.iter().filter(|d| d.held).count() as f64 / self.directions.len() as f64
    }
}

/// The hand and the object in one rapier world, the phases of the test one
/// method each ([`HoldSimulation::squeeze`], [`HoldSimulation::test`]).
pub struct HoldSimulation {
    world: PhysicsWorld,
    object: RigidBodyHandle,
    object_collider: ColliderHandle,
    root: RigidBodyHandle,
    /// The link index of each body, by the handle's index.
    link_of_body: Vec<(RigidBodyHandle, usize)>,
    weight: f64,
    /// The object's centre of mass in its body frame.
    object_com: Vector,
    settings: PhysicsSettings,
}

impl std::fmt::Debug for HoldSimulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HoldSimulation")
            .field("bodies", &self.world.bodies.len())
            .field("colliders", &self.world.colliders.len())
            .field("weight", &self.weight)
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

/// The collider of a primitive, placed at `origin` in its link's frame.
fn primitive_collider(primitive: &Primitive, origin: Pose) -> ColliderBuilder {
    let (builder, correction) = match *primitive {
        Primitive::Box { half_extents } => (
            ColliderBuilder::cuboid(half_extents.x, half_extents.y, half_extents.z),
            None,
        ),
        // parry's cylinder runs along y, ours along z
        Primitive::Cylinder {
            radius,
            half_length,
        } => (
            ColliderBuilder::cylinder(half_length, radius),
            Some(Pose::from_rotation(Rotation::from_rotation_x(
                std::f64::consts::FRAC_PI_2,
            ))),
        ),
        Primitive::Capsule {
            radius,
            half_length,
        } => (ColliderBuilder::capsule_z(half_length, radius), None),
        Primitive::Sphere { radius } => (ColliderBuilder::ball(radius), None),
        // a link mesh's hull: rapier's convex polyhedron of the same shape
        Primitive::Hull { hull } => (
            ColliderBuilder::new(SharedShape::new(hull.polyhedron().clone())),
            None,
        ),
    };
    builder.position(match correction {
        Some(c) => origin * c,
        None => origin,
    })
}

/// A fresh world holding a copy of `w`'s state (the pipelines are
/// workspaces, rebuilt).
fn fork(w: &PhysicsWorld) -> PhysicsWorld {
    PhysicsWorld {
        gravity: w.gravity,
        integration_parameters: w.integration_parameters,
        physics_pipeline: PhysicsPipeline::new(),
        collision_pipeline: CollisionPipeline::new(),
        islands: w.islands.clone(),
        broad_phase: w.broad_phase.clone(),
        narrow_phase: w.narrow_phase.clone(),
        bodies: w.bodies.clone(),
        colliders: w.colliders.clone(),
        impulse_joints: w.impulse_joints.clone(),
        multibody_joints: w.multibody_joints.clone(),
        soft_bodies: w.soft_bodies.clone(),
        ccd_solver: w.ccd_solver.clone(),
    }
}

/// The link order from the root, parents first, and each link's parent
/// joint.
fn links_parent_first(model: &HandModel) -> Vec<usize> {
    let mut order = vec![model.root()];
    let mut k = 0;
    while k < order.len() {
        let l = order[k];
        for &j in &model.links()[l].child_joints {
            order.push(model.joints()[j].child);
        }
        k += 1;
    }
    order
}

impl HoldSimulation {
    /// Builds the scene: the hand of `model` and `shapes` at the executed
    /// configuration `executed` (object frame), its motors aiming at
    /// `squeeze` (one value per independent joint, as
    /// [`HandConfiguration::joints`]; clamped into the joint limits), and
    /// the object at rest at the origin.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] for invalid settings;
    /// [`GraspError::Kinematics`] for a configuration or squeeze target of
    /// the wrong length, with a non-finite value, or a non-finite base.
    pub fn new(
        model: &HandModel,
        shapes: &HandShapes,
        object: &PhysicsObject,
        executed: &HandConfiguration,
        squeeze: &[f64],
        settings: &PhysicsSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let poses = model.fk_in_world(&executed.base, &executed.joints, LimitMode::Clamp)?;
        let (q0, _) = model.joint_values(&executed.joints, LimitMode::Clamp)?;
        let (target, _) = model.joint_values(squeeze, LimitMode::Clamp)?;
        if shapes.shapes.iter().any(|s| s.link >= model.links().len()) {
            return Err(GraspError::NoShapes {
                hand: model.name().to_owned(),
            });
        }

        let mut world = PhysicsWorld {
            gravity: Vector::ZERO,
            integration_parameters: IntegrationParameters {
                dt: settings.dt,
                num_solver_iterations: settings.solver_iterations,
                length_unit: settings.length_unit,
                friction_model: FrictionModel::Coulomb,
                ..IntegrationParameters::default()
            },
            ..PhysicsWorld::default()
        };
        let hand_groups = InteractionGroups::new(HAND, OBJECT, InteractionTestMode::And);
        let object_groups = InteractionGroups::new(OBJECT, HAND, InteractionTestMode::And);

        // the links, parents first
        let order = links_parent_first(model);
        let mut body_of_link: Vec<Option<RigidBodyHandle>> = vec![None; model.links().len()];
        let mut link_of_body = Vec::with_capacity(order.len());
        for &l in &order {
            let pose = poses.poses[l];
            let builder = if l == model.root() {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            }
            .pose(pose)
            .can_sleep(false);
            let has_shape = shapes.shapes.iter().any(|s| s.link == l);
            let builder = if has_shape || l == model.root() {
                builder
            } else {
                builder.additional_mass_properties(MassProperties::from_ball(
                    0.01 / (4.0 / 3.0 * std::f64::consts::PI * 1e-6),
                    0.01,
                ))
            };
            let h = world.insert_body(builder);
            for s in shapes.shapes.iter().filter(|s| s.link == l) {
                world.insert_collider(
                    primitive_collider(&s.primitive, s.origin)
                        .density(settings.link_density)
                        .friction(settings.friction)
                        .restitution(0.0)
                        .collision_groups(hand_groups),
                    Some(h),
                );
            }
            body_of_link[l] = Some(h);
            link_of_body.push((h, l));
        }
        let root = body_of_link[model.root()].ok_or_else(|| GraspError::NoShapes {
            hand: model.name().to_owned(),
        })?;

        // the joints, parents first (the order the links were made in)
        for &l in order.iter().skip(1) {
            let Some(ji) = model.links()[l].parent_joint else {
                continue;
            };
            let j = &model.joints()[ji];
            let (Some(parent), Some(child)) = (body_of_link[j.parent], body_of_link[j.child])
            else {
                continue;
            };
            let align = Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, j.axis));
            let value = q0[ji];
            let motion = match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    Pose::from_rotation(Rotation::from_axis_angle(j.axis, value))
                }
                JointKind::Prismatic => Pose::from_translation(j.axis * value),
                _ => Pose::IDENTITY,
            };
            let joint = match j.kind {
                JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic => {
                    let (mask, axis, stall, saturation) = if j.kind == JointKind::Prismatic {
                        (
                            JointAxesMask::LOCKED_PRISMATIC_AXES,
                            JointAxis::LinX,
                            settings.stall_force,
                            MOTOR_SATURATION_LENGTH,
                        )
                    } else {
                        (
                            JointAxesMask::LOCKED_REVOLUTE_AXES,
                            JointAxis::AngX,
                            settings.stall_torque,
                            MOTOR_SATURATION_ANGLE,
                        )
                    };
                    let stiffness = stall / saturation;
                    let mut b = GenericJointBuilder::new(mask)
                        .local_frame1(j.origin * motion * align)
                        .local_frame2(align)
                        .contacts_enabled(false)
                        .motor_model(axis, MotorModel::ForceBased)
                        .motor_position(
                            axis,
                            target[ji] - value,
                            stiffness,
                            stiffness * MOTOR_DAMPING_TIME,
                        )
                        .motor_max_force(axis, stall);
                    let l = j.limits;
                    if j.mimic.is_none() && l.lower.is_finite() && l.upper.is_finite() {
                        b = b.limits(axis, [l.lower - value, l.upper - value]);
                    }
                    b.build()
                }
                _ => GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES)
                    .local_frame1(j.origin)
                    .local_frame2(Pose::IDENTITY)
                    .contacts_enabled(false)
                    .build(),
            };
            if world.insert_multibody_joint(parent, child, joint).is_none() {
                return Err(GraspError::InvalidSetting {
                    field: "physics.hand",
                    reason: format!("joint `{}` closes a loop in the multibody", j.name),
                });
            }
        }

        let mass = object.mass();
        let body = world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(Pose::IDENTITY)
                .additional_mass_properties(mass.to_parry())
                .can_sleep(false),
        );
        let object_collider = world.insert_collider(
            ColliderBuilder::new(object.shape().clone())
                .density(0.0)
                .friction(settings.friction)
                .restitution(0.0)
                .collision_groups(object_groups),
            Some(body),
        );
        Ok(Self {
            world,
            object: body,
            object_collider,
            root,
            link_of_body,
            weight: mass.weight(),
            object_com: mass.centre_of_mass,
            settings: *settings,
        })
    }

    /// The object's centre of mass and orientation relative to the palm
    /// (the root link).
    fn object_in_palm(
        world: &PhysicsWorld,
        object: RigidBodyHandle,
        root: RigidBodyHandle,
    ) -> (Vector, Rotation) {
        let palm = *world.bodies[root].position();
        let body = &world.bodies[object];
        let rel = palm.inv_mul(body.position());
        (
            palm.inverse_transform_point(body.center_of_mass()),
            rel.rotation,
        )
    }

    /// The pose of link `link` (an index into [`HandModel::links`]) in the
    /// object frame, as simulated now; `None` for an index out of range.
    pub fn link_pose(&self, link: usize) -> Option<Pose> {
        let (h, _) = self.link_of_body.iter().find(|(_, l)| *l == link)?;
        Some(*self.world.bodies.get(*h)?.position())
    }

    /// The object's pose (object frame at the start), as simulated now.
    pub fn object_pose(&self) -> Pose {
        *self.world.bodies[self.object].position()
    }

    /// Phase 1: the motors drive the hand to the squeeze target without
    /// gravity for the squeeze time.
    pub fn squeeze(&mut self) -> SqueezeReport {
        let start = *self.world.bodies[self.object].position();
        // rapier updates a body's centre of mass (world and local) in a
        // step: before the first one it is the origin (issue 31's audit saw
        // every squeeze "move" the cup by its centre's height)
        let start_com = start * self.object_com;
        for _ in 0..self.settings.steps(self.settings.squeeze_time) {
            self.world.step();
        }
        let body = &self.world.bodies[self.object];
        let displacement = (body.center_of_mass() - start_com).length();
        let rotation = rotation_angle(start.rotation.inverse() * body.position().rotation);
        let speed = body.linvel().length();
        let mut links_touching: Vec<usize> = self
            .world
            .narrow_phase
            .contact_pairs_with(self.object_collider)
            .filter(|p| p.has_any_active_contact())
            .filter_map(|p| {
                let other = if p.collider1 == self.object_collider {
                    p.collider2
                } else {
                    p.collider1
                };
                let b = self.world.colliders.get(other)?.parent()?;
                self.link_of_body
                    .iter()
                    .find(|(h, _)| *h == b)
                    .map(|(_, l)| *l)
            })
            .collect();
        links_touching.sort_unstable();
        links_touching.dedup();
        SqueezeReport {
            displacement: finite_or_inf(displacement),
            rotation: finite_or_inf(rotation),
            links_touching,
            speed: finite_or_inf(speed),
        }
    }

    /// Phase 2, one direction: from the current state (a copy of it; `self`
    /// is unchanged), the object's weight pulls along unit `direction`
    /// (object frame) for the test time, or until the object has moved or
    /// turned past a threshold relative to the palm.
    pub fn test(&self, direction: Vector) -> DirectionHold {
        let mut world = fork(&self.world);
        let (com0, rot0) = Self::object_in_palm(&world, self.object, self.root);
        let force = self.weight * direction;
        if let Some(b) = world.bodies.get_mut(self.object) {
            b.reset_forces(true);
            b.add_force(force, true);
        }
        let s = &self.settings;
        let steps = s.steps(s.test_time);
        let (mut displacement, mut rotation): (f64, f64) = (0.0, 0.0);
        let mut held = true;
        let mut time = steps as f64 * s.dt;
        for k in 0..steps {
            world.step();
            let (com, rot) = Self::object_in_palm(&world, self.object, self.root);
            let d = (com - com0).length();
            let r = rotation_angle(rot0.inverse() * rot);
            // a non-finite state (an exploded simulation) is a failure
            let (d, r) = (finite_or_inf(d), finite_or_inf(r));
            displacement = displacement.max(d);
            rotation = rotation.max(r);
            if d >= s.max_displacement || r >= s.max_rotation {
                held = false;
                time = (k + 1) as f64 * s.dt;
                break;
            }
        }
        DirectionHold {
            direction,
            held,
            displacement,
            rotation,
            time,
        }
    }

    /// Both phases: the squeeze, then the six directions of
    /// [`HOLD_DIRECTIONS`] from the squeezed state.
    pub fn run(mut self) -> PhysicsHold {
        let squeeze = self.squeeze();
        let directions: Vec<DirectionHold> =
            HOLD_DIRECTIONS.iter().map(|&d| self.test(d)).collect();
        let holds = directions.iter().all(|d| d.held);
        let lift = directions[LIFT_DIRECTION].held;
        PhysicsHold {
            squeeze,
            directions,
            holds,
            lift,
        }
    }
}

/// The angle of a unit quaternion's rotation (rad, in `[0, π]`).
fn rotation_angle(q: Rotation) -> f64 {
    2.0 * q.xyz().length().atan2(q.w.abs())
}

fn finite_or_inf(v: f64) -> f64 {
    if v.is_finite() { v } else { f64::INFINITY }
}

/// The six-direction physics hold test of one executed grasp (see the
/// module docs): [`HoldSimulation::new`] then [`HoldSimulation::run`].
///
/// # Errors
/// As [`HoldSimulation::new`].
pub fn physics_hold(
    model: &HandModel,
    shapes: &HandShapes,
    object: &PhysicsObject,
    executed: &HandConfiguration,
    squeeze: &[f64],
    settings: &PhysicsSettings,
) -> Result<PhysicsHold> {
    Ok(HoldSimulation::new(model, shapes, object, executed, squeeze, settings)?.run())
}

/// [`physics_hold`] on an object as the rest of the crate takes it: the
/// cup's exact pieces or the mesh's V-HACD decomposition built for this
/// call ([`PhysicsObject::new`]) with `mass`. For many grasps of one mesh
/// object build the [`PhysicsObject`] once and call [`physics_hold`]: the
/// decomposition costs far more than the cup's pieces.
///
/// # Errors
/// As [`PhysicsObject::new`] and [`HoldSimulation::new`].
pub fn physics_hold_object<'a>(
    model: &HandModel,
    shapes: &HandShapes,
    object: impl Into<ObjectRef<'a>>,
    mass: &ObjectMass,
    executed: &HandConfiguration,
    squeeze: &[f64],
    settings: &PhysicsSettings,
) -> Result<PhysicsHold> {
    let object = PhysicsObject::new(object, *mass)?;
    physics_hold(model, shapes, &object, executed, squeeze, settings)
}
