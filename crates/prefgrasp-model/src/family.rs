//! Model families behind one enum (issue 34): the paper's network trained
//! by stagewise model updating with any [`Loss`], and the linear
//! Plackett-Luce utility ([`crate::linear`]). [`crate::select()`] chooses
//! between them by validation over whole commands.
//!
//! Every family fits to a [`PreferenceModel`], so whatever is chosen is
//! saved, loaded, calibrated and adapted ([`crate::OperatorAdapter`]) the
//! same way. Families whose loss is not on the rank scale (Plackett-Luce,
//! pairwise, the linear utility) have their outputs mapped onto it by a
//! least-squares positive affine map fitted on the training examples
//! ([`PreferenceModel::rescaled_to_ranks`]), which changes no predicted
//! order: the outputs then estimate ranks, as the adapter's residual
//! assumes.

use serde::{Deserialize, Serialize};

use crate::dataset::{GroupBy, RankingDataset, Split};
use crate::error::{Result, invalid};
use crate::history::History;
use crate::linear::{LinearConfig, LinearUtility};
use crate::model::{DEFAULT_HIDDEN, PreferenceModel};
use crate::normaliser::Normaliser;
use crate::smu::SmuConfig;
use crate::train::Loss;

/// A model family with its settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ModelFamily {
    /// The preference network ([`PreferenceModel::new`] with these hidden
    /// widths) trained by stagewise model updating; the loss is
    /// `smu.train.loss`.
    Network {
        /// Hidden layer widths.
        hidden: Vec<usize>,
        /// The trainer (metric, stages, loss, ...); its seed is replaced by
        /// the fit's.
        smu: SmuConfig,
    },
    /// The linear utility `u_k = w · z_k + b_k` fitted by the Plackett-Luce
    /// likelihood with L2 ([`LinearUtility`]).
    Linear(LinearConfig),
}

impl Default for ModelFamily {
    /// The paper's: [`ModelFamily::paper`].
    fn default() -> Self {
        Self::paper()
    }
}

/// A fitted family.
#[derive(Clone, Debug, PartialEq)]
pub struct FittedModel {
    /// The model (outputs on the rank scale).
    pub model: PreferenceModel,
    /// The utility, for the linear family.
    pub linear: Option<LinearUtility>,
    /// SMU's history, for the network family.
    pub history: Option<History>,
}

impl ModelFamily {
    /// The paper's protocol: one hidden layer of 10, SMUWT with the squared
    /// error to the ranks, 20 stages of 200 iterations
    /// ([`SmuConfig::default`]).
    pub fn paper() -> Self {
        Self::network(Loss::SquaredError)
    }

    /// The paper's network and trainer with another loss.
    pub fn network(loss: Loss) -> Self {
        Self::Network {
            hidden: DEFAULT_HIDDEN.to_vec(),
            smu: SmuConfig::default().loss(loss),
        }
    }

    /// The linear Plackett-Luce utility with L2 strength `l2`.
    pub fn linear(l2: f64) -> Self {
        Self::Linear(LinearConfig::default().l2(l2))
    }

    /// A short name for reports: `"SMUWT-SE"` (the paper's), `"SMUWT-PL"`,
    /// `"SMUWT-pairwise"`, `"linear-PL (l2 0.01)"`.
    pub fn name(&self) -> String {
        match self {
            Self::Network { smu, .. } => format!("{}-{}", smu.metric.name(), smu.train.loss.name()),
            Self::Linear(c) => format!("linear-PL (l2 {})", c.l2),
        }
    }

    /// The name and every setting that differs from the defaults, for a
    /// model's provenance.
    pub fn describe(&self) -> String {
        match self {
            Self::Network { hidden, smu } => format!(
                "{} network {hidden:?}, {} stages x {} iterations, a snapshot every {}",
                self.name(),
                smu.stages,
                smu.iterations_per_stage,
                smu.snapshot_every
            ),
            Self::Linear(c) => format!(
                "linear utility u_k = w . z_k + b_k (shared w, a bias per strategy), \
                 Plackett-Luce likelihood, L2 {} (Newton)",
                c.l2
            ),
        }
    }

    /// Whether this family's fit uses a validation part (SMU chooses its
    /// snapshots on it; the linear fit has nothing to choose).
    pub fn uses_validation(&self) -> bool {
        matches!(self, Self::Network { .. })
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`crate::ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Network { hidden, smu } => {
                if hidden.contains(&0) {
                    return Err(invalid("hidden", "a hidden width of 0"));
                }
                smu.validate()
            }
            Self::Linear(c) => c.validate(),
        }
    }

    /// Fits the family on `split` of `data`: the network trains on
    /// `split.train` and SMU chooses on `split.validation` (normaliser
    /// fitted on `split.train`, initial weights from `seed`); the linear
    /// utility fits on `split.train` and `split.validation` together.
    /// `split.test` is not looked at.
    ///
    /// # Errors
    /// [`crate::ModelError::InvalidConfig`], [`crate::ModelError::EmptySet`]
    /// and the trainers' errors.
    pub fn fit(&self, data: &RankingDataset, split: &Split, seed: u64) -> Result<FittedModel> {
        self.validate()?;
        match self {
            Self::Network { hidden, smu } => {
                let train = data.subset(&split.train)?;
                let initial =
                    PreferenceModel::new(data.strategies(), data.features(), hidden, seed)?
                        .with_normaliser(Some(Normaliser::fit(&train)?))?;
                let probe = Split {
                    test: Vec::new(),
                    ..split.clone()
                };
                let out = smu.seed(seed).fit(&initial, data, &probe)?;
                let model = if smu.train.loss.on_rank_scale() {
                    out.model
                } else {
                    out.model.rescaled_to_ranks(data, &split.train)?
                };
                Ok(FittedModel {
                    model,
                    linear: None,
                    history: Some(out.history),
                })
            }
            Self::Linear(c) => {
                let mut seen: Vec<usize> = split
                    .train
                    .iter()
                    .chain(&split.validation)
                    .copied()
                    .collect();
                seen.sort_unstable();
                let u = LinearUtility::fit(data, &seen, c)?;
                Ok(FittedModel {
                    model: u.to_model(data, &seen)?,
                    linear: Some(u),
                    history: None,
                })
            }
        }
    }

    /// Fits the family on the examples `indices` of `data`, the validation
    /// part SMU needs made of whole groups under `by` (`validation_share`
    /// of the groups, [`RankingDataset::split_groups`] with `seed`): the fit
    /// wherever a model must generalise to new commands.
    ///
    /// # Errors
    /// As [`ModelFamily::fit`] and [`RankingDataset::split_groups`].
    pub fn fit_grouped(
        &self,
        data: &RankingDataset,
        indices: &[usize],
        by: GroupBy,
        validation_share: f64,
        seed: u64,
    ) -> Result<FittedModel> {
        let split = if self.uses_validation() {
            let (train, validation) = data.split_groups(indices, by, validation_share, seed)?;
            Split {
                train,
                validation,
                test: Vec::new(),
            }
        } else {
            let mut train = indices.to_vec();
            train.sort_unstable();
            Split {
                train,
                ..Split::default()
            }
        };
        self.fit(data, &split, seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::LinearUtilityProblem;

    #[test]
    fn every_family_fits_and_ranks_on_the_rank_scale() {
        let data = LinearUtilityProblem::default()
            .examples(240)
            .noise(0.4)
            .generate(2)
            .unwrap();
        let split = data.split(crate::SplitFractions::default(), 2);
        let test = data.subset(&split.test).unwrap();
        let short = |loss| ModelFamily::Network {
            hidden: vec![6],
            smu: SmuConfig::default()
                .loss(loss)
                .stages(4)
                .iterations_per_stage(100),
        };
        for family in [
            short(Loss::SquaredError),
            short(Loss::PlackettLuce),
            short(Loss::Pairwise),
            ModelFamily::linear(0.01),
        ] {
            let fitted = family.fit(&data, &split, 3).unwrap();
            let m = fitted.model.evaluate(&test).unwrap();
            assert!(m.accuracy > 0.45, "{}: {}", family.name(), m.accuracy);
            // rank scale: the mean output of a command is near the mean rank 2
            let y = fitted.model.outputs_batch(&test).unwrap();
            let mean = (0..y.nrows())
                .flat_map(|i| (0..3).map(move |j| (i, j)))
                .map(|(i, j)| y[(i, j)])
                .sum::<f64>()
                / (3 * y.nrows()) as f64;
            assert!(
                (mean - 2.0).abs() < 0.3,
                "{}: mean output {mean}",
                family.name()
            );
            assert_eq!(fitted.linear.is_some(), !family.uses_validation());
        }
        assert_eq!(ModelFamily::paper().name(), "SMUWT-SE");
        assert!(ModelFamily::linear(-1.0).validate().is_err());
    }
}
