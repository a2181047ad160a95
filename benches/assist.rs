//! The whole online decision: `Assistant::assist` on the built-in robot hands
//! (three strategies, five features with O5 at 32 x 32, inference).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp::control::prelude::{CupTaskData, SeedableRng};
use prefgrasp::control::rand::rngs::StdRng;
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
    let mut g = c.benchmark_group("assist");
    for which in BuiltinHand::ROBOTS {
        let mut a = Assistant::builder(which.load().expect("hand"))
            .build()
            .expect("assistant");
        // A new command each call (the solvers warm-start from the previous cycle).
        let mut i = 0;
        g.bench_function(BenchmarkId::new("varying_commands", which.id()), |b| {
            b.iter(|| {
                i = (i + 1) % commands.len();
                black_box(a.assist(black_box(&commands[i])).expect("assist"))
            })
        });
        // The same command every cycle (a steady hand).
        a.reset();
        g.bench_function(BenchmarkId::new("steady_command", which.id()), |b| {
            b.iter(|| black_box(a.assist(black_box(&commands[0])).expect("assist")))
        });
    }
    g.finish();
}

criterion_group!(benches, assist);
criterion_main!(benches);
