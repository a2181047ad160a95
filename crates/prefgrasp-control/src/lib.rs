#![doc = include_str!("../README.md")]
// Small fixed-size numerical kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod cup;
mod curve;
pub mod error;
pub mod feasible;
pub mod gaussian;
pub mod intent;
pub mod kl;
pub mod roll;
pub mod samples;
pub mod search;
pub mod solver;
pub mod strategy;
pub mod support;
pub mod task;

pub use error::{ControlError, Result};
pub use prefgrasp_kinematics;
pub use rand;

/// The most used items, for `use prefgrasp_control::prelude::*;`.
pub mod prelude {
    pub use crate::cup::{
        CupModels, CupTaskData, GroundedGrasps, HAND_OVER_TASK, HumanCommand, MOVE_TASK,
        TaskGrounding, USE_TASK,
    };
    pub use crate::error::{ControlError, Result};
    pub use crate::gaussian::{
        CovarianceKind, GaussianParams, GaussianTaskModel, Priors, TaskSamples,
    };
    pub use crate::intent::{FixedIntent, IntentModel};
    pub use crate::kl::{MimicWeightParams, MimicWeights, kl_multivariate, kl_univariate};
    pub use crate::samples::{GraspSamples, SampleSource};
    pub use crate::solver::{QpBackend, SolveReport, SolveStatus, SqpSettings};
    pub use crate::strategy::{
        HybridStrategy, IntentStrategy, MimicStrategy, Proposal, Strategy, StrategyInput,
    };
    pub use crate::support::{DEFAULT_SUPPORT_QUANTILE, chi_squared_quantile, support_distance};
    pub use crate::task::{HAND_OVER, MOVE, TaskDistribution, TaskSet, USE};
    pub use rand::SeedableRng;
}
