//! Benches of the assistance strategies: each strategy (C1 intent, C2
//! mimic, C3 hybrid) on the 3-finger and 2-finger hands, with each QP
//! backend, cycling over 18 simulated operator commands (6 per task); and
//! all three strategies for one command, cold and warm-started. Before the
//! criterion runs, the per-command distribution (p50, p99, max over 60
//! commands) of "all three strategies for one command" is printed.

#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion};
use prefgrasp_control::cup::{CupModels, CupTaskData, HumanCommand};
use prefgrasp_control::intent::IntentModel;
use prefgrasp_control::solver::{QpBackend, SqpSettings};
use prefgrasp_control::strategy::{
    HybridStrategy, IntentStrategy, MimicStrategy, Proposal, Strategy, StrategyInput,
};
use prefgrasp_control::task::TaskDistribution;
use prefgrasp_kinematics::{AttributeBounds, Hand, WorkspaceBox, builtin};

struct Setup {
    hands: Vec<(&'static str, Hand, AttributeBounds)>,
    commands: Vec<(HumanCommand, TaskDistribution)>,
    models: CupModels,
}

fn setup() -> Setup {
    let models = CupModels::builtin().unwrap();
    let human = builtin::human().unwrap();
    let commands = CupTaskData::default()
        .commands(&human, 6, 42)
        .unwrap()
        .into_iter()
        .map(|c| {
            let t = models.intent.infer(&c.attributes).unwrap();
            (c, t)
        })
        .collect();
    let hands = [
        ("3f", builtin::three_finger().unwrap()),
        ("2f", builtin::two_finger().unwrap()),
    ]
    .into_iter()
    .map(|(n, h)| {
        let b = h.attribute_bounds(&WorkspaceBox::default()).unwrap();
        (n, h, b)
    })
    .collect();
    Setup {
        hands,
        commands,
        models,
    }
}

fn strategies(m: &CupModels, backend: QpBackend) -> Vec<Box<dyn Strategy>> {
    let s = SqpSettings::default().backend(backend);
    vec![
        Box::new(IntentStrategy::new(m.robot.clone()).settings(s)),
        Box::new(MimicStrategy::new()),
        Box::new(HybridStrategy::new(m.robot.clone(), m.weights).settings(s)),
    ]
}

fn backend_name(b: QpBackend) -> &'static str {
    match b {
        QpBackend::ActiveSet => "active_set",
        _ => "clarabel",
    }
}

const BACKENDS: [QpBackend; 2] = [QpBackend::Clarabel, QpBackend::ActiveSet];

fn all_three(strategies: &[Box<dyn Strategy>], input: &StrategyInput<'_>) -> Vec<Proposal> {
    strategies
        .iter()
        .map(|s| s.propose(input).unwrap())
        .collect()
}

/// The calling thread's CPU time in ns (`/proc/thread-self/schedstat`),
/// where Linux reports it: on a shared machine wall time measures the
/// scheduler too.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Per-command time of all three strategies — the median wall time of 25
/// repeats, and the thread CPU time of 200 repeats divided by 200 (the
/// CPU clock advances in scheduler ticks, so it is only read over many
/// calls) — then p50 / p99 / max over 60 commands (20 per task, another
/// seed).
fn percentiles(s: &Setup) {
    let human = builtin::human().unwrap();
    let commands: Vec<(HumanCommand, TaskDistribution)> = CupTaskData::default()
        .commands(&human, 20, 4242)
        .unwrap()
        .into_iter()
        .map(|c| {
            let t = s.models.intent.infer(&c.attributes).unwrap();
            (c, t)
        })
        .collect();
    println!(
        "all three strategies for one command (cold), over {} commands:",
        commands.len()
    );
    for (hand_name, hand, bounds) in &s.hands {
        for backend in BACKENDS {
            let st = strategies(&s.models, backend);
            let reps = if backend == QpBackend::ActiveSet {
                200
            } else {
                10
            };
            let (mut per, mut cpu): (Vec<Duration>, Vec<Duration>) = commands
                .iter()
                .map(|(c, t)| {
                    let input =
                        StrategyInput::new(&c.attributes, t, hand, bounds).forward_hint(c.forward);
                    let mut wall: Vec<Duration> = (0..25)
                        .map(|_| {
                            let t0 = Instant::now();
                            black_box(all_three(&st, &input));
                            t0.elapsed()
                        })
                        .collect();
                    wall.sort();
                    let c0 = thread_cpu_ns().unwrap_or(0);
                    for _ in 0..reps {
                        black_box(all_three(&st, &input));
                    }
                    let c1 = thread_cpu_ns().unwrap_or(0);
                    (
                        wall[wall.len() / 2],
                        Duration::from_nanos(c1.saturating_sub(c0) / reps),
                    )
                })
                .unzip();
            per.sort();
            cpu.sort();
            let q = |v: &[Duration], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
            println!(
                "  {hand_name} {:10}: wall p50 {:?}  p99 {:?}  max {:?} | thread CPU p50 {:?}  p99 {:?}  max {:?}",
                backend_name(backend),
                q(&per, 0.5),
                q(&per, 0.99),
                q(&per, 1.0),
                q(&cpu, 0.5),
                q(&cpu, 0.99),
                q(&cpu, 1.0)
            );
        }
    }
}

fn bench_strategies(c: &mut Criterion, s: &Setup) {
    for (hand_name, hand, bounds) in &s.hands {
        let mut g = c.benchmark_group(format!("strategy/{hand_name}"));
        for backend in BACKENDS {
            let st = strategies(&s.models, backend);
            for strategy in &st {
                if strategy.name() == "mimic" && backend != QpBackend::Clarabel {
                    continue;
                }
                let id = if strategy.name() == "mimic" {
                    BenchmarkId::new("mimic", "closed_form")
                } else {
                    BenchmarkId::new(strategy.name(), backend_name(backend))
                };
                let mut i = 0;
                g.bench_function(id, |b| {
                    b.iter(|| {
                        let (cmd, t) = &s.commands[i % s.commands.len()];
                        i += 1;
                        let input = StrategyInput::new(&cmd.attributes, t, hand, bounds)
                            .forward_hint(cmd.forward);
                        black_box(strategy.propose(&input).unwrap())
                    })
                });
            }
        }
        g.finish();
    }
}

fn bench_all_three(c: &mut Criterion, s: &Setup) {
    for (hand_name, hand, bounds) in &s.hands {
        let mut g = c.benchmark_group(format!("all_three/{hand_name}"));
        for backend in BACKENDS {
            let st = strategies(&s.models, backend);
            let mut i = 0;
            g.bench_function(BenchmarkId::new("cold", backend_name(backend)), |b| {
                b.iter(|| {
                    let (cmd, t) = &s.commands[i % s.commands.len()];
                    i += 1;
                    let input = StrategyInput::new(&cmd.attributes, t, hand, bounds)
                        .forward_hint(cmd.forward);
                    black_box(all_three(&st, &input))
                })
            });
            // Streaming: the same command every cycle, each strategy warm-started
            // from its previous proposal.
            let (cmd, t) = &s.commands[0];
            let base = StrategyInput::new(&cmd.attributes, t, hand, bounds);
            let mut prev = all_three(&st, &base);
            g.bench_function(BenchmarkId::new("warm", backend_name(backend)), |b| {
                b.iter(|| {
                    for (k, strategy) in st.iter().enumerate() {
                        let start = prev[k].attributes;
                        let p = strategy.propose(&base.warm_start(&start)).unwrap();
                        prev[k] = black_box(p);
                    }
                })
            });
        }
        g.finish();
    }
}

fn main() {
    let s = setup();
    percentiles(&s);
    let mut c = Criterion::default().configure_from_args();
    bench_strategies(&mut c, &s);
    bench_all_three(&mut c, &s);
    c.final_summary();
}
