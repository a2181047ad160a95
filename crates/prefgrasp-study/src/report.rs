//! Results as data and as a report: Table II, the Fig. 4 stability
//! figures, the ranking flow of Fig. 7, and the whole report in Markdown.
//! The SVG plots are in [`crate::plot`].

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::ceiling::Agreement;
use crate::error::{Result, StudyError};
use crate::experiment::{ExperimentConfig, ExperimentOutput, RankingFlow, Stat, TaskRun, by_task};
use crate::simulate::SimulationConfig;
use crate::trial::{SourceKind, TrialSet, TrialSource};

pub use crate::scenario::{hand_title, task_title};

/// One table cell of one run: accuracy, least-preferred accuracy, ceiling.
type Cell = (f64, Option<f64>, f64);

/// One row of Table II.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// The row's label.
    pub label: String,
    /// The hand it is scored on.
    pub hand: String,
    /// Exact-order test accuracy per task (column order of
    /// [`StudyResults::tasks`]) over the seeds.
    pub accuracy: Vec<Stat>,
    /// The average over tasks (per seed, then over seeds).
    pub average: Stat,
    /// Least-preferred ("flexible") accuracy per task (absent for the
    /// ceiling rows).
    pub least_preferred: Option<Vec<Stat>>,
    /// The ceiling on the same test trials, per task.
    pub ceiling: Vec<Stat>,
}

/// The Fig. 4 stability figures of one method on one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityRow {
    /// The task.
    pub task: String,
    /// `"Baseline"`, `"SMUPA"`, `"SMUPE"`, `"SMUWT"`.
    pub method: String,
    /// Variance of the test accuracy from the second epoch on.
    pub variance: Stat,
    /// Cumulative degradation `D`.
    pub degradation: Stat,
    /// Final test accuracy.
    pub accuracy: Stat,
}

/// Agreement of the evaluators on one hand and task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgreementRow {
    /// The hand.
    pub hand: String,
    /// The task.
    pub task: String,
    /// The figures.
    pub agreement: Agreement,
}

/// A mean curve over seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanCurve {
    /// The task.
    pub task: String,
    /// The method.
    pub method: String,
    /// Mean accuracy per point.
    pub mean: Vec<f64>,
}

/// Everything a study run produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyResults {
    /// Where the trials come from (simulated or a lab's).
    pub source: TrialSource,
    /// The simulation config, for simulated trials.
    pub simulation: Option<SimulationConfig>,
    /// The experiment config.
    pub experiment: ExperimentConfig,
    /// The tasks, in column order.
    pub tasks: Vec<String>,
    /// The source and target hands.
    pub hands: (String, String),
    /// Evaluator agreement per hand and task on all trials.
    pub agreement: Vec<AgreementRow>,
    /// Table II.
    pub table: Vec<TableRow>,
    /// Fig. 4 stability figures.
    pub stability: Vec<StabilityRow>,
    /// Source-hand training curves (Fig. 4), mean over seeds.
    pub training_curves: Vec<MeanCurve>,
    /// Refining curves after each transfer method (Fig. 5, 6), mean over
    /// seeds; point 0 is right after transfer.
    pub refining_curves: Vec<MeanCurve>,
    /// Fig. 7.
    pub flow: Option<RankingFlow>,
    /// Every task and seed.
    pub runs: Vec<TaskRun>,
    /// Wall-clock seconds of the experiments.
    pub seconds: f64,
}

fn mean_curve(curves: &[&[f64]]) -> Vec<f64> {
    let len = curves.iter().map(|c| c.len()).min().unwrap_or(0);
    (0..len)
        .map(|i| curves.iter().map(|c| c[i]).sum::<f64>() / curves.len() as f64)
        .collect()
}

impl StudyResults {
    /// Aggregates an experiment's output.
    pub fn new(
        trials: &TrialSet,
        simulation: Option<SimulationConfig>,
        experiment: ExperimentConfig,
        output: ExperimentOutput,
        seconds: f64,
    ) -> Self {
        let tasks = output.tasks.clone();
        let (src, tgt) = (
            experiment.source_hand.clone(),
            experiment.target_hand.clone(),
        );
        let mut agreement = Vec::new();
        for hand in [&src, &tgt] {
            for task in &tasks {
                agreement.push(AgreementRow {
                    hand: hand.clone(),
                    task: task.clone(),
                    agreement: trials.agreement(|t| t.hand == *hand && t.task == *task),
                });
            }
        }
        let grouped = by_task(&tasks, &output.runs);
        let runs_of = |i: usize| grouped.get(&i).cloned().unwrap_or_default();
        // A row from an extractor (accuracy, least-preferred, ceiling).
        let row = |label: String, hand: &str, f: &dyn Fn(&TaskRun) -> Option<Cell>| -> TableRow {
            let mut accuracy = Vec::new();
            let mut least = Vec::new();
            let mut ceiling = Vec::new();
            let mut per_seed: Vec<Vec<f64>> = Vec::new();
            let mut has_least = true;
            for i in 0..tasks.len() {
                let vals: Vec<(f64, Option<f64>, f64)> =
                    runs_of(i).iter().filter_map(|r| f(r)).collect();
                for (s, v) in vals.iter().enumerate() {
                    if per_seed.len() <= s {
                        per_seed.push(Vec::new());
                    }
                    per_seed[s].push(v.0);
                }
                has_least &= vals.iter().all(|v| v.1.is_some());
                accuracy.push(Stat::of(vals.iter().map(|v| v.0).collect()));
                least.push(Stat::of(vals.iter().filter_map(|v| v.1).collect()));
                ceiling.push(Stat::of(vals.iter().map(|v| v.2).collect()));
            }
            let average = Stat::of(
                per_seed
                    .iter()
                    .map(|v| v.iter().sum::<f64>() / v.len().max(1) as f64)
                    .collect(),
            );
            TableRow {
                label,
                hand: hand.to_owned(),
                accuracy,
                average,
                least_preferred: has_least.then_some(least),
                ceiling,
            }
        };
        let (hs, ht) = (hand_title(&src), hand_title(&tgt));
        let mut table = Vec::new();
        let source_methods: Vec<String> = output
            .runs
            .first()
            .map(|r| r.source.iter().map(|s| s.method.clone()).collect())
            .unwrap_or_default();
        for (mi, m) in source_methods.iter().enumerate() {
            let label = if m == "SMUWT" {
                format!("{hs} {m} (learned model)")
            } else {
                format!("{hs} {m}")
            };
            table.push(row(label, &src, &|r: &TaskRun| {
                r.source.get(mi).map(|s| {
                    (
                        s.test.accuracy,
                        Some(s.test.least_preferred_accuracy),
                        r.source_ceiling,
                    )
                })
            }));
        }
        table.push(row(
            format!("{hs} ceiling (same test trials)"),
            &src,
            &|r: &TaskRun| Some((r.source_ceiling, None, r.source_ceiling)),
        ));
        let methods: Vec<String> = output
            .runs
            .first()
            .map(|r| r.transfer.iter().map(|t| t.method.clone()).collect())
            .unwrap_or_default();
        for (mi, m) in methods.iter().enumerate() {
            let label = if m == "Direct" {
                format!("{ht} (Directly Transfer)")
            } else {
                format!("{ht} ({m})")
            };
            table.push(row(label, &tgt, &|r: &TaskRun| {
                r.transfer.get(mi).map(|t| {
                    (
                        t.after_transfer.accuracy,
                        Some(t.after_transfer.least_preferred_accuracy),
                        r.target_ceiling,
                    )
                })
            }));
        }
        for (mi, m) in methods.iter().enumerate() {
            table.push(row(
                format!("{ht} (Refined after {m})"),
                &tgt,
                &|r: &TaskRun| {
                    r.transfer.get(mi).map(|t| {
                        (
                            t.refined.test.accuracy,
                            Some(t.refined.test.least_preferred_accuracy),
                            r.target_ceiling,
                        )
                    })
                },
            ));
        }
        table.push(row(
            format!("{ht} from scratch, all data"),
            &tgt,
            &|r: &TaskRun| {
                Some((
                    r.scratch.test.accuracy,
                    Some(r.scratch.test.least_preferred_accuracy),
                    r.target_ceiling,
                ))
            },
        ));
        table.push(row(
            format!(
                "{ht} from scratch, refining data ({:.0} %)",
                experiment.refine.fraction * 100.0
            ),
            &tgt,
            &|r: &TaskRun| {
                Some((
                    r.scratch_half.test.accuracy,
                    Some(r.scratch_half.test.least_preferred_accuracy),
                    r.target_ceiling,
                ))
            },
        ));
        table.push(row(
            format!("{ht} ceiling (same test trials)"),
            &tgt,
            &|r: &TaskRun| Some((r.target_ceiling, None, r.target_ceiling)),
        ));

        let mut stability = Vec::new();
        let mut training_curves = Vec::new();
        let mut refining_curves = Vec::new();
        for (i, task) in tasks.iter().enumerate() {
            let rs = runs_of(i);
            for (mi, m) in source_methods.iter().enumerate() {
                let runs: Vec<&crate::experiment::RunResult> =
                    rs.iter().filter_map(|r| r.source.get(mi)).collect();
                stability.push(StabilityRow {
                    task: task.clone(),
                    method: m.clone(),
                    variance: Stat::of(runs.iter().map(|r| r.stability.variance).collect()),
                    degradation: Stat::of(runs.iter().map(|r| r.stability.degradation).collect()),
                    accuracy: Stat::of(runs.iter().map(|r| r.test.accuracy).collect()),
                });
                let curves: Vec<&[f64]> = runs.iter().map(|r| r.curve.as_slice()).collect();
                training_curves.push(MeanCurve {
                    task: task.clone(),
                    method: m.clone(),
                    mean: mean_curve(&curves),
                });
            }
            for (mi, m) in methods.iter().enumerate() {
                let curves: Vec<&[f64]> = rs
                    .iter()
                    .filter_map(|r| r.transfer.get(mi).map(|t| t.refined.curve.as_slice()))
                    .collect();
                refining_curves.push(MeanCurve {
                    task: task.clone(),
                    method: m.clone(),
                    mean: mean_curve(&curves),
                });
            }
            let curves: Vec<&[f64]> = rs.iter().map(|r| r.scratch_half.curve.as_slice()).collect();
            refining_curves.push(MeanCurve {
                task: task.clone(),
                method: "from scratch (same data)".into(),
                mean: mean_curve(&curves),
            });
        }
        Self {
            source: trials.source.clone(),
            simulation,
            experiment,
            tasks,
            hands: (src, tgt),
            agreement,
            table,
            stability,
            training_curves,
            refining_curves,
            flow: output.flow,
            runs: output.runs,
            seconds,
        }
    }

    /// The row with this label.
    pub fn row(&self, label: &str) -> Option<&TableRow> {
        self.table.iter().find(|r| r.label == label)
    }

    /// A plain statement of where the trials come from.
    pub fn provenance(&self) -> String {
        match self.source.kind {
            SourceKind::Simulated => format!(
                "The trials are SIMULATED, not human data: {}.",
                self.source.description
            ),
            SourceKind::Lab => format!("The trials come from a lab: {}.", self.source.description),
        }
    }

    /// Table II in Markdown: mean ± std over seeds, with the ceiling of
    /// the same test trials in the ceiling rows.
    pub fn table_markdown(&self) -> String {
        let mut s = String::new();
        let titles: Vec<String> = self.tasks.iter().map(|t| task_title(t)).collect();
        let _ = writeln!(s, "| | {} | Average |", titles.join(" | "));
        let _ = writeln!(s, "|---|{}---|", "---|".repeat(titles.len()));
        for r in &self.table {
            let cells: Vec<String> = r.accuracy.iter().map(fmt_stat).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                r.label,
                cells.join(" | "),
                fmt_stat(&r.average)
            );
        }
        s
    }

    /// Table II as fixed-width text for a terminal.
    pub fn table_text(&self) -> String {
        let mut s = String::new();
        let titles: Vec<String> = self.tasks.iter().map(|t| task_title(t)).collect();
        let w = self
            .table
            .iter()
            .map(|r| r.label.len())
            .max()
            .unwrap_or(10)
            .max(10);
        let _ = write!(s, "{:<w$}", "");
        for t in titles.iter().chain(std::iter::once(&"Average".to_owned())) {
            let _ = write!(s, " {t:>13}");
        }
        s.push('\n');
        for r in &self.table {
            let _ = write!(s, "{:<w$}", r.label);
            for c in r.accuracy.iter().chain(std::iter::once(&r.average)) {
                let _ = write!(s, " {:>13}", fmt_stat(c));
            }
            s.push('\n');
        }
        s
    }

    /// The Fig. 4 stability table in Markdown.
    pub fn stability_markdown(&self) -> String {
        let mut s = String::from(
            "| Task | Method | final test accuracy | variance σ² (from epoch 2) | degradation D |\n|---|---|---|---|---|\n",
        );
        for r in &self.stability {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.5} ± {:.5} | {:.3} ± {:.3} |",
                task_title(&r.task),
                r.method,
                fmt_stat(&r.accuracy),
                r.variance.mean,
                r.variance.std,
                r.degradation.mean,
                r.degradation.std
            );
        }
        s
    }

    /// The evaluators' agreement in Markdown.
    pub fn agreement_markdown(&self) -> String {
        let mut s = String::from(
            "| Hand | Task | trials | commands | ceiling (majority order per command) | disagreement | pairwise disagreement |\n|---|---|---|---|---|---|---|\n",
        );
        for a in &self.agreement {
            let g = &a.agreement;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} |",
                hand_title(&a.hand),
                task_title(&a.task),
                g.trials,
                g.commands,
                g.ceiling,
                g.disagreement,
                g.pairwise_disagreement
            );
        }
        s
    }

    /// Fig. 7 as text.
    pub fn flow_markdown(&self) -> String {
        let Some(f) = &self.flow else {
            return "No ranking flow (the flow task is not in the trials).\n".into();
        };
        let mut s = format!(
            "Task {}, command {} (seed {}); ranks listed for strategies {}.\n\n| step | hand | predicted | majority of evaluators | exact | least preferred right |\n|---|---|---|---|---|---|\n",
            task_title(&f.task),
            f.command,
            f.seed,
            f.strategies.join(", ")
        );
        for st in &f.steps {
            let worst = |r: &[u32]| r.iter().position(|&v| v as usize == r.len());
            let _ = writeln!(
                s,
                "| {} | {} | {:?} | {:?} | {} | {} |",
                st.label,
                hand_title(&st.hand),
                st.predicted,
                st.majority,
                if st.predicted == st.majority {
                    "yes"
                } else {
                    "no"
                },
                if worst(&st.predicted) == worst(&st.majority) {
                    "yes"
                } else {
                    "no"
                }
            );
        }
        s
    }

    /// The whole report in Markdown, linking `plots` (file names in the
    /// same folder).
    pub fn report_markdown(&self, plots: &[String]) -> String {
        let mut s = String::from("# prefgrasp: the paper's experiments\n\n");
        let _ = writeln!(s, "**{}**\n", self.provenance());
        if let Some(sim) = &self.simulation {
            let _ = writeln!(
                s,
                "Simulation config (`SimulationConfig`, saved as `simulation.json` beside this report): \
                 {} commands per task, {} evaluators, {:?} noise, seed {}, command seed {}.\n",
                sim.commands_per_task, sim.evaluators, sim.noise_model, sim.seed, sim.command_seed
            );
        }
        let e = &self.experiment;
        let _ = writeln!(
            s,
            "Protocol: one model per task; {} seeds ({:?}); network hidden layers {:?}; {} stages x {} iterations, \
             snapshot every {}; refining on {:.0} % of the {} data with SMUWT ({} stages x {} iterations); \
             run time {:.1} s.\n",
            e.seeds.len(),
            e.seeds,
            e.hidden,
            e.stages,
            e.iterations_per_stage,
            e.snapshot_every,
            e.refine.fraction * 100.0,
            hand_title(&self.hands.1),
            e.refine.smu.stages,
            e.refine.smu.iterations_per_stage,
            self.seconds
        );
        s.push_str("## Table II: exact-order test accuracy (mean ± std over seeds)\n\n");
        s.push_str(&self.table_markdown());
        s.push_str(
            "\nThe ceiling rows are the accuracy of the best possible predictor (the majority order of each \
             command) on the *same* test trials: no model can score above them.\n\n",
        );
        s.push_str("## Least-preferred (\"flexible\") accuracy\n\n");
        s.push_str(&self.least_preferred_markdown());
        s.push_str("\n## Evaluator agreement (all trials)\n\n");
        s.push_str(&self.agreement_markdown());
        s.push_str("\n## Fig. 4: training stability on the source hand\n\n");
        s.push_str(&self.stability_markdown());
        s.push_str("\n## Fig. 7: one command's ranking flow\n\n");
        s.push_str(&self.flow_markdown());
        if !plots.is_empty() {
            s.push_str("\n## Plots\n\n");
            for p in plots {
                let _ = writeln!(s, "![{p}]({p})\n");
            }
        }
        s
    }

    /// The least-preferred accuracy table in Markdown.
    pub fn least_preferred_markdown(&self) -> String {
        let mut s = String::new();
        let titles: Vec<String> = self.tasks.iter().map(|t| task_title(t)).collect();
        let _ = writeln!(s, "| | {} |", titles.join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(titles.len()));
        for r in &self.table {
            if let Some(l) = &r.least_preferred {
                let cells: Vec<String> = l.iter().map(fmt_stat).collect();
                let _ = writeln!(s, "| {} | {} |", r.label, cells.join(" | "));
            }
        }
        s
    }

    /// The results as pretty JSON.
    ///
    /// # Errors
    /// None in practice.
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| StudyError::Json {
            line: 0,
            column: 0,
            message: e.to_string(),
        })
    }
}

fn fmt_stat(s: &Stat) -> String {
    if s.values.len() > 1 {
        format!("{:.3} ± {:.3}", s.mean, s.std)
    } else {
        format!("{:.3}", s.mean)
    }
}
