//! The ceiling: the accuracy of the best possible predictor, and how much
//! the evaluators disagree.
//!
//! A preference model sees only the features of a command's proposals, so
//! it must give every evaluator of a command the same order. On any set of
//! trials, the best it can do is to predict, for every distinct feature
//! input, the order most of those trials have — the *majority order*. Its
//! exact-order accuracy is the ceiling: no model can score above it on the
//! same trials, and `1 - ceiling` is the share of trials that disagree with
//! their command's majority.

use std::collections::BTreeMap;

use prefgrasp_model::RankingDataset;
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};
use crate::simulate::{Simulation, SimulationLayer, ranks_of, standardise};
use crate::trial::{TrialRecord, TrialSet};

/// The majority order of one group of trials.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Majority {
    /// The most frequent rank (ties: the lexicographically smallest).
    pub rank: Vec<u32>,
    /// How many trials have it.
    pub count: usize,
    /// How many trials the group has.
    pub total: usize,
}

fn majority_of<'a>(ranks: impl IntoIterator<Item = &'a [u32]>) -> Majority {
    let mut counts: BTreeMap<&[u32], usize> = BTreeMap::new();
    let mut total = 0;
    for r in ranks {
        *counts.entry(r).or_default() += 1;
        total += 1;
    }
    let (rank, count) = first_maximum(counts).map_or((Vec::new(), 0), |(r, c)| (r.to_vec(), c));
    Majority { rank, count, total }
}

/// The entry with the largest value of a map of orders, the first in the
/// map's (lexicographic) order among equals; `None` for an empty map.
fn first_maximum<K: Ord, V: PartialOrd + Copy>(map: BTreeMap<K, V>) -> Option<(K, V)> {
    let mut best: Option<(K, V)> = None;
    for (r, v) in map {
        if best.as_ref().is_none_or(|b| v > b.1) {
            best = Some((r, v));
        }
    }
    best
}

/// The group of a trial: (hand, task, command).
pub type CommandKey = (String, String, u32);

/// Agreement figures of a set of trials.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    /// Trials.
    pub trials: usize,
    /// Commands (distinct hand, task, command).
    pub commands: usize,
    /// The ceiling: share of trials with their command's majority order.
    pub ceiling: f64,
    /// `1 - ceiling`: share of trials that disagree with their command's
    /// majority order.
    pub disagreement: f64,
    /// Share of pairs of evaluators ranking the same command differently.
    pub pairwise_disagreement: f64,
}

impl TrialSet {
    /// The majority order of every command (hand, task, command) among the
    /// trials `keep` accepts.
    pub fn majority_orders(
        &self,
        mut keep: impl FnMut(&TrialRecord) -> bool,
    ) -> BTreeMap<CommandKey, Majority> {
        let mut groups: BTreeMap<CommandKey, Vec<&[u32]>> = BTreeMap::new();
        for t in self.trials.iter().filter(|t| keep(t)) {
            groups
                .entry((t.hand.clone(), t.task.clone(), t.command))
                .or_default()
                .push(&t.rank);
        }
        groups
            .into_iter()
            .map(|(k, v)| (k, majority_of(v)))
            .collect()
    }

    /// The ceiling and disagreement of the trials `keep` accepts, grouped
    /// by command (the paper's "majority order per command").
    pub fn agreement(&self, keep: impl FnMut(&TrialRecord) -> bool) -> Agreement {
        let orders = self.majority_orders(keep);
        let trials: usize = orders.values().map(|m| m.total).sum();
        let agree: usize = orders.values().map(|m| m.count).sum();
        // Pairs: for each command, pairs of trials with different ranks.
        let mut pairs = 0usize;
        let mut differing = 0usize;
        let mut by_command: BTreeMap<CommandKey, Vec<&[u32]>> = BTreeMap::new();
        for t in &self.trials {
            let key = (t.hand.clone(), t.task.clone(), t.command);
            if orders.contains_key(&key) {
                by_command.entry(key).or_default().push(&t.rank);
            }
        }
        for ranks in by_command.values() {
            for i in 0..ranks.len() {
                for j in i + 1..ranks.len() {
                    pairs += 1;
                    differing += usize::from(ranks[i] != ranks[j]);
                }
            }
        }
        let ceiling = if trials == 0 {
            0.0
        } else {
            agree as f64 / trials as f64
        };
        Agreement {
            trials,
            commands: orders.len(),
            ceiling,
            disagreement: if trials == 0 { 0.0 } else { 1.0 - ceiling },
            pairwise_disagreement: if pairs == 0 {
                0.0
            } else {
                differing as f64 / pairs as f64
            },
        }
    }
}

/// The ceiling on the examples `indices` of `data`: the exact-order
/// accuracy of predicting, for every distinct feature input among them,
/// its majority rank. Because a model's prediction depends on the features
/// only, **no model scores above this on the same examples**, which makes
/// it a sound bound for a held-out test set (unlike a ceiling computed on
/// other trials). 0 for no examples.
pub fn ceiling_on(data: &RankingDataset, indices: &[usize]) -> f64 {
    let mut groups: BTreeMap<Vec<u64>, Vec<&[u32]>> = BTreeMap::new();
    for &i in indices {
        if let (Some(f), Some(r)) = (data.example_features(i), data.rank(i)) {
            groups
                .entry(f.iter().map(|v| v.to_bits()).collect())
                .or_default()
                .push(r);
        }
    }
    let n: usize = groups.values().map(Vec::len).sum();
    if n == 0 {
        return 0.0;
    }
    let agree: usize = groups.into_values().map(|v| majority_of(v).count).sum();
    agree as f64 / n as f64
}

/// The Bayes-optimal order of one command on one hand (see
/// [`bayes_orders`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BayesOrder {
    /// The hand.
    pub hand: String,
    /// The task.
    pub task: String,
    /// The command's index within its task.
    pub command: u32,
    /// The most probable rank of the command's proposals over the
    /// simulation's evaluators and their noise.
    pub rank: Vec<u32>,
    /// Its probability: the expected share of the command's trials that
    /// rank the proposals so, i.e. the expected exact-order accuracy of
    /// the Bayes-optimal predictor on them.
    pub probability: f64,
}

/// The **Bayes rate** of a simulated study: for every (hand, command), the
/// order a predictor that knows the simulated evaluators (their weights,
/// attitudes and habits, the layer's mechanics) but not the per-trial
/// noise should predict, and how probable it is.
///
/// A trial of a command is one evaluator's ranking of it, so the
/// probability of an order is the mean over the evaluators of its
/// probability under their noise (Monte Carlo, `samples` draws per
/// evaluator and command from `seed`; a random share `r` of the layer mixes
/// in `r / K!`). The most probable order maximises the expected accuracy of
/// any predictor of that command's trials, so the mean probability over a
/// task's commands bounds the *expected* exact-order accuracy of every
/// preference model, which sees the features only, whether the command was
/// trained on or held out. The majority-order ceiling ([`ceiling_on`]) is
/// computed on the test trials themselves and is above this bound by the
/// noise it fits (prefer it only where the evaluators are unknown: real
/// trials).
///
/// # Errors
/// [`crate::StudyError::InvalidConfig`] for `samples == 0`, an invalid
/// layer, or a simulation whose config does not fit its scenario.
pub fn bayes_orders(
    sim: &Simulation,
    layer: &SimulationLayer,
    samples: usize,
    seed: u64,
) -> Result<Vec<BayesOrder>> {
    if samples == 0 {
        return Err(invalid("samples", "must be at least 1"));
    }
    layer.validate()?;
    let cfg = &sim.config;
    let scenario = &sim.scenario;
    cfg.validate_for(&scenario.tasks)?;
    let two_finger = cfg.two_finger_population(&sim.evaluators, layer)?;
    let z = standardise(scenario);
    let eps = cfg.noise_model.unit()?;
    let mut rng = StdRng::seed_from_u64(seed);
    // each evaluator's share of a command's trials, over its noise draws
    let weight = (1.0 - layer.random_share) / (sim.evaluators.len() * samples) as f64;
    let mut out = Vec::with_capacity(scenario.proposals.len());
    for (hp, zk) in scenario.proposals.iter().zip(&z) {
        let c = &scenario.commands[hp.command];
        let k = zk.len();
        let orders = (1..=k).product::<usize>() as f64;
        let mut probability: BTreeMap<Vec<u32>, f64> = BTreeMap::new();
        let mut u = vec![0.0; k];
        for e in 0..sim.evaluators.len() {
            let (mean, noise) =
                cfg.noiseless_utility(&sim.evaluators, two_finger.as_deref(), layer, e, hp, c, zk);
            for _ in 0..samples {
                for (uk, mk) in u.iter_mut().zip(&mean) {
                    *uk = mk + noise * eps.sample(&mut rng);
                }
                *probability.entry(ranks_of(&u)).or_default() += weight;
            }
        }
        let (rank, p) = first_maximum(probability).unwrap_or((Vec::new(), 0.0));
        out.push(BayesOrder {
            hand: hp.hand.clone(),
            task: scenario.tasks[c.task].clone(),
            command: c.index,
            rank,
            probability: p + layer.random_share / orders,
        });
    }
    Ok(out)
}

/// The Bayes rate of one hand's task: the mean of [`BayesOrder::probability`]
/// over the task's commands (each has the same number of trials), or `None`
/// if `orders` has none of them.
pub fn bayes_rate(orders: &[BayesOrder], hand: &str, task: &str) -> Option<f64> {
    let p: Vec<f64> = orders
        .iter()
        .filter(|o| o.hand == hand && o.task == task)
        .map(|o| o.probability)
        .collect();
    (!p.is_empty()).then(|| p.iter().sum::<f64>() / p.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prefgrasp_model::GroupKey;

    #[test]
    fn majority_and_ceiling_on_a_small_set() {
        let mut d = RankingDataset::new(3, 1).expect("dataset");
        let a = [0.0, 1.0, 2.0];
        let b = [5.0, 1.0, 2.0];
        for r in [[1, 2, 3], [1, 2, 3], [2, 1, 3]] {
            d.push(&a, &r, GroupKey::new(0, 0, 0)).expect("push");
        }
        d.push(&b, &[3, 2, 1], GroupKey::new(0, 1, 0))
            .expect("push");
        let all: Vec<usize> = (0..4).collect();
        assert!((ceiling_on(&d, &all) - 0.75).abs() < 1e-12);
        assert!((ceiling_on(&d, &[2, 3]) - 1.0).abs() < 1e-12);
        assert_eq!(ceiling_on(&d, &[]), 0.0);
        let m = majority_of([&[2u32, 1, 3][..], &[1, 2, 3][..]]);
        assert_eq!(m.rank, vec![1, 2, 3]);
        assert_eq!((m.count, m.total), (1, 2));
    }
}
