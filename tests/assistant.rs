//! The Assistant through the facade only, as a user's crate would use it.

use prefgrasp::assistant::{ASSISTANT_MODEL_VERSION, Calibration, PolicyInput, score_margin};
use prefgrasp::control::prelude::{SeedableRng, TaskGrounding};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::prelude::*;
use prefgrasp::{AssistError, AssistantModel, RankedStrategy};

/// An untrained model with the names the default assistant uses.
fn untrained(hand: &str, strategies: &[&str], seed: u64) -> AssistantModel {
    let features = [
        "o1_intent_error",
        "o2_kinematic_distance",
        "o3_joint_distance",
        "o4_fingertip_distance",
        "o5_vision_distance",
    ];
    AssistantModel {
        format_version: ASSISTANT_MODEL_VERSION,
        hand: hand.into(),
        strategies: strategies.iter().map(|s| s.to_string()).collect(),
        features: features.iter().map(|s| s.to_string()).collect(),
        features_on: prefgrasp::features::FeatureGrasp::Executed,
        model: PreferenceModel::new(strategies.len(), features.len(), &[10], seed).expect("model"),
        calibration: Calibration::default(),
        provenance: "untrained, for tests".into(),
    }
}

fn commands(n: usize, seed: u64) -> Vec<Command> {
    let human = prefgrasp::kinematics::builtin::human().expect("human");
    let data = CupTaskData::default();
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            Command::new(
                data.sample_command(&human, i % 3, &mut rng)
                    .expect("command")
                    .configuration,
            )
        })
        .collect()
}

fn assistant(which: BuiltinHand) -> Assistant {
    let hand = which.load().expect("hand");
    let name = hand.name().to_owned();
    Assistant::builder(hand)
        .model(untrained(&name, &["intent", "mimic", "hybrid"], 3))
        .build()
        .expect("assistant")
}

#[test]
fn assist_on_every_built_in_robot_hand() {
    for which in BuiltinHand::ROBOTS {
        let mut a = assistant(which);
        for c in commands(6, 11) {
            let out = a.assist(&c).expect("assist");
            assert_eq!(out.ranking.len(), 3);
            let mut ranks: Vec<u32> = out.ranking.iter().map(|r| r.rank).collect();
            ranks.sort_unstable();
            assert_eq!(ranks, vec![1, 2, 3], "the ranking is a permutation");
            assert_eq!(out.ranking[out.chosen].rank, 1, "most preferred by default");
            assert!(out.confidence > 0.0 && out.confidence < 1.0);
            assert_eq!(out.reports().count(), 3);
            assert_eq!(out.grasp().strategy, out.ranking[out.chosen].strategy);
            // the chosen grasp is feasible for the robot
            let bounds = a
                .robot()
                .attribute_bounds(&WorkspaceBox::default())
                .expect("bounds");
            assert!(bounds.contains(&out.grasp().attributes, 1e-9));
            assert!((out.grasp().attributes.palm_direction().length() - 1.0).abs() < 1e-9);
            assert_eq!(out.features.proposals, 3);
        }
    }
}

#[test]
fn bad_commands_are_errors_and_the_assistant_stays_usable() {
    let mut a = assistant(BuiltinHand::ThreeFinger);
    let good = commands(1, 5).remove(0);
    let first = a.assist(&good).expect("assist");
    let mut nan = good.clone();
    nan.configuration.joints[2] = f64::NAN;
    assert!(a.assist(&nan).is_err());
    let mut short = good.clone();
    short.configuration.joints.pop();
    assert!(a.assist(&short).is_err());
    let mut bad_base = good.clone();
    bad_base.configuration.base.translation.x = f64::INFINITY;
    assert!(a.assist(&bad_base).is_err());
    // still usable, and deterministic given the same warm starts
    let again = a.assist(&good).expect("assist after errors");
    assert_eq!(again.chosen, first.chosen);
    assert_eq!(
        again.ranking.iter().map(|r| r.rank).collect::<Vec<_>>(),
        first.ranking.iter().map(|r| r.rank).collect::<Vec<_>>()
    );
}

#[test]
fn a_given_intent_overrides_the_intent_model() {
    let mut a = assistant(BuiltinHand::TwoFinger);
    let mut c = commands(1, 8).remove(0);
    c.intent = Some(TaskDistribution::one_hot(3, 2).expect("T"));
    let out = a.assist(&c).expect("assist");
    assert_eq!(out.intent.probabilities(), &[0.0, 0.0, 1.0]);
}

/// A user policy: always the strategy named "mimic".
#[derive(Debug)]
struct AlwaysMimic;
impl Policy for AlwaysMimic {
    fn name(&self) -> &str {
        "always_mimic"
    }
    fn choose(&self, input: &PolicyInput<'_>) -> usize {
        input
            .ranking
            .iter()
            .position(|r| r.strategy == "mimic")
            .unwrap_or(0)
    }
}

#[test]
fn custom_and_built_in_policies() {
    let hand = BuiltinHand::ThreeFinger.load().expect("hand");
    let name = hand.name().to_owned();
    let mut a = Assistant::builder(hand)
        .model(untrained(&name, &["intent", "mimic", "hybrid"], 3))
        .policy(Box::new(AlwaysMimic))
        .build()
        .expect("assistant");
    for c in commands(3, 2) {
        let out = a.assist(&c).expect("assist");
        assert_eq!(out.grasp().strategy, "mimic");
    }
    // AvoidLeastPreferred: never the worst-ranked, the best task success among the rest
    let ranking = vec![
        RankedStrategy {
            strategy: "a".into(),
            score: 1.0,
            rank: 1,
            task_success: 0.2,
        },
        RankedStrategy {
            strategy: "b".into(),
            score: 2.0,
            rank: 2,
            task_success: 0.9,
        },
        RankedStrategy {
            strategy: "c".into(),
            score: 3.0,
            rank: 3,
            task_success: 1.0,
        },
    ];
    let intent = TaskDistribution::uniform(3).expect("T");
    let input = PolicyInput {
        ranking: &ranking,
        proposals: &[],
        intent: &intent,
        executed: &[],
    };
    assert_eq!(AvoidLeastPreferred.choose(&input), 1);
    assert_eq!(MostPreferred.choose(&input), 0);
    // nothing executed: the most preferred
    assert_eq!(MostPreferredHolding.choose(&input), 0);
}

/// The default policy executes the most preferred proposal among those in
/// force closure, the most preferred when none is; the paper's
/// `MostPreferred` ignores closure.
#[test]
fn the_default_policy_prefers_grasps_in_force_closure() {
    let mut a = assistant(BuiltinHand::TwoFinger);
    let c = &commands(1, 5)[0];
    let out = a.assist(c).expect("assist");
    assert_eq!(out.executed.len(), 3);
    let mut executed = out.executed.clone();
    let ranking: Vec<RankedStrategy> = [1, 3, 2]
        .iter()
        .zip(["a", "b", "c"])
        .map(|(&rank, s)| RankedStrategy {
            strategy: s.into(),
            score: f64::from(rank),
            rank,
            task_success: 0.5,
        })
        .collect();
    let intent = TaskDistribution::uniform(3).expect("T");
    let choose = |executed: &[prefgrasp::features::ExecutedProposal]| {
        let input = PolicyInput {
            ranking: &ranking,
            proposals: &out.proposals,
            intent: &intent,
            executed,
        };
        (
            MostPreferredHolding.choose(&input),
            MostPreferred.choose(&input),
        )
    };
    for (closed, want) in [
        ([false, true, true], 2),
        ([false, true, false], 1),
        ([true, false, false], 0),
        ([true, true, true], 0),
        ([false, false, false], 0),
    ] {
        for (e, c) in executed.iter_mut().zip(closed) {
            e.quality.force_closure = c;
        }
        assert_eq!(choose(&executed), (want, 0), "closure {closed:?}");
    }
    // and the assistant's decision is that policy's on its own ranking
    let input = PolicyInput {
        ranking: &out.ranking,
        proposals: &out.proposals,
        intent: &out.intent,
        executed: &out.executed,
    };
    assert_eq!(out.chosen, MostPreferredHolding.choose(&input));
    let closed = out.executed.iter().any(|e| e.quality.force_closure);
    assert_eq!(out.executed[out.chosen].quality.force_closure, closed);
}

/// A fourth strategy: the mimic strategy under another name.
#[derive(Debug)]
struct Echo(MimicStrategy);
impl Strategy for Echo {
    fn name(&self) -> &str {
        "echo"
    }
    fn propose(&self, input: &StrategyInput<'_>) -> prefgrasp::control::Result<Proposal> {
        let mut p = self.0.propose(input)?;
        p.strategy = "echo".into();
        Ok(p)
    }
}

#[test]
fn a_user_strategy_joins_the_ranking() {
    let hand = BuiltinHand::TwoFinger.load().expect("hand");
    let name = hand.name().to_owned();
    // the model must rank four strategies
    let err = Assistant::builder(hand.clone())
        .model(untrained(&name, &["intent", "mimic", "hybrid"], 3))
        .add_strategy(Box::new(Echo(MimicStrategy::new())))
        .build()
        .unwrap_err();
    assert!(matches!(err, AssistError::Setup { .. }), "{err}");
    let mut a = Assistant::builder(hand)
        .model(untrained(&name, &["intent", "mimic", "hybrid", "echo"], 3))
        .add_strategy(Box::new(Echo(MimicStrategy::new())))
        .build()
        .expect("assistant");
    let out = a.assist(&commands(1, 4)[0]).expect("assist");
    assert_eq!(out.ranking.len(), 4);
    assert_eq!(out.ranking[3].strategy, "echo");
    assert_eq!(
        a.strategy_names(),
        vec!["intent", "mimic", "hybrid", "echo"]
    );
}

/// The search settings reach the default strategies (a run budget shows in
/// their reports) and are refused beside strategies of the caller's own or
/// when invalid.
#[test]
fn search_settings_reach_the_default_strategies() {
    let hand = BuiltinHand::ThreeFinger.load().expect("hand");
    let name = hand.name().to_owned();
    let budget = SqpSettings::default().max_runs(Some(1));
    let mut a = Assistant::builder(hand.clone())
        .model(untrained(&name, &["intent", "mimic", "hybrid"], 3))
        .search_settings(budget)
        .build()
        .expect("assistant");
    for c in commands(6, 11) {
        let out = a.assist(&c).expect("assist");
        assert!(out.reports().all(|r| r.starts_optimised <= 1));
    }
    let err = Assistant::builder(hand.clone())
        .model(untrained(&name, &["intent", "mimic", "hybrid"], 3))
        .strategies(CupModels::builtin().expect("models").strategies())
        .search_settings(budget)
        .build()
        .unwrap_err();
    assert!(matches!(err, AssistError::Setup { .. }), "{err}");
    let err = Assistant::builder(hand)
        .model(untrained(&name, &["intent", "mimic", "hybrid"], 3))
        .search_settings(SqpSettings::default().max_runs(Some(0)))
        .build()
        .unwrap_err();
    assert!(err.to_string().contains("max_runs"), "{err}");
}

#[test]
fn model_files_round_trip_and_bad_ones_fail() {
    let m = untrained("prefgrasp 3-finger hand", &["intent", "mimic", "hybrid"], 9);
    let json = m.to_json().expect("json");
    assert_eq!(AssistantModel::from_json(&json).expect("parse"), m);
    assert!(AssistantModel::from_json(&json[..json.len() / 2]).is_err());
    assert!(
        AssistantModel::from_json(&json.replacen(
            "\"format_version\": 1",
            "\"format_version\": 7",
            1
        ))
        .is_err()
    );
    let mut wrong = m.clone();
    wrong.features.pop();
    assert!(AssistantModel::from_json(&wrong.to_json().expect("json")).is_err());
}

#[test]
fn calibration_is_fitted_and_monotone() {
    assert_eq!(score_margin(&[2.0, 1.0, 3.0]), 1.0);
    assert_eq!(score_margin(&[1.0]), 0.0);
    let c = Calibration { a: 3.0, b: -1.0 };
    assert!(c.confidence(0.1) < c.confidence(1.0));
    // A model trained on a clean linear problem is confident where it is right.
    let data = prefgrasp::model::synthetic::LinearUtilityProblem::default()
        .examples(400)
        .noise(0.5)
        .generate(3)
        .expect("data");
    let split = data.split(SplitFractions::new(0.7, 0.15, 0.15).expect("fractions"), 1);
    let model = SmuConfig::default()
        .stages(5)
        .fit(
            &PreferenceModel::new(3, 5, &[10], 1).expect("model"),
            &data,
            &split,
        )
        .expect("fit")
        .model;
    let fitted = Calibration::fit(&model, &data.subset(&split.validation).expect("subset"))
        .expect("calibrate");
    assert!(
        fitted.a > 0.0,
        "larger margins are more often right: {fitted:?}"
    );
}

#[test]
fn assist_executes_every_proposal_on_the_cup_surface() {
    use prefgrasp::features::ExecutionSettings;
    use prefgrasp::geometry::{
        Cup, CupGeometry, HandShapes, PosedHand, ShapeSettings, hand_cup_contacts,
    };
    use prefgrasp::kinematics::LimitMode;
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    for which in [BuiltinHand::ThreeFinger, BuiltinHand::TwoFinger] {
        let mut a = assistant(which);
        assert_eq!(*a.execution(), ExecutionSettings::default());
        let shapes = HandShapes::new(a.robot(), &ShapeSettings::default()).expect("shapes");
        let finger_dofs: Vec<usize> = a
            .robot()
            .fingers
            .iter()
            .flat_map(|f| f.joints.iter().map(|j| j.dof))
            .collect();
        let mut touching = 0;
        for c in commands(6, 7) {
            let out = a.assist(&c).expect("assist");
            assert_eq!(out.executed.len(), out.proposals.len());
            assert_eq!(out.executed_grasp(), Some(&out.executed[out.chosen]));
            for (e, p) in out.executed.iter().zip(&out.proposals) {
                assert_eq!(&e.planned, p, "the executed proposal keeps its plan");
                assert!(
                    e.settle.max_penetration <= 0.5e-3,
                    "{}: executed grasp penetrates {} m",
                    p.strategy,
                    e.settle.max_penetration
                );
                // an independent contact query on the executed configuration
                let posed = PosedHand::from_configuration(
                    a.robot(),
                    &shapes,
                    &e.configuration,
                    LimitMode::Clamp,
                )
                .expect("posed");
                let report = hand_cup_contacts(&cup, &posed, 1e-4).expect("contacts");
                assert!(
                    report.max_penetration <= (cup.wall_error + 1e-6).min(0.5e-3),
                    "executed grasp penetrates {} m",
                    report.max_penetration
                );
                // Only the palm's translation along its normal and the
                // finger joints differ from the plan.
                let (pb, eb) = (&p.configuration.base, &e.configuration.base);
                assert!(
                    pb.rotation.dot(eb.rotation).abs() > 1.0 - 1e-12,
                    "the palm turned: {:?} -> {:?}",
                    pb.rotation,
                    eb.rotation
                );
                let n = p.attributes.palm_direction();
                let d = eb.translation - pb.translation;
                let across = d - n * d.dot(n);
                assert!(
                    across.length() <= 1e-9,
                    "the palm moved {across:?} across its normal"
                );
                // (the retreat is negative when the palm advanced)
                assert!(
                    (d.length() - e.settle.palm_retreat.abs()).abs() <= 1e-9,
                    "the palm moved {} m, retreat {} m",
                    d.length(),
                    e.settle.palm_retreat
                );
                assert!(
                    (e.attributes.palm_direction() - n).length() <= 1e-9,
                    "the palm direction changed"
                );
                assert_eq!(e.configuration.joints.len(), p.configuration.joints.len());
                for (j, (q, qp)) in e
                    .configuration
                    .joints
                    .iter()
                    .zip(&p.configuration.joints)
                    .enumerate()
                {
                    if !finger_dofs.contains(&j) {
                        assert_eq!(q, qp, "joint {j} is no finger joint and moved");
                    }
                }
                for f in &e.settle.fingers {
                    // a finger closes until it touches or reaches its limit
                    assert!(
                        f.contact.is_some() || f.progress >= 1.0 - 1e-9,
                        "a finger stopped in air at progress {}",
                        f.progress
                    );
                    touching += usize::from(f.contact.is_some());
                }
                assert!(e.quality.epsilon >= 0.0);
            }
            // task success is read at the grasp the features see
            let task = out.intent.most_likely();
            let tm = &prefgrasp::features::Environment::for_builtin_hand(
                which,
                prefgrasp::control::prelude::TaskGrounding::Grounded,
            )
            .expect("environment")
            .task_model;
            for (r, e) in out.ranking.iter().zip(&out.executed) {
                let s = tm.posterior(e.attributes.as_slice()).expect("posterior")[task];
                assert!((r.task_success - s).abs() <= 1e-12, "{}", r.strategy);
            }
        }
        assert!(
            touching > 0,
            "no finger touched the cup in any executed grasp"
        );
    }
    // bad settings are a named error at build, not a panic
    let mut bad = ExecutionSettings::default();
    bad.settle.tolerance = f64::NAN;
    let hand = BuiltinHand::ThreeFinger.load().expect("hand");
    assert!(matches!(
        Assistant::builder(hand)
            .model(untrained("three_finger", &["intent", "mimic", "hybrid"], 3))
            .execution(bad)
            .build(),
        Err(AssistError::Features(_)) | Err(AssistError::Geometry(_))
    ));
}

#[test]
fn model_files_record_the_grasp_their_features_were_computed_on() {
    use prefgrasp::features::FeatureGrasp;
    let m = untrained("prefgrasp 3-finger hand", &["intent", "mimic", "hybrid"], 3);
    let json = m.to_json().expect("json");
    assert!(json.contains("\"features_on\": \"executed\""), "{json}");
    assert_eq!(AssistantModel::from_json(&json).expect("loads"), m);
    // a file written before the execution stage (no such field) was
    // trained on planned grasps
    let mut old: serde_json::Value = serde_json::from_str(&json).expect("value");
    old.as_object_mut().expect("object").remove("features_on");
    let old = AssistantModel::from_json(&old.to_string()).expect("old file loads");
    assert_eq!(old.features_on, FeatureGrasp::Planned);
    let mut bad: serde_json::Value = serde_json::from_str(&json).expect("value");
    bad["features_on"] = serde_json::Value::from("imagined");
    assert!(AssistantModel::from_json(&bad.to_string()).is_err());
}

#[test]
fn features_are_those_of_the_grasps_features_on_names() {
    use prefgrasp::features::{
        Environment, ExecutionSettings, FeatureGrasp, InterpretationLayer, Operator, PreparedHand,
        ProposedGrasp,
    };
    let human =
        PreparedHand::new(prefgrasp::kinematics::builtin::human().expect("human")).expect("human");
    for which in [BuiltinHand::ThreeFinger, BuiltinHand::TwoFinger] {
        let layer = InterpretationLayer::standard(
            Environment::for_builtin_hand(which, TaskGrounding::Grounded).expect("env"),
            32,
        )
        .expect("layer");
        let robot = PreparedHand::new(which.load().expect("hand")).expect("robot");
        let name = robot.hand.name().to_owned();
        let build = |on| {
            Assistant::builder(which.load().expect("hand"))
                .model(AssistantModel {
                    features_on: on,
                    ..untrained(&name, &["intent", "mimic", "hybrid"], 3)
                })
                .execution(ExecutionSettings {
                    features_on: on,
                    ..ExecutionSettings::default()
                })
                .build()
                .expect("assistant")
        };
        let mut planned = build(FeatureGrasp::Planned);
        let mut executed = build(FeatureGrasp::Executed);
        let mut differ = 0;
        for c in commands(4, 5) {
            let p = planned.assist(&c).expect("assist");
            let e = executed.assist(&c).expect("assist");
            for (x, y) in p.proposals.iter().zip(&e.proposals) {
                // the same plans (the solve times differ)
                assert_eq!(x.attributes, y.attributes);
                assert_eq!(x.configuration, y.configuration);
            }
            let operator = Operator::new(&human, &c.configuration, &p.intent).expect("operator");
            // Planned: the features before the execution stage, computed
            // directly on the proposals.
            let grasps: Vec<ProposedGrasp<'_>> =
                p.proposals.iter().map(ProposedGrasp::from).collect();
            let direct = layer.compute(&operator, &robot, &grasps).expect("features");
            assert_eq!(p.features.values, direct.values);
            let task = p.intent.most_likely();
            let tm = &layer.environment().task_model;
            for (r, g) in p.ranking.iter().zip(&p.proposals) {
                let s = tm.posterior(g.attributes.as_slice()).expect("posterior")[task];
                assert!((r.task_success - s).abs() <= 1e-12);
            }
            // Executed: the features of the settled grasps.
            let grasps: Vec<ProposedGrasp<'_>> = e
                .executed
                .iter()
                .map(|x| x.feature_grasp(FeatureGrasp::Executed))
                .collect();
            let direct = layer.compute(&operator, &robot, &grasps).expect("features");
            assert_eq!(e.features.values, direct.values);
            differ += usize::from(e.features.values != p.features.values);
        }
        assert!(differ > 0, "settling changed no feature on {name}");
    }
}

#[test]
fn the_model_decides_which_grasps_are_ranked_and_settled() {
    use prefgrasp::features::{ExecutionSettings, FeatureGrasp};
    let hand = || BuiltinHand::ThreeFinger.load().expect("hand");
    let name = hand().name().to_owned();
    let planned_model = AssistantModel {
        features_on: FeatureGrasp::Planned,
        ..untrained(&name, &["intent", "mimic", "hybrid"], 4)
    };
    // default execution settings follow the model: nothing settled
    let mut fast = Assistant::builder(hand())
        .model(planned_model.clone())
        .build()
        .expect("assistant");
    assert_eq!(fast.execution().features_on, FeatureGrasp::Planned);
    let c = &commands(1, 9)[0];
    let out = fast.assist(c).expect("assist");
    assert!(out.executed.is_empty());
    assert!(out.executed_grasp().is_none());
    // settled on request, as assist settles for an executed-grasp model
    let e = fast.execute(out.grasp()).expect("execute");
    assert!(
        e.settle.max_penetration <= 0.5e-3,
        "{}",
        e.settle.max_penetration
    );
    let mut settling = Assistant::builder(hand())
        .model(AssistantModel {
            features_on: FeatureGrasp::Executed,
            ..planned_model.clone()
        })
        .build()
        .expect("assistant");
    let out2 = settling.assist(c).expect("assist");
    assert_eq!(out2.executed[out2.chosen].configuration, {
        let again = settling
            .execute(&out2.proposals[out2.chosen])
            .expect("execute");
        again.configuration
    });
    // settings that compute other features than the model's are refused
    let err = Assistant::builder(hand())
        .model(planned_model)
        .execution(ExecutionSettings::default())
        .build()
        .unwrap_err();
    assert!(
        matches!(&err, AssistError::Setup { reason } if reason.contains("planned")),
        "{err}"
    );
}

/// A strategy that always fails, naming itself in its error.
struct Failing(&'static str);
impl Strategy for Failing {
    fn name(&self) -> &str {
        self.0
    }
    fn propose(&self, _input: &StrategyInput<'_>) -> prefgrasp::control::Result<Proposal> {
        Err(prefgrasp::control::ControlError::WrongLength {
            what: self.0,
            expected: 1,
            got: 0,
        })
    }
}

/// An `Assistance` with its timings zeroed (the only part that may differ
/// between two runs of the same decisions).
fn untimed(mut a: prefgrasp::Assistance) -> String {
    for p in &mut a.proposals {
        p.report.elapsed = std::time::Duration::ZERO;
    }
    for e in &mut a.executed {
        e.planned.report.elapsed = std::time::Duration::ZERO;
    }
    format!("{a:?}")
}

/// The strategies' stages on the machine's cores give the same decisions to
/// the bit as in turn, cycle after cycle (each settle remembering its
/// strategy's last one, the shares of the threads changing with the last
/// call's durations), across a bad command in the middle and a reset; and
/// the error of a failing stage is the first in strategy order.
#[test]
fn parallel_stages_decide_as_stages_in_turn() {
    for which in BuiltinHand::ROBOTS {
        let build = |parallel: bool| {
            Assistant::builder(which.load().expect("hand"))
                .parallel(parallel)
                .build()
                .expect("assistant")
        };
        let (mut par, mut seq) = (build(true), build(false));
        assert!(par.is_parallel() && !seq.is_parallel());
        // a smooth stream between sampled commands, so that the settles'
        // memories and the warm starts are used
        let ends = commands(4, 31);
        let mut stream = Vec::new();
        for w in ends.windows(2) {
            for i in 0..6 {
                let t = f64::from(i) / 6.0;
                let (a, b) = (&w[0].configuration, &w[1].configuration);
                let mut c = a.clone();
                c.base.translation = a.base.translation.lerp(b.base.translation, t);
                c.base.rotation = a.base.rotation.slerp(b.base.rotation, t);
                for (j, (x, y)) in c.joints.iter_mut().zip(a.joints.iter().zip(&b.joints)) {
                    *j = x + t * (y - x);
                }
                stream.push(Command::new(c));
            }
        }
        for (i, c) in stream.iter().enumerate() {
            if i == 7 {
                let mut bad = c.clone();
                bad.configuration.joints[0] = f64::NAN;
                assert!(par.assist(&bad).is_err() && seq.assist(&bad).is_err());
            }
            if i == 12 {
                par.reset();
                seq.reset();
            }
            let (p, s) = (
                par.assist(c).expect("parallel"),
                seq.assist(c).expect("in turn"),
            );
            assert!(
                !p.executed.is_empty(),
                "the shipped model settles every proposal"
            );
            assert_eq!(untimed(p), untimed(s), "{} cycle {i}", which.id());
        }
    }
    // the first failing strategy's error, whichever thread ran it
    let hand = BuiltinHand::ThreeFinger.load().expect("hand");
    let name = hand.name().to_owned();
    let names = ["intent", "mimic", "hybrid", "first", "second"];
    for parallel in [true, false] {
        let mut a = Assistant::builder(hand.clone())
            .model(untrained(&name, &names, 3))
            .add_strategy(Box::new(Failing("first")))
            .add_strategy(Box::new(Failing("second")))
            .parallel(parallel)
            .build()
            .expect("assistant");
        for c in commands(3, 5) {
            let err = a.assist(&c).unwrap_err().to_string();
            assert!(err.contains("first") && !err.contains("second"), "{err}");
        }
    }
}
