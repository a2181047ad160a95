//! Training histories: one record per stage (SMU) or epoch (baseline), and
//! the stability figures of Fig. 4.

use serde::{Deserialize, Serialize};

use crate::metrics::{Metrics, SmuMetric, Stability};
use crate::model::PreferenceModel;

/// Which trainer produced a history.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Method {
    /// Continuous training with a fresh random split each epoch.
    Baseline,
    /// Stagewise model updating with the given metric.
    Smu(SmuMetric),
}

impl Method {
    /// The paper's name: `"Baseline"`, `"SMUPA"`, `"SMUPE"`, `"SMUWT"`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Baseline => "Baseline",
            Method::Smu(m) => m.name(),
        }
    }
}

/// One snapshot `M_s^j` of the candidate pool.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotRecord {
    /// Iteration within the stage at which it was taken (a multiple of N).
    pub iteration: usize,
    /// Training loss of the step that produced it.
    pub loss: f64,
    /// Exact-order accuracy on the validation set.
    pub validation_accuracy: f64,
    /// RMS rank error (eq. 2) on the validation set.
    pub validation_rms_error: f64,
    /// KL divergence of weight distributions (eq. 3) against the reference
    /// (SMUWT only).
    pub kl: Option<f64>,
}

/// How the candidate was drawn from the pool (ε-updating).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Choice {
    /// The best-performing snapshot `M_s^*` (probability `1 - ε`).
    Best,
    /// A uniformly random snapshot (probability `ε`).
    Explore,
}

/// Why the current model was kept (the last safe model recalled).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Rollback {
    /// SMUWT: already the first snapshot's weights changed by more than the
    /// threshold, so no snapshot was safe.
    NoSafeSnapshot,
    /// The validation step: the candidate's validation accuracy is below
    /// the current model's.
    AccuracyDrop {
        /// Validation accuracy of the candidate.
        candidate: f64,
        /// Validation accuracy of the current model.
        current: f64,
    },
}

/// What happened at the end of one SMU stage (Fig. 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageUpdate {
    /// The candidate pool, in the order the snapshots were taken.
    pub pool: Vec<SnapshotRecord>,
    /// Index into `pool` of the candidate chosen for `M_c` (`None` if no
    /// snapshot was eligible).
    pub candidate: Option<usize>,
    /// How it was chosen.
    pub choice: Choice,
    /// SMUWT: index into `pool` of the first snapshot whose KL divergence
    /// exceeded the threshold; the stage stopped there and only the earlier
    /// snapshots were eligible.
    pub kl_breach: Option<usize>,
    /// `None` if `M_c` took the candidate; otherwise why it was kept.
    pub rollback: Option<Rollback>,
}

/// One point of a training curve: the current model after one stage/epoch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// 1-based stage / epoch number.
    pub epoch: usize,
    /// Iterations run in this stage (fewer than configured if SMUWT stopped
    /// at a threshold breach).
    pub iterations: usize,
    /// Training loss of the current model on the training set.
    pub loss: f64,
    /// Metrics on the training set.
    pub train: Metrics,
    /// Metrics on the validation set (`None` if it is empty).
    pub validation: Option<Metrics>,
    /// Metrics on the test set (`None` if it is empty).
    pub test: Option<Metrics>,
    /// SMU only: the pool and the update decision.
    pub update: Option<StageUpdate>,
}

/// Which accuracy curve to read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Curve {
    /// Training-set accuracy.
    Train,
    /// Validation-set accuracy.
    Validation,
    /// Test-set accuracy (the default of reports).
    Test,
}

/// The record of one training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Which trainer.
    pub method: Method,
    /// Metrics of the initial model on the (first) validation set, if any.
    pub initial_validation: Option<Metrics>,
    /// One record per stage / epoch.
    pub epochs: Vec<EpochRecord>,
}

impl History {
    /// The exact-order accuracy per epoch on `curve`, or `None` if some
    /// epoch has no such set.
    pub fn accuracy(&self, curve: Curve) -> Option<Vec<f64>> {
        self.epochs
            .iter()
            .map(|e| match curve {
                Curve::Train => Some(e.train.accuracy),
                Curve::Validation => e.validation.map(|m| m.accuracy),
                Curve::Test => e.test.map(|m| m.accuracy),
            })
            .collect()
    }

    /// The Fig. 4 stability figures of `curve` (variance from the second
    /// point on, cumulative degradation `D`).
    pub fn stability(&self, curve: Curve) -> Option<Stability> {
        self.accuracy(curve).map(|a| Stability::of(&a))
    }

    /// Number of stages in which the current model was kept (rollbacks).
    pub fn rollbacks(&self) -> usize {
        self.epochs
            .iter()
            .filter(|e| e.update.as_ref().is_some_and(|u| u.rollback.is_some()))
            .count()
    }

    /// Total iterations run.
    pub fn iterations(&self) -> usize {
        self.epochs.iter().map(|e| e.iterations).sum()
    }

    /// The last record.
    pub fn last(&self) -> Option<&EpochRecord> {
        self.epochs.last()
    }
}

/// What a trainer returns: the final (current) model and the history.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingOutcome {
    /// The model after the last stage / epoch.
    pub model: PreferenceModel,
    /// Per-stage / per-epoch records.
    pub history: History,
}

/// Reported to a progress callback after each stage / epoch.
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// Which trainer.
    pub method: Method,
    /// 1-based stage / epoch just finished.
    pub epoch: usize,
    /// Total stages / epochs.
    pub epochs: usize,
    /// Its record.
    pub record: &'a EpochRecord,
}
