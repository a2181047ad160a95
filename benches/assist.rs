//! The whole online decision: `Assistant::assist` on the built-in robot hands
//! (three strategies, five features with O5 at 32 x 32, inference).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp::assistant::train_simulated;
use prefgrasp::control::prelude::{CupTaskData, SeedableRng, SqpSettings};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::features::FeatureGrasp;
use prefgrasp::kinematics::builtin::{self, BuiltinHand};
use prefgrasp::{Assistant, Command};

fn assist(c: &mut Criterion) {
    let human = builtin::human().expect("human");
    let data = CupTaskData::default();
    let mut rng = StdRng::seed_from_u64(21);
    let commands: Vec<Command> = (0..12)
        .map(|i| {
            Command::new(
                data.sample_command(&human, i % 3, &mut rng)
                    .expect("command")
                    .configuration,
            )
        })
        .collect();
    percentiles(&commands);
    let mut g = c.benchmark_group("assist");
    for which in BuiltinHand::ROBOTS {
        let mut a = Assistant::builder(which.load().expect("hand"))
            .build()
            .expect("assistant");
        // A new command each call (the solvers warm-start from the previous cycle).
        varying(&mut g, "varying_commands", which, &mut a, &commands);
        // The same command every cycle (a steady hand).
        a.reset();
        g.bench_function(BenchmarkId::new("steady_command", which.id()), |b| {
            b.iter(|| black_box(a.assist(black_box(&commands[0])).expect("assist")))
        });
        // A control loop's setting: a budget of 2 SQP runs per search.
        let budget = SqpSettings::default().max_runs(Some(2));
        let mut a = Assistant::builder(which.load().expect("hand"))
            .search_settings(budget)
            .build()
            .expect("assistant");
        varying(&mut g, "varying_commands_budget2", which, &mut a, &commands);
        // The control loop's assistant: the budget and a model of
        // planned-grasp features (nothing settled per cycle).
        let (planned, _) = train_simulated(which, FeatureGrasp::Planned).expect("planned model");
        let mut a = Assistant::builder(which.load().expect("hand"))
            .search_settings(budget)
            .model(planned)
            .build()
            .expect("assistant");
        varying(
            &mut g,
            "varying_commands_budget2_planned",
            which,
            &mut a,
            &commands,
        );
    }
    g.finish();
}

/// `assist` on a new command each call, in turn.
fn varying(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    which: BuiltinHand,
    a: &mut Assistant,
    commands: &[Command],
) {
    let mut i = 0;
    g.bench_function(BenchmarkId::new(name, which.id()), |b| {
        b.iter(|| {
            i = (i + 1) % commands.len();
            black_box(a.assist(black_box(&commands[i])).expect("assist"))
        })
    });
}

/// Streaming p50 / p99 / max of one `assist` call: 20 passes over the
/// commands, each call warm-started from the previous cycle, every call
/// timed (wall clock; run on a quiet machine).
fn percentiles(commands: &[Command]) {
    for which in BuiltinHand::ROBOTS {
        let mut a = Assistant::builder(which.load().expect("hand"))
            .build()
            .expect("assistant");
        let mut t: Vec<Duration> = Vec::with_capacity(20 * commands.len());
        for _ in 0..20 {
            for cmd in commands {
                let t0 = Instant::now();
                black_box(a.assist(black_box(cmd)).expect("assist"));
                t.push(t0.elapsed());
            }
        }
        t.sort();
        let q = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
        println!(
            "assist streaming {} ({} calls): p50 {:?}  p99 {:?}  max {:?}",
            which.id(),
            t.len(),
            q(0.5),
            q(0.99),
            q(1.0)
        );
    }
}

/// One adaptation update from a new ranking (`OperatorAdapter::observe`,
/// what `Assistant::feedback` does) with 20 rankings kept and at the cap
/// (500 kept: the oldest is downdated), and `assist` of an adapted
/// assistant with the hysteresis policy (the streaming configuration).
fn adaptation(c: &mut Criterion) {
    use criterion::BatchSize;
    use prefgrasp::model::adapt::{AdaptConfig, OperatorAdapter};
    use prefgrasp::{Hysteresis, HysteresisConfig, MostPreferred};

    let human = builtin::human().expect("human");
    let data = CupTaskData::default();
    let mut rng = StdRng::seed_from_u64(22);
    let commands: Vec<Command> = (0..24)
        .map(|i| {
            Command::new(
                data.sample_command(&human, i % 3, &mut rng)
                    .expect("command")
                    .configuration,
            )
        })
        .collect();
    let mut a = Assistant::builder(builtin::three_finger().expect("hand"))
        .policy(Box::new(
            Hysteresis::new(MostPreferred, HysteresisConfig::default()).expect("policy"),
        ))
        .build()
        .expect("assistant");
    let outs: Vec<_> = commands
        .iter()
        .map(|cmd| a.assist(cmd).expect("assist"))
        .collect();
    let rank = |i: usize| match i % 3 {
        0 => [2, 1, 3],
        1 => [1, 3, 2],
        _ => [3, 2, 1],
    };
    let model = a.model().model.clone();
    let contexts = outs[0].intent.len();
    let mut kept20 =
        OperatorAdapter::for_model(&model, contexts, AdaptConfig::default()).expect("adapter");
    for (i, o) in outs.iter().take(20).enumerate() {
        kept20
            .observe(
                &model,
                o.features.as_slice(),
                o.intent.probabilities(),
                &rank(i),
            )
            .expect("observe");
    }
    let config = AdaptConfig {
        max_rankings: 500,
        ..AdaptConfig::default()
    };
    let mut kept500 = OperatorAdapter::for_model(&model, contexts, config).expect("adapter");
    for i in 0..500 {
        let o = &outs[i % outs.len()];
        kept500
            .observe(
                &model,
                o.features.as_slice(),
                o.intent.probabilities(),
                &rank(i),
            )
            .expect("observe");
    }
    let new = &outs[23];
    let mut g = c.benchmark_group("adaptation");
    for (name, base) in [("kept_20", &kept20), ("at_cap_500", &kept500)] {
        g.bench_function(BenchmarkId::new("observe_one_ranking", name), |b| {
            b.iter_batched(
                || base.clone(),
                |mut ad| {
                    ad.observe(
                        &model,
                        new.features.as_slice(),
                        new.intent.probabilities(),
                        &[2, 3, 1],
                    )
                    .expect("observe");
                    ad
                },
                BatchSize::SmallInput,
            )
        });
    }
    // What adaptation adds to each assist call: the residual.
    let base_out = model.outputs(new.features.as_slice()).expect("outputs");
    g.bench_function("adjust_outputs", |b| {
        b.iter(|| {
            let mut o = base_out.clone();
            kept20
                .adjust(
                    &model,
                    black_box(new.features.as_slice()),
                    new.intent.probabilities(),
                    &mut o,
                )
                .expect("adjust");
            black_box(o)
        })
    });
    // The same assistant and commands before and after adaptation.
    let mut i = 0;
    g.bench_function("assist_unadapted_hysteresis", |b| {
        b.iter(|| {
            i = (i + 1) % commands.len();
            black_box(a.assist(black_box(&commands[i])).expect("assist"))
        })
    });
    // An adapted assistant with hysteresis in the stream.
    for (i, o) in outs.iter().take(20).enumerate() {
        // (By ranking the features: the ids are forgotten after the bench
        // above's thousands of calls.)
        a.feedback_features(&o.features, &o.intent, &rank(i))
            .expect("feedback");
    }
    let mut i = 0;
    g.bench_function("assist_adapted_hysteresis", |b| {
        b.iter(|| {
            i = (i + 1) % commands.len();
            black_box(a.assist(black_box(&commands[i])).expect("assist"))
        })
    });
    g.finish();
}

/// The control loop's assistant in a stream: the simulated operator of
/// `teleop_stream` (seed 1, 5 s at 200 Hz, four grasps, a reset at each),
/// the shipped model (features on the executed grasps: every proposal
/// settled each cycle), a budget of 2 SQP runs, hysteresis; with the
/// strategies' stages side by side (the default) and in turn. First both
/// assistants go through the stream twice side by side, each call timed
/// (the two calls of a cycle in alternating order, so that a change in the
/// machine's speed falls on both), and p50 / p99 / max are printed (wall
/// clock: run on a quiet machine); then criterion's figure, the mean call
/// over the stream, cycling.
fn stream(c: &mut Criterion) {
    use prefgrasp::study::stream::TeleopStream;
    use prefgrasp::{Hysteresis, HysteresisConfig, MostPreferred};

    let human = builtin::human().expect("human");
    let stream =
        TeleopStream::simulated(&human, &CupTaskData::default(), 1, 5.0, 200.0).expect("stream");
    let cycles: Vec<_> = stream.cycles().collect();
    let budget = SqpSettings::default().max_runs(Some(2));
    let modes = [("parallel", true), ("in_turn", false)];
    let mut g = c.benchmark_group("assist_stream");
    for which in BuiltinHand::ROBOTS {
        let mut assistants: Vec<Assistant> = modes
            .iter()
            .map(|&(_, parallel)| {
                Assistant::builder(which.load().expect("hand"))
                    .search_settings(budget)
                    .policy(Box::new(
                        Hysteresis::new(MostPreferred, HysteresisConfig::default())
                            .expect("policy"),
                    ))
                    .parallel(parallel)
                    .build()
                    .expect("assistant")
            })
            .collect();
        let step = |a: &mut Assistant, i: usize| {
            let cycle = &cycles[i % cycles.len()];
            if cycle.first {
                a.reset();
            }
            black_box(
                a.assist(black_box(&Command::new(cycle.configuration.clone())))
                    .expect("assist"),
            );
        };
        let mut t: Vec<Vec<Duration>> = vec![Vec::with_capacity(2 * cycles.len()); modes.len()];
        for i in 0..2 * cycles.len() {
            for j in 0..modes.len() {
                let m = (i + j) % modes.len();
                let t0 = Instant::now();
                step(&mut assistants[m], i);
                t[m].push(t0.elapsed());
            }
        }
        for ((name, _), t) in modes.iter().zip(&mut t) {
            t.sort();
            let q = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
            println!(
                "assist stream {} {name} ({} calls): p50 {:?}  p99 {:?}  max {:?}",
                which.id(),
                t.len(),
                q(0.5),
                q(0.99),
                q(1.0)
            );
        }
        for ((name, _), a) in modes.iter().zip(&mut assistants) {
            a.reset();
            let mut i = 0;
            g.bench_function(BenchmarkId::new(*name, which.id()), |b| {
                b.iter(|| {
                    step(a, i);
                    i += 1;
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, stream, assist, adaptation);
criterion_main!(benches);
