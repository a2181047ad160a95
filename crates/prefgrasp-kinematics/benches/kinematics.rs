//! Forward kinematics and attribute extraction of the built-in hands.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp_kinematics::builtin::BuiltinHand;
use prefgrasp_kinematics::model::LinkPoses;
use prefgrasp_kinematics::{GraspAttributes, HandConfiguration, LimitMode, Pose, Vector};

fn fk(c: &mut Criterion) {
    let mut g = c.benchmark_group("fk");
    for which in BuiltinHand::ALL {
        let hand = which.load().expect("built-in hand");
        let q = hand.model.mid_configuration();
        let mut scratch = Vec::new();
        let mut out = LinkPoses {
            poses: Vec::new(),
            clamped: Vec::new(),
        };
        g.bench_with_input(BenchmarkId::new("fk_into", which.id()), &q, |b, q| {
            b.iter(|| {
                hand.model
                    .fk_into(
                        &Pose::IDENTITY,
                        black_box(q),
                        LimitMode::Strict,
                        &mut scratch,
                        &mut out,
                    )
                    .expect("fk");
                black_box(&out.poses);
            })
        });
        g.bench_with_input(BenchmarkId::new("fk_alloc", which.id()), &q, |b, q| {
            b.iter(|| black_box(hand.model.fk(black_box(q), LimitMode::Strict).expect("fk")))
        });
    }
    g.finish();
}

fn attributes(c: &mut Criterion) {
    let mut g = c.benchmark_group("attributes");
    for which in BuiltinHand::ALL {
        let hand = which.load().expect("built-in hand");
        let cfg = HandConfiguration {
            base: Pose::IDENTITY,
            joints: hand.model.mid_configuration(),
        };
        g.bench_with_input(BenchmarkId::new("extract", which.id()), &cfg, |b, cfg| {
            b.iter(|| black_box(hand.attributes(black_box(cfg)).expect("attributes")))
        });
        let a = GraspAttributes::new(
            Vector::new(0.0, -1.0, 0.0),
            Vector::new(0.0, 0.1, 0.06),
            [0.4, 0.5, 0.5],
        )
        .expect("attributes");
        g.bench_with_input(
            BenchmarkId::new("to_configuration", which.id()),
            &a,
            |b, a| {
                b.iter(|| {
                    black_box(
                        hand.configuration_from_attributes(
                            black_box(a),
                            Vector::Z,
                            LimitMode::Clamp,
                        )
                        .expect("inverse"),
                    )
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, fk, attributes);
criterion_main!(benches);
