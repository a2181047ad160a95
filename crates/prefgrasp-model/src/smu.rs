//! Stagewise model updating (Sec. IV, Fig. 2): SMUPA, SMUPE, SMUWT and the
//! ε-updating policy.
//!
//! One *stage* (the paper's "trial"): the stand-alone model `M_s` starts
//! from the current model `M_c` (with fresh optimiser moments), trains for
//! `iterations_per_stage` full-batch iterations on the training set, and
//! every `snapshot_every` iterations a snapshot `M_s^j` joins the candidate
//! pool. The pool is evaluated on the validation set by the chosen metric;
//! with probability `ε` a random candidate is drawn, otherwise the best one;
//! `M_c` takes it (for SMUWT only after the validation step). Each stage
//! adds one point to the history.
//!
//! SMUWT (eq. 3): each snapshot's weight distribution is compared with that
//! of the reference (by default `M_c`, "the last updated model") by KL
//! divergence. The first snapshot above the threshold `T` ends the stage
//! ("terminates the updates"); the last snapshot before it is the last
//! normal (safe) one and is the candidate. A validation step then keeps
//! `M_c` (the last safe model) if the candidate's validation accuracy is
//! lower. The test is skipped in the first stage (the paper: "the algorithm
//! kicks in at the second iteration", as it needs a reference model).

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::dataset::{RankingDataset, Split};
use crate::error::{ModelError, Result, invalid};
use crate::history::{
    Choice, EpochRecord, History, Method, Progress, Rollback, SnapshotRecord, StageUpdate,
    TrainingOutcome,
};
pub use crate::metrics::SmuMetric;
use crate::model::PreferenceModel;
use crate::network::Network;
use crate::train::{EvalSet, TrainConfig, Trainer};

/// Against which weights SMUWT measures a snapshot's change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum KlReference {
    /// The current model `M_c`, the last updated model (the paper's
    /// `P(w_k)`).
    #[default]
    CurrentModel,
    /// The previous snapshot of the same stage (the first snapshot compares
    /// with `M_c`): a reading as "sudden change" between consecutive
    /// snapshots.
    PreviousSnapshot,
}

/// Settings of stagewise model updating. `Default` is the paper's protocol
/// (Sec. VI): 20 stages of 200 iterations, a snapshot every 10.
///
/// ```
/// use prefgrasp_model::{SmuConfig, SmuMetric};
/// let c = SmuConfig::default().metric(SmuMetric::Accuracy).epsilon(0.0).seed(7);
/// assert_eq!(c.stages, 20);
/// assert!(c.validate().is_ok());
/// assert!(SmuConfig::default().snapshot_every(0).validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmuConfig {
    /// Pool evaluation metric (SMUPA / SMUPE / SMUWT).
    pub metric: SmuMetric,
    /// Number of stages (trials, epochs).
    pub stages: usize,
    /// Iterations per stage.
    pub iterations_per_stage: usize,
    /// A snapshot every `N` iterations.
    pub snapshot_every: usize,
    /// Probability of drawing a random snapshot instead of the best (ε).
    /// The paper gives no value; default 0.1.
    pub epsilon: f64,
    /// SMUWT threshold `T` on the KL divergence (eq. 3), in nats summed over
    /// layers. Default 0.02 (tuned on generated data: a normal stage of the
    /// default network moves its distributions by ~0.001-0.01).
    pub kl_threshold: f64,
    /// Floor of each neuron's share before renormalising (keeps eq. 3
    /// finite). Default `1e-6`.
    pub kl_floor: f64,
    /// Reference of the KL divergence.
    pub kl_reference: KlReference,
    /// Whether SMUWT's threshold test also runs in the first stage (where
    /// the reference is the initial model). Default false, per the paper.
    pub kl_in_first_stage: bool,
    /// Whether the validation step (keep `M_c` if the candidate's validation
    /// accuracy is lower) applies. `None` = the paper: SMUWT only.
    pub validation_step: Option<bool>,
    /// Whether each stage starts the optimiser afresh (zero Adam / momentum
    /// buffers). Default false: the buffers carry over from the previous
    /// stage, only the parameters restart from `M_c`. A fresh Adam start
    /// moves every parameter by about the learning rate in its first steps,
    /// a shock that undid each stage's start on generated data; and with
    /// fresh buffers a rejected stage would repeat bit for bit.
    pub reset_optimizer: bool,
    /// Loss and optimiser.
    pub train: TrainConfig,
    /// Seed of the ε draws.
    pub seed: u64,
}

impl Default for SmuConfig {
    fn default() -> Self {
        Self {
            metric: SmuMetric::default(),
            stages: 20,
            iterations_per_stage: 200,
            snapshot_every: 10,
            epsilon: 0.1,
            kl_threshold: 0.02,
            kl_floor: 1e-6,
            kl_reference: KlReference::default(),
            kl_in_first_stage: false,
            validation_step: None,
            reset_optimizer: false,
            train: TrainConfig::default(),
            seed: 0,
        }
    }
}

setters!(SmuConfig {
    metric: SmuMetric,
    stages: usize,
    iterations_per_stage: usize,
    snapshot_every: usize,
    epsilon: f64,
    kl_threshold: f64,
    kl_floor: f64,
    kl_reference: KlReference,
    kl_in_first_stage: bool,
    validation_step: Option<bool>,
    reset_optimizer: bool,
    train: TrainConfig,
    seed: u64,
});
setters!(SmuConfig: train);

impl SmuConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.stages == 0 {
            return Err(invalid("stages", "must be positive"));
        }
        if self.snapshot_every == 0 {
            return Err(invalid("snapshot_every", "must be positive"));
        }
        if self.iterations_per_stage < self.snapshot_every {
            return Err(invalid(
                "iterations_per_stage",
                format!(
                    "{} gives no snapshot with snapshot_every = {}",
                    self.iterations_per_stage, self.snapshot_every
                ),
            ));
        }
        if !(self.epsilon.is_finite() && (0.0..=1.0).contains(&self.epsilon)) {
            return Err(invalid(
                "epsilon",
                format!("{} is not in [0, 1]", self.epsilon),
            ));
        }
        if !(self.kl_threshold.is_finite() && self.kl_threshold > 0.0) {
            return Err(invalid(
                "kl_threshold",
                format!("{} is not positive", self.kl_threshold),
            ));
        }
        if !(self.kl_floor.is_finite() && self.kl_floor > 0.0 && self.kl_floor < 1.0) {
            return Err(invalid(
                "kl_floor",
                format!("{} is not in (0, 1)", self.kl_floor),
            ));
        }
        self.train.validate()
    }

    fn uses_validation_step(&self) -> bool {
        self.validation_step
            .unwrap_or(self.metric == SmuMetric::WeightTendency)
    }

    /// Trains `initial` by stagewise model updating on `data` with `split`
    /// (train on `split.train`, choose on `split.validation`, report on
    /// `split.test`, which may be empty).
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`], [`ModelError::ShapeMismatch`],
    /// [`ModelError::EmptySet`] (training or validation set empty),
    /// [`ModelError::IndexOutOfRange`], [`ModelError::Diverged`].
    pub fn fit(
        &self,
        initial: &PreferenceModel,
        data: &RankingDataset,
        split: &Split,
    ) -> Result<TrainingOutcome> {
        self.fit_with_progress(initial, data, split, |_| {})
    }

    /// [`SmuConfig::fit`], calling `on_progress` after every stage.
    ///
    /// # Errors
    /// As [`SmuConfig::fit`].
    pub fn fit_with_progress(
        &self,
        initial: &PreferenceModel,
        data: &RankingDataset,
        split: &Split,
        mut on_progress: impl FnMut(&Progress<'_>),
    ) -> Result<TrainingOutcome> {
        self.validate()?;
        initial.check_data(data)?;
        let mut val = EvalSet::new(initial, data, &split.validation)?
            .ok_or(ModelError::EmptySet { part: "validation" })?;
        let mut test = EvalSet::new(initial, data, &split.test)?;
        let mut trainer = Trainer::on_subset(initial.clone(), data, &split.train, self.train)?;
        let method = Method::Smu(self.metric);
        let guard = self.uses_validation_step();
        let mut rng = StdRng::seed_from_u64(self.seed);

        let mut current = initial.network().clone();
        let mut current_val = val.evaluate(&current);
        let mut snapshot = current.clone();
        let mut previous = current.clone();
        let mut history = History {
            method,
            initial_validation: Some(current_val),
            epochs: Vec::with_capacity(self.stages),
        };
        let per_stage = self.iterations_per_stage / self.snapshot_every;
        let mut pool_params: Vec<Vec<f64>> = Vec::with_capacity(per_stage);

        for stage in 1..=self.stages {
            trainer.set_parameters(current.parameters())?;
            if self.reset_optimizer || stage == 1 {
                trainer.reset_optimizer();
            }
            pool_params.clear();
            let mut pool = Vec::with_capacity(per_stage);
            let mut kl_breach = None;
            let check_kl =
                self.metric == SmuMetric::WeightTendency && (stage > 1 || self.kl_in_first_stage);
            previous.set_parameters(current.parameters())?;
            let mut ran = 0;
            for it in 1..=self.iterations_per_stage {
                let loss = trainer.step()?;
                ran = it;
                if it % self.snapshot_every != 0 {
                    continue;
                }
                snapshot.set_parameters(trainer.model().network().parameters())?;
                let m = val.evaluate(&snapshot);
                let kl = if self.metric == SmuMetric::WeightTendency {
                    let reference = match self.kl_reference {
                        KlReference::CurrentModel => &current,
                        KlReference::PreviousSnapshot => &previous,
                    };
                    Some(weight_kl(reference, &snapshot, self.kl_floor)?)
                } else {
                    None
                };
                pool.push(SnapshotRecord {
                    iteration: it,
                    loss,
                    validation_accuracy: m.accuracy,
                    validation_rms_error: m.rms_rank_error,
                    kl,
                });
                pool_params.push(snapshot.parameters().to_vec());
                previous.set_parameters(snapshot.parameters())?;
                if check_kl && kl.is_some_and(|k| k > self.kl_threshold) {
                    kl_breach = Some(pool.len() - 1);
                    break;
                }
            }

            let eligible = kl_breach.unwrap_or(pool.len());
            let (candidate, choice) = if eligible == 0 {
                (None, Choice::Best)
            } else if self.epsilon > 0.0 && rng.random::<f64>() < self.epsilon {
                (Some(rng.random_range(0..eligible)), Choice::Explore)
            } else {
                (Some(self.best(&pool[..eligible])), Choice::Best)
            };
            let rollback = match candidate {
                None => Some(Rollback::NoSafeSnapshot),
                Some(c) if guard && pool[c].validation_accuracy < current_val.accuracy => {
                    Some(Rollback::AccuracyDrop {
                        candidate: pool[c].validation_accuracy,
                        current: current_val.accuracy,
                    })
                }
                Some(_) => None,
            };
            if let (Some(c), None) = (candidate, rollback) {
                current.set_parameters(&pool_params[c])?;
                current_val = val.evaluate(&current);
            }
            let (loss, train) = trainer.evaluate_network(&current);
            let record = EpochRecord {
                epoch: stage,
                iterations: ran,
                loss,
                train,
                validation: Some(current_val),
                test: test.as_mut().map(|t| t.evaluate(&current)),
                update: Some(StageUpdate {
                    pool,
                    candidate,
                    choice,
                    kl_breach,
                    rollback,
                }),
            };
            history.epochs.push(record);
            if let Some(record) = history.epochs.last() {
                on_progress(&Progress {
                    method,
                    epoch: stage,
                    epochs: self.stages,
                    record,
                });
            }
        }
        let model = PreferenceModel::from_network(
            initial.strategies(),
            initial.features(),
            current,
            initial.normaliser().cloned(),
        )?;
        Ok(TrainingOutcome { model, history })
    }

    fn best(&self, pool: &[SnapshotRecord]) -> usize {
        let mut best = 0;
        for (j, s) in pool.iter().enumerate().skip(1) {
            let b = &pool[best];
            let better = match self.metric {
                SmuMetric::Accuracy => {
                    s.validation_accuracy > b.validation_accuracy
                        || (s.validation_accuracy == b.validation_accuracy
                            && s.validation_rms_error <= b.validation_rms_error)
                }
                SmuMetric::RankError => s.validation_rms_error <= b.validation_rms_error,
                // the last normal snapshot
                SmuMetric::WeightTendency => true,
            };
            if better {
                best = j;
            }
        }
        best
    }
}

/// The weight distribution of eq. 3: for each layer, each neuron's share of
/// the layer's total absolute incoming weight (biases excluded), floored at
/// `floor` and renormalised. One vector per layer.
pub fn weight_distribution(net: &Network, floor: f64) -> Vec<Vec<f64>> {
    (0..net.layer_count())
        .filter_map(|l| net.layer(l))
        .map(|layer| {
            let w = layer.weights;
            let mass: Vec<f64> = (0..w.nrows())
                .map(|o| (0..w.ncols()).map(|i| w[(o, i)].abs()).sum())
                .collect();
            let total: f64 = mass.iter().sum();
            let n = mass.len() as f64;
            let mut p: Vec<f64> = mass
                .iter()
                .map(|m| {
                    if total > 0.0 {
                        (m / total).max(floor)
                    } else {
                        1.0 / n
                    }
                })
                .collect();
            let s: f64 = p.iter().sum();
            p.iter_mut().for_each(|v| *v /= s);
            p
        })
        .collect()
}

/// KL divergence of eq. 3 summed over layers:
/// `sum_l sum_k P_l(k) ln(P_l(k) / P'_l(k))`, `P` of `reference` (the last
/// updated model), `P'` of `current`.
///
/// # Errors
/// [`ModelError::ShapeMismatch`] if the architectures differ.
pub fn weight_kl(reference: &Network, current: &Network, floor: f64) -> Result<f64> {
    if reference.architecture() != current.architecture() {
        return Err(ModelError::ShapeMismatch {
            what: "network parameters (architectures differ)",
            expected: reference.parameters().len(),
            found: current.parameters().len(),
        });
    }
    let p = weight_distribution(reference, floor);
    let q = weight_distribution(current, floor);
    Ok(p.iter()
        .zip(&q)
        .map(|(pl, ql)| {
            pl.iter()
                .zip(ql)
                .map(|(a, b)| a * crate::fastmath::ln(a / b))
                .sum::<f64>()
        })
        .sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::Architecture;
    use crate::optim::Optimizer;
    use approx::assert_abs_diff_eq;

    #[test]
    fn weight_distribution_and_kl_by_hand() {
        // one layer 2 x 2: neuron masses |1|+|-1| = 2 and |3|+0 = 3 -> (0.4, 0.6)
        let a = Architecture::new(2, vec![], 2).unwrap();
        let n1 = Network::from_parameters(a.clone(), vec![1.0, 3.0, -1.0, 0.0, 5.0, 5.0]).unwrap();
        let p = weight_distribution(&n1, 1e-9);
        assert_abs_diff_eq!(p[0][0], 0.4, epsilon = 1e-9);
        assert_abs_diff_eq!(p[0][1], 0.6, epsilon = 1e-9);
        // masses 1 and 1 -> (0.5, 0.5)
        let n2 = Network::from_parameters(a.clone(), vec![1.0, 0.5, 0.0, 0.5, 0.0, 0.0]).unwrap();
        let kl = weight_kl(&n1, &n2, 1e-9).unwrap();
        let want = 0.4 * (0.4f64 / 0.5).ln() + 0.6 * (0.6f64 / 0.5).ln();
        assert_abs_diff_eq!(kl, want, epsilon = 1e-9);
        assert_abs_diff_eq!(weight_kl(&n1, &n1, 1e-9).unwrap(), 0.0);
        // a neuron with all-zero weights gets the floor, so KL stays finite
        let n3 = Network::from_parameters(a.clone(), vec![1.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        assert!(weight_kl(&n1, &n3, 1e-6).unwrap().is_finite());
        let other = Network::new(Architecture::new(2, vec![3], 2).unwrap(), 0).unwrap();
        assert!(weight_kl(&n1, &other, 1e-6).is_err());
        // scaling all weights of a layer leaves the distribution unchanged
        let mut n4 = n1.clone();
        n4.parameters_mut()[..4].iter_mut().for_each(|w| *w *= 3.0);
        assert_abs_diff_eq!(weight_kl(&n1, &n4, 1e-9).unwrap(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn config_validation_names_fields() {
        for (c, field) in [
            (SmuConfig::default().stages(0), "stages"),
            (SmuConfig::default().epsilon(1.5), "epsilon"),
            (SmuConfig::default().kl_threshold(0.0), "kl_threshold"),
            (SmuConfig::default().kl_floor(1.0), "kl_floor"),
            (
                SmuConfig::default().iterations_per_stage(5),
                "iterations_per_stage",
            ),
            (
                SmuConfig::default().optimizer(Optimizer::sgd(0.1, 2.0)),
                "optimizer.momentum",
            ),
        ] {
            let e = c.validate().unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
        }
    }
}
