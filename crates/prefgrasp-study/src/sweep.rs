//! The sweep: the paper's experiments on every scenario family of the
//! **simulated** study, and a verdict per family and claim of the paper
//! (issue 14).
//!
//! For each family ([`crate::families`]) the study is simulated once, the
//! paper's protocol ([`crate::experiment::run_experiments`]) runs on every
//! seed, and the learned models are also measured under the command
//! hold-out ([`crate::holdout`]) over several command draws. The claims are
//! the seven rows of the table "Comparison with the paper's Table II" in
//! `docs/results.md`, the first one under both splits and, under the
//! command hold-out, for the paper's SMUWT and for the model
//! [`prefgrasp_model::select()`] chooses ([`CLAIMS`]).
//!
//! # The verdict rule
//!
//! Every claim is judged from per-run numbers (each the average over the
//! tasks of one run: a seed of the random split, a (command draw, fold
//! seed) pair of the hold-out) by one comparison, written once in
//! [`compare`]: a per-run difference `d`, oriented so that positive is the
//! claim's direction, is **better** if `mean(d) - std(d) > margin`,
//! **worse** if `mean(d) + std(d) < -margin`, otherwise a **tie** (std:
//! sample standard deviation over the runs; margin [`ACCURACY_MARGIN`] =
//! 0.01 for accuracies, 0 for stability figures). Then, per claim
//! ([`judge`]):
//!
//! 1. *learns* (both splits): the gap `ceiling - SMUWT` (3-finger) is
//!    **holds** if `mean + std <= ` [`CEILING_GAP`] (0.05), **does not hold**
//!    if `mean - std > 0.05`; under the command hold-out, holding also needs
//!    SMUWT better than the memorising baseline, and the memorising
//!    baseline better than SMUWT is *does not hold*. The same rule judges
//!    the selected model (`learns_new_commands_selected`), with the
//!    selected model in SMUWT's place.
//! 2. *stable*: baseline minus SMUWT of the degradation `D` and of the
//!    variance: both better and SMUWT better than the more stable of SMUPA
//!    and SMUPE in `D` → holds; any worse → does not hold.
//! 3. *direct drops*: SMUWT (3-finger) minus direct transfer (2-finger).
//! 4. *transfer beats direct*: the mean of TrPW, TrNW and TrEW right after
//!    transfer minus direct transfer.
//! 5. *refining recovers*: the mean refined model (after Direct, TrPW, TrNW,
//!    TrEW) minus direct transfer better and minus the from-scratch model
//!    on all data not worse → holds; either worse → does not hold.
//! 6. *transfer makes half enough*: the mean refined model minus the
//!    from-scratch model on the same half.
//! 7. *TrEW best*: refined after TrEW minus the best of refined after
//!    Direct, TrPW, TrNW.
//!
//! For 3, 4, 6 and 7: better → holds, worse → does not hold, tie → not
//! shown. Everything else is *not shown*. The rule does not look at the
//! family.

use std::fmt::Write as _;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{Result, StudyError, invalid};
use crate::experiment::{ExperimentConfig, ExperimentOutput, ExperimentProgress, Stat, TaskRun};
use crate::families::ScenarioFamily;
use crate::holdout::{HoldoutConfig, HoldoutRun, command_holdout_draws, per_run};
use crate::report::StudyResults;

/// The margin of an accuracy comparison in [`compare`].
pub const ACCURACY_MARGIN: f64 = 0.01;
/// How close to the ceiling the learned model must be for *learns*.
pub const CEILING_GAP: f64 = 0.05;

/// The claims (id, the paper's words), in column order: the seven rows of
/// `docs/results.md`'s comparison table, *learns* under both splits.
pub const CLAIMS: [(&str, &str); 9] = [
    (
        "learns",
        "the 3-finger model learns the preferences (random trial split)",
    ),
    (
        "learns_new_commands",
        "the 3-finger model learns the preferences (command hold-out)",
    ),
    (
        "learns_new_commands_selected",
        "the selected 3-finger model learns the preferences (command hold-out)",
    ),
    (
        "stable",
        "SMU trains more stably than the baseline; SMUWT the most stable",
    ),
    ("direct_drops", "direct transfer drops the accuracy"),
    (
        "transfer_beats_direct",
        "the transfer methods (TrPW, TrNW, TrEW) beat direct transfer",
    ),
    (
        "refining_recovers",
        "refining recovers the accuracy, comparable with a target model from scratch",
    ),
    (
        "transfer_makes_half_enough",
        "transfer is what makes half the data enough",
    ),
    ("trew_best", "TrEW + SMUWT is the best combination"),
];

/// A verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The numbers support the claim.
    Holds,
    /// The numbers contradict it.
    DoesNotHold,
    /// The numbers cannot tell.
    NotShown,
}

impl Verdict {
    /// `holds`, `does_not_hold`, `not_shown`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Holds => "holds",
            Self::DoesNotHold => "does_not_hold",
            Self::NotShown => "not_shown",
        }
    }
}

/// The outcome of one comparison ([`compare`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// `mean - std > margin`.
    Better,
    /// `mean + std < -margin`.
    Worse,
    /// Neither.
    Tie,
}

/// The one comparison of the verdict rule: a per-seed difference `d`
/// (positive = the claim's direction) against `margin`.
pub fn compare(d: &Stat, margin: f64) -> Side {
    if d.mean - d.std > margin {
        Side::Better
    } else if d.mean + d.std < -margin {
        Side::Worse
    } else {
        Side::Tie
    }
}

fn by_side(s: Side) -> Verdict {
    match s {
        Side::Better => Verdict::Holds,
        Side::Worse => Verdict::DoesNotHold,
        Side::Tie => Verdict::NotShown,
    }
}

/// A named number of a cell (mean ± std over seeds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quantity {
    /// What it is (`"SMUWT"`, `"ceiling - SMUWT"`, ...).
    pub name: String,
    /// Its statistics over the seeds.
    pub stat: Stat,
}

/// Per-seed inputs of the verdict rule: every vector has one value per
/// seed (the average over the tasks of that seed).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ClaimInputs {
    /// 3-finger SMUWT, random split.
    pub smuwt: Vec<f64>,
    /// 3-finger ceiling of the same test trials.
    pub source_ceiling: Vec<f64>,
    /// 3-finger SMUWT under the command hold-out, one value per (draw,
    /// fold seed) run.
    pub holdout_smuwt: Vec<f64>,
    /// The memorising baseline under the command hold-out, per run.
    pub holdout_memorise: Vec<f64>,
    /// The ceiling of the held-out trials, per run.
    pub holdout_ceiling: Vec<f64>,
    /// The selected model under the command hold-out, per run.
    #[serde(default)]
    pub holdout_selected: Vec<f64>,
    /// Degradation `D` of the baseline, SMUPA, SMUPE, SMUWT.
    pub degradation: [Vec<f64>; 4],
    /// Variance from epoch 2 of the baseline, SMUPA, SMUPE, SMUWT.
    pub variance: [Vec<f64>; 4],
    /// 2-finger accuracy right after transfer: Direct, TrPW, TrNW, TrEW.
    pub after_transfer: [Vec<f64>; 4],
    /// 2-finger accuracy refined after Direct, TrPW, TrNW, TrEW.
    pub refined: [Vec<f64>; 4],
    /// 2-finger from scratch, all non-test data.
    pub scratch_all: Vec<f64>,
    /// 2-finger from scratch, the refining half.
    pub scratch_half: Vec<f64>,
    /// 2-finger ceiling of the common test trials.
    pub target_ceiling: Vec<f64>,
}

/// One cell of the sweep: a family and a claim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClaimCell {
    /// The family preset.
    pub family: String,
    /// The claim id ([`CLAIMS`]).
    pub claim: String,
    /// The split: `"random"` (the paper's) or `"command"` (hold-out).
    pub split: String,
    /// The verdict.
    pub verdict: Verdict,
    /// The numbers behind it.
    pub numbers: Vec<Quantity>,
    /// The ceiling of the test trials the claim is scored on.
    pub ceiling: Option<Stat>,
    /// Why the verdict is what it is, in words (the hold-out claims).
    #[serde(default)]
    pub why: String,
}

const TRANSFER: [&str; 4] = ["Direct", "TrPW", "TrNW", "TrEW"];
const SOURCE: [&str; 4] = ["Baseline", "SMUPA", "SMUPE", "SMUWT"];

fn diff(a: &[f64], b: &[f64]) -> Stat {
    Stat::of(a.iter().zip(b).map(|(x, y)| x - y).collect())
}

fn mean_of(rows: &[&Vec<f64>]) -> Vec<f64> {
    let n = rows.iter().map(|r| r.len()).min().unwrap_or(0);
    (0..n)
        .map(|i| rows.iter().map(|r| r[i]).sum::<f64>() / rows.len().max(1) as f64)
        .collect()
}

fn q(name: &str, v: &[f64]) -> Quantity {
    Quantity {
        name: name.to_owned(),
        stat: Stat::of(v.to_vec()),
    }
}

fn qd(name: &str, d: Stat) -> Quantity {
    Quantity {
        name: name.to_owned(),
        stat: d,
    }
}

/// The verdict rule (module docs): one [`ClaimCell`] per [`CLAIMS`] entry.
pub fn judge(family: &str, x: &ClaimInputs) -> Vec<ClaimCell> {
    let cell = |claim: &str, split: &str, verdict, numbers, ceiling: Option<&[f64]>| ClaimCell {
        family: family.to_owned(),
        claim: claim.to_owned(),
        split: split.to_owned(),
        verdict,
        numbers,
        ceiling: ceiling.map(|c| Stat::of(c.to_vec())),
        why: String::new(),
    };
    let gap_verdict = |gap: &Stat| {
        if gap.mean + gap.std <= CEILING_GAP {
            Verdict::Holds
        } else if gap.mean - gap.std > CEILING_GAP {
            Verdict::DoesNotHold
        } else {
            Verdict::NotShown
        }
    };
    let mut out = Vec::new();
    // 1. learns, random split.
    let gap = diff(&x.source_ceiling, &x.smuwt);
    out.push(cell(
        "learns",
        "random",
        gap_verdict(&gap),
        vec![q("SMUWT", &x.smuwt), qd("ceiling - SMUWT", gap)],
        Some(&x.source_ceiling),
    ));
    // 1'. learns, command hold-out: SMUWT, then the selected model.
    for (claim, name, model) in [
        ("learns_new_commands", "SMUWT", &x.holdout_smuwt),
        (
            "learns_new_commands_selected",
            "selected",
            &x.holdout_selected,
        ),
    ] {
        let gap = diff(&x.holdout_ceiling, model);
        let vs_memo = diff(model, &x.holdout_memorise);
        let memo = compare(&vs_memo, ACCURACY_MARGIN);
        let g = gap_verdict(&gap);
        let v = match (g, memo) {
            (_, Side::Worse) | (Verdict::DoesNotHold, _) => Verdict::DoesNotHold,
            (Verdict::Holds, Side::Better) => Verdict::Holds,
            _ => Verdict::NotShown,
        };
        let mut why = Vec::new();
        match g {
            Verdict::Holds => why.push(format!(
                "within {CEILING_GAP} of the ceiling (gap {:.3} ± {:.3})",
                gap.mean, gap.std
            )),
            Verdict::DoesNotHold => why.push(format!(
                "too far from the ceiling (gap {:.3} ± {:.3} > {CEILING_GAP})",
                gap.mean, gap.std
            )),
            Verdict::NotShown => why.push(format!(
                "the gap to the ceiling {:.3} ± {:.3} straddles {CEILING_GAP}",
                gap.mean, gap.std
            )),
        }
        why.push(match memo {
            Side::Better => format!(
                "better than memorising ({:+.3} ± {:.3})",
                vs_memo.mean, vs_memo.std
            ),
            Side::Worse => format!(
                "worse than memorising ({:+.3} ± {:.3})",
                vs_memo.mean, vs_memo.std
            ),
            Side::Tie => format!(
                "not clearly better than memorising ({:+.3} ± {:.3})",
                vs_memo.mean, vs_memo.std
            ),
        });
        let mut c = cell(
            claim,
            "command",
            v,
            vec![
                q(name, model),
                q("memorising baseline", &x.holdout_memorise),
                qd(&format!("ceiling - {name}"), gap),
                qd(&format!("{name} - memorising"), vs_memo),
            ],
            Some(&x.holdout_ceiling),
        );
        c.why = why.join("; ");
        out.push(c);
    }
    // 2. stable.
    let [d_base, d_pa, d_pe, d_wt] = &x.degradation;
    let [v_base, _, _, v_wt] = &x.variance;
    let dd = diff(d_base, d_wt);
    let dv = diff(v_base, v_wt);
    let best_other: Vec<f64> = d_pa.iter().zip(d_pe).map(|(a, b)| a.min(*b)).collect();
    let dw = diff(&best_other, d_wt);
    let (sd, sv, sw) = (compare(&dd, 0.0), compare(&dv, 0.0), compare(&dw, 0.0));
    let v = if [sd, sv, sw].contains(&Side::Worse) {
        Verdict::DoesNotHold
    } else if [sd, sv, sw] == [Side::Better; 3] {
        Verdict::Holds
    } else {
        Verdict::NotShown
    };
    out.push(cell(
        "stable",
        "random",
        v,
        vec![
            q("D baseline", d_base),
            q("D SMUWT", d_wt),
            qd("D: min(SMUPA, SMUPE) - SMUWT", dw),
            q("variance baseline", v_base),
            q("variance SMUWT", v_wt),
        ],
        None,
    ));
    // 3. direct drops.
    let [direct, pw, nw, ew] = &x.after_transfer;
    let d = diff(&x.smuwt, direct);
    out.push(cell(
        "direct_drops",
        "random",
        by_side(compare(&d, ACCURACY_MARGIN)),
        vec![
            q("3-finger SMUWT", &x.smuwt),
            q("direct transfer", direct),
            qd("SMUWT - direct", d),
        ],
        Some(&x.target_ceiling),
    ));
    // 4. transfer beats direct.
    let methods = mean_of(&[pw, nw, ew]);
    let d = diff(&methods, direct);
    out.push(cell(
        "transfer_beats_direct",
        "random",
        by_side(compare(&d, ACCURACY_MARGIN)),
        vec![
            q("direct transfer", direct),
            q("TrPW", pw),
            q("TrNW", nw),
            q("TrEW", ew),
            qd("mean(TrPW, TrNW, TrEW) - direct", d),
        ],
        Some(&x.target_ceiling),
    ));
    // 5. refining recovers.
    let refined = mean_of(&x.refined.iter().collect::<Vec<_>>());
    let d1 = diff(&refined, direct);
    let d2 = diff(&refined, &x.scratch_all);
    let (s1, s2) = (compare(&d1, ACCURACY_MARGIN), compare(&d2, ACCURACY_MARGIN));
    let v = if s1 == Side::Worse || s2 == Side::Worse {
        Verdict::DoesNotHold
    } else if s1 == Side::Better {
        Verdict::Holds
    } else {
        Verdict::NotShown
    };
    out.push(cell(
        "refining_recovers",
        "random",
        v,
        vec![
            q("refined (mean of 4)", &refined),
            q("from scratch, all data", &x.scratch_all),
            qd("refined - direct", d1),
            qd("refined - scratch all", d2),
        ],
        Some(&x.target_ceiling),
    ));
    // 6. transfer makes half enough.
    let d = diff(&refined, &x.scratch_half);
    out.push(cell(
        "transfer_makes_half_enough",
        "random",
        by_side(compare(&d, ACCURACY_MARGIN)),
        vec![
            q("refined (mean of 4)", &refined),
            q("from scratch, same half", &x.scratch_half),
            qd("refined - scratch half", d),
        ],
        Some(&x.target_ceiling),
    ));
    // 7. TrEW best.
    let [r_direct, r_pw, r_nw, r_ew] = &x.refined;
    let best: Vec<f64> = (0..r_ew.len())
        .map(|i| {
            [r_direct, r_pw, r_nw]
                .iter()
                .filter_map(|r| r.get(i).copied())
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let d = diff(r_ew, &best);
    out.push(cell(
        "trew_best",
        "random",
        by_side(compare(&d, ACCURACY_MARGIN)),
        vec![
            q("refined after TrEW", r_ew),
            q("best refined of Direct, TrPW, TrNW", &best),
            qd("TrEW - best other", d),
        ],
        Some(&x.target_ceiling),
    ));
    out
}

/// Per-seed averages over the tasks of `f` on the runs.
fn per_seed(runs: &[TaskRun], seeds: &[u64], f: impl Fn(&TaskRun) -> Option<f64>) -> Vec<f64> {
    seeds
        .iter()
        .map(|s| {
            let v: Vec<f64> = runs
                .iter()
                .filter(|r| r.seed == *s)
                .filter_map(&f)
                .collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        })
        .collect()
}

/// The verdict rule's inputs from an experiment output and a hold-out.
///
/// # Errors
/// [`StudyError::Unusable`] if a method the claims need (`Baseline`,
/// `SMUPA`, `SMUPE`, `SMUWT`, `Direct`, `TrPW`, `TrNW`, `TrEW`) is missing.
pub fn claim_inputs(
    output: &ExperimentOutput,
    holdout: &[HoldoutRun],
    seeds: &[u64],
) -> Result<ClaimInputs> {
    let runs = &output.runs;
    let missing = |m: &str| StudyError::Unusable {
        reason: format!("the sweep's claims need method `{m}`"),
    };
    if let Some(r) = runs.first() {
        for m in SOURCE {
            if !r.source.iter().any(|s| s.method == m) {
                return Err(missing(m));
            }
        }
        for m in TRANSFER {
            if !r.transfer.iter().any(|s| s.method == m) {
                return Err(missing(m));
            }
        }
    }
    let src = |m: &'static str, f: fn(&crate::experiment::RunResult) -> f64| {
        per_seed(runs, seeds, move |r| {
            r.source.iter().find(|s| s.method == m).map(f)
        })
    };
    let tr = |m: &'static str, refined: bool| {
        per_seed(runs, seeds, move |r| {
            r.transfer.iter().find(|t| t.method == m).map(|t| {
                if refined {
                    t.refined.test.accuracy
                } else {
                    t.after_transfer.accuracy
                }
            })
        })
    };
    Ok(ClaimInputs {
        smuwt: src("SMUWT", |s| s.test.accuracy),
        source_ceiling: per_seed(runs, seeds, |r| Some(r.source_ceiling)),
        holdout_smuwt: per_run(holdout, "SMUWT-SE"),
        holdout_memorise: per_run(holdout, "memorising baseline"),
        holdout_ceiling: per_run(holdout, "ceiling"),
        holdout_selected: per_run(holdout, "selected"),
        degradation: SOURCE.map(|m| src(m, |s| s.stability.degradation)),
        variance: SOURCE.map(|m| src(m, |s| s.stability.variance)),
        after_transfer: TRANSFER.map(|m| tr(m, false)),
        refined: TRANSFER.map(|m| tr(m, true)),
        scratch_all: per_seed(runs, seeds, |r| Some(r.scratch.test.accuracy)),
        scratch_half: per_seed(runs, seeds, |r| Some(r.scratch_half.test.accuracy)),
        target_ceiling: per_seed(runs, seeds, |r| Some(r.target_ceiling)),
    })
}

/// Settings of [`run_sweep`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// The family presets, in row order.
    pub families: Vec<ScenarioFamily>,
    /// The experiments run on each.
    pub experiment: ExperimentConfig,
    /// The command hold-out (folds, command draws, the selection).
    #[serde(default)]
    pub holdout: HoldoutConfig,
    /// Whether this is a quick run (recorded in the outputs).
    pub quick: bool,
}

impl SweepConfig {
    /// Every preset ([`ScenarioFamily::all`]), the default experiments
    /// ([`ExperimentConfig::quick`] when `quick`) over seeds `0..seeds`
    /// (default 5, or 1 when quick), the default hold-out
    /// ([`HoldoutConfig::default`]: 6 folds, 5 command draws each with one
    /// fold seed, the selection over the linear penalties:
    /// [`HoldoutConfig::sweep`]; [`HoldoutConfig::quick`] when quick).
    pub fn new(quick: bool, seeds: Option<u64>) -> Self {
        let mut experiment = if quick {
            ExperimentConfig::quick()
        } else {
            ExperimentConfig::default()
        };
        if let Some(n) = seeds {
            experiment.seeds = (0..n).collect();
        }
        Self {
            families: ScenarioFamily::all(),
            experiment,
            holdout: if quick {
                HoldoutConfig::quick()
            } else {
                HoldoutConfig::sweep()
            },
            quick,
        }
    }

    /// Checks every family and the experiments before any work.
    ///
    /// # Errors
    /// [`StudyError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.families.is_empty() {
            return Err(invalid("families", "at least one family is needed"));
        }
        for f in &self.families {
            f.validate()?;
            let folds = self.holdout.folds;
            if f.simulation.commands_per_task < folds {
                return Err(invalid(
                    "holdout.folds",
                    format!(
                        "{folds} folds need at least {folds} commands per task ({} has {})",
                        f.name, f.simulation.commands_per_task
                    ),
                ));
            }
        }
        self.holdout.validate()?;
        self.experiment.validate()
    }
}

/// What a sweep reports while it works.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepProgress {
    /// Index of the family in [`SweepConfig::families`].
    pub family: usize,
    /// Protocols (task x seed runs and hold-out folds) of this family done.
    pub done: usize,
    /// Protocols of this family in all.
    pub total: usize,
}

/// One family's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyResult {
    /// The preset.
    pub family: ScenarioFamily,
    /// Table II under the paper's random split.
    pub table: Vec<crate::report::TableRow>,
    /// The command hold-out of the learned model, per task and seed.
    pub holdout: Vec<HoldoutRun>,
    /// The verdict rule's inputs.
    pub inputs: ClaimInputs,
    /// Measured share of uniformly random rankings in the trials.
    pub random_share: f64,
    /// Wall seconds of this family.
    pub seconds: f64,
}

/// The outcome of [`run_sweep`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResults {
    /// Always `"SIMULATED"`: every number comes from simulated evaluators.
    pub source: String,
    /// The settings.
    pub config: SweepConfig,
    /// The claims (id, words), in column order.
    pub claims: Vec<(String, String)>,
    /// Per family.
    pub families: Vec<FamilyResult>,
    /// One per family and claim, family-major.
    pub cells: Vec<ClaimCell>,
    /// Wall seconds of the whole sweep.
    pub seconds: f64,
}

/// Runs the sweep: every family simulated, the paper's experiments and the
/// command hold-out on each, the verdicts (module docs). Families run one
/// after the other, each family's protocols in parallel.
///
/// # Errors
/// [`SweepConfig::validate`]'s errors before any work, then the
/// simulation's and experiments' errors.
pub fn run_sweep(
    cfg: &SweepConfig,
    on_progress: &(dyn Fn(SweepProgress) + Sync),
) -> Result<SweepResults> {
    cfg.validate()?;
    let start = Instant::now();
    let mut families = Vec::new();
    let mut cells = Vec::new();
    let seeds = &cfg.experiment.seeds;
    // Scenarios (commands, proposals, features) by what makes them: the
    // families share them, only the rankings differ.
    let scenarios: std::sync::Mutex<Vec<(String, crate::scenario::Scenario)>> =
        std::sync::Mutex::new(Vec::new());
    let scenario_of = |f: &ScenarioFamily| -> Result<Option<crate::scenario::Scenario>> {
        let s = &f.simulation;
        let key = serde_json::to_string(&(
            s.command_seed,
            s.commands_per_task,
            s.image_side,
            &s.execution,
        ))
        .unwrap_or_default();
        if let Ok(cache) = scenarios.lock()
            && let Some((_, sc)) = cache.iter().find(|(k, _)| *k == key)
        {
            return Ok(Some(sc.clone()));
        }
        let sim = f.simulate()?;
        if let Ok(mut cache) = scenarios.lock() {
            cache.push((key, sim.simulation.scenario.clone()));
        }
        Ok(Some(sim.simulation.scenario))
    };
    let memo = crate::holdout::HoldoutMemo::default();
    for (fi, family) in cfg.families.iter().enumerate() {
        let t0 = Instant::now();
        let sim = match scenario_of(family)? {
            Some(sc) => family.rank(sc)?,
            None => family.simulate()?,
        };
        let trials = &sim.simulation.trials;
        let tasks = trials.tasks().len();
        let runs = tasks * seeds.len();
        let total = runs + tasks * cfg.holdout.runs(seeds).len() * cfg.holdout.folds;
        on_progress(SweepProgress {
            family: fi,
            done: 0,
            total,
        });
        let output = crate::experiment::run_experiments(trials, &cfg.experiment, &|p| {
            on_progress(SweepProgress {
                family: fi,
                done: p.done,
                total,
            })
        })?;
        let holdout = command_holdout_draws(
            family,
            Some(trials),
            &cfg.experiment,
            &cfg.holdout,
            &scenario_of,
            Some(&memo),
            &|p: ExperimentProgress| {
                on_progress(SweepProgress {
                    family: fi,
                    done: runs + p.done,
                    total,
                })
            },
        )?;
        let inputs = claim_inputs(&output, &holdout, seeds)?;
        cells.extend(judge(&family.name, &inputs));
        let n = sim.trace.random.len().max(1) as f64;
        let random_share = sim.trace.random.iter().filter(|r| **r).count() as f64 / n;
        let results = StudyResults::new(
            trials,
            Some(family.simulation.clone()),
            cfg.experiment.clone(),
            output,
            0.0,
        );
        families.push(FamilyResult {
            family: family.clone(),
            table: results.table,
            holdout,
            inputs,
            random_share,
            seconds: t0.elapsed().as_secs_f64(),
        });
    }
    Ok(SweepResults {
        source: "SIMULATED".into(),
        config: cfg.clone(),
        claims: CLAIMS
            .iter()
            .map(|(a, b)| ((*a).to_owned(), (*b).to_owned()))
            .collect(),
        families,
        cells,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn pm(s: &Stat) -> String {
    format!("{:.3} ± {:.3}", s.mean, s.std)
}

impl SweepResults {
    /// The cell of a family and claim.
    pub fn cell(&self, family: &str, claim: &str) -> Option<&ClaimCell> {
        self.cells
            .iter()
            .find(|c| c.family == family && c.claim == claim)
    }

    /// The report in Markdown: the verdict table, the numbers of every
    /// cell, the hold-out table.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let seeds = self.config.experiment.seeds.len();
        let _ = writeln!(
            s,
            "# Sweep over the scenario families of the SIMULATED study\n\n\
             **Every number here comes from SIMULATED evaluators, not from people.** \
             {} families x {} claims, {} seed(s){}, command hold-out with {} folds over {}; {:.1} s wall.\n",
            self.families.len(),
            self.claims.len(),
            seeds,
            if self.config.quick {
                ", QUICK settings"
            } else {
                ""
            },
            self.config.holdout.folds,
            self.config
                .holdout
                .spread_source(self.config.experiment.seeds.len()),
            self.seconds
        );
        let _ = writeln!(s, "Claims:\n");
        for (id, words) in &self.claims {
            let _ = writeln!(s, "- `{id}`: {words}");
        }
        let _ = writeln!(
            s,
            "\nVerdict rule (`prefgrasp_study::sweep`, written once): a per-run difference d in the \
             claim's direction (runs: seeds of the random split; (command draw, fold seed) pairs of \
             the hold-out) is better if mean - std > margin (0.01 for accuracies, 0 for stability), \
             worse if mean + std < -margin, else a tie; `learns` holds if ceiling - model has \
             mean + std <= 0.05 (and, under the command hold-out, the model beats the memorising \
             baseline; `learns_new_commands` judges SMUWT, `learns_new_commands_selected` the \
             selected model).\n"
        );
        let _ = write!(s, "| family |");
        for (id, _) in &self.claims {
            let _ = write!(s, " {id} |");
        }
        let _ = write!(s, "\n|---|");
        for _ in &self.claims {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s);
        for f in &self.families {
            let _ = write!(s, "| {} |", f.family.name);
            for (id, _) in &self.claims {
                let v = self
                    .cell(&f.family.name, id)
                    .map_or("-", |c| c.verdict.name());
                let _ = write!(s, " {v} |");
            }
            let _ = writeln!(s);
        }
        let _ = writeln!(
            s,
            "\n## The numbers behind each cell (mean ± std over seeds)\n"
        );
        for f in &self.families {
            let _ = writeln!(
                s,
                "### {}\n\n{} (measured share of random rankings {:.3}; {:.1} s)\n",
                f.family.name, f.family.hypothesis, f.random_share, f.seconds
            );
            let _ = writeln!(
                s,
                "| claim | verdict | numbers | ceiling |\n|---|---|---|---|"
            );
            for c in self.cells.iter().filter(|c| c.family == f.family.name) {
                let nums: Vec<String> = c
                    .numbers
                    .iter()
                    .map(|q| format!("{} {}", q.name, pm(&q.stat)))
                    .collect();
                let verdict = if c.why.is_empty() {
                    c.verdict.name().to_owned()
                } else {
                    format!("{}: {}", c.verdict.name(), c.why)
                };
                let _ = writeln!(
                    s,
                    "| {} ({}) | {} | {} | {} |",
                    c.claim,
                    c.split,
                    verdict,
                    nums.join("; "),
                    c.ceiling.as_ref().map_or("-".into(), pm)
                );
            }
            let _ = writeln!(s);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compare_is_three_valued() {
        assert_eq!(compare(&Stat::of(vec![0.05, 0.07]), 0.01), Side::Better);
        assert_eq!(compare(&Stat::of(vec![-0.05, -0.07]), 0.01), Side::Worse);
        assert_eq!(compare(&Stat::of(vec![0.1, -0.1]), 0.01), Side::Tie);
        assert_eq!(compare(&Stat::of(vec![0.005]), 0.01), Side::Tie);
    }
}
