//! Data and training: `TrialSet` (trial files), `AssistantModel` (training,
//! files, the shipped models), `transfer` and `refine` between hands, and
//! the study (`reproduce_paper`).

use std::path::PathBuf;

use prefgrasp::AssistantModel;
use prefgrasp::assistant::{Calibration, TrainSettings, shipped_model};
use prefgrasp::features::FeatureGrasp;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::model::Metrics;
use prefgrasp::study::{ExperimentConfig, SimulationConfig, StudyConfig, TrialSet, run_study};
use prefgrasp::transfer::{EnhanceVariant, RefineConfig, Transfer, TransferMethod};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{Result, detached, detached_rs, io_error, value_error};

/// A study's trials (each: a command, every strategy's proposal and
/// features, the evaluator's ranking), read from and written to the JSON
/// or CSV trial files of docs/data-format.md.
#[pyclass(name = "TrialSet", module = "prefgrasp", frozen)]
#[derive(Clone)]
pub struct PyTrialSet {
    /// The Rust trials.
    pub inner: TrialSet,
}

/// Merges `overrides` (a JSON object, e.g. `{"commands_per_task": 2}`)
/// into the JSON of `default` and reads the result back: unknown or
/// ill-typed fields raise `ValueError` naming them.
fn with_overrides<T: serde::Serialize + serde::de::DeserializeOwned>(
    default: &T,
    overrides: Option<&str>,
    what: &str,
) -> Result<T> {
    let Some(text) = overrides else {
        return serde_json::to_value(default)
            .and_then(serde_json::from_value)
            .map_err(|e| value_error(format!("{what}: {e}")));
    };
    let mut base =
        serde_json::to_value(default).map_err(|e| value_error(format!("{what}: {e}")))?;
    let patch: serde_json::Value =
        serde_json::from_str(text).map_err(|e| value_error(format!("{what}: {e}")))?;
    let (Some(b), serde_json::Value::Object(p)) = (base.as_object_mut(), patch) else {
        return Err(value_error(format!("{what}: expected a dict of settings")));
    };
    for (k, v) in p {
        if !b.contains_key(&k) {
            return Err(value_error(format!(
                "{what}: unknown setting `{k}`; the settings are {:?}",
                b.keys().collect::<Vec<_>>()
            )));
        }
        b.insert(k, v);
    }
    serde_json::from_value(base).map_err(|e| value_error(format!("{what}: {e}")))
}

#[pymethods]
impl PyTrialSet {
    /// Reads a trial file (`.json` or `.csv`).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> Result<Self> {
        detached_rs(py, move || TrialSet::load(path).map(|inner| Self { inner }))
    }

    /// Writes the trials (`.csv` as CSV, anything else as JSON).
    fn save(&self, py: Python<'_>, path: PathBuf) -> Result<()> {
        let t = &self.inner;
        detached_rs(py, move || t.save(path))
    }

    /// Parses trials from JSON text.
    #[staticmethod]
    fn from_json(text: &str) -> Result<Self> {
        Ok(Self {
            inner: TrialSet::from_json(text)?,
        })
    }

    /// The trials as JSON text.
    fn to_json(&self) -> Result<String> {
        Ok(self.inner.to_json()?)
    }

    /// The SIMULATED study's trials: `config_json` overrides fields of
    /// the Rust `SimulationConfig` (e.g. `{"commands_per_task": 2}`).
    /// Releases the GIL.
    #[staticmethod]
    #[pyo3(signature = (config_json=None))]
    fn simulate_json(py: Python<'_>, config_json: Option<&str>) -> Result<Self> {
        let config = with_overrides(&SimulationConfig::default(), config_json, "config")?;
        detached_rs(py, move || {
            config.simulate().map(|s| Self { inner: s.trials })
        })
    }

    /// The strategies' names, in proposal order.
    #[getter]
    fn strategies(&self) -> Vec<String> {
        self.inner.strategies.clone()
    }

    /// The features' names, in feature order.
    #[getter]
    fn features(&self) -> Vec<String> {
        self.inner.features.clone()
    }

    /// The hands with trials, in first-seen order.
    #[getter]
    fn hands(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for t in &self.inner.trials {
            if !out.contains(&t.hand) {
                out.push(t.hand.clone());
            }
        }
        out
    }

    /// The tasks with trials, in first-seen order.
    #[getter]
    fn tasks(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for t in &self.inner.trials {
            if !out.contains(&t.task) {
                out.push(t.task.clone());
            }
        }
        out
    }

    /// Where the trials come from.
    #[getter]
    fn source(&self) -> String {
        self.inner.source.description.clone()
    }

    fn __len__(&self) -> usize {
        self.inner.trials.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "TrialSet({} trials, hands={:?}, strategies={:?}, features={:?})",
            self.inner.trials.len(),
            self.hands(),
            self.inner.strategies,
            self.inner.features
        )
    }
}

/// A trained assistant model: the preference network with its feature
/// normaliser, the confidence calibration, what it ranks and where it
/// comes from.
#[pyclass(name = "AssistantModel", module = "prefgrasp", frozen)]
#[derive(Clone)]
pub struct PyAssistantModel {
    /// The Rust model.
    pub inner: AssistantModel,
    /// The held-out test metrics when this model was trained here.
    pub test_metrics: Option<Metrics>,
}

fn metrics_dict(m: &Metrics) -> Vec<(&'static str, f64)> {
    vec![
        ("accuracy", m.accuracy),
        ("least_preferred_accuracy", m.least_preferred_accuracy),
        ("top1_accuracy", m.top1_accuracy),
        ("kendall_tau", m.kendall_tau),
        ("rms_rank_error", m.rms_rank_error),
        ("examples", m.examples as f64),
    ]
}

fn features_on(name: &str) -> Result<FeatureGrasp> {
    match name {
        "executed" => Ok(FeatureGrasp::Executed),
        "planned" => Ok(FeatureGrasp::Planned),
        other => Err(value_error(format!(
            "features_on: `{other}` is neither \"executed\" nor \"planned\""
        ))),
    }
}

#[pymethods]
impl PyAssistantModel {
    /// The model shipped for a built-in robot hand (`"three_finger"` or
    /// `"two_finger"`, or the hand's name).
    #[staticmethod]
    fn shipped(hand: &str) -> Result<Self> {
        let name = match BuiltinHand::ROBOTS.into_iter().find(|b| b.id() == hand) {
            Some(b) => b.load()?.name().to_owned(),
            None => hand.to_owned(),
        };
        Ok(Self {
            inner: shipped_model(&name)?,
            test_metrics: None,
        })
    }

    /// Reads a model file (JSON).
    #[staticmethod]
    fn load(path: PathBuf) -> Result<Self> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            crate::errors::Error(pyo3::exceptions::PyOSError::new_err(format!(
                "cannot read {}: {e}",
                path.display()
            )))
        })?;
        Self::from_json(&text)
    }

    /// Writes the model file (JSON).
    fn save(&self, path: PathBuf) -> Result<()> {
        let text = self.inner.to_json()?;
        std::fs::write(&path, text).map_err(|e| io_error(&path, &e))
    }

    /// Parses a model from JSON text.
    #[staticmethod]
    fn from_json(text: &str) -> Result<Self> {
        Ok(Self {
            inner: AssistantModel::from_json(text)?,
            test_metrics: None,
        })
    }

    /// The model as JSON text.
    fn to_json(&self) -> Result<String> {
        Ok(self.inner.to_json()?)
    }

    /// Trains a model for `hand` on its trials in `trials` (optionally only
    /// `tasks`) by the paper's protocol (SMUWT, a 70/15/15 split by
    /// `seed`, one hidden layer of 10), or with `select=True` choosing the
    /// family by validation over whole commands. The Rust defaults
    /// (`TrainSettings::default()`). Releases the GIL.
    #[staticmethod]
    #[pyo3(signature = (trials, hand, *, seed=1, tasks=None, select=false, features_on="executed", provenance=None))]
    #[allow(clippy::too_many_arguments)]
    fn train(
        py: Python<'_>,
        trials: &PyTrialSet,
        hand: String,
        seed: u64,
        tasks: Option<Vec<String>>,
        select: bool,
        features_on: &str,
        provenance: Option<String>,
    ) -> Result<Self> {
        let settings = TrainSettings {
            seed,
            select,
            features_on: self::features_on(features_on)?,
            ..TrainSettings::default()
        };
        let provenance = provenance.unwrap_or_else(|| {
            format!(
                "trained from Python on {} ({} trials), seed {seed}",
                trials.inner.source.description,
                trials.inner.trials.len()
            )
        });
        let t = &trials.inner;
        let (inner, metrics) = detached_rs(py, move || {
            AssistantModel::train(
                t,
                &hand,
                |r| r.hand == hand && tasks.as_ref().is_none_or(|ts| ts.contains(&r.task)),
                &settings,
                provenance,
            )
        })?;
        Ok(Self {
            inner,
            test_metrics: Some(metrics),
        })
    }

    /// The hand the model is for.
    #[getter]
    fn hand(&self) -> String {
        self.inner.hand.clone()
    }

    /// The strategies it ranks, in order.
    #[getter]
    fn strategies(&self) -> Vec<String> {
        self.inner.strategies.clone()
    }

    /// The features it reads, in order.
    #[getter]
    fn features(&self) -> Vec<String> {
        self.inner.features.clone()
    }

    /// `"executed"` or `"planned"`: the grasp its features were computed on.
    #[getter]
    fn features_on(&self) -> &'static str {
        self.inner.features_on.name()
    }

    /// Where it comes from.
    #[getter]
    fn provenance(&self) -> String {
        self.inner.provenance.clone()
    }

    /// The held-out test metrics (a dict) when trained here, else `None`.
    #[getter]
    fn test_metrics<'py>(&self, py: Python<'py>) -> Result<Option<Bound<'py, PyDict>>> {
        let Some(m) = &self.test_metrics else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        for (k, v) in metrics_dict(m) {
            d.set_item(k, v)?;
        }
        Ok(Some(d))
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!(
            "AssistantModel(hand='{}', strategies={:?}, features={:?}, features_on='{}')",
            self.inner.hand,
            self.inner.strategies,
            self.inner.features,
            self.inner.features_on.name()
        )
    }
}

fn method(name: &str, alpha: f64) -> Result<TransferMethod> {
    match name.to_ascii_lowercase().as_str() {
        "direct" => Ok(TransferMethod::Direct),
        "trpw" | "positive" => Ok(TransferMethod::PositiveWeights),
        "trnw" | "negative" => Ok(TransferMethod::NegativeWeights),
        "trew" | "enhanced" => {
            if !alpha.is_finite() {
                return Err(value_error(format!("alpha: {alpha} is not finite")));
            }
            Ok(TransferMethod::EnhancedWeights {
                alpha,
                variant: EnhanceVariant::AsPrinted,
            })
        }
        other => Err(value_error(format!(
            "method: `{other}` is not a transfer method; the methods are \"direct\", \"trpw\", \"trnw\" and \"trew\""
        ))),
    }
}

/// Transfers a model to another hand (Sec. V): `method` is `"direct"`,
/// `"trpw"` (positive weights), `"trnw"` (negative weights) or `"trew"`
/// (enhanced weights, eq. 4 as printed, gain `alpha`). The result keeps
/// the source's normaliser and calibration and is for `hand` (default:
/// the source's hand).
#[pyfunction]
#[pyo3(signature = (model, method="trew", *, alpha=0.1, hand=None))]
pub fn transfer(
    model: &PyAssistantModel,
    method: &str,
    alpha: f64,
    hand: Option<String>,
) -> Result<PyAssistantModel> {
    let m = self::method(method, alpha)?;
    let moved = m.transfer(&model.inner.model)?;
    Ok(PyAssistantModel {
        inner: AssistantModel {
            hand: hand.unwrap_or_else(|| model.inner.hand.clone()),
            model: moved,
            provenance: format!("{} of: {}", m.name(), model.inner.provenance),
            ..model.inner.clone()
        },
        test_metrics: None,
    })
}

/// Refines a (transferred) model on `hand`'s trials (Sec. V, Fig. 5-6):
/// SMUWT on `fraction` of the data (5 stages by default), the confidence
/// recalibrated on the refining validation split. Returns the refined model
/// (its `test_metrics` those after the last epoch) and the test accuracy
/// curve (after transfer, then after each epoch). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (model, trials, hand, *, fraction=0.5, seed=0, stages=5))]
pub fn refine(
    py: Python<'_>,
    model: &PyAssistantModel,
    trials: &PyTrialSet,
    hand: String,
    fraction: f64,
    seed: u64,
    stages: usize,
) -> Result<(PyAssistantModel, Vec<f64>)> {
    let config = RefineConfig::default().fraction(fraction).seed(seed);
    let config = RefineConfig {
        smu: config.smu.stages(stages),
        ..config
    };
    let source = model.inner.clone();
    let t = &trials.inner;
    detached(py, move || {
        let data = t.to_dataset(|r| r.hand == hand)?;
        if data.is_empty() {
            return Err(value_error(format!("hand: no trials of `{hand}`")));
        }
        let report = prefgrasp::transfer::refine(&source.model, &data, &config)?;
        let validation = data.subset(&report.split.refine.validation)?;
        let calibration = Calibration::fit(&report.outcome.model, &validation)?;
        let curve = report.accuracy_curve();
        let last = report.epochs.last().copied();
        Ok((
            PyAssistantModel {
                inner: AssistantModel {
                    hand: hand.clone(),
                    model: report.outcome.model,
                    calibration,
                    provenance: format!(
                        "{}; refined by SMUWT on {} trials of `{hand}`",
                        source.provenance,
                        data.len()
                    ),
                    ..source
                },
                test_metrics: last,
            },
            curve,
        ))
    })
}

/// The study end to end (Table II, Fig. 4-7): on `trials` or the SIMULATED
/// study (`config_json`: `{"simulation": {...}, "experiment": {...}}`
/// overriding the Rust defaults, or the quick settings with `quick`),
/// writing the report to `out` when given. Returns the results as JSON
/// text (the `prefgrasp.reproduce_paper` wrapper parses it).
#[pyfunction]
#[pyo3(signature = (config_json=None, *, quick=false, trials=None, out=None))]
pub fn reproduce_paper_json(
    py: Python<'_>,
    config_json: Option<&str>,
    quick: bool,
    trials: Option<&PyTrialSet>,
    out: Option<PathBuf>,
) -> Result<String> {
    let base = StudyConfig {
        simulation: SimulationConfig::default(),
        experiment: if quick {
            ExperimentConfig::quick()
        } else {
            ExperimentConfig::default()
        },
    };
    let mut config = base.clone();
    if let Some(text) = config_json {
        let patch: serde_json::Value =
            serde_json::from_str(text).map_err(|e| value_error(format!("config: {e}")))?;
        let serde_json::Value::Object(p) = patch else {
            return Err(value_error("config: expected a dict"));
        };
        for (k, v) in p {
            let v = v.to_string();
            match k.as_str() {
                "simulation" => {
                    config.simulation = with_overrides(&base.simulation, Some(&v), "simulation")?;
                }
                "experiment" => {
                    config.experiment = with_overrides(&base.experiment, Some(&v), "experiment")?;
                }
                other => {
                    return Err(value_error(format!(
                        "config: unknown part `{other}`; the parts are \"simulation\" and \"experiment\""
                    )));
                }
            }
        }
    }
    let given = trials.map(|t| t.inner.clone());
    detached(py, move || {
        config.experiment.validate()?;
        let (trials, simulation) = match given {
            Some(t) => (t, None),
            None => (
                config.simulation.simulate()?.trials,
                Some(config.simulation.clone()),
            ),
        };
        let results = run_study(&trials, simulation, &config.experiment, &|_| {})?;
        let written = match &out {
            Some(dir) => results.write_all(dir)?,
            None => Vec::new(),
        };
        let value = serde_json::json!({
            "tasks": results.tasks,
            "hands": [results.hands.0, results.hands.1],
            "table": results.table,
            "table_text": results.table_text(),
            "provenance": results.provenance(),
            "seconds": results.seconds,
            "written": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        Ok(value.to_string())
    })
}
