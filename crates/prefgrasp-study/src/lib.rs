#![doc = include_str!("../README.md")]

pub mod adaptation;
pub mod ceiling;
pub mod error;
pub mod experiment;
pub mod families;
pub mod figure7;
pub mod holdout;
mod output;
pub mod plot;
pub mod report;
pub mod scenario;
pub mod simulate;
pub mod stream;
pub mod sweep;
pub mod trial;

pub use adaptation::{AdaptationCurve, AdaptationSettings, CurvePoint, adaptation_curve};
pub use ceiling::{Agreement, BayesOrder, Majority, bayes_orders, bayes_rate, ceiling_on};
pub use error::{Result, StudyError};
pub use experiment::{
    ExperimentConfig, ExperimentOutput, ExperimentProgress, LinearTransferRun, RankingFlow, Stat,
    TaskRun, linear_transfer, run_experiments,
};
pub use families::ScenarioFamily;
pub use holdout::{HoldoutConfig, HoldoutMemo, HoldoutRun};
pub use report::{StudyResults, TableRow};
pub use simulate::{
    LayerTrace, NoiseModel, Simulation, SimulationConfig, SimulationLayer, TaskPopulation,
    TwoFingerRule,
};
pub use sweep::{SweepConfig, SweepResults, Verdict, run_sweep};
pub use trial::{
    ExecutedGrasp, Proposal, SourceKind, TRIAL_FORMAT_VERSION, TrialRecord, TrialSet, TrialSource,
};

/// The most used items of this crate.
pub mod prelude {
    pub use crate::experiment::{ExperimentConfig, run_experiments};
    pub use crate::report::StudyResults;
    pub use crate::simulate::{NoiseModel, SimulationConfig};
    pub use crate::trial::{Proposal, SourceKind, TrialRecord, TrialSet, TrialSource};
}

/// Runs the experiments on `trials` and aggregates the results, timing the
/// run. `simulation` is the config that made simulated trials (stored in
/// the results and the report).
///
/// # Errors
/// As [`run_experiments`].
pub fn run_study(
    trials: &TrialSet,
    simulation: Option<SimulationConfig>,
    config: &ExperimentConfig,
    on_progress: &(dyn Fn(ExperimentProgress) + Sync),
) -> Result<StudyResults> {
    let start = std::time::Instant::now();
    let output = run_experiments(trials, config, on_progress)?;
    Ok(StudyResults::new(
        trials,
        simulation,
        config.clone(),
        output,
        start.elapsed().as_secs_f64(),
    ))
}

/// A study config file: the simulation and the experiments, each optional
/// (missing parts and fields take their defaults).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyConfig {
    /// The simulated study.
    #[serde(default)]
    pub simulation: SimulationConfig,
    /// The experiments.
    #[serde(default)]
    pub experiment: ExperimentConfig,
}

impl StudyConfig {
    /// Reads and validates a JSON config file.
    ///
    /// # Errors
    /// [`StudyError::Io`], [`StudyError::ConfigFile`] with line and column,
    /// [`StudyError::InvalidConfig`] naming the field.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| StudyError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json_named(&text, &path.display().to_string())
    }

    /// Parses and validates a JSON config from a string (as
    /// [`StudyConfig::load`], with the path of its errors `<string>`).
    ///
    /// # Errors
    /// [`StudyError::ConfigFile`] with line and column,
    /// [`StudyError::InvalidConfig`] naming the field.
    pub fn from_json(text: &str) -> Result<Self> {
        Self::from_json_named(text, "<string>")
    }

    fn from_json_named(text: &str, path: &str) -> Result<Self> {
        let cfg: Self = serde_json::from_str(text).map_err(|e| StudyError::ConfigFile {
            path: path.to_owned(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        cfg.simulation.validate()?;
        cfg.experiment.validate()?;
        Ok(cfg)
    }
}
