//! # prefgrasp
//!
//! Preference-aware assistance for teleoperated robot hands whose shape is
//! not a human hand's. Several assistance strategies each propose a grasp
//! for the operator's command; a small neural preference model, trained on
//! operators' rankings with stagewise model updating, predicts which
//! proposal the operator would prefer; the knowledge learned on one hand is
//! transferred to another.
//!
//! This facade re-exports the workspace's crates under short names:
//!
//! | module | crate | owns |
//! |---|---|---|
//! | [`kinematics`] | `prefgrasp-kinematics` | URDF hands, forward kinematics, grasp attributes, mappings |
//! | [`geometry`] | `prefgrasp-geometry` | the object (cup or mesh), hand shapes, contacts, clearance, depth rendering |
//! | [`grasp`] | `prefgrasp-grasp` | executing a grasp on the object, grasp quality |
//! | [`viz`] | `prefgrasp-viz` | shaded pictures and glTF scene files of grasps |
//! | [`control`] | `prefgrasp-control` | task models, KL divergences, strategies, solver |
//! | [`features`] | `prefgrasp-features` | the preference features O1-O5 |
//! | [`model`] | `prefgrasp-model` | preference network, SMU training, metrics |
//! | [`transfer`] | `prefgrasp-transfer` | knowledge transfer between hands |
//! | [`study`] | `prefgrasp-study` | simulated study, experiments, reports |
//!
//! ```
//! use prefgrasp::prelude::*;
//! use prefgrasp::kinematics::{builtin, Pose};
//!
//! // The operator's hand, half closed, wrist at the object-frame origin.
//! let human = builtin::human()?;
//! let command = HandConfiguration { base: Pose::IDENTITY, joints: human.joints_from_closures([0.5; 3]) };
//! let h = human.attributes(&command)?;
//! assert!((h.palm_direction().length() - 1.0).abs() < 1e-12);
//!
//! // The same attributes realised by the 2-finger robot hand.
//! let robot = builtin::two_finger()?;
//! let forward = human.palm_forward(&command)?;
//! let r = robot.configuration_from_attributes(&h, forward, LimitMode::Strict)?;
//! assert!((robot.attributes(&r)?.palm_centre() - h.palm_centre()).length() < 1e-9);
//! # Ok::<(), prefgrasp::kinematics::Error>(())
//! ```
//!
//! The whole method in one call, once per control cycle:
//!
//! ```
//! use prefgrasp::prelude::*;
//! use prefgrasp::kinematics::{builtin, Pose};
//!
//! // The built-in 3-finger hand with every default: the three strategies,
//! // the five features, the shipped model (trained on the SIMULATED study)
//! // and the "most preferred" policy.
//! let mut assistant = Assistant::builder(builtin::three_finger()?).build()?;
//! let human = builtin::human()?;
//! let command = HandConfiguration { base: Pose::IDENTITY, joints: human.joints_from_closures([0.4; 3]) };
//! let out = assistant.assist(&Command::new(command))?;
//! assert_eq!(out.ranking.len(), 3);
//! assert!(out.confidence > 0.0 && out.confidence < 1.0);
//! let grasp = out.grasp(); // attributes, joint configuration, solve report
//! assert_eq!(grasp.configuration.joints.len(), assistant.robot().model.dof());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod assistant;

pub use assistant::{
    AssistError, Assistance, Assistant, AssistantBuilder, AssistantModel, AvoidLeastPreferred,
    Calibration, Command, Decision, Hysteresis, HysteresisConfig, MostPreferred,
    MostPreferredHolding, OperatorProfile, Policy, PolicyInput, RankedStrategy,
};
pub use prefgrasp_control as control;
pub use prefgrasp_features as features;
pub use prefgrasp_geometry as geometry;
pub use prefgrasp_grasp as grasp;
pub use prefgrasp_kinematics as kinematics;
pub use prefgrasp_model as model;
pub use prefgrasp_study as study;
pub use prefgrasp_transfer as transfer;
pub use prefgrasp_viz as viz;

/// The most used items of every crate, in one import.
pub mod prelude {
    pub use crate::assistant::{
        Assistance, Assistant, AssistantModel, AvoidLeastPreferred, Command, Hysteresis,
        HysteresisConfig, MostPreferred, MostPreferredHolding, OperatorProfile, Policy,
    };
    // The control and study preludes export names that clash with std or
    // with each other (`Result`, `Proposal`): their items are listed here.
    pub use prefgrasp_control::prelude::{
        CupModels, CupTaskData, FixedIntent, GaussianTaskModel, HybridStrategy, IntentModel,
        IntentStrategy, MimicStrategy, MimicWeights, Proposal, SolveReport, SolveStatus,
        SqpSettings, Strategy, StrategyInput, TaskDistribution, TaskSet,
    };
    pub use prefgrasp_features::prelude::*;
    pub use prefgrasp_geometry::prelude::*;
    pub use prefgrasp_grasp::prelude::*;
    pub use prefgrasp_kinematics::prelude::*;
    pub use prefgrasp_model::prelude::*;
    pub use prefgrasp_study::prelude::{SourceKind, TrialRecord, TrialSet, TrialSource};
    pub use prefgrasp_transfer::prelude::*;
    pub use prefgrasp_viz::prelude::*;
}
