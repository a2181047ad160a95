//! Settling one planned grasp on the cup and measuring its quality (the
//! per-proposal cost of the execution stage, issue 13).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp_geometry::{
    Cup, CupGeometry, GraspObject, HandShapes, PosedHand, ShapeSettings, hand_cup_contacts,
};
use prefgrasp_grasp::{
    GraspSettings, QualitySettings, SettleSettings, cup_grasp_quality, execute_grasp, settle,
    settle_remembering, settle_warm,
};
use prefgrasp_kinematics::builtin::BuiltinHand;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector};

/// A side grasp of the body at azimuth `az`, palm `standoff` off the
/// surface, fingers planned at `closure` (wrapped into the wall).
fn side(hand: &Hand, az: f64, standoff: f64, closure: f64) -> HandConfiguration {
    let out = Vector::new(az.cos(), az.sin(), 0.0);
    let a = GraspAttributes::new(
        -out,
        out * (0.04 + standoff) + Vector::new(0.0, 0.0, 0.05),
        [closure; 3],
    )
    .expect("valid attributes");
    hand.configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
        .expect("reachable")
}

fn bench(c: &mut Criterion) {
    let cup = CupGeometry::new(&Cup::default()).expect("default cup");
    // as the execution stage settles (the plan's penetration not measured)
    let settings = SettleSettings {
        measure_plan: false,
        ..SettleSettings::default()
    };
    let quality = QualitySettings::default();
    let mut group = c.benchmark_group("settle");
    for which in [BuiltinHand::ThreeFinger, BuiltinHand::TwoFinger] {
        let hand = which.load().expect("built-in hand");
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let cases = [
            ("side_wrapped", side(&hand, -1.6, 0.01, 0.75)),
            ("side_apart", side(&hand, 2.0, 0.06, 0.3)),
        ];
        for (name, planned) in &cases {
            group.bench_with_input(
                BenchmarkId::new(format!("{name}_settle_and_quality"), hand.name()),
                planned,
                |b, planned| {
                    b.iter(|| {
                        let s = settle(&hand, &shapes, &cup, black_box(planned), &settings)
                            .expect("settles");
                        cup_grasp_quality(&cup, &s.report.contacts, &quality).expect("quality")
                    })
                },
            );
        }
        // the next control cycle: the plan moved by 1 mm and 0.01 rad,
        // settled warm from the previous cycle's settle
        for (name, planned) in &cases {
            let previous = settle(&hand, &shapes, &cup, planned, &settings).expect("settles");
            let mut next = planned.clone();
            next.base.translation += Vector::new(5e-4, -5e-4, 7e-4);
            for q in &mut next.joints {
                *q += 0.01;
            }
            group.bench_with_input(
                BenchmarkId::new(format!("{name}_next_cycle_warm"), hand.name()),
                &next,
                |b, next| {
                    b.iter(|| {
                        let s = settle_warm(
                            &hand,
                            &shapes,
                            &cup,
                            black_box(next),
                            &settings,
                            Some(&previous.report),
                        )
                        .expect("settles");
                        cup_grasp_quality(&cup, &s.report.contacts, &quality).expect("quality")
                    })
                },
            );
            // the same, from the previous settle's memory (its scan's
            // certified answers reused)
            let (_, memory) = settle_remembering(&hand, &shapes, &cup, planned, &settings, None)
                .expect("settles");
            group.bench_with_input(
                BenchmarkId::new(format!("{name}_next_cycle_remembered"), hand.name()),
                &next,
                |b, next| {
                    b.iter(|| {
                        let (s, _) = settle_remembering(
                            &hand,
                            &shapes,
                            &cup,
                            black_box(next),
                            &settings,
                            Some(&memory),
                        )
                        .expect("settles");
                        cup_grasp_quality(&cup, &s.report.contacts, &quality).expect("quality")
                    })
                },
            );
        }
        let s = settle(&hand, &shapes, &cup, &cases[0].1, &settings).expect("settles");
        group.bench_with_input(
            BenchmarkId::new("quality_only", hand.name()),
            &s.report.contacts,
            |b, contacts| b.iter(|| cup_grasp_quality(&cup, black_box(contacts), &quality)),
        );
    }
    group.finish();
}

/// Contacts and settle of one grasp on the cup as a mesh (32 azimuths,
/// 3.6k triangles, within 0.19 mm of the cup) against the parametric cup
/// (issue 19: within 2x).
fn bench_mesh(c: &mut Criterion) {
    let cup = CupGeometry::new(&Cup::default()).expect("default cup");
    let mesh = cup.solid.to_mesh(32).expect("tessellates");
    let triangles = mesh.triangles().len();
    let objects = [
        ("cup".to_owned(), GraspObject::from(cup.clone())),
        (
            format!("cup_mesh_{triangles}_triangles"),
            GraspObject::mesh(mesh).expect("closed"),
        ),
    ];
    let settings = SettleSettings {
        measure_plan: false,
        ..SettleSettings::default()
    };
    let mut group = c.benchmark_group("settle_and_contacts");
    for which in [BuiltinHand::ThreeFinger, BuiltinHand::TwoFinger] {
        let hand = which.load().expect("built-in hand");
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        for (case, planned) in [
            ("side_wrapped", side(&hand, -1.6, 0.01, 0.75)),
            ("side_apart", side(&hand, 2.0, 0.06, 0.3)),
        ] {
            for (name, object) in &objects {
                group.bench_with_input(
                    BenchmarkId::new(format!("{case}_{name}"), hand.name()),
                    &planned,
                    |b, planned| {
                        b.iter(|| {
                            let s = settle(&hand, &shapes, object, black_box(planned), &settings)
                                .expect("settles");
                            let posed = PosedHand::from_configuration(
                                &hand,
                                &shapes,
                                &s.configuration,
                                LimitMode::Clamp,
                            )
                            .expect("posed");
                            hand_cup_contacts(object, &posed, 1e-4).expect("contacts")
                        })
                    },
                );
            }
        }
    }
    group.finish();
}

/// The grasping execution (issue 30) on the same plans: the execution
/// alone, and with the executed contacts' quality (ε) as the features
/// stage computes it.
fn bench_execute(c: &mut Criterion) {
    let cup = CupGeometry::new(&Cup::default()).expect("default cup");
    let settings = GraspSettings {
        measure_plan: false,
        ..GraspSettings::default()
    };
    let quality = QualitySettings::default();
    let mut group = c.benchmark_group("execute");
    for which in [BuiltinHand::ThreeFinger, BuiltinHand::TwoFinger] {
        let hand = which.load().expect("built-in hand");
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        for (name, planned) in [
            ("side_wrapped", side(&hand, -1.6, 0.01, 0.75)),
            ("side_apart", side(&hand, 2.0, 0.06, 0.3)),
        ] {
            group.bench_with_input(
                BenchmarkId::new(format!("{name}_execute"), hand.name()),
                &planned,
                |b, planned| {
                    b.iter(|| {
                        execute_grasp(&hand, &shapes, &cup, black_box(planned), &settings)
                            .expect("executes")
                    })
                },
            );
            let g = execute_grasp(&hand, &shapes, &cup, &planned, &settings).expect("executes");
            group.bench_with_input(
                BenchmarkId::new(
                    format!("{name}_quality_of_{}_contacts", g.report.contacts.len()),
                    hand.name(),
                ),
                &g,
                |b, g| {
                    b.iter(|| {
                        cup_grasp_quality(&cup, black_box(&g.report.contacts), &quality)
                            .expect("quality")
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, bench, bench_mesh, bench_execute);
criterion_main!(benches);
