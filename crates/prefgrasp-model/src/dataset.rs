//! Ranking datasets, group keys and seeded splits.
//!
//! One example is one operator command: the `K x M` preference features of
//! the `K` strategies' proposals (Sec. III, `C_n -> [O_1 .. O_M]`) and the
//! operator's rank of those strategies. Features are flattened
//! strategy-major: value `m` of strategy `k` sits at index `k * M + m`.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result, invalid};

/// Who ranked, which command, which task: the keys a split can group by.
///
/// Plain ids; the study crate maps its subjects, commands and tasks onto them.
/// A command id is only meaningful within its task, so grouping by command
/// groups by the pair `(task, command)`.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct GroupKey {
    /// The evaluator (human subject) who gave the rank.
    pub subject: u32,
    /// The operator command (within its task).
    pub command: u32,
    /// The principal task (e.g. Use, Move, Hand Over).
    pub task: u32,
}

impl GroupKey {
    /// A key from its three ids.
    pub fn new(subject: u32, command: u32, task: u32) -> Self {
        Self {
            subject,
            command,
            task,
        }
    }
}

/// One example, owned: used to build datasets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Example {
    /// The `K x M` features, flattened strategy-major (`k * M + m`).
    pub features: Vec<f64>,
    /// The true rank of each strategy: `rank[k]` is strategy `k`'s place,
    /// 1 = most preferred. A permutation of `1..=K`.
    pub rank: Vec<u32>,
    /// Group keys for splitting.
    pub group: GroupKey,
}

/// Checks that `rank` is a permutation of `1..=k`.
pub(crate) fn is_permutation(rank: &[u32], k: usize) -> bool {
    if rank.len() != k {
        return false;
    }
    let mut seen = vec![false; k];
    for &r in rank {
        let r = r as usize;
        if r == 0 || r > k || seen[r - 1] {
            return false;
        }
        seen[r - 1] = true;
    }
    true
}

/// A validated set of ranking examples with a fixed `K` (strategies) and
/// `M` (features per strategy).
///
/// Invariants (checked by every constructor): every feature is finite,
/// every feature vector has `K * M` values, every rank is a permutation of
/// `1..=K`.
#[derive(Clone, Debug, PartialEq)]
pub struct RankingDataset {
    strategies: usize,
    features: usize,
    x: Vec<f64>,
    ranks: Vec<u32>,
    groups: Vec<GroupKey>,
}

impl RankingDataset {
    /// An empty dataset for `strategies` (`K >= 2`) strategies of `features`
    /// (`M >= 1`) features each.
    ///
    /// # Errors
    /// [`ModelError::BadShape`] if `K < 2` or `M < 1`.
    pub fn new(strategies: usize, features: usize) -> Result<Self> {
        if strategies < 2 || features < 1 {
            return Err(ModelError::BadShape {
                strategies,
                features,
            });
        }
        Ok(Self {
            strategies,
            features,
            x: Vec::new(),
            ranks: Vec::new(),
            groups: Vec::new(),
        })
    }

    /// Builds a dataset from examples; errors name the example's position.
    ///
    /// # Errors
    /// As [`RankingDataset::new`] and [`RankingDataset::push`].
    pub fn from_examples<I>(strategies: usize, features: usize, examples: I) -> Result<Self>
    where
        I: IntoIterator<Item = Example>,
    {
        let mut data = Self::new(strategies, features)?;
        for e in examples {
            data.push(&e.features, &e.rank, e.group)?;
        }
        Ok(data)
    }

    /// Appends one example after validating it.
    ///
    /// # Errors
    /// [`ModelError::FeatureCount`], [`ModelError::NonFiniteFeature`],
    /// [`ModelError::RankLength`] or [`ModelError::NotAPermutation`], naming
    /// the index the example would have had. The dataset is unchanged on error.
    pub fn push(&mut self, features: &[f64], rank: &[u32], group: GroupKey) -> Result<()> {
        let example = self.len();
        let expected = self.input_len();
        if features.len() != expected {
            return Err(ModelError::FeatureCount {
                example,
                expected,
                found: features.len(),
            });
        }
        if let Some((index, &value)) = features.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::NonFiniteFeature {
                example,
                index,
                value,
            });
        }
        if rank.len() != self.strategies {
            return Err(ModelError::RankLength {
                example,
                expected: self.strategies,
                found: rank.len(),
            });
        }
        if !is_permutation(rank, self.strategies) {
            return Err(ModelError::NotAPermutation {
                example,
                rank: rank.to_vec(),
                strategies: self.strategies,
            });
        }
        self.x.extend_from_slice(features);
        self.ranks.extend_from_slice(rank);
        self.groups.push(group);
        Ok(())
    }

    /// Number of examples.
    pub fn len(&self) -> usize {
        self.groups.len()
    }

    /// Whether there are no examples.
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }

    /// `K`, the number of strategies ranked per example.
    pub fn strategies(&self) -> usize {
        self.strategies
    }

    /// `M`, the number of features per strategy.
    pub fn features(&self) -> usize {
        self.features
    }

    /// `K * M`, the length of one flattened feature vector.
    pub fn input_len(&self) -> usize {
        self.strategies * self.features
    }

    /// The flattened features of example `i`, or `None` if out of range.
    pub fn example_features(&self, i: usize) -> Option<&[f64]> {
        let d = self.input_len();
        self.x.get(i * d..(i + 1) * d)
    }

    /// The true rank of example `i`, or `None` if out of range.
    pub fn rank(&self, i: usize) -> Option<&[u32]> {
        let k = self.strategies;
        self.ranks.get(i * k..(i + 1) * k)
    }

    /// The group keys of example `i`, or `None` if out of range.
    pub fn group(&self, i: usize) -> Option<GroupKey> {
        self.groups.get(i).copied()
    }

    /// All features, row-major `len x (K * M)`.
    pub fn feature_rows(&self) -> &[f64] {
        &self.x
    }

    /// All ranks, row-major `len x K`.
    pub fn rank_rows(&self) -> &[u32] {
        &self.ranks
    }

    /// All group keys, one per example.
    pub fn groups(&self) -> &[GroupKey] {
        &self.groups
    }

    /// Iterates over the examples as owned [`Example`]s.
    pub fn examples(&self) -> impl Iterator<Item = Example> + '_ {
        (0..self.len()).map(move |i| Example {
            features: self.x[i * self.input_len()..(i + 1) * self.input_len()].to_vec(),
            rank: self.ranks[i * self.strategies..(i + 1) * self.strategies].to_vec(),
            group: self.groups[i],
        })
    }

    /// The examples at `indices`, in that order (repeats allowed).
    ///
    /// # Errors
    /// [`ModelError::IndexOutOfRange`].
    pub fn subset(&self, indices: &[usize]) -> Result<Self> {
        let mut out = Self::new(self.strategies, self.features)?;
        let (d, k) = (self.input_len(), self.strategies);
        for &i in indices {
            if i >= self.len() {
                return Err(ModelError::IndexOutOfRange {
                    index: i,
                    len: self.len(),
                });
            }
            out.x.extend_from_slice(&self.x[i * d..(i + 1) * d]);
            out.ranks.extend_from_slice(&self.ranks[i * k..(i + 1) * k]);
            out.groups.push(self.groups[i]);
        }
        Ok(out)
    }

    /// Indices of the examples whose group key satisfies `keep`
    /// (e.g. one task: `|g| g.task == 2`).
    pub fn indices_where(&self, mut keep: impl FnMut(&GroupKey) -> bool) -> Vec<usize> {
        (0..self.len()).filter(|&i| keep(&self.groups[i])).collect()
    }

    /// Appends all examples of `other` (same `K` and `M`).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] if `K` or `M` differ.
    pub fn extend_from(&mut self, other: &Self) -> Result<()> {
        if other.strategies != self.strategies {
            return Err(ModelError::ShapeMismatch {
                what: "strategies per example",
                expected: self.strategies,
                found: other.strategies,
            });
        }
        if other.features != self.features {
            return Err(ModelError::ShapeMismatch {
                what: "features per strategy",
                expected: self.features,
                found: other.features,
            });
        }
        self.x.extend_from_slice(&other.x);
        self.ranks.extend_from_slice(&other.ranks);
        self.groups.extend_from_slice(&other.groups);
        Ok(())
    }

    /// A seeded random split of the examples by `fractions`.
    ///
    /// Sizes: `train = round(n * f_train)`, `validation = round(n *
    /// f_validation)` (capped by what is left), `test` = the rest. Each
    /// part's indices are sorted.
    pub fn split(&self, fractions: SplitFractions, seed: u64) -> Split {
        let mut rng = StdRng::seed_from_u64(seed);
        self.split_with(fractions, &mut rng)
    }

    pub(crate) fn split_with(&self, fractions: SplitFractions, rng: &mut StdRng) -> Split {
        let n = self.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(rng);
        let (n_train, n_val) = fractions.counts(n);
        let mut split = Split {
            train: order[..n_train].to_vec(),
            validation: order[n_train..n_train + n_val].to_vec(),
            test: order[n_train + n_val..].to_vec(),
        };
        split.sort();
        split
    }

    /// A seeded split that keeps every group (all examples of one subject,
    /// one command or one task, per `by`) on one side.
    ///
    /// Groups are shuffled and dealt in turn to the training part until it
    /// holds at least `round(n * f_train)` examples, then to validation until
    /// it holds `round(n * f_validation)`, the rest to test; so the sizes
    /// follow the fractions as closely as whole groups allow.
    pub fn split_by_group(&self, by: GroupBy, fractions: SplitFractions, seed: u64) -> Split {
        let mut members: BTreeMap<(u32, u32), Vec<usize>> = BTreeMap::new();
        for (i, g) in self.groups.iter().enumerate() {
            members.entry(by.key(g)).or_default().push(i);
        }
        let mut groups: Vec<Vec<usize>> = members.into_values().collect();
        let mut rng = StdRng::seed_from_u64(seed);
        groups.shuffle(&mut rng);
        let (t_train, t_val) = fractions.counts(self.len());
        let mut split = Split::default();
        for g in groups {
            if split.train.len() < t_train {
                split.train.extend(g);
            } else if split.validation.len() < t_val {
                split.validation.extend(g);
            } else {
                split.test.extend(g);
            }
        }
        split.sort();
        split
    }
    /// The distinct groups (under `by`) of the examples `indices`, each with
    /// its members in index order; groups in key order.
    fn groups_of(&self, indices: &[usize], by: GroupBy) -> Vec<Vec<usize>> {
        let mut members: BTreeMap<(u32, u32), Vec<usize>> = BTreeMap::new();
        for &i in indices {
            if let Some(g) = self.groups.get(i) {
                members.entry(by.key(g)).or_default().push(i);
            }
        }
        members.into_values().collect()
    }

    /// `k` seeded folds of the examples `indices` that keep every group
    /// (under `by`) in one fold: the groups are shuffled with `seed` and
    /// dealt in turn, so fold sizes differ by at most one group. Each fold's
    /// indices are sorted. The inner folds of [`crate::select()`].
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] (`folds`) if `k < 2` or the examples
    /// have fewer than `k` groups; [`ModelError::IndexOutOfRange`].
    pub fn group_folds(
        &self,
        indices: &[usize],
        by: GroupBy,
        k: usize,
        seed: u64,
    ) -> Result<Vec<Vec<usize>>> {
        self.check_indices(indices)?;
        let mut groups = self.groups_of(indices, by);
        if k < 2 || groups.len() < k {
            return Err(invalid(
                "folds",
                format!(
                    "{k} folds need k >= 2 and at least k groups (the examples have {})",
                    groups.len()
                ),
            ));
        }
        groups.shuffle(&mut StdRng::seed_from_u64(seed));
        let mut folds = vec![Vec::new(); k];
        for (j, g) in groups.into_iter().enumerate() {
            folds[j % k].extend(g);
        }
        folds.iter_mut().for_each(|f| f.sort_unstable());
        Ok(folds)
    }

    /// Divides the examples `indices` into a training and a validation part
    /// of whole groups (under `by`): `round(share * groups)` seeded groups
    /// (at least 1, and at least 1 left to train on) are the validation
    /// part. Returns `(train, validation)`, each sorted. SMU's validation
    /// split wherever generalisation to new commands is measured
    /// ([`crate::ModelFamily::fit_grouped`]).
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] (`validation_share`) for a share
    /// outside `(0, 1)` or fewer than 2 groups;
    /// [`ModelError::IndexOutOfRange`].
    pub fn split_groups(
        &self,
        indices: &[usize],
        by: GroupBy,
        share: f64,
        seed: u64,
    ) -> Result<(Vec<usize>, Vec<usize>)> {
        self.check_indices(indices)?;
        if !(share.is_finite() && share > 0.0 && share < 1.0) {
            return Err(invalid(
                "validation_share",
                format!("{share} is not in (0, 1)"),
            ));
        }
        let mut groups = self.groups_of(indices, by);
        let n = groups.len();
        if n < 2 {
            return Err(invalid(
                "validation_share",
                format!("a group split needs at least 2 groups, the examples have {n}"),
            ));
        }
        groups.shuffle(&mut StdRng::seed_from_u64(seed));
        let held = ((share * n as f64).round() as usize).clamp(1, n - 1);
        let mut validation: Vec<usize> = groups[..held].concat();
        let mut train: Vec<usize> = groups[held..].concat();
        train.sort_unstable();
        validation.sort_unstable();
        Ok((train, validation))
    }

    fn check_indices(&self, indices: &[usize]) -> Result<()> {
        match indices.iter().find(|&&i| i >= self.len()) {
            Some(&index) => Err(ModelError::IndexOutOfRange {
                index,
                len: self.len(),
            }),
            None => Ok(()),
        }
    }
}

/// What a group split keeps together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum GroupBy {
    /// Hold out whole subjects (evaluators).
    Subject,
    /// Hold out whole commands (the pair task, command).
    Command,
    /// Hold out whole tasks.
    Task,
}

impl GroupBy {
    fn key(self, g: &GroupKey) -> (u32, u32) {
        match self {
            GroupBy::Subject => (g.subject, 0),
            GroupBy::Command => (g.task, g.command),
            GroupBy::Task => (g.task, 0),
        }
    }

    /// The group a key belongs to under this grouping (as a comparable pair).
    pub fn group_of(self, g: &GroupKey) -> (u32, u32) {
        self.key(g)
    }
}

/// Fractions of a train / validation / test split.
///
/// `Default` is the paper's 70 / 15 / 15 (Sec. VI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplitFractions {
    /// Share of examples to train on.
    pub train: f64,
    /// Share to choose snapshots / check for drops on.
    pub validation: f64,
    /// Share to report on.
    pub test: f64,
}

impl Default for SplitFractions {
    fn default() -> Self {
        Self {
            train: 0.70,
            validation: 0.15,
            test: 0.15,
        }
    }
}

impl SplitFractions {
    /// Validated fractions: each finite and in `[0, 1]`, summing to 1
    /// (within `1e-9`), with a positive training share.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn new(train: f64, validation: f64, test: f64) -> Result<Self> {
        let f = Self {
            train,
            validation,
            test,
        };
        f.validate()?;
        Ok(f)
    }

    /// Checks the invariants of [`SplitFractions::new`].
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("fractions.train", self.train),
            ("fractions.validation", self.validation),
            ("fractions.test", self.test),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(invalid(field, format!("{v} is not in [0, 1]")));
            }
        }
        if self.train <= 0.0 {
            return Err(invalid("fractions.train", "must be positive"));
        }
        let sum = self.train + self.validation + self.test;
        if (sum - 1.0).abs() > 1e-9 {
            return Err(invalid("fractions", format!("sum to {sum}, not 1")));
        }
        Ok(())
    }

    /// `(train, validation)` counts for `n` examples; test gets the rest.
    pub fn counts(&self, n: usize) -> (usize, usize) {
        let n_train = ((n as f64) * self.train).round().clamp(0.0, n as f64) as usize;
        let n_val = ((n as f64) * self.validation)
            .round()
            .clamp(0.0, (n - n_train) as f64) as usize;
        (n_train, n_val)
    }
}

/// Indices of a train / validation / test split of one dataset.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    /// Examples to train on.
    pub train: Vec<usize>,
    /// Examples for choosing between snapshots and for the validation step.
    pub validation: Vec<usize>,
    /// Held-out examples to report on.
    pub test: Vec<usize>,
}

impl Split {
    fn sort(&mut self) {
        self.train.sort_unstable();
        self.validation.sort_unstable();
        self.test.sort_unstable();
    }

    /// Total number of indices.
    pub fn len(&self) -> usize {
        self.train.len() + self.validation.len() + self.test.len()
    }

    /// Whether all three parts are empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize) -> RankingDataset {
        let mut d = RankingDataset::new(3, 2).unwrap();
        for i in 0..n {
            let f = [i as f64, 0.0, 1.0, 2.0, 3.0, 4.0];
            d.push(
                &f,
                &[1, 2, 3],
                GroupKey::new((i % 20) as u32, (i / 20 % 18) as u32, (i % 3) as u32),
            )
            .unwrap();
        }
        d
    }

    #[test]
    fn constructors_name_the_example_and_reason() {
        let mut d = data(4);
        let err = d
            .push(&[0.0; 5], &[1, 2, 3], GroupKey::default())
            .unwrap_err();
        assert!(matches!(
            err,
            ModelError::FeatureCount {
                example: 4,
                expected: 6,
                found: 5
            }
        ));
        let err = d
            .push(
                &[0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0],
                &[1, 2, 3],
                GroupKey::default(),
            )
            .unwrap_err();
        assert!(matches!(
            err,
            ModelError::NonFiniteFeature {
                example: 4,
                index: 2,
                ..
            }
        ));
        let err = d
            .push(&[0.0; 6], &[1, 1, 3], GroupKey::default())
            .unwrap_err();
        assert!(matches!(
            err,
            ModelError::NotAPermutation { example: 4, .. }
        ));
        assert!(err.to_string().contains("example 4"));
        let err = d
            .push(&[0.0; 6], &[0, 1, 2], GroupKey::default())
            .unwrap_err();
        assert!(matches!(err, ModelError::NotAPermutation { .. }));
        let err = d.push(&[0.0; 6], &[1, 2], GroupKey::default()).unwrap_err();
        assert!(matches!(
            err,
            ModelError::RankLength {
                expected: 3,
                found: 2,
                ..
            }
        ));
        assert_eq!(d.len(), 4, "failed pushes leave the dataset unchanged");
        assert!(matches!(
            RankingDataset::new(1, 5),
            Err(ModelError::BadShape { .. })
        ));
        let ex = vec![
            Example {
                features: vec![0.0; 6],
                rank: vec![2, 1, 3],
                group: GroupKey::default(),
            },
            Example {
                features: vec![f64::INFINITY; 6],
                rank: vec![2, 1, 3],
                group: GroupKey::default(),
            },
        ];
        assert!(matches!(
            RankingDataset::from_examples(3, 2, ex),
            Err(ModelError::NonFiniteFeature {
                example: 1,
                index: 0,
                ..
            })
        ));
    }

    #[test]
    fn split_sizes_follow_the_fractions() {
        let d = data(756);
        let s = d.split(SplitFractions::default(), 7);
        assert_eq!(
            (s.train.len(), s.validation.len(), s.test.len()),
            (529, 113, 114)
        );
        let mut all: Vec<usize> = s
            .train
            .iter()
            .chain(&s.validation)
            .chain(&s.test)
            .copied()
            .collect();
        all.sort_unstable();
        assert_eq!(all, (0..756).collect::<Vec<_>>());
        assert_eq!(s, d.split(SplitFractions::default(), 7), "seeded");
        assert_ne!(s, d.split(SplitFractions::default(), 8));
        let s = d.split(SplitFractions::new(0.5, 0.5, 0.0).unwrap(), 1);
        assert_eq!(
            (s.train.len(), s.validation.len(), s.test.len()),
            (378, 378, 0)
        );
        let s = data(10).split(SplitFractions::default(), 3);
        assert_eq!((s.train.len(), s.validation.len(), s.test.len()), (7, 2, 1));
        assert!(SplitFractions::new(0.7, 0.2, 0.2).is_err());
        assert!(SplitFractions::new(0.0, 0.5, 0.5).is_err());
        assert!(SplitFractions::new(f64::NAN, 0.5, 0.5).is_err());
    }

    #[test]
    fn group_split_leaves_no_group_on_both_sides() {
        let d = data(756);
        for by in [GroupBy::Subject, GroupBy::Command, GroupBy::Task] {
            for seed in 0..5 {
                let s = d.split_by_group(by, SplitFractions::default(), seed);
                assert_eq!(s.len(), 756);
                let side = |idx: &[usize]| -> std::collections::BTreeSet<(u32, u32)> {
                    idx.iter().map(|&i| by.group_of(&d.groups()[i])).collect()
                };
                let (a, b, c) = (side(&s.train), side(&s.validation), side(&s.test));
                assert!(
                    a.is_disjoint(&b) && a.is_disjoint(&c) && b.is_disjoint(&c),
                    "{by:?}"
                );
                assert!(!s.train.is_empty());
                if by == GroupBy::Subject {
                    // 20 subjects of 37-38 examples: training takes whole
                    // subjects until it holds >= round(0.7 * 756) = 529.
                    assert!(
                        (529..529 + 38).contains(&s.train.len()),
                        "{}",
                        s.train.len()
                    );
                    assert!((113..113 + 38).contains(&s.validation.len()));
                    assert_eq!(a.len() + b.len() + c.len(), 20);
                }
            }
        }
    }

    #[test]
    fn subset_and_accessors() {
        let d = data(5);
        let s = d.subset(&[4, 1]).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.example_features(0).unwrap()[0], 4.0);
        assert_eq!(s.group(1), d.group(1));
        assert!(d.subset(&[5]).is_err());
        assert!(d.example_features(5).is_none());
        assert_eq!(d.indices_where(|g| g.task == 1), vec![1, 4]);
    }
}
