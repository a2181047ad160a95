//! The features O1-O5 on hand-worked cases, hand-agnostic matrices, errors.

use std::sync::OnceLock;

use approx::assert_abs_diff_eq;
use prefgrasp_control::prelude::*;
use prefgrasp_features::{
    Environment, Feature, FeatureError, FeatureInput, FeatureMatrix, FeatureNormaliser,
    FingertipDistance, IntentError, InterpretationLayer, JointDistance, KinematicDistance,
    Operator, PreparedHand, ProposedGrasp, TipFrame, VisionDistance,
};
use prefgrasp_kinematics::{
    GraspAttributes, HandConfiguration, LimitMode, Pose, Vector, WorkspaceBox, builtin,
};
use proptest::prelude::*;

fn env() -> &'static Environment {
    static ENV: OnceLock<Environment> = OnceLock::new();
    ENV.get_or_init(|| Environment::builtin().expect("built-in environment"))
}

fn human() -> &'static PreparedHand {
    static H: OnceLock<PreparedHand> = OnceLock::new();
    H.get_or_init(|| PreparedHand::new(builtin::human().expect("human")).expect("shapes"))
}

/// The human hand again, as if it were a robot: an identical copy.
fn human_copy() -> &'static PreparedHand {
    static H: OnceLock<PreparedHand> = OnceLock::new();
    H.get_or_init(|| PreparedHand::new(builtin::human().expect("human")).expect("shapes"))
}

fn three() -> &'static PreparedHand {
    static H: OnceLock<PreparedHand> = OnceLock::new();
    H.get_or_init(|| PreparedHand::new(builtin::three_finger().expect("3f")).expect("shapes"))
}

fn two() -> &'static PreparedHand {
    static H: OnceLock<PreparedHand> = OnceLock::new();
    H.get_or_init(|| PreparedHand::new(builtin::two_finger().expect("2f")).expect("shapes"))
}

fn intent() -> &'static TaskDistribution {
    static T: OnceLock<TaskDistribution> = OnceLock::new();
    T.get_or_init(|| TaskDistribution::new(vec![0.6, 0.3, 0.1]).expect("T"))
}

/// A human grasp from the side of the cup, half closed.
fn human_config(closure: f64, offset: Vector) -> HandConfiguration {
    let h = &human().hand;
    let a = GraspAttributes::new(
        Vector::new(0.0, 1.0, 0.0),
        Vector::new(0.0, -0.1, 0.06) + offset,
        [closure; 3],
    )
    .expect("attributes");
    h.configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
        .expect("configuration")
}

fn one(
    feature: &dyn Feature,
    operator: &Operator<'_>,
    robot: &PreparedHand,
    grasp: (&GraspAttributes, &HandConfiguration),
) -> f64 {
    let poses = robot
        .hand
        .link_poses(grasp.1, LimitMode::Clamp)
        .expect("poses");
    let mapping = prefgrasp_kinematics::HandMapping::between(&operator.hand.hand, &robot.hand);
    let memo = std::sync::OnceLock::new();
    let input = FeatureInput {
        operator,
        robot,
        grasp: ProposedGrasp {
            attributes: grasp.0,
            configuration: grasp.1,
        },
        robot_poses: &poses,
        mapping: &mapping,
        environment: env(),
        memo: &memo,
    };
    feature.compute(&input).expect("feature")
}

/// A feature that returns a fixed value (NaN to test the error path).
#[derive(Debug)]
struct Dummy(String);
impl Feature for Dummy {
    fn name(&self) -> &str {
        &self.0
    }
    fn compute(&self, _: &FeatureInput<'_>) -> prefgrasp_features::Result<f64> {
        Ok(if self.0 == "nan" { f64::NAN } else { 1.0 })
    }
}

fn copy_grasp(cfg: &HandConfiguration) -> (GraspAttributes, HandConfiguration) {
    (
        human().hand.attributes(cfg).expect("attributes"),
        cfg.clone(),
    )
}

#[test]
fn o1_is_the_intent_objective() {
    let cfg = human_config(0.5, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    let robot = three();
    let a = GraspAttributes::new(
        Vector::new(0.0, 1.0, 0.0),
        Vector::new(0.0, -0.09, 0.06),
        [0.5; 3],
    )
    .expect("attributes");
    let rc = robot
        .hand
        .configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
        .expect("config");
    let p = env().task_model.posterior(a.as_slice()).expect("posterior");
    let expect = 0.5
        * p.iter()
            .zip(intent().probabilities())
            .map(|(x, t)| (x - t).powi(2))
            .sum::<f64>();
    let got = one(&IntentError, &op, robot, (&a, &rc));
    assert_abs_diff_eq!(got, expect, epsilon = 1e-15);
    assert!((0.0..=1.0).contains(&got));
    // with T equal to P(R), the error is 0
    let t = TaskDistribution::new(p.clone()).expect("T");
    let op2 = Operator::new(human(), &cfg, &t).expect("operator");
    assert_abs_diff_eq!(
        one(&IntentError, &op2, robot, (&a, &rc)),
        0.0,
        epsilon = 1e-15
    );
}

#[test]
fn o2_is_the_lambda_weighted_distance() {
    let cfg = human_config(0.5, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    // R = H shifted by 2 cm in x and closures + 0.1
    let mut r = *op.attributes.as_array();
    r[3] += 0.02;
    for v in &mut r[6..9] {
        *v += 0.1;
    }
    let ra = GraspAttributes::from_array(r).expect("R");
    let rc = three()
        .hand
        .configuration_from_attributes(&ra, Vector::Z, LimitMode::Clamp)
        .expect("config");
    let l = env().weights.lambda;
    let expect = 0.02f64.powi(2) / l[3] + 0.01 / l[6] + 0.01 / l[7] + 0.01 / l[8];
    assert_abs_diff_eq!(
        one(&KinematicDistance, &op, three(), (&ra, &rc)),
        expect,
        epsilon = 1e-12
    );
}

#[test]
fn o2_to_o5_vanish_for_an_identical_copy_in_the_same_pose() {
    let cfg = human_config(0.4, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    let (a, c) = copy_grasp(&cfg);
    let features: Vec<Box<dyn Feature>> = vec![
        Box::new(KinematicDistance),
        Box::new(JointDistance::default()),
        Box::new(JointDistance { normalised: true }),
        Box::new(FingertipDistance::default()),
        Box::new(FingertipDistance {
            frame: TipFrame::Palm,
        }),
        Box::new(VisionDistance::with_size(32).expect("O5")),
    ];
    for f in &features {
        assert_abs_diff_eq!(
            one(f.as_ref(), &op, human_copy(), (&a, &c)),
            0.0,
            epsilon = 1e-20
        );
    }
}

#[test]
fn o3_counts_each_mapped_joint_offset() {
    let cfg = human_config(0.4, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    let (_, mut c) = copy_grasp(&cfg);
    let h = &human_copy().hand;
    // move the index MCP by 0.1 rad: one mapped pair changes
    let mcp = h
        .model
        .dof_of_joint(h.model.joint_index("index_mcp").expect("joint"))
        .expect("dof");
    c.joints[mcp] += 0.1;
    let a = h.attributes(&c).expect("attributes");
    assert_abs_diff_eq!(
        one(&JointDistance::default(), &op, human_copy(), (&a, &c)),
        0.01,
        epsilon = 1e-12
    );
    // the abduction joint is not mapped (no closure drives it)
    let (_, mut c2) = copy_grasp(&cfg);
    let abd = h
        .model
        .dof_of_joint(h.model.joint_index("index_mcp_abd").expect("joint"))
        .expect("dof");
    c2.joints[abd] += 0.1;
    let a2 = h.attributes(&c2).expect("attributes");
    assert_abs_diff_eq!(
        one(&JointDistance::default(), &op, human_copy(), (&a2, &c2)),
        0.0,
        epsilon = 1e-20
    );
}

#[test]
fn o4_in_the_object_frame_sees_a_translation_and_the_palm_frame_does_not() {
    let cfg = human_config(0.4, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    let (_, mut c) = copy_grasp(&cfg);
    let t = Vector::new(0.01, -0.02, 0.005);
    c.base = Pose::from_translation(t) * c.base;
    let a = human_copy().hand.attributes(&c).expect("attributes");
    // every role tip moves by t: 3 |t|^2
    assert_abs_diff_eq!(
        one(&FingertipDistance::default(), &op, human_copy(), (&a, &c)),
        3.0 * t.length_squared(),
        epsilon = 1e-15
    );
    assert_abs_diff_eq!(
        one(
            &FingertipDistance {
                frame: TipFrame::Palm
            },
            &op,
            human_copy(),
            (&a, &c)
        ),
        0.0,
        epsilon = 1e-20
    );
}

#[test]
fn o5_grows_with_the_displacement() {
    let cfg = human_config(0.4, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    let o5 = VisionDistance::with_size(32).expect("O5");
    let at = |dz: f64| {
        let c = human_config(0.4, Vector::new(0.0, 0.0, dz));
        let a = human_copy().hand.attributes(&c).expect("attributes");
        one(&o5, &op, human_copy(), (&a, &c))
    };
    let (near, far) = (at(0.005), at(0.05));
    assert!(near > 0.0, "a 5 mm move changes some pixels: {near}");
    assert!(far > near, "5 cm ({far}) differs more than 5 mm ({near})");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// O2-O4 are 0 for the copy and grow as the copy's pose moves away.
    #[test]
    fn distances_grow_as_poses_move_apart(
        closure in 0.1f64..0.8,
        dx in -1.0f64..1.0, dy in -1.0f64..1.0, dz in -1.0f64..1.0,
        dc in 0.02f64..0.1,
    ) {
        let cfg = human_config(closure, Vector::ZERO);
        let op = Operator::new(human(), &cfg, intent()).expect("operator");
        let dir = Vector::new(dx, dy, dz);
        prop_assume!(dir.length() > 0.1);
        let dir = dir.normalize() * 0.01;
        let features: [&dyn Feature; 3] = [&KinematicDistance, &JointDistance::default(), &FingertipDistance::default()];
        let mut last = [0.0; 3];
        for step in 1..=3 {
            let s = step as f64;
            let c = human_config((closure + dc * s).min(1.0), dir * s);
            let a = human_copy().hand.attributes(&c).expect("attributes");
            for (i, f) in features.iter().enumerate() {
                let v = one(*f, &op, human_copy(), (&a, &c));
                prop_assert!(v > last[i], "{} at step {step}: {v} <= {}", f.name(), last[i]);
                last[i] = v;
            }
        }
    }
}

fn proposals(robot: &PreparedHand, op: &Operator<'_>) -> Vec<Proposal> {
    let models = CupModels::builtin().expect("models");
    let bounds = robot
        .hand
        .attribute_bounds(&WorkspaceBox::default())
        .expect("bounds");
    let input = StrategyInput::new(&op.attributes, op.intent, &robot.hand, &bounds);
    models
        .strategies()
        .iter()
        .map(|s| s.propose(&input).expect("proposal"))
        .collect()
}

#[test]
fn three_and_two_finger_matrices_have_the_same_shape_and_names() {
    let layer = InterpretationLayer::standard(env().clone(), 32).expect("layer");
    let cfg = human_config(0.5, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    let mut shapes = Vec::new();
    for robot in [three(), two()] {
        let ps = proposals(robot, &op);
        let grasps: Vec<ProposedGrasp<'_>> = ps.iter().map(ProposedGrasp::from).collect();
        let m = layer.compute(&op, robot, &grasps).expect("matrix");
        assert!(m.values.iter().all(|v| v.is_finite() && *v >= 0.0));
        shapes.push((m.proposals, m.features.clone()));
    }
    assert_eq!(shapes[0], shapes[1]);
    assert_eq!(shapes[0].0, 3);
    assert_eq!(
        shapes[0].1,
        [
            "o1_intent_error",
            "o2_kinematic_distance",
            "o3_joint_distance",
            "o4_fingertip_distance",
            "o5_vision_distance"
        ]
    );
}

#[test]
fn errors_for_bad_sets_and_mismatched_inputs() {
    assert!(matches!(
        InterpretationLayer::new(env().clone(), vec![]),
        Err(FeatureError::EmptyFeatureSet)
    ));
    let dup: Vec<Box<dyn Feature>> = vec![Box::new(IntentError), Box::new(IntentError)];
    assert!(matches!(
        InterpretationLayer::new(env().clone(), dup),
        Err(FeatureError::DuplicateFeature { .. })
    ));
    let cfg = human_config(0.5, Vector::ZERO);
    let op = Operator::new(human(), &cfg, intent()).expect("operator");
    // a 3-finger configuration given for the 2-finger hand
    let ps = proposals(three(), &op);
    let grasps: Vec<ProposedGrasp<'_>> = ps.iter().map(ProposedGrasp::from).collect();
    let layer = InterpretationLayer::standard(env().clone(), 16).expect("layer");
    assert!(matches!(
        layer.compute(&op, two(), &grasps),
        Err(FeatureError::Mismatch { .. })
    ));
    assert!(matches!(
        layer.compute(&op, three(), &[]),
        Err(FeatureError::Mismatch { .. })
    ));
    // a feature that returns NaN
    let nan = InterpretationLayer::new(env().clone(), vec![Box::new(Dummy("nan".into()))])
        .expect("layer");
    let err = nan.compute(&op, three(), &grasps).unwrap_err();
    assert!(
        matches!(err, FeatureError::NonFinite { ref feature, proposal: 0, .. } if feature == "nan"),
        "{err}"
    );
    // an intent over two tasks for a three-task model
    let t2 = TaskDistribution::new(vec![0.5, 0.5]).expect("T");
    let op2 = Operator::new(human(), &cfg, &t2).expect("operator");
    let o1 = InterpretationLayer::new(env().clone(), vec![Box::new(IntentError)]).expect("layer");
    assert!(matches!(
        o1.compute(&op2, three(), &grasps),
        Err(FeatureError::Mismatch { .. })
    ));
    // a NaN command
    let mut bad = cfg.clone();
    bad.joints[0] = f64::NAN;
    assert!(Operator::new(human(), &bad, intent()).is_err());
    // bad O5 settings
    let mut s = prefgrasp_features::VisionSettings::with_size(8).expect("settings");
    s.pixel_weights = Some(vec![1.0; 3]);
    assert!(matches!(
        VisionDistance::new(s),
        Err(FeatureError::InvalidSetting { .. })
    ));
    assert!(VisionDistance::with_size(0).is_err());
}

#[test]
fn user_features_are_added_at_the_end() {
    let mut layer = InterpretationLayer::standard(env().clone(), 16).expect("layer");
    layer
        .push(Box::new(Dummy("my_feature".into())))
        .expect("push");
    assert_eq!(layer.len(), 6);
    assert_eq!(layer.names().last().map(String::as_str), Some("my_feature"));
    assert!(layer.push(Box::new(Dummy("my_feature".into()))).is_err());
    assert_eq!(layer.len(), 6);
}

#[test]
fn normaliser_centres_and_scales_and_round_trips() {
    let m = |v: Vec<f64>| FeatureMatrix {
        features: vec!["a".into(), "b".into()],
        proposals: v.len() / 2,
        values: v,
    };
    let data = [m(vec![1.0, 10.0, 3.0, 10.0]), m(vec![5.0, 10.0, 7.0, 10.0])];
    let n = FeatureNormaliser::fit(&data).expect("fit");
    assert_abs_diff_eq!(n.mean[0], 4.0, epsilon = 1e-15);
    assert_abs_diff_eq!(n.scale[0], 5.0f64.sqrt(), epsilon = 1e-15);
    assert_eq!(n.scale[1], 1.0, "a constant feature keeps scale 1");
    let mut x = data[0].clone();
    n.apply(&mut x).expect("apply");
    assert_abs_diff_eq!(x.values[0], -3.0 / 5.0f64.sqrt(), epsilon = 1e-15);
    assert_eq!(x.values[1], 0.0);
    let json = serde_json::to_string(&n).expect("json");
    assert_eq!(
        serde_json::from_str::<FeatureNormaliser>(&json).expect("parse"),
        n
    );
    let mut other = FeatureMatrix {
        features: vec!["c".into()],
        proposals: 1,
        values: vec![1.0],
    };
    assert!(n.apply(&mut other).is_err());
    assert!(FeatureNormaliser::fit(&[]).is_err());
}
