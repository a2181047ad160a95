//! One strategy's stage (`CommandStage::run`) against the same steps taken
//! one by one: propose, execute, features, task success.

use prefgrasp_control::prelude::*;
use prefgrasp_features::{
    CommandStage, Environment, ExecuteWhen, ExecutedProposal, ExecutionSettings, FeatureError,
    FeatureGrasp, InterpretationLayer, Operator, PreparedHand, ProposedGrasp,
};
use prefgrasp_kinematics::{
    AttributeBounds, GraspAttributes, LimitMode, Vector, WorkspaceBox, builtin,
};

struct Setup {
    human: PreparedHand,
    robot: PreparedHand,
    layer: InterpretationLayer,
    models: CupModels,
    bounds: AttributeBounds,
}

fn setup() -> Setup {
    let robot = PreparedHand::new(builtin::three_finger().expect("3f")).expect("shapes");
    Setup {
        human: PreparedHand::new(builtin::human().expect("human")).expect("shapes"),
        bounds: robot
            .hand
            .attribute_bounds(&WorkspaceBox::default())
            .expect("bounds"),
        robot,
        layer: InterpretationLayer::standard(Environment::builtin().expect("env"), 32)
            .expect("layer"),
        models: CupModels::builtin().expect("models"),
    }
}

fn command(s: &Setup) -> (prefgrasp_kinematics::HandConfiguration, TaskDistribution) {
    let a = GraspAttributes::new(
        Vector::new(0.0, 1.0, 0.0),
        Vector::new(0.0, -0.1, 0.06),
        [0.5; 3],
    )
    .expect("attributes");
    let cfg = s
        .human
        .hand
        .configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
        .expect("configuration");
    (cfg, TaskDistribution::new(vec![0.6, 0.3, 0.1]).expect("T"))
}

/// Each stage equals the steps one by one, to the bit: the strategy's
/// proposal, its execution, the layer's row of the whole matrix and the
/// task model's posterior of the most likely task at the ranked grasp.
#[test]
fn a_stage_is_propose_execute_features_and_task_success() {
    let s = setup();
    let (cfg, intent) = command(&s);
    let op = Operator::new(&s.human, &cfg, &intent).expect("operator");
    let bounds = &s.bounds;
    let execution = ExecutionSettings::default();
    let forward = Vector::new(0.0, 1.0, 0.0);
    let stages = CommandStage::new(
        &op, &intent, &s.robot, bounds, &s.layer, &execution, forward,
    );
    let strategies = s.models.strategies();
    let input =
        StrategyInput::new(&op.attributes, &intent, &s.robot.hand, bounds).forward_hint(forward);
    let mut executed = Vec::new();
    let mut outcomes = Vec::new();
    for (k, strategy) in strategies.iter().enumerate() {
        let o = stages.run(strategy.as_ref(), k, None, None).expect("stage");
        let p = strategy.propose(&input).expect("proposal");
        assert_eq!(o.proposal.attributes, p.attributes);
        assert_eq!(o.proposal.configuration.joints, p.configuration.joints);
        let e = ExecutedProposal::execute(p, &s.robot, s.layer.environment(), &execution)
            .expect("execution");
        let (oe, _) = o.executed.as_ref().expect("executed features execute");
        assert_eq!(oe.configuration.joints, e.configuration.joints);
        assert_eq!(oe.configuration.base, e.configuration.base);
        let want = s
            .layer
            .environment()
            .task_model
            .posterior(e.attributes.as_slice())
            .expect("posterior")[intent.most_likely()];
        assert_eq!(o.success.to_bits(), want.to_bits());
        executed.push(e);
        outcomes.push(o);
    }
    let grasps: Vec<ProposedGrasp<'_>> = executed
        .iter()
        .map(|e| e.feature_grasp(FeatureGrasp::Executed))
        .collect();
    let m = s.layer.compute(&op, &s.robot, &grasps).expect("matrix");
    for (k, o) in outcomes.iter().enumerate() {
        assert_eq!(o.row.as_slice(), m.row(k).expect("row"));
    }
}

/// Planned features: a ranked-only stage executes nothing and its row is
/// the planned grasp's; an always-executing stage executes and still ranks
/// the planned grasp (the study's trials record the execution).
#[test]
fn planned_features_execute_only_when_asked() {
    let s = setup();
    let (cfg, intent) = command(&s);
    let op = Operator::new(&s.human, &cfg, &intent).expect("operator");
    let bounds = &s.bounds;
    let execution = ExecutionSettings {
        features_on: FeatureGrasp::Planned,
        ..ExecutionSettings::default()
    };
    let strategies = s.models.strategies();
    let make = || {
        CommandStage::new(
            &op,
            &intent,
            &s.robot,
            bounds,
            &s.layer,
            &execution,
            Vector::new(0.0, 1.0, 0.0),
        )
    };
    let ranked = make()
        .run(strategies[1].as_ref(), 1, None, None)
        .expect("stage");
    let always = make()
        .execute(ExecuteWhen::Always)
        .run(strategies[1].as_ref(), 1, None, None)
        .expect("stage");
    assert!(ranked.executed.is_none());
    assert!(always.executed.is_some());
    assert_eq!(ranked.row, always.row);
    let planned = ProposedGrasp::from(&ranked.proposal);
    let m = s.layer.compute(&op, &s.robot, &[planned]).expect("matrix");
    assert_eq!(ranked.row.as_slice(), m.row(0).expect("row"));
}

/// A strategy's error comes out of the stage as the control error it is.
#[test]
fn a_strategy_error_is_a_control_error() {
    let s = setup();
    let (cfg, _) = command(&s);
    // an intent over 2 tasks where the task models have 3
    let wrong = TaskDistribution::new(vec![0.5, 0.5]).expect("T");
    let intent = TaskDistribution::new(vec![0.6, 0.3, 0.1]).expect("T");
    let op = Operator::new(&s.human, &cfg, &intent).expect("operator");
    let bounds = &s.bounds;
    let execution = ExecutionSettings::default();
    let stages = CommandStage::new(
        &op,
        &wrong,
        &s.robot,
        bounds,
        &s.layer,
        &execution,
        Vector::new(0.0, 1.0, 0.0),
    );
    let strategies = s.models.strategies();
    let e = stages
        .run(strategies[0].as_ref(), 0, None, None)
        .expect_err("a 2-task intent");
    assert!(matches!(e, FeatureError::Control(_)), "{e}");
}

/// A plan that is the last one's to the bit takes the last execution (marked
/// here, so that a second execution would show), with the new proposal as
/// its plan, and the features and task success of that execution; a plan
/// that differs in one bit of one joint is executed again.
#[test]
fn a_repeated_plan_reuses_its_execution_and_a_changed_one_is_executed() {
    let s = setup();
    let (cfg, intent) = command(&s);
    let op = Operator::new(&s.human, &cfg, &intent).expect("operator");
    let execution = ExecutionSettings::default();
    let stages = CommandStage::new(
        &op,
        &intent,
        &s.robot,
        &s.bounds,
        &s.layer,
        &execution,
        Vector::new(0.0, 1.0, 0.0),
    );
    let strategies = s.models.strategies();
    for (k, strategy) in strategies.iter().enumerate() {
        let first = stages.run(strategy.as_ref(), k, None, None).expect("stage");
        let (mut last, memory) = first.executed.clone().expect("executed");
        // a mark no execution of this plan gives
        last.settle.palm_retreat = 0.123;
        last.planned.report.iterations += 1000;
        let reused = stages
            .run_reusing(strategy.as_ref(), k, None, Some(&memory), Some(&last))
            .expect("stage");
        let (e, m) = reused.executed.as_ref().expect("executed");
        assert_eq!(
            e.settle.palm_retreat,
            0.123,
            "{}: executed again",
            strategy.name()
        );
        assert_eq!(
            &e.planned, &reused.proposal,
            "the reused execution takes the new plan"
        );
        assert_eq!(e.configuration, last.configuration);
        assert_eq!(m.palm_retreat(), memory.palm_retreat());
        // the features and task success are those of the reused grasp
        assert_eq!(reused.row, first.row);
        assert_eq!(reused.success.to_bits(), first.success.to_bits());

        // one bit of one joint of the last plan changed: executed again
        let mut moved = last.clone();
        let j = &mut moved.planned.configuration.joints[0];
        *j = f64::from_bits(j.to_bits() + 1);
        let fresh = stages
            .run_reusing(strategy.as_ref(), k, None, Some(&memory), Some(&moved))
            .expect("stage");
        let (e, _) = fresh.executed.as_ref().expect("executed");
        assert_ne!(
            e.settle.palm_retreat,
            0.123,
            "{}: reused a changed plan",
            strategy.name()
        );
        assert_eq!(&e.planned, &fresh.proposal);
    }
}
