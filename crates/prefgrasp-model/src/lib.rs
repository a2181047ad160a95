#![doc = include_str!("../README.md")]

pub mod dataset;
pub mod error;
pub mod metrics;
pub mod model;
pub mod network;
pub mod normaliser;
pub mod optim;
pub mod train;

pub use dataset::{Example, GroupBy, GroupKey, RankingDataset, Split, SplitFractions};
pub use error::{ModelError, Result};
pub use metrics::{Metrics, Stability};
pub use model::{PreferenceModel, Ranking};
pub use network::{Architecture, Network};
pub use normaliser::Normaliser;
pub use optim::Optimizer;
pub use train::{Loss, TrainConfig, Trainer};
