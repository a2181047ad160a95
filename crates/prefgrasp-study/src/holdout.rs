//! Generalisation to new commands: the learned models under a **command
//! hold-out** beside the paper's random trial split (issues 14 and 34).
//!
//! The paper splits *trials* at random, so every test command also appears
//! in training (ranked by other evaluators): a model that memorised each
//! command's majority order would reach the ceiling. Here the source hand's
//! data of each task is cut into `k` folds of whole commands (`k = 6`: 3 of
//! the 18 commands of a task per fold, commands dealt in a seeded order);
//! each fold in turn is the test set, the rest is training and validation.
//! **The validation part is made of whole commands too** (issue 34: a
//! validation part of random trials of the training commands rewards
//! fitting commands already seen): [`RankingDataset::split_groups`] with the
//! validation share of the paper's split. For every fold this measures
//!
//! - the paper's model: SMUWT with the squared error to the ranks
//!   (`SMUWT-SE`, the experiment's settings);
//! - the same network and trainer with the Plackett-Luce loss (`SMUWT-PL`);
//! - the linear Plackett-Luce utility at a fixed L2
//!   ([`HoldoutConfig::linear_l2`], `linear-PL`);
//! - the **selected** model: [`prefgrasp_model::select()`] over the
//!   candidates of [`HoldoutConfig::select`] by inner folds of whole
//!   commands of the fold's training commands only (it never sees the
//!   fold's test commands), then fitted on all of them;
//! - the **ceiling** of the held-out trials (per-command majority order on
//!   them, [`crate::ceiling::ceiling_on`]);
//! - a **memorising baseline**: each held-out trial is predicted by the
//!   majority order of the training command nearest to its command in
//!   feature space (features standardised on the training trials).
//!
//! Per task, command draw and fold seed the folds are pooled (correct
//! predictions over all held-out trials), so each command is tested
//! exactly once per fold seed. The 18 commands of a task are one **draw**
//! of the simulation's command seed; [`command_holdout_draws`] repeats the
//! hold-out on several draws so that a verdict does not rest on one set of
//! 18 commands, and every spread says whether it is over draws, fold seeds
//! or both ([`HoldoutRun::command_seed`], [`HoldoutRun::seed`]).

use std::collections::{BTreeMap, BTreeSet};

use prefgrasp_model::{
    GroupBy, Loss, ModelFamily, RankingDataset, SelectConfig, SmuMetric, Split, select,
};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::ceiling::ceiling_on;
use crate::error::{Result, StudyError, invalid};
use crate::experiment::{ExperimentConfig, ExperimentProgress, Stat, parallel_map, task_columns};
use crate::families::ScenarioFamily;
use crate::trial::TrialSet;

/// The number of folds of the protocol (3 of 18 commands per fold).
pub const DEFAULT_FOLDS: usize = 6;

/// The names of the hold-out's model rows, in row order.
pub const MODEL_ROWS: [&str; 4] = ["SMUWT-SE", "SMUWT-PL", "linear-PL", "selected"];

/// Settings of the command hold-out beyond the experiment's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoldoutConfig {
    /// Folds of whole commands per task (default 6).
    pub folds: usize,
    /// Command draws: draw `d` simulates the family with command seed
    /// `command_seed + d` (draw 0 is the family's own trial set). Default 5.
    pub draws: u64,
    /// Whether every draw runs with every fold seed (the experiment's
    /// seeds; `draws x seeds` runs) or draw `d` with the `d`-th seed only
    /// (`max(draws, seeds)` runs, seeds and draws cycled). Default false.
    pub crossed: bool,
    /// L2 of the `linear-PL` row (default 0.01).
    pub linear_l2: f64,
    /// The selection: candidates (network candidates take the experiment's
    /// hidden widths, stages and iterations), inner folds; its seed is
    /// replaced by each fold's.
    pub select: SelectConfig,
    /// Whether the comparison rows `SMUWT-PL` and `linear-PL` are computed
    /// (default true). The sweep judges only `SMUWT-SE` and `selected` and
    /// leaves them out ([`HoldoutConfig::sweep`]); a run then has no entry
    /// for them.
    pub comparison_rows: bool,
}

impl Default for HoldoutConfig {
    fn default() -> Self {
        Self {
            folds: DEFAULT_FOLDS,
            draws: 5,
            crossed: false,
            linear_l2: 0.01,
            select: SelectConfig::default(),
            comparison_rows: true,
        }
    }
}

impl HoldoutConfig {
    /// A small hold-out for smoke runs and CI, not a measurement: 2 command
    /// draws, and a selection over three candidates (the linear utility at
    /// L2 1 and 0.01, the network with the Plackett-Luce loss) by 3 inner
    /// folds of whole commands.
    pub fn quick() -> Self {
        let d = Self::default();
        Self {
            draws: 2,
            select: SelectConfig {
                candidates: vec![
                    ModelFamily::linear(1.0),
                    ModelFamily::linear(0.01),
                    ModelFamily::network(Loss::PlackettLuce),
                ],
                folds: 3,
                ..d.select.clone()
            },
            ..d
        }
    }

    /// The sweep's hold-out: the default's folds and draws, the selection
    /// over the linear utility's penalties only
    /// ([`HoldoutConfig::linear_candidates`]), no comparison rows. The
    /// network candidates cost 15 of a fold's 18 network fits and were
    /// chosen in 10 of 450 outer folds of `paper-default` (the full
    /// selection, `reproduce_paper --holdout`, docs/results.md): the sweep,
    /// which runs the hold-out on every family, leaves them to that table.
    pub fn sweep() -> Self {
        let d = Self::default();
        Self {
            select: SelectConfig {
                candidates: Self::linear_candidates(),
                ..d.select.clone()
            },
            comparison_rows: false,
            ..d
        }
    }

    /// The linear candidates of [`SelectConfig::default_candidates`]: the
    /// linear Plackett-Luce utility at L2 1, 0.1, 0.01 and 0.001.
    pub fn linear_candidates() -> Vec<ModelFamily> {
        SelectConfig::default_candidates()
            .into_iter()
            .filter(|c| matches!(c, ModelFamily::Linear(_)))
            .collect()
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`StudyError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.folds < 2 {
            return Err(invalid("holdout.folds", "at least 2 folds"));
        }
        if self.draws == 0 {
            return Err(invalid("holdout.draws", "at least one command draw"));
        }
        if !(self.linear_l2.is_finite() && self.linear_l2 > 0.0) {
            return Err(invalid("holdout.linear_l2", "must be positive"));
        }
        self.select.validate()?;
        Ok(())
    }

    /// The (draw, fold seed) runs for the experiment's `seeds`.
    pub fn runs(&self, seeds: &[u64]) -> Vec<(u64, u64)> {
        if self.crossed {
            (0..self.draws)
                .flat_map(|d| seeds.iter().map(move |&s| (d, s)))
                .collect()
        } else {
            let n = (self.draws as usize).max(seeds.len());
            (0..n)
                .map(|i| (i as u64 % self.draws, seeds[i % seeds.len().max(1)]))
                .collect()
        }
    }

    /// Where the spread over these runs comes from, for a table's caption.
    pub fn spread_source(&self, seeds: usize) -> String {
        if self.crossed {
            format!(
                "{} command draws x {seeds} fold seeds ({} runs: the spread mixes draws and fold seeds)",
                self.draws,
                self.draws as usize * seeds
            )
        } else {
            format!(
                "{} runs, draw d with fold seed d (the spread mixes draws and fold seeds, one run each)",
                (self.draws as usize).max(seeds)
            )
        }
    }

    /// The selection's candidates with the experiment's network settings.
    pub fn candidates(&self, cfg: &ExperimentConfig) -> Vec<ModelFamily> {
        self.select
            .candidates
            .iter()
            .map(|c| match c {
                ModelFamily::Network { smu, .. } => cfg.family(smu.train.loss),
                other => other.clone(),
            })
            .collect()
    }
}

impl ExperimentConfig {
    /// The paper's network and SMUWT with this config's hidden widths,
    /// stages and iterations, trained with `loss`.
    pub fn family(&self, loss: Loss) -> ModelFamily {
        ModelFamily::Network {
            hidden: self.hidden.clone(),
            smu: self.smu(SmuMetric::WeightTendency, 0).loss(loss),
        }
    }

    /// The validation share of the non-test data in the paper's split
    /// (0.15 / 0.85).
    pub fn validation_share(&self) -> f64 {
        let f = self.fractions;
        (f.validation / (f.train + f.validation).max(1e-12)).clamp(1e-6, 1.0 - 1e-6)
    }
}

/// One model row's accuracy in a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelAccuracy {
    /// The row ([`MODEL_ROWS`]).
    pub model: String,
    /// Exact-order accuracy on the held-out trials.
    pub accuracy: f64,
}

/// One task, command draw and fold seed under the command hold-out,
/// pooled over the folds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoldoutRun {
    /// The task.
    pub task: String,
    /// The fold seed (folds, validation part, initial weights).
    pub seed: u64,
    /// The command draw (0 = the trial set's own commands).
    #[serde(default)]
    pub draw: u64,
    /// The simulation's command seed of the draw (`None` for a given trial
    /// set).
    #[serde(default)]
    pub command_seed: Option<u64>,
    /// Held-out trials (all of the task's trials, each tested once).
    pub trials: usize,
    /// Exact-order accuracy of the paper's learned model (SMUWT-SE).
    pub learned: f64,
    /// Exact-order accuracy of the memorising baseline.
    pub memorise: f64,
    /// The ceiling (per-command majority order of the held-out trials).
    pub ceiling: f64,
    /// Every model row ([`MODEL_ROWS`]), SMUWT-SE included.
    #[serde(default)]
    pub models: Vec<ModelAccuracy>,
    /// How many folds chose each candidate (the selected row).
    #[serde(default)]
    pub chosen: BTreeMap<String, usize>,
}

impl HoldoutRun {
    /// The accuracy of a model row, if measured.
    pub fn accuracy(&self, model: &str) -> Option<f64> {
        match model {
            "memorising baseline" => Some(self.memorise),
            "ceiling" => Some(self.ceiling),
            _ => self
                .models
                .iter()
                .find(|m| m.model == model)
                .map(|m| m.accuracy),
        }
    }
}

/// The `k` folds of whole commands of `data`: each a sorted list of
/// example indices. Commands are shuffled with `seed` and dealt in turn.
///
/// # Errors
/// [`StudyError::InvalidConfig`] (`folds`) if `k < 2` or the data has fewer
/// than `k` commands.
pub fn command_folds(data: &RankingDataset, k: usize, seed: u64) -> Result<Vec<Vec<usize>>> {
    let commands: BTreeSet<(u32, u32)> =
        data.groups().iter().map(|g| (g.task, g.command)).collect();
    if k < 2 || commands.len() < k {
        return Err(invalid(
            "folds",
            format!(
                "{k} folds need k >= 2 and at least k commands (the data has {})",
                commands.len()
            ),
        ));
    }
    let mut order: Vec<(u32, u32)> = commands.into_iter().collect();
    order.shuffle(&mut StdRng::seed_from_u64(seed ^ 0xF01D));
    let fold_of: BTreeMap<(u32, u32), usize> = order
        .into_iter()
        .enumerate()
        .map(|(i, c)| (c, i % k))
        .collect();
    let mut folds = vec![Vec::new(); k];
    for (i, g) in data.groups().iter().enumerate() {
        if let Some(&f) = fold_of.get(&(g.task, g.command)) {
            folds[f].push(i);
        }
    }
    Ok(folds)
}

/// A training command's features and how often each rank was given.
type CommandCounts = (Vec<f64>, BTreeMap<Vec<u32>, usize>);

/// Exact-order accuracy (count of correct trials) of the memorising
/// baseline on `test`, trained on `train`.
pub fn memorise_correct(data: &RankingDataset, train: &[usize], test: &[usize]) -> usize {
    let width = data.input_len();
    // Standardisation of the training examples.
    let n = train.len().max(1) as f64;
    let mut mean = vec![0.0; width];
    let mut sq = vec![0.0; width];
    for &i in train {
        if let Some(f) = data.example_features(i) {
            for (j, v) in f.iter().enumerate() {
                mean[j] += v / n;
                sq[j] += v * v / n;
            }
        }
    }
    let sd: Vec<f64> = mean
        .iter()
        .zip(&sq)
        .map(|(m, s)| (s - m * m).max(0.0).sqrt())
        .map(|s| if s > 1e-12 { s } else { 1.0 })
        .collect();
    // Training commands: features and rank counts.
    let mut commands: BTreeMap<(u32, u32), CommandCounts> = BTreeMap::new();
    for &i in train {
        let (Some(g), Some(f), Some(r)) = (data.group(i), data.example_features(i), data.rank(i))
        else {
            continue;
        };
        let e = commands
            .entry((g.task, g.command))
            .or_insert_with(|| (f.to_vec(), BTreeMap::new()));
        *e.1.entry(r.to_vec()).or_default() += 1;
    }
    let majority: Vec<(Vec<f64>, Vec<u32>)> = commands
        .into_values()
        .filter_map(|(f, counts)| {
            let mut best: Option<(&Vec<u32>, usize)> = None;
            for (r, c) in &counts {
                if best.is_none_or(|b| *c > b.1) {
                    best = Some((r, *c));
                }
            }
            let z = f
                .iter()
                .zip(&mean)
                .zip(&sd)
                .map(|((v, m), s)| (v - m) / s)
                .collect();
            best.map(|b| (z, b.0.clone()))
        })
        .collect();
    let mut correct = 0;
    for &i in test {
        let (Some(f), Some(r)) = (data.example_features(i), data.rank(i)) else {
            continue;
        };
        let z: Vec<f64> = f
            .iter()
            .zip(&mean)
            .zip(&sd)
            .map(|((v, m), s)| (v - m) / s)
            .collect();
        let nearest = majority.iter().min_by(|a, b| {
            let da: f64 = a.0.iter().zip(&z).map(|(x, y)| (x - y).powi(2)).sum();
            let db: f64 = b.0.iter().zip(&z).map(|(x, y)| (x - y).powi(2)).sum();
            da.total_cmp(&db)
        });
        if nearest.is_some_and(|m| m.1 == r) {
            correct += 1;
        }
    }
    correct
}

/// One fold's counts: held-out trials, correct predictions of each model
/// row, of the memorising baseline, ceiling agreements, and the chosen
/// candidate.
struct FoldCounts {
    n: usize,
    /// Correct predictions of each row of [`MODEL_ROWS`] (`None`: not
    /// computed).
    models: [Option<f64>; 4],
    memorise: usize,
    ceiling: f64,
    chosen: String,
}

/// The training and (whole-command) validation part of the trials of
/// `data` outside `test`.
fn grouped_split(
    cfg: &ExperimentConfig,
    data: &RankingDataset,
    test: &[usize],
    seed: u64,
) -> Result<Split> {
    let held: BTreeSet<usize> = test.iter().copied().collect();
    let rest: Vec<usize> = (0..data.len()).filter(|i| !held.contains(i)).collect();
    let (train, validation) =
        data.split_groups(&rest, GroupBy::Command, cfg.validation_share(), seed)?;
    let mut test = test.to_vec();
    test.sort_unstable();
    Ok(Split {
        train,
        validation,
        test,
    })
}

/// A run's pooled counts: held-out trials, each model row's correct
/// predictions, the memorising baseline's, ceiling agreements, choices.
type Pooled = (usize, [Option<f64>; 4], usize, f64, BTreeMap<String, usize>);

fn run_fold(
    cfg: &ExperimentConfig,
    hold: &HoldoutConfig,
    data: &RankingDataset,
    test: &[usize],
    seed: u64,
) -> Result<FoldCounts> {
    let split = grouped_split(cfg, data, test, seed)?;
    let test_set = data.subset(test)?;
    let n = test.len() as f64;
    let score = |family: &ModelFamily| -> Result<f64> {
        let fitted = family.fit(data, &split, seed)?;
        Ok(fitted.model.evaluate(&test_set)?.accuracy * n)
    };
    let se = score(&cfg.family(Loss::SquaredError))?;
    let (pl, linear) = if hold.comparison_rows {
        (
            Some(score(&cfg.family(Loss::PlackettLuce))?),
            Some(score(&ModelFamily::linear(hold.linear_l2))?),
        )
    } else {
        (None, None)
    };
    // The selection sees the training commands only.
    let mut seen: Vec<usize> = split
        .train
        .iter()
        .chain(&split.validation)
        .copied()
        .collect();
    seen.sort_unstable();
    let sc = SelectConfig {
        candidates: hold.candidates(cfg),
        seed,
        validation_share: cfg.validation_share(),
        ..hold.select.clone()
    };
    let selection = select(data, &seen, &sc)?;
    let selected = selection
        .fit(data, &seen)?
        .model
        .evaluate(&test_set)?
        .accuracy
        * n;
    let memorise = memorise_correct(data, &seen, test);
    let ceiling = ceiling_on(data, test) * n;
    Ok(FoldCounts {
        n: test.len(),
        models: [Some(se), pl, linear, Some(selected)],
        memorise,
        ceiling,
        chosen: selection.family().name(),
    })
}

/// Every model row, the memorising baseline and the ceiling under a
/// `k`-fold command hold-out ([`HoldoutConfig::folds`]) on the source hand,
/// for every task and fold seed of `cfg` (the seeds of `seeds`, or all of
/// `cfg.seeds`), on one trial set labelled draw `draw` (folds run in
/// parallel on [`ExperimentConfig::threads`]).
///
/// # Errors
/// [`StudyError::InvalidConfig`] for the config or too few commands,
/// [`StudyError::Unusable`] for a missing source hand, and the model
/// crate's errors.
pub fn command_holdout(
    trials: &TrialSet,
    cfg: &ExperimentConfig,
    hold: &HoldoutConfig,
    draw: (u64, Option<u64>),
    seeds: Option<&[u64]>,
    on_progress: &(dyn Fn(ExperimentProgress) + Sync),
) -> Result<Vec<HoldoutRun>> {
    cfg.validate()?;
    hold.validate()?;
    if !trials.hands().contains(&cfg.source_hand) {
        return Err(StudyError::Unusable {
            reason: format!("no trials of hand `{}`", cfg.source_hand),
        });
    }
    let seeds = seeds.unwrap_or(&cfg.seeds);
    let tasks = task_columns(&trials.tasks());
    let mut data = Vec::new();
    for task in &tasks {
        data.push(trials.to_dataset(|t| t.hand == cfg.source_hand && t.task == *task)?);
    }
    let mut jobs = Vec::new();
    for (t, d) in data.iter().enumerate() {
        for &seed in seeds {
            for fold in command_folds(d, hold.folds, seed)? {
                jobs.push((t, seed, fold));
            }
        }
    }
    let counts = parallel_map(&jobs, cfg.threads, on_progress, |(t, seed, fold)| {
        run_fold(cfg, hold, &data[*t], fold, *seed)
    })?;
    let mut pooled: BTreeMap<(usize, u64), Pooled> = BTreeMap::new();
    for ((t, seed, _), c) in jobs.iter().zip(counts) {
        let e = pooled
            .entry((*t, *seed))
            .or_insert_with(|| (0, [Some(0.0); 4], 0, 0.0, BTreeMap::new()));
        e.0 += c.n;
        for (a, b) in e.1.iter_mut().zip(c.models) {
            *a = a.zip(b).map(|(a, b)| a + b);
        }
        e.2 += c.memorise;
        e.3 += c.ceiling;
        *e.4.entry(c.chosen).or_default() += 1;
    }
    Ok(pooled
        .into_iter()
        .map(|((t, seed), (n, models, memorise, ceiling, chosen))| {
            let n_f = n.max(1) as f64;
            HoldoutRun {
                task: tasks[t].clone(),
                seed,
                draw: draw.0,
                command_seed: draw.1,
                trials: n,
                learned: models[0].unwrap_or(f64::NAN) / n_f,
                memorise: memorise as f64 / n_f,
                ceiling: ceiling / n_f,
                models: MODEL_ROWS
                    .iter()
                    .zip(models)
                    .filter_map(|(name, c)| {
                        c.map(|c| ModelAccuracy {
                            model: (*name).to_owned(),
                            accuracy: c / n_f,
                        })
                    })
                    .collect(),
                chosen,
            }
        })
        .collect())
}

/// Hold-out runs already computed, by what decides them: the source hand's
/// trials, the experiment and hold-out settings, the draw's label and its
/// fold seeds. Families that differ only in the target hand (the sweep's
/// related-hands presets) rank the source hand identically, and their
/// hold-outs are then computed once ([`command_holdout_draws`]).
#[derive(Debug, Default)]
pub struct HoldoutMemo {
    done: std::sync::Mutex<Vec<(u64, Vec<HoldoutRun>)>>,
}

impl HoldoutMemo {
    fn key(
        trials: &TrialSet,
        cfg: &ExperimentConfig,
        hold: &HoldoutConfig,
        draw: (u64, Option<u64>),
        seeds: &[u64],
    ) -> Option<u64> {
        use std::hash::{Hash, Hasher};
        let source: Vec<&crate::trial::TrialRecord> = trials
            .trials
            .iter()
            .filter(|t| t.hand == cfg.source_hand)
            .collect();
        // a draw whose settings cannot be written is not memoised (an
        // empty text would make every such draw the same)
        let text =
            serde_json::to_string(&(source, &trials.features, cfg, hold, draw, seeds)).ok()?;
        let mut h = std::collections::hash_map::DefaultHasher::new();
        text.hash(&mut h);
        Some(h.finish())
    }

    /// How many draws' runs are kept.
    pub fn len(&self) -> usize {
        self.done.lock().map(|d| d.len()).unwrap_or(0)
    }

    /// Whether nothing is kept yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn get(&self, key: u64) -> Option<Vec<HoldoutRun>> {
        let done = self.done.lock().ok()?;
        done.iter().find(|(k, _)| *k == key).map(|(_, r)| r.clone())
    }

    fn put(&self, key: u64, runs: &[HoldoutRun]) {
        if let Ok(mut done) = self.done.lock() {
            done.push((key, runs.to_vec()));
        }
    }
}

/// The command hold-out of `family` over [`HoldoutConfig::draws`] command
/// draws: draw `d` is the family simulated with command seed
/// `family.simulation.command_seed + d` (`draw_0`, if given, is the
/// family's own simulation, reused), each with the fold seeds
/// [`HoldoutConfig::runs`] gives it. `scenario_of(command_seed)` may hand
/// back an already generated scenario of that draw (the sweep shares them
/// between families); `None` generates it. With a `memo`, a draw whose
/// source-hand trials and settings were held out before reuses those runs
/// ([`HoldoutMemo`]).
///
/// # Errors
/// As [`command_holdout`] and the simulation's errors.
pub fn command_holdout_draws(
    family: &ScenarioFamily,
    draw_0: Option<&TrialSet>,
    cfg: &ExperimentConfig,
    hold: &HoldoutConfig,
    scenario_of: &dyn Fn(&ScenarioFamily) -> Result<Option<crate::scenario::Scenario>>,
    memo: Option<&HoldoutMemo>,
    on_progress: &(dyn Fn(ExperimentProgress) + Sync),
) -> Result<Vec<HoldoutRun>> {
    hold.validate()?;
    let runs = hold.runs(&cfg.seeds);
    let per_draw = |d: u64| -> Vec<u64> { runs.iter().filter(|r| r.0 == d).map(|r| r.1).collect() };
    let total_jobs = runs.len() * hold.folds * 3;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut out = Vec::new();
    for d in 0..hold.draws {
        let seeds = per_draw(d);
        if seeds.is_empty() {
            continue;
        }
        let mut f = family.clone();
        f.simulation.command_seed = family.simulation.command_seed.wrapping_add(d);
        let owned;
        let trials = match (d, draw_0) {
            (0, Some(t)) => t,
            _ => {
                let sim = match scenario_of(&f)? {
                    Some(scenario) => f.rank(scenario)?,
                    None => f.simulate()?,
                };
                owned = sim.simulation.trials;
                &owned
            }
        };
        let base = done.load(std::sync::atomic::Ordering::SeqCst);
        let label = (d, Some(f.simulation.command_seed));
        let key = memo.and_then(|_| HoldoutMemo::key(trials, cfg, hold, label, &seeds));
        let known = memo.zip(key).and_then(|(m, k)| m.get(k));
        let runs = match known {
            Some(runs) => runs,
            None => {
                let runs = command_holdout(trials, cfg, hold, label, Some(&seeds), &|p| {
                    on_progress(ExperimentProgress {
                        done: base + p.done,
                        total: total_jobs.max(base + p.total),
                    })
                })?;
                if let (Some(m), Some(k)) = (memo, key) {
                    m.put(k, &runs);
                }
                runs
            }
        };
        done.fetch_add(
            seeds.len() * hold.folds * 3,
            std::sync::atomic::Ordering::SeqCst,
        );
        out.extend(runs);
    }
    Ok(out)
}

/// Per-run values of a model row: one value per (draw, fold seed), the
/// average over the tasks, in (draw, seed) order.
pub fn per_run(runs: &[HoldoutRun], model: &str) -> Vec<f64> {
    let mut by: BTreeMap<(u64, u64), Vec<f64>> = BTreeMap::new();
    for r in runs {
        if let Some(a) = r.accuracy(model) {
            by.entry((r.draw, r.seed)).or_default().push(a);
        }
    }
    by.into_values()
        .map(|v| v.iter().sum::<f64>() / v.len().max(1) as f64)
        .collect()
}

/// The hold-out's Table II in Markdown: one row per model ([`MODEL_ROWS`],
/// the memorising baseline, the ceiling), one column per task and the
/// average, mean ± std over the (draw, fold seed) runs; then how often the
/// selection chose each candidate.
pub fn holdout_markdown(runs: &[HoldoutRun], tasks: &[String]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = write!(s, "| model |");
    for t in tasks {
        let _ = write!(s, " {} |", crate::scenario::task_title(t));
    }
    let _ = writeln!(s, " average |");
    let _ = write!(s, "|---|");
    for _ in tasks {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s, "---|");
    let rows: Vec<&str> = MODEL_ROWS
        .iter()
        .copied()
        .chain(["memorising baseline", "ceiling"])
        .collect();
    for row in rows {
        let _ = write!(s, "| {row} |");
        for t in tasks {
            let v: Vec<f64> = runs
                .iter()
                .filter(|r| r.task == *t)
                .filter_map(|r| r.accuracy(row))
                .collect();
            let st = Stat::of(v);
            let _ = write!(s, " {:.3} ± {:.3} |", st.mean, st.std);
        }
        let st = Stat::of(per_run(runs, row));
        let _ = writeln!(s, " {:.3} ± {:.3} |", st.mean, st.std);
    }
    let mut chosen: BTreeMap<&str, usize> = BTreeMap::new();
    for r in runs {
        for (k, v) in &r.chosen {
            *chosen.entry(k).or_default() += v;
        }
    }
    let total: usize = chosen.values().sum();
    let list: Vec<String> = chosen
        .iter()
        .map(|(k, v)| format!("{k} {v} of {total}"))
        .collect();
    let _ = writeln!(
        s,
        "
The selection chose (outer folds): {}.",
        list.join(", ")
    );
    s
}

/// Every Table II row under the command hold-out: the paper's whole
/// protocol ([`crate::experiment`]) once per task, seed and fold, with the
/// fold's commands held out on **both** hands (the source test set and the
/// target test set are the trials of those commands; the rest is divided
/// as the paper's split divides it, except that every validation part is
/// made of whole commands: on the source hand, and within the refining
/// half and the from-scratch data on the target hand).
/// The rows' statistics are over the `seeds x k` (seed, fold) runs, not
/// pooled per seed; the ceilings are those of each fold's test trials.
///
/// # Errors
/// As [`crate::experiment::run_experiments`] and [`command_folds`].
pub fn table_under_holdout(
    trials: &TrialSet,
    cfg: &ExperimentConfig,
    k: usize,
    on_progress: &(dyn Fn(ExperimentProgress) + Sync),
) -> Result<crate::report::StudyResults> {
    use prefgrasp_transfer::TargetSplit;
    cfg.validate()?;
    let start = std::time::Instant::now();
    let tasks = task_columns(&trials.tasks());
    let mut jobs = Vec::new();
    for task in &tasks {
        let source = trials.to_dataset(|t| t.hand == cfg.source_hand && t.task == *task)?;
        let target = trials.to_dataset(|t| t.hand == cfg.target_hand && t.task == *task)?;
        if target.is_empty() {
            return Err(StudyError::Unusable {
                reason: format!("no trials of hand `{}` for `{task}`", cfg.target_hand),
            });
        }
        for &seed in &cfg.seeds {
            let folds = command_folds(&source, k, seed)?;
            for fold in folds {
                let held: BTreeSet<(u32, u32)> = fold
                    .iter()
                    .filter_map(|&i| source.group(i))
                    .map(|g| (g.task, g.command))
                    .collect();
                let is_held = |d: &RankingDataset, i: usize| {
                    d.group(i)
                        .is_some_and(|g| held.contains(&(g.task, g.command)))
                };
                // Source: the fold is the test set, validation on whole
                // commands of the rest.
                let s = grouped_split(cfg, &source, &fold, seed)?;
                // Target: the same commands held out; refining half and
                // full split as `RefineConfig::target_split` divides them.
                let test: Vec<usize> = (0..target.len()).filter(|&i| is_held(&target, i)).collect();
                let mut pool: Vec<usize> = (0..target.len())
                    .filter(|&i| !is_held(&target, i))
                    .collect();
                pool.shuffle(&mut StdRng::seed_from_u64(seed));
                let rc = &cfg.refine;
                let n_refine =
                    ((rc.fraction * target.len() as f64).round() as usize).min(pool.len());
                // Validation on whole commands of each part, as on the source.
                let divide = |part: &[usize]| -> Result<Split> {
                    let (train, validation) = target
                        .split_groups(part, GroupBy::Command, rc.validation_share, seed)
                        .map_err(|e| {
                            invalid(
                                "folds",
                                format!("too few target commands to validate on: {e}"),
                            )
                        })?;
                    Ok(Split {
                        train,
                        validation,
                        test: test.clone(),
                    })
                };
                let ts = TargetSplit {
                    refine: divide(&pool[..n_refine])?,
                    full: divide(&pool)?,
                };
                jobs.push((task.clone(), seed, Some((s, ts))));
            }
        }
    }
    let runs = parallel_map(&jobs, cfg.threads, on_progress, |(task, seed, given)| {
        crate::experiment::run_task_on_splits(cfg, trials, task, *seed, given)
    })?;
    let output = crate::experiment::ExperimentOutput {
        tasks,
        runs,
        flow: None,
    };
    Ok(crate::report::StudyResults::new(
        trials,
        None,
        cfg.clone(),
        output,
        start.elapsed().as_secs_f64(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use prefgrasp_model::GroupKey;

    fn toy() -> RankingDataset {
        let mut d = RankingDataset::new(3, 1).expect("dataset");
        for c in 0..6u32 {
            let f = [c as f64, 0.0, -(c as f64)];
            let r = if c < 3 { [1, 2, 3] } else { [3, 2, 1] };
            for s in 0..4u32 {
                d.push(&f, &r, GroupKey::new(s, c, 0)).expect("push");
            }
        }
        d
    }

    #[test]
    fn folds_hold_out_whole_commands_once() {
        let d = toy();
        let folds = command_folds(&d, 3, 7).expect("folds");
        let mut all: Vec<usize> = folds.concat();
        all.sort_unstable();
        assert_eq!(all, (0..d.len()).collect::<Vec<_>>());
        for f in &folds {
            let cmds: BTreeSet<u32> = f
                .iter()
                .filter_map(|&i| d.group(i))
                .map(|g| g.command)
                .collect();
            assert_eq!(cmds.len(), 2);
            assert_eq!(f.len(), 8);
        }
        assert!(command_folds(&d, 7, 0).is_err());
    }

    #[test]
    fn memorising_baseline_uses_the_nearest_training_command() {
        let d = toy();
        // Hold out command 1 (nearest training commands 0 and 2: order [1,2,3])
        // and command 4 (nearest 3 and 5: [3,2,1]).
        let test: Vec<usize> = (0..d.len())
            .filter(|&i| d.group(i).is_some_and(|g| g.command == 1 || g.command == 4))
            .collect();
        let train: Vec<usize> = (0..d.len()).filter(|i| !test.contains(i)).collect();
        assert_eq!(memorise_correct(&d, &train, &test), test.len());
        // Trained only on commands 3-5, command 1 is predicted [3,2,1]: wrong.
        let far: Vec<usize> = (0..d.len())
            .filter(|&i| d.group(i).is_some_and(|g| g.command >= 3 && g.command != 4))
            .collect();
        assert_eq!(memorise_correct(&d, &far, &test), 4);
    }
}
