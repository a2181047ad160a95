//! Refining a transferred model on a fraction of the target hand's data
//! (Sec. V, VII.4: "refined ... with 540 samples (half of the data when
//! train from scratch)").

use prefgrasp_model::{
    Metrics, PreferenceModel, RankingDataset, SmuConfig, SmuMetric, Split, TrainingOutcome,
};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TransferError};
use crate::methods::Transfer;

/// How the target hand's data is divided and how a model is refined on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineConfig {
    /// Share of the whole target dataset used for refining (train plus
    /// validation). The paper: half (540 of 1080 trials). Default 0.5.
    pub fraction: f64,
    /// Share of the target dataset held out for testing, common to the
    /// refined model and a model trained from scratch. Default 0.15.
    pub test_fraction: f64,
    /// Share of the refining data used for validation (the rest trains).
    /// Default 15/85, the paper's 70/15 ratio.
    pub validation_share: f64,
    /// The trainer: stagewise model updating, SMUWT by default, with
    /// [`RefineConfig::default`] using 5 stages ("all cases reached peak
    /// performance in less than 4 training epochs").
    pub smu: SmuConfig,
    /// Seed of the data division.
    pub seed: u64,
}

impl Default for RefineConfig {
    fn default() -> Self {
        Self {
            fraction: 0.5,
            test_fraction: 0.15,
            validation_share: 15.0 / 85.0,
            smu: SmuConfig::default()
                .metric(SmuMetric::WeightTendency)
                .stages(5),
            seed: 0,
        }
    }
}

impl RefineConfig {
    /// Sets [`RefineConfig::fraction`].
    pub fn fraction(mut self, fraction: f64) -> Self {
        self.fraction = fraction;
        self
    }
    /// Sets [`RefineConfig::smu`].
    pub fn smu(mut self, smu: SmuConfig) -> Self {
        self.smu = smu;
        self
    }
    /// Sets [`RefineConfig::seed`].
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks the shares.
    ///
    /// # Errors
    /// [`TransferError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let share = |field: &'static str, v: f64, open_zero: bool| {
            let ok = v.is_finite() && v <= 1.0 && if open_zero { v > 0.0 } else { v >= 0.0 };
            if ok {
                Ok(())
            } else {
                Err(TransferError::InvalidConfig {
                    field,
                    reason: format!("{v} must be in {}0, 1]", if open_zero { "(" } else { "[" }),
                })
            }
        };
        share("fraction", self.fraction, true)?;
        share("test_fraction", self.test_fraction, false)?;
        share("validation_share", self.validation_share, true)?;
        if self.test_fraction >= 1.0 || self.validation_share >= 1.0 {
            return Err(TransferError::InvalidConfig {
                field: "test_fraction",
                reason: "test and validation shares must leave data to train on".into(),
            });
        }
        Ok(())
    }

    /// Divides `n` target examples: a held-out test set, the refining split
    /// (`fraction * n` examples, capped by what the test set leaves) and the
    /// full split (every non-test example), both sharing the test set — so
    /// a refined and a from-scratch model are compared on the same trials.
    ///
    /// # Errors
    /// [`TransferError::InvalidConfig`] for invalid shares or too few
    /// examples to train and validate on.
    pub fn target_split(&self, n: usize) -> Result<TargetSplit> {
        self.validate()?;
        let mut idx: Vec<usize> = (0..n).collect();
        idx.shuffle(&mut StdRng::seed_from_u64(self.seed));
        let n_test = (self.test_fraction * n as f64).round() as usize;
        let (test, pool) = idx.split_at(n_test.min(n));
        let n_refine = ((self.fraction * n as f64).round() as usize).min(pool.len());
        let divide = |part: &[usize]| -> Result<Split> {
            let n_val = ((self.validation_share * part.len() as f64).round() as usize).max(1);
            if part.len() < n_val + 1 {
                return Err(TransferError::InvalidConfig {
                    field: "fraction",
                    reason: format!(
                        "{} examples are too few to train and validate on",
                        part.len()
                    ),
                });
            }
            let mut s = Split {
                train: part[n_val..].to_vec(),
                validation: part[..n_val].to_vec(),
                test: test.to_vec(),
            };
            s.train.sort_unstable();
            s.validation.sort_unstable();
            s.test.sort_unstable();
            Ok(s)
        };
        Ok(TargetSplit {
            refine: divide(&pool[..n_refine])?,
            full: divide(pool)?,
        })
    }
}

/// The division of a target dataset made by [`RefineConfig::target_split`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TargetSplit {
    /// What refining trains and validates on (a fraction of the data).
    pub refine: Split,
    /// Every non-test example (for a model trained from scratch).
    pub full: Split,
}

/// What refining did.
#[derive(Debug, Clone)]
pub struct RefineReport {
    /// The transfer method's name.
    pub method: String,
    /// Test metrics right after transfer, before any refining.
    pub after_transfer: Metrics,
    /// Test metrics after each refining epoch (stage).
    pub epochs: Vec<Metrics>,
    /// The refined model and its full training history.
    pub outcome: TrainingOutcome,
    /// The division of the target data used.
    pub split: TargetSplit,
}

impl RefineReport {
    /// Test accuracy right after transfer followed by the accuracy after each
    /// epoch (the curve of Fig. 5 and 6).
    pub fn accuracy_curve(&self) -> Vec<f64> {
        std::iter::once(self.after_transfer.accuracy)
            .chain(self.epochs.iter().map(|m| m.accuracy))
            .collect()
    }

    /// The first epoch (1-based) whose test accuracy reaches `target`, if any.
    pub fn epochs_to_reach(&self, target: f64) -> Option<usize> {
        self.epochs
            .iter()
            .position(|m| m.accuracy >= target)
            .map(|i| i + 1)
    }
}

/// Transfers `source` with `method` and refines the result on the target
/// data with `config` (Sec. V; Fig. 5, 6).
///
/// # Errors
/// [`TransferError::InvalidConfig`], the method's errors, and the model
/// crate's (shape of the target data, training).
pub fn transfer_and_refine(
    method: &dyn Transfer,
    source: &PreferenceModel,
    target: &RankingDataset,
    config: &RefineConfig,
) -> Result<RefineReport> {
    let start = method.transfer(source)?;
    let mut report = refine(&start, target, config)?;
    report.method = method.name();
    Ok(report)
}

/// Refines `model` on a fraction of `target` ([`RefineConfig::target_split`])
/// by stagewise model updating, reporting test metrics before and after each
/// epoch.
///
/// # Errors
/// As [`transfer_and_refine`].
pub fn refine(
    model: &PreferenceModel,
    target: &RankingDataset,
    config: &RefineConfig,
) -> Result<RefineReport> {
    let split = config.target_split(target.len())?;
    refine_on(model, target, split, config)
}

/// Refines `model` on a given division of `target` (the study's command
/// hold-out gives its own): [`RefineConfig::smu`] fitted on `split.refine`,
/// with test metrics on `split.refine.test` before and after each epoch.
/// [`refine`] is this on [`RefineConfig::target_split`].
///
/// # Errors
/// As [`transfer_and_refine`] (indices of `split` past `target` among
/// them).
pub fn refine_on(
    model: &PreferenceModel,
    target: &RankingDataset,
    split: TargetSplit,
    config: &RefineConfig,
) -> Result<RefineReport> {
    config.validate()?;
    let test = target.subset(&split.refine.test)?;
    let after_transfer = model.evaluate(&test)?;
    let outcome = config.smu.fit(model, target, &split.refine)?;
    let epochs = outcome
        .history
        .epochs
        .iter()
        .filter_map(|e| e.test)
        .collect();
    Ok(RefineReport {
        method: "refined".into(),
        after_transfer,
        epochs,
        outcome,
        split,
    })
}
