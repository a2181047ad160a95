//! Reproduce the paper's experiments (Table II, Fig. 4-7) end to end on the built-in SIMULATED study, or on a lab's trial file.
//!
//! ```text
//! cargo run --release --example reproduce_paper -- [--quick] [--seeds N] [--out DIR]
//!                                                  [--trials FILE] [--config FILE]
//! cargo run --release --example reproduce_paper -- --sweep [--quick] [--seeds N] [--out DIR]
//!                                                  [--family NAME]...
//! cargo run --release --example reproduce_paper -- --holdout [--quick] [--seeds N] [--draws N]
//!                                                  [--out DIR] [--family NAME]...
//! cargo run --release --example reproduce_paper -- --linear-transfer [--quick] [--seeds N] [--out DIR]
//!                                                  [--trials FILE] [--config FILE]
//! ```
//!
//! - `--quick`: a small run for CI and smoke tests (the full simulated
//!   study, but one seed and short training).
//! - `--seeds N`: run the protocol over seeds `0..N` (default 5).
//! - `--out DIR`: where the report, JSON and SVGs go (default
//!   `target/reproduce_paper`).
//! - `--trials FILE`: a lab's trials (JSON or CSV, `docs/data-format.md`)
//!   instead of the simulator.
//! - `--config FILE`: a JSON `StudyConfig` (`{"simulation": {...},
//!   "experiment": {...}}`, either part optional).
//! - `--sweep`: the experiments on every scenario family
//!   (`prefgrasp_study::families`) with a verdict per family and claim of
//!   the paper; writes `sweep.md`, `sweep.json` and `sweep.svg` (default
//!   out `target/reproduce_paper/sweep`). `--family NAME` (repeatable)
//!   limits it to some families or presets.
//! - `--holdout`: the command hold-out alone (issue 34) on `paper-default`
//!   (or the `--family` presets): every model row (SMUWT-SE, SMUWT-PL,
//!   linear-PL, the selected model), the memorising baseline and the
//!   ceiling over `--draws N` command draws (default 5; 2 with `--quick`)
//!   crossed with the seeds (default 5; 1 with `--quick`); writes `holdout_models.md` and `holdout_models.json` (default
//!   out `target/reproduce_paper/holdout`).
//!
//! The default run also writes `linear_transfer.md`: the transfer methods
//! on the linear Plackett-Luce utility on the same splits as Table II
//! (Table II itself is the paper's protocol, unchanged); `--linear-transfer`
//! writes only that (no network is trained).

#[path = "common/args.rs"]
mod cli;

use std::error::Error;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use indicatif::MultiProgress;
use indicatif::{ProgressBar, ProgressStyle};
use prefgrasp::study::families::ScenarioFamily;
use prefgrasp::study::holdout;
use prefgrasp::study::{
    ExperimentConfig, SimulationConfig, StudyConfig, SweepConfig, TrialSet, run_study, run_sweep,
};

struct Args {
    quick: bool,
    seeds: Option<u64>,
    out: PathBuf,
    trials: Option<PathBuf>,
    config: Option<PathBuf>,
    sweep: bool,
    holdout: bool,
    linear_transfer: bool,
    draws: Option<u64>,
    families: Vec<String>,
    out_given: bool,
}

const USAGE: &str = "usage: reproduce_paper [--quick] [--seeds N] [--out DIR] [--trials FILE] [--config FILE]\n       reproduce_paper --sweep [--quick] [--seeds N] [--out DIR] [--family NAME]...\n       reproduce_paper --holdout [--quick] [--seeds N] [--draws N] [--out DIR] [--family NAME]...\n       reproduce_paper --linear-transfer [--quick] [--seeds N] [--out DIR] [--trials FILE] [--config FILE]";

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        quick: false,
        seeds: None,
        out: PathBuf::from("target/reproduce_paper"),
        trials: None,
        config: None,
        sweep: false,
        holdout: false,
        linear_transfer: false,
        draws: None,
        families: Vec::new(),
        out_given: false,
    };
    let mut cl = cli::CommandLine::new(USAGE);
    while let Some(a) = cl.next_flag() {
        match a.as_str() {
            "--quick" => args.quick = true,
            "--seeds" => {
                let n: u64 = cl.whole("--seeds")?;
                if n == 0 {
                    return Err(format!("--seeds: at least 1 seed is needed\n{USAGE}"));
                }
                args.seeds = Some(n);
            }
            "--out" => {
                args.out = PathBuf::from(cl.value("--out")?);
                args.out_given = true;
            }
            "--sweep" => args.sweep = true,
            "--holdout" => args.holdout = true,
            "--linear-transfer" => args.linear_transfer = true,
            "--draws" => {
                let n: u64 = cl.whole("--draws")?;
                if n == 0 {
                    return Err(format!("--draws: at least 1 draw is needed\n{USAGE}"));
                }
                args.draws = Some(n);
            }
            "--family" => args.families.push(cl.value("--family")?),
            "--trials" => args.trials = Some(PathBuf::from(cl.value("--trials")?)),
            "--config" => args.config = Some(PathBuf::from(cl.value("--config")?)),
            "-h" | "--help" => return Err(USAGE.to_owned()),
            other => return Err(cl.unknown("option", other)),
        }
    }
    Ok(args)
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg:<28} [{bar:40}] {pos}/{len} {elapsed}") {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_owned());
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

/// An error printed as its message (not `Debug`) when `main` returns it.
struct Failure(Box<dyn Error>);

impl std::fmt::Debug for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl<E: Into<Box<dyn Error>>> From<E> for Failure {
    fn from(e: E) -> Self {
        Self(e.into())
    }
}

fn main() -> Result<(), Failure> {
    let args = cli::or_exit(parse_args());
    if args.sweep {
        return sweep(&args);
    }
    if args.holdout {
        return holdout_models(&args);
    }
    let start = Instant::now();
    let mut cfg = match &args.config {
        Some(p) => StudyConfig::load(p)?,
        None if args.quick => StudyConfig {
            simulation: SimulationConfig::default(),
            experiment: ExperimentConfig::quick(),
        },
        None => StudyConfig::default(),
    };
    if let Some(n) = args.seeds {
        cfg.experiment.seeds = (0..n).collect();
    }

    let (trials, simulation) = match &args.trials {
        Some(path) => {
            let t = TrialSet::load(path)?;
            println!(
                "Read {} trials from {} ({:?}: {}).",
                t.trials.len(),
                path.display(),
                t.source.kind,
                t.source.description
            );
            (t, None)
        }
        None => {
            println!("Simulating the study: {}", cfg.simulation.describe());
            let pb = bar(0, "commands x hands");
            let sim = cfg.simulation.simulate_with_progress(|done, total| {
                pb.set_length(total as u64);
                pb.set_position(done as u64);
            })?;
            pb.finish();
            println!(
                "{} SIMULATED trials ({} per hand).",
                sim.trials.trials.len(),
                sim.trials.trials.len() / sim.trials.hands().len().max(1)
            );
            (sim.trials, Some(cfg.simulation.clone()))
        }
    };

    if args.linear_transfer {
        let (text, path) = linear_transfer_table(&trials, &cfg, &args.out, "the trials above")?;
        println!(
            "{text}\n  wrote {} ({:.1} s)",
            path.display(),
            start.elapsed().as_secs_f64()
        );
        return Ok(());
    }

    let pb = bar(0, "task x seed protocols");
    let results = run_study(&trials, simulation, &cfg.experiment, &|p| {
        pb.set_length(p.total as u64);
        pb.set_position(p.done as u64);
    })?;
    pb.finish();

    println!();
    println!("{}", results.provenance());
    println!(
        "Table II: exact-order test accuracy (mean ± std over {} seeds)",
        cfg.experiment.seeds.len()
    );
    println!("{}", results.table_text());
    println!(
        "Fig. 4 stability (mean over seeds): variance from epoch 2 / cumulative degradation D"
    );
    for r in &results.stability {
        println!(
            "  {:<10} {:<9} var {:.5}  D {:.3}  final {:.3}",
            prefgrasp::study::report::task_title(&r.task),
            r.method,
            r.variance.mean,
            r.degradation.mean,
            r.accuracy.mean
        );
    }
    let mut written = results.write_all(&args.out)?;
    // The transfer methods on the linear utility, beside Table II.
    let (text, path) = linear_transfer_table(&trials, &cfg, &args.out, &results.provenance())?;
    written.push(path);
    println!("Linear utility, transfer (mean ± std over seeds):");
    println!("{}", text.lines().skip(4).collect::<Vec<_>>().join("\n"));
    println!();
    for p in &written {
        println!("  wrote {}", p.display());
    }
    println!(
        "Results in {} (report.md, results.json, SVG plots); total {:.1} s.",
        args.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The transfer methods on the linear Plackett-Luce utility on the random
/// splits of Table II, written to `out/linear_transfer.md`.
fn linear_transfer_table(
    trials: &TrialSet,
    cfg: &StudyConfig,
    out: &std::path::Path,
    provenance: &str,
) -> Result<(String, PathBuf), Failure> {
    let linear = prefgrasp::study::linear_transfer(trials, &cfg.experiment, 0.01)?;
    let text = format!(
        "# The transfer methods on the linear Plackett-Luce utility ({provenance})\n\n\
         The same random splits as Table II; TrPW / TrNW rectify the shared feature weights w, \
         TrEW enhances their spread around their mean; refined = refitted on the refining half \
         with L2 0.01 toward the transferred utility. Mean ± std over {} seeds.\n\n{}",
        cfg.experiment.seeds.len(),
        prefgrasp::study::experiment::linear_transfer_markdown(&linear, &cfg.experiment)
    );
    std::fs::create_dir_all(out)?;
    let path = out.join("linear_transfer.md");
    std::fs::write(&path, &text)?;
    Ok((text, path))
}

/// `--sweep`: every scenario family, one progress bar each.
fn sweep(args: &Args) -> Result<(), Failure> {
    if args.trials.is_some() || args.config.is_some() {
        return Err("--sweep simulates its own studies: no --trials or --config".into());
    }
    let mut cfg = SweepConfig::new(args.quick, args.seeds);
    if !args.families.is_empty() {
        cfg.families = ScenarioFamily::resolve(&args.families)?;
    }
    cfg.validate()?;
    let out = if args.out_given {
        args.out.clone()
    } else {
        args.out.join("sweep")
    };
    println!(
        "Sweep over {} scenario families of the SIMULATED study, {} seed(s){}.",
        cfg.families.len(),
        cfg.experiment.seeds.len(),
        if args.quick { ", quick settings" } else { "" }
    );
    let multi = MultiProgress::new();
    let bars: Vec<ProgressBar> = cfg
        .families
        .iter()
        .map(|f| {
            let pb = multi.add(bar(0, &f.name));
            pb.disable_steady_tick();
            pb
        })
        .collect();
    let results = run_sweep(&cfg, &|p| {
        if let Some(pb) = bars.get(p.family) {
            if pb.length() == Some(0) {
                pb.enable_steady_tick(Duration::from_millis(200));
            }
            pb.set_length(p.total as u64);
            pb.set_position(p.done as u64);
            if p.done == p.total {
                pb.finish();
            }
        }
    })?;
    for pb in &bars {
        pb.finish();
    }
    println!();
    let mut header = format!("{:<26}", "family");
    for (id, _) in &results.claims {
        header.push_str(&format!(" {:>14}", shorten(id)));
    }
    println!("{header}");
    for f in &results.families {
        let mut line = format!("{:<26}", f.family.name);
        for (id, _) in &results.claims {
            let v = results
                .cell(&f.family.name, id)
                .map_or("-", |c| c.verdict.name());
            line.push_str(&format!(" {v:>14}"));
        }
        println!("{line}");
    }
    let written = results.write_all(&out)?;
    println!();
    for p in &written {
        println!("  wrote {}", p.display());
    }
    println!(
        "Sweep in {:.1} s wall (SIMULATED evaluators).",
        results.seconds
    );

    // Every Table II row under the command hold-out, on paper-default.
    if let Some(f) = cfg.families.iter().find(|f| f.name == "paper-default") {
        let t0 = Instant::now();
        let sim = f.simulate()?;
        let pb = bar(0, "Table II, command hold-out");
        let table = holdout::table_under_holdout(
            &sim.simulation.trials,
            &cfg.experiment,
            cfg.holdout.folds,
            &|p| {
                pb.set_length(p.total as u64);
                pb.set_position(p.done as u64);
            },
        )?;
        pb.finish();
        let path = out.join("holdout_table.md");
        let text = format!(
            "# Table II under the command hold-out (paper-default, SIMULATED)\n\n\
             Every row's test trials are whole held-out commands ({} folds per task); \
             every validation part is made of whole commands; mean ± std over {} (seed, fold) runs.\n\n{}\n",
            cfg.holdout.folds,
            cfg.experiment.seeds.len() * cfg.holdout.folds,
            table.table_text()
        );
        std::fs::write(&path, text)?;
        println!(
            "  wrote {} ({:.1} s wall)",
            path.display(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// `--holdout`: the command hold-out of every model row over command draws
/// crossed with the seeds.
///
/// Beside the table, the Bayes rate of each draw's SIMULATED evaluators
/// ([`prefgrasp::study::bayes_orders`]): what a predictor that knows them
/// (not their noise) expects to score, the bound of every model.
fn holdout_models(args: &Args) -> Result<(), Failure> {
    use prefgrasp::study::HoldoutConfig;
    if args.trials.is_some() || args.config.is_some() {
        return Err("--holdout simulates its own studies: no --trials or --config".into());
    }
    let start = Instant::now();
    let sweep = SweepConfig::new(args.quick, args.seeds);
    let families = if args.families.is_empty() {
        vec![ScenarioFamily::paper_default()]
    } else {
        ScenarioFamily::resolve(&args.families)?
    };
    // Every draw with every seed, every model row and the full selection
    // (the sweep's is over the linear penalties only); --quick:
    // HoldoutConfig::quick's selection.
    let full = if args.quick {
        HoldoutConfig::quick()
    } else {
        HoldoutConfig::default()
    };
    let hold = HoldoutConfig {
        draws: args.draws.unwrap_or(full.draws),
        crossed: true,
        ..full
    };
    let out = if args.out_given {
        args.out.clone()
    } else {
        args.out.join("holdout")
    };
    std::fs::create_dir_all(&out)?;
    let mut md = String::from("# Command hold-out of every model (SIMULATED evaluators)\n\n");
    let mut all = Vec::new();
    for f in &families {
        let t0 = Instant::now();
        let pb = bar(0, &f.name);
        let runs = holdout::command_holdout_draws(
            f,
            None,
            &sweep.experiment,
            &hold,
            &|_| Ok(None),
            None,
            &|p| {
                pb.set_length(p.total as u64);
                pb.set_position(p.done as u64);
            },
        )?;
        pb.finish();
        let tasks = prefgrasp::study::experiment::task_columns(
            &runs.iter().map(|r| r.task.clone()).collect::<Vec<_>>(),
        );
        let table = holdout::holdout_markdown(&runs, &tasks);
        let per = |m: &str| holdout::per_run(&runs, m);
        let d: Vec<f64> = per("selected")
            .iter()
            .zip(per("memorising baseline"))
            .map(|(a, b)| a - b)
            .collect();
        let g: Vec<f64> = per("ceiling")
            .iter()
            .zip(per("selected"))
            .map(|(a, b)| a - b)
            .collect();
        let (d, g) = (prefgrasp::study::Stat::of(d), prefgrasp::study::Stat::of(g));
        let bayes = bayes_rates(f, &hold, &sweep.experiment.source_hand, &tasks)?;
        md.push_str(&format!(
            "## {}\n\n{} folds of whole commands per task, validation on whole commands; \
             mean ± std over {}; per task the spread is over the same runs.\n\n{}\n\
             selected - memorising baseline (3-task average, per run): {:.3} ± {:.3}; \
             ceiling - selected: {:.3} ± {:.3}. {:.1} s wall.\n\n{}\n",
            f.name,
            hold.folds,
            hold.spread_source(sweep.experiment.seeds.len()),
            table,
            d.mean,
            d.std,
            g.mean,
            g.std,
            t0.elapsed().as_secs_f64(),
            bayes
        ));
        println!("{}: {table}", f.name);
        println!(
            "selected - memorising {:.3} ± {:.3}; ceiling - selected {:.3} ± {:.3}",
            d.mean, d.std, g.mean, g.std
        );
        all.push((f.name.clone(), runs));
    }
    let md_path = out.join("holdout_models.md");
    std::fs::write(&md_path, md)?;
    let json_path = out.join("holdout_models.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&all)?)?;
    println!(
        "  wrote {} and {} ({:.1} s wall)",
        md_path.display(),
        json_path.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn shorten(id: &str) -> String {
    id.chars().take(14).collect()
}

/// The Bayes rate of `hand`'s tasks per command draw of `family` (the draws
/// of [`prefgrasp::study::holdout::command_holdout_draws`]), as a markdown
/// paragraph: per task and on the 3-task average, mean ± std over the draws.
fn bayes_rates(
    family: &ScenarioFamily,
    hold: &prefgrasp::study::HoldoutConfig,
    hand: &str,
    tasks: &[String],
) -> Result<String, Failure> {
    use prefgrasp::study::{Stat, bayes_orders, bayes_rate};
    let mut per_task = vec![Vec::new(); tasks.len()];
    let mut average = Vec::new();
    for d in 0..hold.draws {
        let mut f = family.clone();
        f.simulation.command_seed = family.simulation.command_seed.wrapping_add(d);
        let sim = f.simulate()?;
        let orders = bayes_orders(&sim.simulation, &f.layer, 4000, 7)?;
        let mut sum = 0.0;
        for (t, v) in tasks.iter().zip(&mut per_task) {
            let r = bayes_rate(&orders, hand, t).unwrap_or(0.0);
            v.push(r);
            sum += r;
        }
        average.push(sum / tasks.len() as f64);
    }
    let mut s = format!(
        "Bayes rate (a predictor that knows the SIMULATED evaluators' weights, attitudes and \
         habits but not their per-trial noise; no model's expected accuracy is above it), mean ± std \
         over the {} command draws:",
        hold.draws
    );
    for (t, v) in tasks.iter().zip(per_task) {
        let st = Stat::of(v);
        s.push_str(&format!(
            " {} {:.3} ± {:.3};",
            prefgrasp::study::scenario::task_title(t),
            st.mean,
            st.std
        ));
    }
    let st = Stat::of(average);
    s.push_str(&format!(" average {:.3} ± {:.3}.\n", st.mean, st.std));
    Ok(s)
}
