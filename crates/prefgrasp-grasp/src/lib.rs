#![doc = include_str!("../README.md")]

pub mod error;
pub mod execute;
pub mod hold;
mod hull;
pub mod mass;
pub mod physics;
mod placement;
pub mod predicate;
pub mod quality;
pub mod sample;
pub mod settle;

pub use error::{GraspError, Result};
pub use execute::{ExecutedGrasp, GraspApproach, GraspExecution, GraspSettings, execute_grasp};

pub use hold::{
    AT_LIMIT_ANGLE, AT_LIMIT_DISTANCE, DirectionResistance, HOLD_DIRECTIONS, JointLever, JointStop,
    LIFT_DIRECTION, ResistanceSettings, ResistanceStatus, WrenchResistance, hand_wrench_resistance,
    hand_wrench_resistance_if_held, joint_levers, object_wrench_resistance,
    object_wrench_resistance_if_held, posed_wrench_resistance, posed_wrench_resistance_if_held,
    wrench_resistance,
};
pub use mass::{CERAMIC_DENSITY, GRAVITY, ObjectMass};
pub use physics::{
    DirectionHold, HoldSimulation, PhysicsHold, PhysicsObject, PhysicsSettings, SqueezeReport,
    physics_hold, physics_hold_object,
};

pub use predicate::{PalmAngle, PalmPosition, PredicateVerdict, Region, TaskPredicates, TaskRule};
pub use quality::{
    ContactPoint, GraspQuality, QualitySettings, contact_wrenches, cup_grasp_quality,
    grasp_quality, object_grasp_quality,
};
pub use sample::{Candidate, SampledGrasp, SampledGrasps, SamplerSettings, sample_grasps};
pub use settle::{
    Approach, FingerContact, FingerSettle, SettleMemory, SettleReport, SettleSettings,
    SettledGrasp, settle, settle_remembering, settle_warm,
};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::{
        ExecutedGrasp, GraspQuality, GraspSettings, ObjectMass, PhysicsObject, PhysicsSettings,
        QualitySettings, ResistanceSettings, SettleReport, SettleSettings, cup_grasp_quality,
        execute_grasp, object_wrench_resistance, physics_hold, settle,
    };
}
