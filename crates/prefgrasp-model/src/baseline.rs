//! The paper's baseline (Sec. VI): conventional continuous training that
//! draws a fresh random 70 / 15 / 15 split at each epoch and reports the
//! accuracy on that epoch's test part.

use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

use crate::dataset::{RankingDataset, SplitFractions};
use crate::error::{ModelError, Result, invalid};
use crate::history::{EpochRecord, History, Method, Progress, TrainingOutcome};
use crate::model::PreferenceModel;
use crate::train::{EvalSet, TrainConfig, Trainer};

/// Settings of the baseline trainer. `Default` matches the SMU protocol:
/// 20 epochs of 200 iterations, 70 / 15 / 15.
///
/// The parameters and the optimiser state carry over from epoch to epoch
/// (continuous training); only the split is drawn anew. As in the paper,
/// an epoch's test part may contain examples trained on in earlier epochs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaselineConfig {
    /// Number of epochs.
    pub epochs: usize,
    /// Iterations per epoch.
    pub iterations_per_epoch: usize,
    /// Split drawn at each epoch.
    pub fractions: SplitFractions,
    /// Loss and optimiser.
    pub train: TrainConfig,
    /// Seed of the splits.
    pub seed: u64,
}

impl Default for BaselineConfig {
    fn default() -> Self {
        Self {
            epochs: 20,
            iterations_per_epoch: 200,
            fractions: SplitFractions::default(),
            train: TrainConfig::default(),
            seed: 0,
        }
    }
}

setters!(BaselineConfig {
    epochs: usize,
    iterations_per_epoch: usize,
    fractions: SplitFractions,
    train: TrainConfig,
    seed: u64,
});
setters!(BaselineConfig: train);

impl BaselineConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.epochs == 0 {
            return Err(invalid("epochs", "must be positive"));
        }
        self.fractions.validate()?;
        self.train.validate()
    }

    /// Trains `initial` continuously on `data`.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`], [`ModelError::ShapeMismatch`],
    /// [`ModelError::EmptySet`] if a training part is empty,
    /// [`ModelError::Diverged`].
    pub fn fit(&self, initial: &PreferenceModel, data: &RankingDataset) -> Result<TrainingOutcome> {
        self.fit_with_progress(initial, data, |_| {})
    }

    /// [`BaselineConfig::fit`], calling `on_progress` after every epoch.
    ///
    /// # Errors
    /// As [`BaselineConfig::fit`].
    pub fn fit_with_progress(
        &self,
        initial: &PreferenceModel,
        data: &RankingDataset,
        mut on_progress: impl FnMut(&Progress<'_>),
    ) -> Result<TrainingOutcome> {
        self.validate()?;
        initial.check_data(data)?;
        let mut rng = StdRng::seed_from_u64(self.seed);
        let mut trainer: Option<Trainer> = None;
        let mut history = History {
            method: Method::Baseline,
            initial_validation: None,
            epochs: Vec::with_capacity(self.epochs),
        };
        for epoch in 1..=self.epochs {
            let split = data.split_with(self.fractions, &mut rng);
            if split.train.is_empty() {
                return Err(ModelError::EmptySet { part: "training" });
            }
            let mut t = match trainer.take() {
                Some(mut t) => {
                    t.set_training_set(data, &split.train)?;
                    t
                }
                None => Trainer::on_subset(initial.clone(), data, &split.train, self.train)?,
            };
            let mut val = EvalSet::new(initial, data, &split.validation)?;
            let mut test = EvalSet::new(initial, data, &split.test)?;
            if epoch == 1 {
                history.initial_validation = val.as_mut().map(|v| v.evaluate(initial.network()));
            }
            t.run(self.iterations_per_epoch)?;
            let net = t.model().network().clone();
            let (loss, train) = t.evaluate_network(&net);
            history.epochs.push(EpochRecord {
                epoch,
                iterations: self.iterations_per_epoch,
                loss,
                train,
                validation: val.as_mut().map(|v| v.evaluate(&net)),
                test: test.as_mut().map(|v| v.evaluate(&net)),
                update: None,
            });
            if let Some(record) = history.epochs.last() {
                on_progress(&Progress {
                    method: Method::Baseline,
                    epoch,
                    epochs: self.epochs,
                    record,
                });
            }
            trainer = Some(t);
        }
        let model = match trainer {
            Some(t) => t.into_model(),
            None => initial.clone(),
        };
        Ok(TrainingOutcome { model, history })
    }
}
