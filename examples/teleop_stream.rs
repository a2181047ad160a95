//! The assistant in a 200 Hz control loop: latency per cycle and strategy switches with and without hysteresis.
//!
//! ```text
//! cargo run --release --example teleop_stream -- [--seed S] [--seconds T] [--hz F] [--max-runs N] [--features-on planned|executed] [--json FILE]
//! ```
//!
//! A simulated operator (seed `S`, default 1) makes four grasps of the cup
//! in `T` seconds (default 5) sampled at `F` Hz (default 200): Use by the
//! handle, Move from the top or side, Hand Over, Use by the body. Each
//! grasp is a smooth trajectory in three phases of minimum-jerk motion —
//! approach (the open hand comes in from 12 cm back along the palm
//! direction, turned by up to 0.3 rad), pre-shape (the fingers close to 60
//! % of the grasp while the palm reaches it), grasp (the fingers close) —
//! with a seeded tremor of about 1 mm and 0.01 rad on top
//! ([`TeleopStream`](prefgrasp::study::stream::TeleopStream)). Between grasps
//! the operator lets go: both assistants are reset (warm starts and the
//! hysteresis' held decision).
//!
//! Every cycle's command goes to two assistants on the 3-finger hand: one
//! with the plain "most preferred" policy, one with that policy wrapped in
//! [`Hysteresis`] (default settings: a 0.1 rank margin for 10 cycles). The
//! example prints the latency of `assist` (wall clock of every call of the
//! hysteresis assistant, which is the one a robot would run; the plain one's
//! is printed beside it), the number of times the executed strategy changes
//! from one cycle to the next within a grasp, and the cycles the hysteresis
//! assistant held a decision against the model's top choice. With
//! `--features-on executed`, a third assistant, the hysteresis one with the
//! second wave's execution ([`ExecutionMethod::Settle`], warm-started from
//! the previous cycle's settle), runs on the same commands for its latency
//! side by side. `--json` writes `p50_us`, `p99_us`, `max_us`,
//! `settle_p50_us`, `switches_plain`, `switches_hysteresis`, `cycles` (and
//! a few more fields).
//!
//! The assistants rank planned-grasp features by default (`--features-on
//! planned`): a model trained on them at start-up (the shipped models'
//! simulated study and settings, features on the planned grasps), so no
//! proposal is settled per cycle; `--features-on executed` uses the shipped
//! models, which rank executed grasps, and settles every proposal each
//! cycle (warm-started from the previous cycle's settles) — the default
//! assistant, over the loop's budget today (docs/benchmarks.md).
//!
//! Both assistants run the strategies' search with a budget of `N` SQP
//! runs per cycle (`--max-runs`, default 2; `0` for no budget: the full
//! search), the setting a control loop uses
//! ([`SqpSettings::max_runs`](prefgrasp::control::prelude::SqpSettings)):
//! the first runs are the warm start's, so the budget bounds the cycle and
//! gives up the search's global reach within one cycle. What that costs is
//! measured here against a third assistant running the full search on the
//! same commands: the cycles whose budgeted proposal's objective is above
//! the full search's (by more than `1e-6 (1 + f)`), per strategy, and the
//! cycles whose executed strategy differs.

#[path = "common/args.rs"]
mod cli;

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use prefgrasp::assistant::{shipped_model, train_simulated};
use prefgrasp::control::prelude::{CupTaskData, SqpSettings};
use prefgrasp::features::{ExecutionMethod, ExecutionSettings, FeatureGrasp};
use prefgrasp::kinematics::builtin;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::study::stream::TeleopStream;
use prefgrasp::{Assistant, Command, Hysteresis, HysteresisConfig, MostPreferredHolding};
use serde::Serialize;

const USAGE: &str = "usage: teleop_stream [--seed S] [--seconds T] [--hz F] [--max-runs N] [--features-on planned|executed] [--json FILE]";

struct Args {
    seed: u64,
    seconds: f64,
    hz: f64,
    max_runs: usize,
    features_on: FeatureGrasp,
    json: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        seed: 1,
        seconds: 5.0,
        hz: 200.0,
        max_runs: 2,
        features_on: FeatureGrasp::Planned,
        json: None,
    };
    let mut cl = cli::CommandLine::new(USAGE);
    while let Some(a) = cl.next_flag() {
        let positive = |name: &str, v: String| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| format!("{name}: `{v}` is not a positive number\n{USAGE}"))
        };
        match a.as_str() {
            "--seed" => args.seed = cl.whole("--seed")?,
            "--seconds" => args.seconds = positive("--seconds", cl.value("--seconds")?)?,
            "--hz" => args.hz = positive("--hz", cl.value("--hz")?)?,
            "--max-runs" => args.max_runs = cl.whole("--max-runs")?,
            "--features-on" => {
                args.features_on = match cl.value("--features-on")?.as_str() {
                    "planned" => FeatureGrasp::Planned,
                    "executed" => FeatureGrasp::Executed,
                    v => {
                        return Err(format!(
                            "--features-on: `{v}` is not `planned` or `executed`\n{USAGE}"
                        ));
                    }
                }
            }
            "--json" => args.json = Some(PathBuf::from(cl.value("--json")?)),
            "-h" | "--help" => return Err(USAGE.to_owned()),
            other => return Err(cl.unknown("argument", other)),
        }
    }
    Ok(args)
}

#[derive(Serialize)]
struct Report {
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    switches_plain: usize,
    switches_hysteresis: usize,
    cycles: usize,
    held_cycles: usize,
    plain_p50_us: f64,
    plain_p99_us: f64,
    plain_max_us: f64,
    /// The hysteresis assistant with the second wave's execution (settle)
    /// on the same commands (`executed` features only; 0 otherwise).
    settle_p50_us: f64,
    settle_p99_us: f64,
    settle_max_us: f64,
    grasps: usize,
    seed: u64,
    hz: f64,
    seconds: f64,
    hysteresis_margin: f64,
    hysteresis_cycles: u32,
    /// The budget of SQP runs per cycle (0: none).
    max_runs: usize,
    /// The grasps the model ranks: `planned` (nothing settled per cycle,
    /// a model trained on planned-grasp features at start-up) or
    /// `executed` (every proposal settled each cycle, the shipped model).
    features_on: FeatureGrasp,
    /// Per strategy: cycles whose proposal's objective is above the full
    /// search's `f` by more than `1e-6 (1 + f)`.
    cycles_above_full_search: Vec<usize>,
    /// Cycles whose executed strategy (plain policy) differs from the full
    /// search's.
    choices_unlike_full_search: usize,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = cli::or_exit(parse_args());
    let human = builtin::human()?;
    let robot = builtin::three_finger()?;
    let data = CupTaskData::default();
    let stream = TeleopStream::simulated(&human, &data, args.seed, args.seconds, args.hz)?;
    let grasps = &stream.grasps;

    let config = HysteresisConfig::default();
    let budget = SqpSettings::default().max_runs((args.max_runs > 0).then_some(args.max_runs));
    let model = match args.features_on {
        FeatureGrasp::Executed => shipped_model(robot.name())?,
        FeatureGrasp::Planned => {
            train_simulated(BuiltinHand::ThreeFinger, FeatureGrasp::Planned)?.0
        }
    };
    let mut plain = Assistant::builder(robot.clone())
        .search_settings(budget)
        .model(model.clone())
        .build()?;
    let mut steady = Assistant::builder(robot.clone())
        .search_settings(budget)
        .model(model.clone())
        .policy(Box::new(Hysteresis::new(MostPreferredHolding, config)?))
        .build()?;
    // The second wave's execution (settle, warm-started from the previous
    // cycle's) on the same commands and model, for its latency side by side
    // (executed-grasp features only: with planned ones nothing is executed).
    let mut settling = match args.features_on {
        FeatureGrasp::Executed => Some(
            Assistant::builder(robot.clone())
                .search_settings(budget)
                .model(model.clone())
                .policy(Box::new(Hysteresis::new(MostPreferredHolding, config)?))
                .execution(ExecutionSettings {
                    method: ExecutionMethod::Settle,
                    ..ExecutionSettings::default()
                })
                .build()?,
        ),
        FeatureGrasp::Planned => None,
    };
    let mut t_settle = Vec::with_capacity(stream.len());
    // The full search on the same commands: what the budget gives up.
    let mut full = Assistant::builder(robot).model(model).build()?;
    let mut worse = vec![0usize; full.strategy_names().len()];
    let mut worst_gap = vec![0.0_f64; worse.len()];
    let mut other_choice = 0usize;

    let cycles = stream.len();
    let (mut t_plain, mut t_steady) = (Vec::with_capacity(cycles), Vec::with_capacity(cycles));
    let (mut sw_plain, mut sw_steady, mut held) = (0, 0, 0);
    let (mut last_plain, mut last_steady) = (None, None);
    let mut per_grasp_switches = vec![(0usize, 0usize); grasps.len()];
    // Latency of the hysteresis assistant per phase: approach, pre-shape, grasp.
    let mut per_phase: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    // Per strategy: SQP iterations, optimised starts, QP solves (summed).
    let mut solves = vec![(0usize, 0usize, 0usize); steady.strategy_names().len()];
    for cycle in stream.cycles() {
        let gi = cycle.grasp;
        if cycle.first {
            plain.reset();
            steady.reset();
            full.reset();
            if let Some(a) = settling.as_mut() {
                a.reset();
            }
            last_plain = None;
            last_steady = None;
        }
        let s = cycle.phase;
        let command = Command::new(cycle.configuration);

        let t0 = Instant::now();
        let a = plain.assist(&command)?;
        t_plain.push(t0.elapsed().as_secs_f64() * 1e6);
        let t0 = Instant::now();
        let b = steady.assist(&command)?;
        let us = t0.elapsed().as_secs_f64() * 1e6;
        t_steady.push(us);
        per_phase[usize::from(s >= 0.5) + usize::from(s >= 0.75)].push(us);

        if last_plain.is_some_and(|l| l != a.chosen) {
            sw_plain += 1;
            per_grasp_switches[gi].0 += 1;
        }
        if last_steady.is_some_and(|l| l != b.chosen) {
            sw_steady += 1;
            per_grasp_switches[gi].1 += 1;
        }
        held += usize::from(b.held_against.is_some());
        if let Some(a) = settling.as_mut() {
            let t0 = Instant::now();
            a.assist(&command)?;
            t_settle.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        let f = full.assist(&command)?;
        other_choice += usize::from(f.chosen != a.chosen);
        for (k, (rb, rf)) in a.reports().zip(f.reports()).enumerate() {
            if rb.objective - rf.objective > 1e-6 * (1.0 + rf.objective.abs()) {
                worse[k] += 1;
                worst_gap[k] = worst_gap[k].max(rb.objective - rf.objective);
            }
        }
        for (k, r) in b.reports().enumerate() {
            if let Some(acc) = solves.get_mut(k) {
                acc.0 += r.iterations;
                acc.1 += r.starts_optimised;
                acc.2 += r.qp_solves;
            }
        }
        last_plain = Some(a.chosen);
        last_steady = Some(b.chosen);
    }
    t_plain.sort_by(f64::total_cmp);
    t_steady.sort_by(f64::total_cmp);
    t_settle.sort_by(f64::total_cmp);

    println!(
        "teleop_stream: {cycles} cycles ({} s at {} Hz, seed {}), 3-finger hand, {} grasps, features on the {} grasps{}",
        args.seconds,
        args.hz,
        args.seed,
        grasps.len(),
        args.features_on.name(),
        match args.features_on {
            FeatureGrasp::Planned =>
                " (a model of planned-grasp features trained at start-up on the simulated study; nothing settled per cycle; `--features-on executed` settles every proposal, as the default assistant does)",
            FeatureGrasp::Executed =>
                " (every proposal executed on the cup each cycle, the shipped model)",
        }
    );
    println!("\n| grasp | task | habit | switches plain | switches hysteresis |");
    println!("|---|---|---|---|---|");
    for (k, (g, (a, b))) in grasps.iter().zip(&per_grasp_switches).enumerate() {
        println!(
            "| {} | {} | {} | {a} | {b} |",
            k + 1,
            prefgrasp::study::scenario::TASK_NAMES
                .get(g.task)
                .copied()
                .unwrap_or("?"),
            g.habit
        );
    }
    println!("| all | | | {sw_plain} | {sw_steady} |");
    println!(
        "\nhysteresis (margin {} ranks, {} cycles) held the executed strategy against the model's top choice in {held} of {cycles} cycles",
        config.margin, config.cycles
    );
    println!("\n| assist latency | p50 | p99 | max |");
    println!("|---|---|---|---|");
    for (name, t) in [
        ("hysteresis", &t_steady),
        ("plain", &t_plain),
        ("hysteresis, settle execution (before issue 30)", &t_settle),
    ] {
        if t.is_empty() {
            continue;
        }
        println!(
            "| {name} | {:.0} µs | {:.0} µs | {:.0} µs |",
            percentile(t, 0.5),
            percentile(t, 0.99),
            percentile(t, 1.0)
        );
    }
    println!("\n| phase (hysteresis assistant) | cycles | p50 | p99 |");
    println!("|---|---|---|---|");
    for (name, t) in ["approach", "pre-shape", "grasp"]
        .iter()
        .zip(per_phase.iter_mut())
    {
        t.sort_by(f64::total_cmp);
        println!(
            "| {name} | {} | {:.0} µs | {:.0} µs |",
            t.len(),
            percentile(t, 0.5),
            percentile(t, 0.99)
        );
    }
    let budget_name = if args.max_runs > 0 {
        format!("{} SQP runs per cycle", args.max_runs)
    } else {
        "none (the full search)".to_owned()
    };
    println!("\nsearch budget: {budget_name}");
    println!(
        "\n| strategy | mean SQP iterations | mean starts optimised | mean QP solves | cycles above the full search's objective | largest excess |"
    );
    println!("|---|---|---|---|---|---|");
    for (k, (name, (it, st, qp))) in steady.strategy_names().iter().zip(&solves).enumerate() {
        let n = cycles.max(1) as f64;
        println!(
            "| {name} | {:.1} | {:.2} | {:.1} | {} | {:.2e} |",
            *it as f64 / n,
            *st as f64 / n,
            *qp as f64 / n,
            worse[k],
            worst_gap[k]
        );
    }
    println!(
        "\nthe plain assistant's executed strategy differs from the full search's in {other_choice} of {cycles} cycles"
    );
    let report = Report {
        p50_us: percentile(&t_steady, 0.5),
        p99_us: percentile(&t_steady, 0.99),
        max_us: percentile(&t_steady, 1.0),
        switches_plain: sw_plain,
        switches_hysteresis: sw_steady,
        cycles,
        held_cycles: held,
        plain_p50_us: percentile(&t_plain, 0.5),
        plain_p99_us: percentile(&t_plain, 0.99),
        plain_max_us: percentile(&t_plain, 1.0),
        settle_p50_us: percentile(&t_settle, 0.5),
        settle_p99_us: percentile(&t_settle, 0.99),
        settle_max_us: percentile(&t_settle, 1.0),
        grasps: grasps.len(),
        seed: args.seed,
        hz: args.hz,
        seconds: args.seconds,
        hysteresis_margin: config.margin,
        hysteresis_cycles: config.cycles,
        max_runs: args.max_runs,
        features_on: args.features_on,
        cycles_above_full_search: worse,
        choices_unlike_full_search: other_choice,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)?;
        println!("\nwrote {}", path.display());
    }
    Ok(())
}
