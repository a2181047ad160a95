#![doc = include_str!("../README.md")]

pub mod adapt;
pub mod baseline;
pub mod dataset;
pub mod error;
mod fastmath;
pub mod history;
mod kernel;
pub mod metrics;
pub mod model;
pub mod network;
pub mod normaliser;
pub mod optim;
pub mod smu;
pub mod synthetic;
pub mod train;

pub use adapt::{AdaptConfig, Observation, OperatorAdapter, QueryRule};
pub use baseline::BaselineConfig;
pub use dataset::{Example, GroupBy, GroupKey, RankingDataset, Split, SplitFractions};
pub use error::{ModelError, Result};
pub use history::{
    Choice, Curve, EpochRecord, History, Method, Progress, Rollback, SnapshotRecord, StageUpdate,
    TrainingOutcome,
};
pub use metrics::{Metrics, Stability, predicted_ranks};
pub use model::{DEFAULT_HIDDEN, FORMAT_VERSION, PreferenceModel, Ranking};
pub use network::{Architecture, Layer, LayerMut, Network};
pub use normaliser::Normaliser;
pub use optim::Optimizer;
pub use smu::{KlReference, SmuConfig, SmuMetric, weight_distribution, weight_kl};
pub use train::{IterationKernel, Loss, TrainConfig, Trainer};

/// The most used items, for `use prefgrasp_model::prelude::*;`.
pub mod prelude {
    pub use crate::{
        BaselineConfig, Curve, GroupBy, GroupKey, History, Loss, Metrics, ModelError, Normaliser,
        Optimizer, PreferenceModel, Ranking, RankingDataset, SmuConfig, SmuMetric, Split,
        SplitFractions, Stability, TrainConfig, TrainingOutcome,
    };
}
