#![doc = include_str!("../README.md")]

#[macro_use]
mod setters;

pub mod adapt;
pub mod baseline;
pub mod dataset;
pub mod error;
pub mod family;
mod fastmath;
pub mod history;
mod kernel;
pub mod linear;
mod loss;
pub mod metrics;
pub mod model;
pub mod network;
pub mod normaliser;
pub mod optim;
pub mod select;
pub mod smu;
pub mod synthetic;
pub mod train;

pub use adapt::{AdaptConfig, Observation, OperatorAdapter, QueryRule};
pub use baseline::BaselineConfig;
pub use dataset::{Example, GroupBy, GroupKey, RankingDataset, Split, SplitFractions};
pub use error::{ModelError, Result};
pub use family::{FittedModel, ModelFamily};
pub use history::{
    Choice, Curve, EpochRecord, History, Method, Progress, Rollback, SnapshotRecord, StageUpdate,
    TrainingOutcome,
};
pub use linear::{LinearConfig, LinearUtility};
pub use metrics::{
    Metrics, Stability, fit_inverse_temperature, predicted_ranks, tempered_log_likelihood,
};
pub use model::{DEFAULT_HIDDEN, FORMAT_VERSION, PreferenceModel, Ranking};
pub use network::{Architecture, Layer, LayerMut, Network};
pub use normaliser::Normaliser;
pub use optim::Optimizer;
pub use select::{CandidateScore, Criterion, SelectConfig, Selection, select};
pub use smu::{KlReference, SmuConfig, SmuMetric, weight_distribution, weight_kl};
pub use train::{IterationKernel, Loss, TrainConfig, Trainer};

/// The most used items, for `use prefgrasp_model::prelude::*;`.
pub mod prelude {
    pub use crate::{
        BaselineConfig, Curve, GroupBy, GroupKey, History, LinearConfig, LinearUtility, Loss,
        Metrics, ModelError, ModelFamily, Normaliser, Optimizer, PreferenceModel, Ranking,
        RankingDataset, SelectConfig, Selection, SmuConfig, SmuMetric, Split, SplitFractions,
        Stability, TrainConfig, TrainingOutcome,
    };
}
