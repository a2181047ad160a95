//! Choosing a model family and its regularisation by validation over whole
//! commands (issue 34): [`select`].
//!
//! The examples given are cut into `k` folds of whole groups (by default
//! commands, [`GroupBy::Command`]; [`RankingDataset::group_folds`]). Every
//! candidate ([`ModelFamily`] with its settings) is fitted on `k - 1` folds
//! (SMU's own validation part made of whole commands of those folds,
//! [`ModelFamily::fit_grouped`]) and scored on the fold left out, pooled
//! over the `k` folds (each example scored once), by the
//! [`SelectConfig::criterion`]:
//!
//! - [`Criterion::Likelihood`] (the default): the held-out Plackett-Luce
//!   log-likelihood of the true orders, the candidate's outputs read as
//!   scores at the one inverse temperature that fits the fold left out
//!   best ([`crate::fit_inverse_temperature`]). The temperature only scales
//!   the scores (no predicted order changes) and every candidate gets the
//!   same one degree of freedom, so the criterion compares how well the
//!   candidates order the held-out examples, not how well their outputs'
//!   scale happens to be calibrated: a squared-error network (outputs on
//!   the rank scale) and a likelihood model are scored alike, and a network
//!   that fits its training commands closely is not judged by the
//!   overconfidence a training-fitted temperature would give it (with the
//!   temperature fitted on the training folds, the shipped 3-finger model's
//!   selection preferred a linear utility of accuracy 0.34 to a network of
//!   0.51). Unlike the exact-order accuracy it rewards the probability put
//!   on what the evaluators did, not just whether the single most likely
//!   order was right, so it separates candidates that the accuracy leaves
//!   tied or reorders by a few commands' luck (with 15 training commands
//!   per task, one command is worth 1/15 of a fold's accuracy);
//! - [`Criterion::Accuracy`]: the exact-order accuracy (eq. 1), the
//!   criterion of the study before.
//!
//! The highest score wins; a tie (to `1e-12`) goes to the candidate listed
//! first, so list the simpler candidates first. Nothing outside the
//! examples given is looked at: under an outer command hold-out, pass only
//! the outer training commands and the selection never sees the outer test
//! commands.
//!
//! Deterministic for a seed: the folds, every fit and so the choice.

use serde::{Deserialize, Serialize};

use crate::dataset::{GroupBy, RankingDataset};
use crate::error::{Result, invalid};
use crate::family::{FittedModel, ModelFamily};
use crate::metrics::{fit_inverse_temperature, tempered_log_likelihood};
use crate::train::Loss;

/// What [`select`] scores a candidate by on the folds left out (module
/// docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Criterion {
    /// Mean held-out Plackett-Luce log-likelihood per example, each fold's
    /// outputs at the inverse temperature that fits that fold best.
    #[default]
    Likelihood,
    /// Held-out exact-order accuracy.
    Accuracy,
}

impl Criterion {
    /// `"held-out log-likelihood"` or `"exact-order accuracy"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Likelihood => "held-out log-likelihood",
            Self::Accuracy => "exact-order accuracy",
        }
    }

    /// The criterion of files written before it existed: the accuracy.
    fn of_old_files() -> Self {
        Self::Accuracy
    }
}

/// Settings of [`select`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelectConfig {
    /// The candidates, simplest first (ties go to the earlier one).
    pub candidates: Vec<ModelFamily>,
    /// Inner folds (default 5).
    pub folds: usize,
    /// What a fold keeps whole (default [`GroupBy::Command`]).
    pub by: GroupBy,
    /// Share of the training groups SMU validates on in each fit (default
    /// 0.15 / 0.85, the paper's validation share of the non-test data).
    pub validation_share: f64,
    /// Seed of the folds and of every fit.
    pub seed: u64,
    /// What a candidate is scored by (default [`Criterion::Likelihood`];
    /// absent in files written before it: [`Criterion::Accuracy`], what
    /// they used).
    #[serde(default = "Criterion::of_old_files")]
    pub criterion: Criterion,
}

impl Default for SelectConfig {
    /// [`SelectConfig::default_candidates`], 5 folds of whole commands.
    fn default() -> Self {
        Self {
            candidates: Self::default_candidates(),
            folds: 5,
            by: GroupBy::Command,
            validation_share: 0.15 / 0.85,
            seed: 0,
            criterion: Criterion::default(),
        }
    }
}

impl SelectConfig {
    /// The linear Plackett-Luce utility at L2 1, 0.1, 0.01 and 0.001
    /// (strongest first), then the paper's network trained by SMUWT with
    /// the Plackett-Luce loss, with the pairwise logistic loss and with the
    /// paper's squared error (its early stopping is SMU's own, on whole
    /// commands).
    pub fn default_candidates() -> Vec<ModelFamily> {
        vec![
            ModelFamily::linear(1.0),
            ModelFamily::linear(0.1),
            ModelFamily::linear(0.01),
            ModelFamily::linear(0.001),
            ModelFamily::network(Loss::PlackettLuce),
            ModelFamily::network(Loss::Pairwise),
            ModelFamily::paper(),
        ]
    }

    /// Sets [`SelectConfig::candidates`].
    pub fn candidates(mut self, candidates: Vec<ModelFamily>) -> Self {
        self.candidates = candidates;
        self
    }

    /// Sets [`SelectConfig::folds`].
    pub fn folds(mut self, folds: usize) -> Self {
        self.folds = folds;
        self
    }

    /// Sets [`SelectConfig::criterion`].
    pub fn criterion(mut self, criterion: Criterion) -> Self {
        self.criterion = criterion;
        self
    }

    /// Sets [`SelectConfig::seed`].
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks every field and candidate.
    ///
    /// # Errors
    /// [`crate::ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.candidates.is_empty() {
            return Err(invalid("candidates", "at least one candidate is needed"));
        }
        if self.folds < 2 {
            return Err(invalid("folds", "at least 2 folds"));
        }
        let v = self.validation_share;
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            return Err(invalid("validation_share", format!("{v} is not in (0, 1)")));
        }
        self.candidates.iter().try_for_each(ModelFamily::validate)
    }
}

/// One candidate's inner-fold score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    /// The candidate.
    pub family: ModelFamily,
    /// Its name ([`ModelFamily::name`]).
    pub name: String,
    /// Exact-order accuracy on each fold left out.
    pub fold_accuracy: Vec<f64>,
    /// Correct predictions over all examples (each scored once).
    pub accuracy: f64,
    /// Held-out Plackett-Luce log-likelihood on each fold left out, per
    /// example ([`Criterion::Likelihood`]).
    #[serde(default)]
    pub fold_log_likelihood: Vec<f64>,
    /// Held-out log-likelihood per example over all examples (`-inf` for
    /// non-finite outputs).
    #[serde(default)]
    pub log_likelihood: f64,
}

impl CandidateScore {
    /// The score [`select`] compares under `criterion` (higher is better).
    pub fn score(&self, criterion: Criterion) -> f64 {
        match criterion {
            Criterion::Likelihood => self.log_likelihood,
            Criterion::Accuracy => self.accuracy,
        }
    }
}

/// The outcome of [`select`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Index of the chosen candidate in [`Selection::scores`].
    pub chosen: usize,
    /// Every candidate's score, in the order given.
    pub scores: Vec<CandidateScore>,
    /// The settings.
    pub config: SelectConfig,
}

impl Selection {
    /// The chosen family.
    pub fn family(&self) -> &ModelFamily {
        &self.scores[self.chosen].family
    }

    /// What was chosen and why, in one sentence.
    pub fn reason(&self) -> String {
        let best = &self.scores[self.chosen];
        let others: Vec<String> = self
            .scores
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != self.chosen)
            .map(|(_, s)| format!("{} {:.3}", s.name, s.score(self.config.criterion)))
            .collect();
        format!(
            "{} had the highest {} on {} inner folds of whole {} ({:.3}, accuracy {:.3}; {})",
            best.name,
            self.config.criterion.name(),
            self.config.folds,
            match self.config.by {
                GroupBy::Subject => "subjects",
                GroupBy::Command => "commands",
                GroupBy::Task => "tasks",
            },
            best.score(self.config.criterion),
            best.accuracy,
            others.join(", ")
        )
    }

    /// Fits the chosen family on the examples `indices` (all the selection
    /// saw), SMU validating on whole groups as in the inner folds.
    ///
    /// # Errors
    /// As [`ModelFamily::fit_grouped`].
    pub fn fit(&self, data: &RankingDataset, indices: &[usize]) -> Result<FittedModel> {
        self.family().fit_grouped(
            data,
            indices,
            self.config.by,
            self.config.validation_share,
            self.config.seed,
        )
    }
}

/// Chooses a family by `k`-fold validation over whole groups of the
/// examples `indices` of `data` (module docs).
///
/// # Errors
/// [`crate::ModelError::InvalidConfig`] for the settings or too few groups
/// for the folds, and the fits' errors.
pub fn select(data: &RankingDataset, indices: &[usize], cfg: &SelectConfig) -> Result<Selection> {
    cfg.validate()?;
    let folds = data.group_folds(indices, cfg.by, cfg.folds, cfg.seed)?;
    let total: usize = folds.iter().map(Vec::len).sum();
    let mut scores = Vec::with_capacity(cfg.candidates.len());
    for family in &cfg.candidates {
        let mut fold_accuracy = Vec::with_capacity(folds.len());
        let mut fold_log_likelihood = Vec::with_capacity(folds.len());
        let mut correct = 0.0;
        let mut log_likelihood = 0.0;
        for (f, test) in folds.iter().enumerate() {
            let train: Vec<usize> = folds
                .iter()
                .enumerate()
                .filter(|(g, _)| *g != f)
                .flat_map(|(_, v)| v.iter().copied())
                .collect();
            let seed = cfg.seed.wrapping_add(f as u64);
            let fitted = family.fit_grouped(data, &train, cfg.by, cfg.validation_share, seed)?;
            let test_set = data.subset(test)?;
            let acc = fitted.model.evaluate(&test_set)?.accuracy;
            correct += acc * test.len() as f64;
            fold_accuracy.push(acc);
            let ll = held_out_log_likelihood(&fitted, &test_set)?;
            log_likelihood += ll;
            fold_log_likelihood.push(ll / test.len().max(1) as f64);
        }
        scores.push(CandidateScore {
            name: family.name(),
            family: family.clone(),
            fold_accuracy,
            accuracy: correct / total.max(1) as f64,
            fold_log_likelihood,
            log_likelihood: if log_likelihood.is_finite() {
                log_likelihood / total.max(1) as f64
            } else {
                f64::NEG_INFINITY
            },
        });
    }
    let by = cfg.criterion;
    let mut chosen = 0;
    for (i, s) in scores.iter().enumerate() {
        if s.score(by) > scores[chosen].score(by) + 1e-12 {
            chosen = i;
        }
    }
    Ok(Selection {
        chosen,
        scores,
        config: cfg.clone(),
    })
}

/// The summed Plackett-Luce log-likelihood of `test`'s orders under
/// `fitted`'s outputs at the inverse temperature that fits `test` best
/// (`-inf` if an output is not finite; module docs).
fn held_out_log_likelihood(fitted: &FittedModel, test: &RankingDataset) -> Result<f64> {
    let k = test.strategies();
    let y = fitted.model.outputs_batch(test)?;
    let mut out = Vec::with_capacity(test.len() * k);
    let mut ranks = Vec::with_capacity(test.len() * k);
    for i in 0..test.len() {
        out.extend((0..k).map(|j| y[(i, j)]));
        ranks.extend_from_slice(test.rank(i).unwrap_or_default());
    }
    let beta = fit_inverse_temperature(&out, &ranks, k)?;
    let ll = tempered_log_likelihood(&out, &ranks, k, beta)?;
    Ok(if ll.is_finite() {
        ll
    } else {
        f64::NEG_INFINITY
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SmuConfig;
    use crate::dataset::GroupKey;
    use crate::synthetic::LinearUtilityProblem;

    /// A linear-utility problem whose examples come in commands: 24
    /// commands of 8 raters each, the features shared by a command's raters.
    fn commands(seed: u64) -> RankingDataset {
        let base = LinearUtilityProblem::default()
            .examples(24 * 8)
            .noise(0.6)
            .generate(seed)
            .unwrap();
        let mut d = RankingDataset::new(3, 5).unwrap();
        for i in 0..base.len() {
            let c = i / 8;
            let f = base.example_features(c * 8).unwrap();
            let r = base.rank(i).unwrap();
            d.push(f, r, GroupKey::new((i % 8) as u32, c as u32, 0))
                .unwrap();
        }
        d
    }

    /// As [`commands`], but each rater ranks the command's own features by
    /// the problem's utility plus normal noise of scale 1 (so the features
    /// say something about the ranks).
    fn informative(seed: u64) -> RankingDataset {
        use rand::{SeedableRng, rngs::StdRng};
        use rand_distr::{Distribution, Normal};
        let problem = LinearUtilityProblem::default();
        let base = problem.clone().examples(24).generate(seed).unwrap();
        let noise = Normal::new(0.0, 1.0).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut d = RankingDataset::new(3, 5).unwrap();
        for c in 0..24 {
            let f = base.example_features(c).unwrap();
            for j in 0..8 {
                let u: Vec<f64> = problem
                    .utilities(f)
                    .iter()
                    .map(|u| u + noise.sample(&mut rng))
                    .collect();
                let r = LinearUtilityProblem::rank_of(&u);
                d.push(f, &r, GroupKey::new(j, c as u32, 0)).unwrap();
            }
        }
        d
    }

    fn quick() -> SelectConfig {
        SelectConfig::default()
            .candidates(vec![
                ModelFamily::linear(1.0),
                ModelFamily::linear(0.01),
                ModelFamily::Network {
                    hidden: vec![4],
                    smu: SmuConfig::default().stages(3).iterations_per_stage(50),
                },
            ])
            .folds(4)
            .seed(9)
    }

    /// The same data and seed: the same folds, scores and choice, bit for
    /// bit; and the choice is the best score.
    #[test]
    fn selection_is_deterministic() {
        let d = commands(1);
        let idx: Vec<usize> = (0..d.len()).collect();
        let a = select(&d, &idx, &quick()).unwrap();
        let b = select(&d, &idx, &quick()).unwrap();
        assert_eq!(a, b);
        let by = a.config.criterion;
        let best = a
            .scores
            .iter()
            .map(|s| s.score(by))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(a.scores[a.chosen].score(by), best);
        assert_eq!(a.scores.len(), 3);
        assert!(a.scores.iter().all(|s| s.fold_accuracy.len() == 4));
        assert!(a.reason().contains(&a.scores[a.chosen].name));
        let fitted = a.fit(&d, &idx).unwrap();
        assert_eq!(fitted.model.strategies(), 3);
        // another seed deals other folds
        let c = select(&d, &idx, &quick().seed(10)).unwrap();
        assert_ne!(a.scores[0].fold_accuracy, c.scores[0].fold_accuracy);
    }

    /// The [`crate::OperatorAdapter`] works on top of whatever the selection
    /// chose (here the linear family, the only candidate): the population
    /// is fitted on one utility, the operator ranks by another (feature 0's
    /// weight flipped); after 30 of the operator's rankings the adapted
    /// model agrees with the operator on commands it never ranked clearly
    /// more often than the population model does.
    #[test]
    fn the_adapter_adapts_the_selected_model() {
        use crate::{AdaptConfig, OperatorAdapter};
        let d = commands(3);
        let idx: Vec<usize> = (0..d.len()).collect();
        let cfg = SelectConfig::default()
            .candidates(vec![ModelFamily::linear(0.01)])
            .folds(3)
            .seed(4);
        let population = select(&d, &idx, &cfg).unwrap().fit(&d, &idx).unwrap().model;
        let operator = LinearUtilityProblem::default().weights(vec![-1.0, -0.8, 0.6, -0.4, 0.3]);
        let fresh = LinearUtilityProblem::default()
            .examples(230)
            .generate(77)
            .unwrap();
        let rank_of = |i: usize| {
            LinearUtilityProblem::rank_of(&operator.utilities(fresh.example_features(i).unwrap()))
        };
        let mut adapter =
            OperatorAdapter::for_model(&population, 0, AdaptConfig::default()).unwrap();
        for i in 0..30 {
            adapter
                .observe(
                    &population,
                    fresh.example_features(i).unwrap(),
                    &[],
                    &rank_of(i),
                )
                .unwrap();
        }
        let (mut before, mut after) = (0, 0);
        for i in 30..fresh.len() {
            let f = fresh.example_features(i).unwrap();
            let want = rank_of(i);
            before += usize::from(population.rank(f).unwrap().ranks == want);
            after += usize::from(adapter.rank(&population, f, &[]).unwrap().ranks == want);
        }
        assert!(
            after >= before + 20,
            "population {before}, adapted {after} of 200"
        );
    }

    /// The selection only looks at the examples given: changing the ranks
    /// of examples outside them changes nothing.
    #[test]
    fn selection_never_sees_other_examples() {
        let d = commands(2);
        let inside: Vec<usize> = (0..d.len()).filter(|i| i / 8 < 16).collect();
        let mut other = RankingDataset::new(3, 5).unwrap();
        for i in 0..d.len() {
            let r = if i / 8 < 16 {
                d.rank(i).unwrap().to_vec()
            } else {
                vec![3, 2, 1]
            };
            other
                .push(d.example_features(i).unwrap(), &r, d.group(i).unwrap())
                .unwrap();
        }
        let cfg = quick();
        assert_eq!(
            select(&d, &inside, &cfg).unwrap(),
            select(&other, &inside, &cfg).unwrap()
        );
        assert!(select(&d, &inside, &cfg.clone().folds(17)).is_err());
        assert!(select(&d, &inside, &cfg.candidates(Vec::new())).is_err());
    }

    /// The likelihood criterion: every candidate's held-out log-likelihood
    /// per example is the size-weighted mean of its folds' and lies between
    /// 0 and much below chance; a utility fitted with a sensible penalty is
    /// more likely than one whose weights are penalised to nothing (only
    /// the strategy biases left), and is chosen though listed second and
    /// though the two may tie on accuracy; the accuracy criterion picks
    /// the best accuracy.
    #[test]
    fn the_likelihood_criterion_scores_probabilities() {
        let d = informative(5);
        let idx: Vec<usize> = (0..d.len()).collect();
        let cfg = SelectConfig::default()
            .candidates(vec![ModelFamily::linear(1e4), ModelFamily::linear(0.01)])
            .folds(4)
            .seed(2);
        assert_eq!(cfg.criterion, Criterion::Likelihood);
        let s = select(&d, &idx, &cfg).unwrap();
        let folds = d.group_folds(&idx, GroupBy::Command, 4, 2).unwrap();
        for c in &s.scores {
            let pooled: f64 = c
                .fold_log_likelihood
                .iter()
                .zip(&folds)
                .map(|(l, f)| l * f.len() as f64)
                .sum::<f64>()
                / d.len() as f64;
            approx::assert_abs_diff_eq!(pooled, c.log_likelihood, epsilon = 1e-12);
            assert!(c.log_likelihood < 0.0 && c.log_likelihood > 3.0 * (1.0f64 / 6.0).ln());
        }
        assert!(
            s.scores[1].log_likelihood > s.scores[0].log_likelihood + 0.05,
            "{:?}",
            s.scores
        );
        assert_eq!(s.chosen, 1);
        assert!(s.reason().contains("log-likelihood"));
        let a = select(&d, &idx, &cfg.clone().criterion(Criterion::Accuracy)).unwrap();
        let best = a.scores.iter().map(|c| c.accuracy).fold(0.0, f64::max);
        assert_eq!(a.scores[a.chosen].accuracy, best);
        // the folds and fits are the criterion's only difference
        assert_eq!(a.scores[0].fold_accuracy, s.scores[0].fold_accuracy);
    }

    /// A selection file written before the criterion existed loads with
    /// the accuracy, the criterion it was chosen by.
    #[test]
    fn old_selection_files_keep_the_accuracy_criterion() {
        let mut v = serde_json::to_value(SelectConfig::default()).unwrap();
        v.as_object_mut().unwrap().remove("criterion");
        let old: SelectConfig = serde_json::from_value(v).unwrap();
        assert_eq!(old.criterion, Criterion::Accuracy);
    }
}
