//! The per-operator adaptation protocol: how well a population model,
//! adapted to one simulated evaluator with a few of their rankings, predicts
//! that evaluator's rankings of commands they did not rank.
//!
//! For each seed, a study of **individual** evaluators is simulated: the
//! default populations with every evaluator's personal deviation (feature
//! weights and strategy attitudes) scaled by
//! [`AdaptationSettings::spread_scale`], so that each is far from the
//! population mean, on commands drawn with a command seed of their own (the
//! population model never saw them). Each evaluator's commands are split at
//! random into a **pool** the evaluator may be asked about and the
//! **held-out** rest. After `n` rankings (`n` in
//! [`AdaptationSettings::budgets`]) the protocol measures, on the held-out
//! commands, the exact-order accuracy (eq. 1) against the evaluator's own
//! rankings of:
//!
//! - `population`: the population model as it is;
//! - `adapted_random`: the population model with an
//!   [`OperatorAdapter`] fed `n` rankings of pool commands chosen at random;
//! - `adapted_<rule>`: the same with the pool command to ask about chosen by
//!   [`QueryRule`] before each ranking (same evaluators, seeds and budget);
//! - `from_scratch`: a fresh network (same shape and input normaliser as the
//!   population model) trained on the same `n` random rankings only.
//!
//! Each point is a mean and standard deviation over every (evaluator, seed)
//! pair, with the standard deviation of the per-seed means beside it.

use std::collections::BTreeMap;

use prefgrasp_model::adapt::{AdaptConfig, OperatorAdapter, QueryRule};
use prefgrasp_model::metrics::{exact_order_match, top1_match};
use prefgrasp_model::{GroupKey, PreferenceModel, RankingDataset, TrainConfig, Trainer};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};
use crate::scenario::{Scenario, TASK_NAMES, THREE_FINGER, task_index};
use crate::simulate::SimulationConfig;

/// Settings of [`adaptation_curve`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptationSettings {
    /// One simulated study per seed (evaluators, noise, splits, query ties).
    pub seeds: Vec<u64>,
    /// Evaluators per study (default 20).
    pub evaluators: usize,
    /// Commands per task (default 18, the paper's).
    pub commands_per_task: usize,
    /// Factor on the populations' `spread` and `bias_spread` (default 4:
    /// individuals far from the mean; 1 gives population-typical ones).
    pub spread_scale: f64,
    /// Pool commands per evaluator (default 24; the rest is held out).
    pub pool: usize,
    /// Numbers of rankings measured (default 0, 3, 5, 10, 20).
    pub budgets: Vec<usize>,
    /// The adapter's settings.
    pub adapt: AdaptConfig,
    /// The query rules measured besides random choice.
    pub rules: Vec<QueryRule>,
    /// Training iterations of the from-scratch model (default 400).
    pub scratch_iterations: usize,
    /// Image side of O5 (default 32, as the shipped models).
    pub image_side: usize,
}

impl Default for AdaptationSettings {
    fn default() -> Self {
        Self {
            seeds: vec![1, 2, 3, 4, 5],
            evaluators: 20,
            commands_per_task: 18,
            spread_scale: 4.0,
            pool: 24,
            budgets: vec![0, 3, 5, 10, 20],
            adapt: AdaptConfig::default(),
            rules: vec![QueryRule::Uncertainty, QueryRule::Information],
            scratch_iterations: 400,
            image_side: 32,
        }
    }
}

impl AdaptationSettings {
    /// Checks every setting.
    ///
    /// # Errors
    /// [`crate::StudyError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.seeds.is_empty() {
            return Err(invalid("seeds", "at least one seed"));
        }
        if self.evaluators == 0 {
            return Err(invalid("evaluators", "must be at least 1"));
        }
        if !(self.spread_scale.is_finite() && self.spread_scale >= 0.0) {
            return Err(invalid(
                "spread_scale",
                format!("{} is not a finite number >= 0", self.spread_scale),
            ));
        }
        let commands = 3 * self.commands_per_task;
        if self.pool == 0 || self.pool >= commands {
            return Err(invalid(
                "pool",
                format!("must be in 1..{commands} (the evaluator's commands)"),
            ));
        }
        if let Some(&b) = self.budgets.iter().find(|&&b| b > self.pool) {
            return Err(invalid(
                "budgets",
                format!("{b} rankings asked of a pool of {}", self.pool),
            ));
        }
        self.adapt.validate()?;
        Ok(())
    }
}

/// One point of a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// `population`, `adapted_random`, `adapted_uncertainty`, ...,
    /// `from_scratch`.
    pub method: String,
    /// Number of the evaluator's rankings used.
    pub rankings: usize,
    /// Mean held-out exact-order accuracy over (evaluator, seed) pairs.
    pub accuracy: f64,
    /// Its standard deviation over the pairs.
    pub accuracy_std: f64,
    /// Standard deviation of the per-seed mean accuracies.
    pub seed_std: f64,
    /// Mean held-out top-1 accuracy.
    pub top1: f64,
    /// Number of (evaluator, seed) pairs.
    pub runs: usize,
}

/// The outcome of [`adaptation_curve`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptationCurve {
    /// The settings that made it.
    pub settings: AdaptationSettings,
    /// Every point, method by method, budget by budget.
    pub points: Vec<CurvePoint>,
    /// Held-out commands per evaluator.
    pub held_out: usize,
}

impl AdaptationCurve {
    /// The point of `method` at `rankings`.
    pub fn point(&self, method: &str, rankings: usize) -> Option<&CurvePoint> {
        self.points
            .iter()
            .find(|p| p.method == method && p.rankings == rankings)
    }

    /// The method names, in order.
    pub fn methods(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for p in &self.points {
            if !out.contains(&p.method) {
                out.push(p.method.clone());
            }
        }
        out
    }
}

/// The name of a query rule in curve method names.
pub fn rule_name(rule: QueryRule) -> &'static str {
    match rule {
        QueryRule::Uncertainty => "uncertainty",
        QueryRule::Information => "information",
        QueryRule::SmallestMargin => "smallest_margin",
    }
}

/// Per seed, each evaluator's (exact-order, top-1) held-out accuracy.
type PerSeed = Vec<Vec<(f64, f64)>>;

/// One evaluator's ranked command.
struct Item {
    features: Vec<f64>,
    context: Vec<f64>,
    rank: Vec<u32>,
}

/// The simulated individual study of one seed, by evaluator.
fn individual_study(settings: &AdaptationSettings, seed: u64) -> Result<Vec<Vec<Item>>> {
    let mut config = SimulationConfig {
        seed: 10_000 + seed,
        command_seed: 1_000 + seed,
        commands_per_task: settings.commands_per_task,
        evaluators: settings.evaluators,
        image_side: settings.image_side,
        ..SimulationConfig::default()
    };
    config.scale_spread(settings.spread_scale);
    let hand = prefgrasp_kinematics::builtin::three_finger()?;
    let scenario = Scenario::generate_grounded(
        config.grounding,
        &config.execution,
        settings.commands_per_task,
        config.command_seed,
        settings.image_side,
        vec![(THREE_FINGER.to_owned(), hand)],
        |_, _| {},
    )?;
    let mut intents: BTreeMap<(usize, u32), Vec<f64>> = BTreeMap::new();
    for c in &scenario.commands {
        intents.insert((c.task, c.index), c.intent.clone());
    }
    let sim = config.rank(scenario)?;
    let mut by_evaluator: Vec<Vec<Item>> = (0..settings.evaluators).map(|_| Vec::new()).collect();
    for t in &sim.trials.trials {
        let task = task_index(&t.task).ok_or_else(|| invalid("task", t.task.clone()))?;
        let context = intents
            .get(&(task, t.command))
            .cloned()
            .ok_or_else(|| invalid("command", format!("{} {}", t.task, t.command)))?;
        let features = t
            .proposals
            .iter()
            .flat_map(|p| p.features.iter().copied())
            .collect();
        if let Some(list) = by_evaluator.get_mut(t.subject as usize) {
            list.push(Item {
                features,
                context,
                rank: t.rank.clone(),
            });
        }
    }
    Ok(by_evaluator)
}

fn accuracy(outputs: &[Vec<f64>], items: &[&Item]) -> (f64, f64) {
    let n = items.len().max(1) as f64;
    let exact = outputs
        .iter()
        .zip(items)
        .filter(|(o, it)| exact_order_match(o, &it.rank))
        .count() as f64;
    let top = outputs
        .iter()
        .zip(items)
        .filter(|(o, it)| top1_match(o, &it.rank))
        .count() as f64;
    (exact / n, top / n)
}

fn adapted_accuracy(
    model: &PreferenceModel,
    adapter: &OperatorAdapter,
    held: &[&Item],
) -> Result<(f64, f64)> {
    let outs = held
        .iter()
        .map(|it| Ok(adapter.rank(model, &it.features, &it.context)?.outputs))
        .collect::<Result<Vec<_>>>()?;
    Ok(accuracy(&outs, held))
}

/// Runs the protocol (see the module docs) with `population`, a model of
/// the built-in 3-finger hand's 3 strategies and 5 features (e.g. the
/// shipped one).
///
/// # Errors
/// [`crate::StudyError::InvalidConfig`] for bad settings or a model of
/// another shape; simulation and model errors.
pub fn adaptation_curve(
    population: &PreferenceModel,
    settings: &AdaptationSettings,
    mut on_seed: impl FnMut(u64),
) -> Result<AdaptationCurve> {
    settings.validate()?;
    let (k, m) = (population.strategies(), population.features());
    let contexts = TASK_NAMES.len();
    let mut methods = vec!["population".to_owned(), "adapted_random".to_owned()];
    methods.extend(
        settings
            .rules
            .iter()
            .map(|r| format!("adapted_{}", rule_name(*r))),
    );
    methods.push("from_scratch".to_owned());
    // results[method][budget] = per seed, the per-evaluator (exact, top1).
    let nb = settings.budgets.len();
    let mut results: Vec<Vec<PerSeed>> =
        vec![vec![vec![Vec::new(); settings.seeds.len()]; nb]; methods.len()];
    let mut held_out = 0;
    for (si, &seed) in settings.seeds.iter().enumerate() {
        on_seed(seed);
        let study = individual_study(settings, seed)?;
        for (e, items) in study.iter().enumerate() {
            if items.is_empty() || items[0].features.len() != k * m {
                return Err(invalid(
                    "population",
                    format!(
                        "the model takes {k} x {m} features, the study has {} values",
                        items.first().map_or(0, |i| i.features.len())
                    ),
                ));
            }
            let mut rng = StdRng::seed_from_u64(seed.wrapping_mul(1_000_003) ^ e as u64);
            let mut order: Vec<usize> = (0..items.len()).collect();
            order.shuffle(&mut rng);
            let pool: Vec<&Item> = order[..settings.pool].iter().map(|&i| &items[i]).collect();
            let held: Vec<&Item> = order[settings.pool..].iter().map(|&i| &items[i]).collect();
            held_out = held.len();
            // Population.
            let pop_out = held
                .iter()
                .map(|it| population.outputs(&it.features))
                .collect::<std::result::Result<Vec<_>, _>>()?;
            let pop = accuracy(&pop_out, &held);
            for per_budget in &mut results[0] {
                per_budget[si].push(pop);
            }
            // Adapted, random queries (the pool is already in random order).
            let mut adapter = OperatorAdapter::for_model(population, contexts, settings.adapt)?;
            let max_b = settings.budgets.iter().copied().max().unwrap_or(0);
            let mut at = vec![(0.0, 0.0); max_b + 1];
            at[0] = adapted_accuracy(population, &adapter, &held)?;
            for (n, it) in pool.iter().take(max_b).enumerate() {
                adapter.observe(population, &it.features, &it.context, &it.rank)?;
                if settings.budgets.contains(&(n + 1)) {
                    at[n + 1] = adapted_accuracy(population, &adapter, &held)?;
                }
            }
            for (b, &n) in settings.budgets.iter().enumerate() {
                results[1][b][si].push(at[n]);
            }
            // Adapted, chosen queries.
            for (ri, &rule) in settings.rules.iter().enumerate() {
                let mut adapter = OperatorAdapter::for_model(population, contexts, settings.adapt)?;
                let mut left: Vec<&Item> = pool.clone();
                let mut at = vec![(0.0, 0.0); max_b + 1];
                at[0] = adapted_accuracy(population, &adapter, &held)?;
                for n in 0..max_b {
                    let pick = adapter
                        .choose_query(
                            population,
                            left.iter()
                                .map(|it| (it.features.as_slice(), it.context.as_slice())),
                            rule,
                        )?
                        .unwrap_or(0);
                    let it = left.remove(pick);
                    adapter.observe(population, &it.features, &it.context, &it.rank)?;
                    if settings.budgets.contains(&(n + 1)) {
                        at[n + 1] = adapted_accuracy(population, &adapter, &held)?;
                    }
                }
                for (b, &n) in settings.budgets.iter().enumerate() {
                    results[2 + ri][b][si].push(at[n]);
                }
            }
            // From scratch on the same random rankings.
            let last = methods.len() - 1;
            for (b, &n) in settings.budgets.iter().enumerate() {
                let arch = population.network().architecture();
                let fresh = PreferenceModel::new(k, m, &arch.hidden, seed ^ (e as u64) << 8)?
                    .with_normaliser(population.normaliser().cloned())?;
                let model = if n == 0 {
                    fresh
                } else {
                    let mut data = RankingDataset::new(k, m)?;
                    for it in pool.iter().take(n) {
                        data.push(&it.features, &it.rank, GroupKey::default())?;
                    }
                    let mut trainer = Trainer::new(fresh, &data, TrainConfig::default())?;
                    trainer.run(settings.scratch_iterations)?;
                    trainer.into_model()
                };
                let outs = held
                    .iter()
                    .map(|it| model.outputs(&it.features))
                    .collect::<std::result::Result<Vec<_>, _>>()?;
                results[last][b][si].push(accuracy(&outs, &held));
            }
        }
    }
    let mut points = Vec::new();
    for (mi, method) in methods.iter().enumerate() {
        for (b, &n) in settings.budgets.iter().enumerate() {
            let per_seed = &results[mi][b];
            let all: Vec<(f64, f64)> = per_seed.iter().flatten().copied().collect();
            let exact: Vec<f64> = all.iter().map(|v| v.0).collect();
            let seed_means: Vec<f64> = per_seed
                .iter()
                .map(|s| mean(&s.iter().map(|v| v.0).collect::<Vec<_>>()))
                .collect();
            points.push(CurvePoint {
                method: method.clone(),
                rankings: n,
                accuracy: mean(&exact),
                accuracy_std: std(&exact),
                seed_std: std(&seed_means),
                top1: mean(&all.iter().map(|v| v.1).collect::<Vec<_>>()),
                runs: all.len(),
            });
        }
    }
    Ok(AdaptationCurve {
        settings: settings.clone(),
        points,
        held_out,
    })
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Sample standard deviation (0 for fewer than two values).
fn std(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn sample_std_matches_hand_worked_values() {
        // mean 2, squared deviations 1 + 0 + 1 = 2, / (3 - 1) = 1.
        assert_abs_diff_eq!(std(&[1.0, 2.0, 3.0]), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(std(&[5.0]), 0.0);
        assert_abs_diff_eq!(mean(&[1.0, 2.0, 3.0, 6.0]), 3.0);
    }

    #[test]
    fn bad_settings_are_named() {
        let s = AdaptationSettings {
            budgets: vec![0, 30],
            ..AdaptationSettings::default()
        };
        assert!(
            s.validate()
                .expect_err("budget")
                .to_string()
                .contains("budgets")
        );
        let s = AdaptationSettings {
            pool: 54,
            ..AdaptationSettings::default()
        };
        assert!(s.validate().expect_err("pool").to_string().contains("pool"));
        AdaptationSettings::default().validate().expect("default");
    }
}
