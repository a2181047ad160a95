#![doc = include_str!("../README.md")]

pub mod error;
pub mod execution;
pub mod features;
pub mod grounded;
pub mod input;
pub mod layer;
pub mod normaliser;
pub mod stage;

pub use error::{FeatureError, Result};
pub use execution::{ExecutedProposal, ExecutionMethod, ExecutionSettings, FeatureGrasp};
pub use features::{
    Feature, FingertipDistance, IntentError, JointDistance, KinematicDistance, TipFrame,
    VisionDistance, VisionSettings,
};
pub use grounded::{GroundedSettings, GroundedTask, GroundedTasks};
pub use input::{Environment, FeatureInput, Operator, PreparedHand, ProposedGrasp};
pub use layer::{CommandMemo, FeatureMatrix, InterpretationLayer, standard_features};
pub use normaliser::FeatureNormaliser;
pub use stage::{CommandStage, ExecuteWhen, StageOutcome};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::execution::{
        ExecutedProposal, ExecutionMethod, ExecutionSettings, FeatureGrasp,
    };
    pub use crate::features::{
        Feature, FingertipDistance, IntentError, JointDistance, KinematicDistance, VisionDistance,
    };
    pub use crate::input::{Environment, Operator, PreparedHand, ProposedGrasp};
    pub use crate::layer::{FeatureMatrix, InterpretationLayer};
    pub use crate::normaliser::FeatureNormaliser;
    pub use crate::stage::{CommandStage, ExecuteWhen, StageOutcome};
}
