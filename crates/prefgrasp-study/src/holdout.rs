//! Generalisation to new commands: the learned model under a **command
//! hold-out** beside the paper's random trial split (issue 14).
//!
//! The paper splits *trials* at random, so every test command also appears
//! in training (ranked by other evaluators): a model that memorised each
//! command's majority order would reach the ceiling. Here the source hand's
//! data of each task is cut into `k` folds of whole commands (`k = 6`: 3 of
//! the 18 commands of a task per fold, commands dealt in a seeded order);
//! each fold in turn is the test set, the rest is training and validation
//! (the validation share of the paper's split, at random). For every fold
//! this measures
//!
//! - the learned model (SMUWT, the experiment's settings) on the held-out
//!   trials;
//! - the **ceiling** of the held-out trials (per-command majority order on
//!   them, [`crate::ceiling::ceiling_on`]);
//! - a **memorising baseline**: each held-out trial is predicted by the
//!   majority order of the training command nearest to its command in
//!   feature space (features standardised on the training trials).
//!
//! Per task and seed the folds are pooled (correct predictions over all
//! held-out trials), so each command is tested exactly once per seed.

use std::collections::{BTreeMap, BTreeSet};

use prefgrasp_model::{Normaliser, PreferenceModel, RankingDataset, SmuMetric, Split};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::ceiling::ceiling_on;
use crate::error::{Result, StudyError, invalid};
use crate::experiment::{ExperimentConfig, ExperimentProgress, parallel_map, task_columns};
use crate::trial::TrialSet;

/// The number of folds of the protocol (3 of 18 commands per fold).
pub const DEFAULT_FOLDS: usize = 6;

/// One task and seed under the command hold-out, pooled over the folds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoldoutRun {
    /// The task.
    pub task: String,
    /// The seed.
    pub seed: u64,
    /// Held-out trials (all of the task's trials, each tested once).
    pub trials: usize,
    /// Exact-order accuracy of the learned model (SMUWT).
    pub learned: f64,
    /// Exact-order accuracy of the memorising baseline.
    pub memorise: f64,
    /// The ceiling (per-command majority order of the held-out trials).
    pub ceiling: f64,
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

/// One fold's counts: (held-out trials, learned correct, memorise correct,
/// ceiling agreements).
type FoldCounts = (usize, f64, usize, f64);

fn run_fold(
    cfg: &ExperimentConfig,
    data: &RankingDataset,
    test: &[usize],
    seed: u64,
) -> Result<FoldCounts> {
    let held: BTreeSet<usize> = test.iter().copied().collect();
    let mut rest: Vec<usize> = (0..data.len()).filter(|i| !held.contains(i)).collect();
    rest.shuffle(&mut StdRng::seed_from_u64(seed));
    let f = cfg.fractions;
    let share = f.validation / (f.train + f.validation).max(1e-12);
    let n_val =
        ((share * rest.len() as f64).round() as usize).clamp(1, rest.len().saturating_sub(1));
    let mut split = Split {
        train: rest[n_val..].to_vec(),
        validation: rest[..n_val].to_vec(),
        test: test.to_vec(),
    };
    split.train.sort_unstable();
    split.validation.sort_unstable();
    split.test.sort_unstable();
    let train = data.subset(&split.train)?;
    let initial = PreferenceModel::new(data.strategies(), data.features(), &cfg.hidden, seed)?
        .with_normaliser(Some(Normaliser::fit(&train)?))?;
    let out = cfg
        .smu(SmuMetric::WeightTendency, seed)
        .fit(&initial, data, &split)?;
    let learned = out.model.evaluate(&data.subset(test)?)?.accuracy * test.len() as f64;
    let seen: Vec<usize> = split
        .train
        .iter()
        .chain(&split.validation)
        .copied()
        .collect();
    let memorise = memorise_correct(data, &seen, test);
    let ceiling = ceiling_on(data, test) * test.len() as f64;
    Ok((test.len(), learned, memorise, ceiling))
}

/// The learned model, the memorising baseline and the ceiling under a
/// `k`-fold command hold-out on the source hand, for every task and seed
/// of `cfg` (folds run in parallel on [`ExperimentConfig::threads`]).
///
/// # Errors
/// [`StudyError::InvalidConfig`] for the config or too few commands,
/// [`StudyError::Unusable`] for a missing source hand, and the model
/// crate's errors.
pub fn command_holdout(
    trials: &TrialSet,
    cfg: &ExperimentConfig,
    k: usize,
    on_progress: &(dyn Fn(ExperimentProgress) + Sync),
) -> Result<Vec<HoldoutRun>> {
    cfg.validate()?;
    if !trials.hands().contains(&cfg.source_hand) {
        return Err(StudyError::Unusable {
            reason: format!("no trials of hand `{}`", cfg.source_hand),
        });
    }
    let tasks = task_columns(&trials.tasks());
    let mut data = Vec::new();
    for task in &tasks {
        data.push(trials.to_dataset(|t| t.hand == cfg.source_hand && t.task == *task)?);
    }
    let mut jobs = Vec::new();
    for (t, d) in data.iter().enumerate() {
        for &seed in &cfg.seeds {
            for fold in command_folds(d, k, seed)? {
                jobs.push((t, seed, fold));
            }
        }
    }
    let counts = parallel_map(&jobs, cfg.threads, on_progress, |(t, seed, fold)| {
        run_fold(cfg, &data[*t], fold, *seed)
    })?;
    let mut pooled: BTreeMap<(usize, u64), FoldCounts> = BTreeMap::new();
    for ((t, seed, _), c) in jobs.iter().zip(counts) {
        let e = pooled.entry((*t, *seed)).or_insert((0, 0.0, 0, 0.0));
        e.0 += c.0;
        e.1 += c.1;
        e.2 += c.2;
        e.3 += c.3;
    }
    Ok(pooled
        .into_iter()
        .map(|((t, seed), (n, learned, memorise, ceiling))| {
            let n_f = n.max(1) as f64;
            HoldoutRun {
                task: tasks[t].clone(),
                seed,
                trials: n,
                learned: learned / n_f,
                memorise: memorise as f64 / n_f,
                ceiling: ceiling / n_f,
            }
        })
        .collect())
}

/// Every Table II row under the command hold-out: the paper's whole
/// protocol ([`crate::experiment`]) once per task, seed and fold, with the
/// fold's commands held out on **both** hands (the source test set and the
/// target test set are the trials of those commands; the rest is divided
/// as the paper's split divides it: validation at random on the source
/// hand, the refining half and the from-scratch data on the target hand).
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
                // Source: the fold is the test set, validation at random.
                let mut rest: Vec<usize> = (0..source.len())
                    .filter(|&i| !is_held(&source, i))
                    .collect();
                rest.shuffle(&mut StdRng::seed_from_u64(seed));
                let f = cfg.fractions;
                let share = f.validation / (f.train + f.validation).max(1e-12);
                let n_val = ((share * rest.len() as f64).round() as usize)
                    .clamp(1, rest.len().saturating_sub(1));
                let mut s = Split {
                    train: rest[n_val..].to_vec(),
                    validation: rest[..n_val].to_vec(),
                    test: fold.clone(),
                };
                s.train.sort_unstable();
                s.validation.sort_unstable();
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
                let divide = |part: &[usize]| -> Result<Split> {
                    let n_val = ((rc.validation_share * part.len() as f64).round() as usize).max(1);
                    if part.len() < n_val + 1 {
                        return Err(invalid(
                            "folds",
                            "too few target trials to train and validate on",
                        ));
                    }
                    let mut s = Split {
                        train: part[n_val..].to_vec(),
                        validation: part[..n_val].to_vec(),
                        test: test.clone(),
                    };
                    s.train.sort_unstable();
                    s.validation.sort_unstable();
                    Ok(s)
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
