//! All features for the three strategies' proposals, with O5 at 32 x 32 and 64 x 64.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use prefgrasp_control::prelude::*;
use prefgrasp_features::prelude::*;
use prefgrasp_kinematics::{WorkspaceBox, builtin};

fn features(c: &mut Criterion) {
    let env = Environment::builtin().expect("environment");
    let human = PreparedHand::new(builtin::human().expect("human")).expect("shapes");
    let models = CupModels::builtin().expect("models");
    let command = CupTaskData::default()
        .sample_command(
            &human.hand,
            MOVE_TASK,
            &mut prefgrasp_control::rand::rngs::StdRng::seed_from_u64(5),
        )
        .expect("command");
    let intent = models.intent.infer(&command.attributes).expect("intent");
    let mut g = c.benchmark_group("features");
    for (name, hand) in [
        ("three_finger", builtin::three_finger()),
        ("two_finger", builtin::two_finger()),
    ] {
        let robot = PreparedHand::new(hand.expect("hand")).expect("shapes");
        let operator = Operator::new(&human, &command.configuration, &intent).expect("operator");
        let bounds = robot
            .hand
            .attribute_bounds(&WorkspaceBox::default())
            .expect("bounds");
        let input = StrategyInput::new(&operator.attributes, &intent, &robot.hand, &bounds)
            .forward_hint(command.forward);
        let proposals: Vec<Proposal> = models
            .strategies()
            .iter()
            .map(|s| s.propose(&input).expect("proposal"))
            .collect();
        let grasps: Vec<ProposedGrasp> = proposals.iter().map(ProposedGrasp::from).collect();
        for side in [32usize, 64] {
            let layer = InterpretationLayer::standard(env.clone(), side).expect("layer");
            g.bench_with_input(
                BenchmarkId::new(format!("all_5_{name}"), format!("{side}x{side}")),
                &side,
                |b, _| {
                    b.iter(|| {
                        black_box(
                            layer
                                .compute(black_box(&operator), &robot, &grasps)
                                .expect("matrix"),
                        )
                    })
                },
            );
        }
        let no_vision = InterpretationLayer::new(
            env.clone(),
            vec![
                Box::new(IntentError),
                Box::new(KinematicDistance),
                Box::new(JointDistance::default()),
                Box::new(FingertipDistance::default()),
            ],
        )
        .expect("layer");
        g.bench_function(BenchmarkId::new(format!("o1_to_o4_{name}"), "-"), |b| {
            b.iter(|| {
                black_box(
                    no_vision
                        .compute(black_box(&operator), &robot, &grasps)
                        .expect("matrix"),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, features);
criterion_main!(benches);
