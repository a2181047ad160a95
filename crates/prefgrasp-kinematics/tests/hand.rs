//! Built-in hands, grasp attributes, the inverse map and hand mappings.

use approx::assert_abs_diff_eq;
use prefgrasp_kinematics::attributes::{CLOSURE_INDEX, CLOSURE_MIDDLE, CLOSURE_THUMB};
use prefgrasp_kinematics::builtin::{self, BuiltinHand};
use prefgrasp_kinematics::hand::frame_from_normal_forward;
use prefgrasp_kinematics::{
    Error, FingerRole, GraspAttributes, Hand, HandConfiguration, HandDescription, HandMapping,
    LimitMode, Pose, Vector, WorkspaceBox,
};
use proptest::prelude::*;

fn all_hands() -> Vec<Hand> {
    BuiltinHand::ALL
        .iter()
        .map(|h| h.load().expect("built-in hand loads"))
        .collect()
}

fn at_origin(joints: Vec<f64>) -> HandConfiguration {
    HandConfiguration {
        base: Pose::IDENTITY,
        joints,
    }
}

#[test]
fn built_in_hands_load_with_expected_fingers() {
    let human = builtin::human().unwrap();
    let three = builtin::three_finger().unwrap();
    let two = builtin::two_finger().unwrap();
    assert_eq!(human.fingers.len(), 3);
    assert_eq!(three.fingers.len(), 3);
    assert_eq!(two.fingers.len(), 2);
    assert_eq!(
        two.fingers[1].roles,
        vec![FingerRole::Index, FingerRole::Middle]
    );
    // the human hand has mimic DIP joints that follow PIP
    let dip = human.model.joint_index("index_dip").unwrap();
    assert!(human.model.joints()[dip].mimic.is_some());
    assert_eq!(human.model.dof(), 10);
    assert_eq!(three.model.dof(), 8);
    assert_eq!(two.model.dof(), 5);
}

#[test]
fn two_finger_hand_shares_every_parameter_but_the_finger_count() {
    let three = builtin::three_finger().unwrap();
    let two = builtin::two_finger().unwrap();
    // palm, thumb and the finger links are identical; only finger_1's lateral placement differs
    assert_eq!(three.description.palm, two.description.palm);
    assert_eq!(three.description.fingers[0], two.description.fingers[0]);
    assert_eq!(
        three.description.fingers[1].joints,
        two.description.fingers[1].joints
    );
    for j in two.model.joints() {
        let k = &three.model.joints()[three.model.joint_index(&j.name).unwrap()];
        assert_eq!(j.kind, k.kind, "{}", j.name);
        assert_eq!(j.limits, k.limits, "{}", j.name);
        assert_eq!(j.axis, k.axis, "{}", j.name);
        assert_eq!(
            j.mimic.map(|m| (m.multiplier, m.offset)),
            k.mimic.map(|m| (m.multiplier, m.offset)),
            "{}",
            j.name
        );
        if j.name != "finger_1_spread" {
            assert_eq!(j.origin, k.origin, "{}", j.name);
        } else {
            assert_abs_diff_eq!(j.origin.translation.y, 0.0, epsilon = 0.0);
            assert_abs_diff_eq!(k.origin.translation.y, 0.03, epsilon = 1e-15);
        }
    }
    for l in two.model.links() {
        let k = &three.model.links()[three.model.link_index(&l.name).unwrap()];
        assert_eq!(l.collisions, k.collisions, "{}", l.name);
    }
}

#[test]
fn open_robot_hand_attributes_are_hand_worked() {
    // At the rest configuration (all closures 0) with the base at the origin,
    // the palm frame is the base frame shifted to the palm surface.
    let three = builtin::three_finger().unwrap();
    let a = three
        .attributes(&at_origin(three.rest_configuration()))
        .unwrap();
    assert_abs_diff_eq!(a.palm_direction().z, 1.0, epsilon = 1e-15);
    assert_abs_diff_eq!(a.palm_centre().z, 0.03, epsilon = 1e-15);
    assert_eq!(a.closures(), [0.0, 0.0, 0.0]);
    // open fingers stand straight up: the thumb tip at (-0.04, 0, 0.03 + 0.055 + 0.045 + 0.035)
    let tips = three
        .fingertips(&at_origin(three.rest_configuration()))
        .unwrap();
    assert_abs_diff_eq!(tips[0].x, -0.04, epsilon = 1e-15);
    assert_abs_diff_eq!(tips[0].z, 0.165, epsilon = 1e-12);
    assert_abs_diff_eq!(tips[1].y, 0.03, epsilon = 1e-12);
}

#[test]
fn closure_maps_onto_coupled_joints() {
    let three = builtin::three_finger().unwrap();
    let q = three.joints_from_closures([0.5, 0.25, 1.0]);
    let get = |n: &str| {
        q[three
            .model
            .dof_of_joint(three.model.joint_index(n).unwrap())
            .unwrap()]
    };
    assert_abs_diff_eq!(get("thumb_proximal_joint"), 0.55, epsilon = 1e-15);
    assert_abs_diff_eq!(get("thumb_medial_joint"), 0.6, epsilon = 1e-15);
    assert_abs_diff_eq!(get("finger_1_proximal_joint"), 0.275, epsilon = 1e-15);
    assert_abs_diff_eq!(get("finger_2_medial_joint"), 1.2, epsilon = 1e-15);
    assert_eq!(three.role_closures(&q).unwrap(), [0.5, 0.25, 1.0]);
    // 2-finger: the opposing finger takes the mean of index and middle
    let two = builtin::two_finger().unwrap();
    let q2 = two.joints_from_closures([0.5, 0.2, 0.6]);
    let c = two.role_closures(&q2).unwrap();
    assert_abs_diff_eq!(c[1], 0.4, epsilon = 1e-15);
    assert_abs_diff_eq!(c[2], 0.4, epsilon = 1e-15);
}

#[test]
fn human_hand_closure_is_least_squares_over_its_joints() {
    let human = builtin::human().unwrap();
    // index mcp 0.7 (= 0.5 of 1.4), pip 0.9 (= 0.6 of 1.5): c = (0.7*1.4 + 0.9*1.5) / (1.4^2 + 1.5^2)
    let q = human
        .model
        .configuration_by_name([("index_mcp", 0.7), ("index_pip", 0.9)])
        .unwrap();
    let c = human.role_closures(&q).unwrap();
    assert_abs_diff_eq!(
        c[1],
        (0.7 * 1.4 + 0.9 * 1.5) / (1.4_f64.powi(2) + 1.5_f64.powi(2)),
        epsilon = 1e-15
    );
    assert_abs_diff_eq!(c[2], 0.0, epsilon = 1e-15);
}

#[test]
fn base_pose_moves_attributes_rigidly() {
    let three = builtin::three_finger().unwrap();
    let r =
        frame_from_normal_forward(Vector::new(0.0, -1.0, 0.0), Vector::new(0.0, 0.0, 1.0)).unwrap();
    let base = Pose::from_parts(Vector::new(0.0, 0.12, 0.08), r);
    let cfg = HandConfiguration {
        base,
        joints: three.joints_from_closures([0.3, 0.3, 0.3]),
    };
    let a = three.attributes(&cfg).unwrap();
    // palm normal (0,0,1) in the base frame -> (0,-1,0); centre (0,0,0.03) -> (0, 0.12-0.03, 0.08)
    assert_abs_diff_eq!(a.palm_direction().y, -1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(a.palm_centre().y, 0.09, epsilon = 1e-12);
    assert_abs_diff_eq!(a.palm_centre().z, 0.08, epsilon = 1e-12);
}

#[test]
fn attributes_to_configuration_to_attributes_round_trips() {
    for hand in all_hands() {
        let closures = [0.4, 0.35, 0.35];
        let a = GraspAttributes::new(
            Vector::new(0.6, -0.8, 0.0),
            Vector::new(-0.1, 0.07, 0.09),
            closures,
        )
        .unwrap();
        let hint = Vector::new(0.0, 0.0, 1.0);
        let cfg = hand
            .configuration_from_attributes(&a, hint, LimitMode::Strict)
            .unwrap();
        let b = hand.attributes(&cfg).unwrap();
        for i in 0..9 {
            assert_abs_diff_eq!(a.as_slice()[i], b.as_slice()[i], epsilon = 1e-9);
        }
        // the roll follows the hint: forward axis = hint projected off the palm direction
        let fwd = hand.palm_forward(&cfg).unwrap();
        assert_abs_diff_eq!(fwd.z, 1.0, epsilon = 1e-9);
    }
}

#[test]
fn out_of_range_closures_error_in_strict_mode_and_clamp_otherwise() {
    let three = builtin::three_finger().unwrap();
    let a = GraspAttributes::new(Vector::Z, Vector::ZERO, [1.5, 0.5, 0.5]).unwrap();
    let err = three
        .configuration_from_attributes(&a, Vector::X, LimitMode::Strict)
        .unwrap_err();
    assert!(
        matches!(err, Error::OutOfLimits { ref joint, .. } if joint.starts_with("thumb")),
        "{err}"
    );
    let cfg = three
        .configuration_from_attributes(&a, Vector::X, LimitMode::Clamp)
        .unwrap();
    let b = three.attributes(&cfg).unwrap();
    assert!(
        b.closures()[0] < 1.5 && b.closures()[0] > 1.0,
        "clamped to the joint limits: {:?}",
        b.closures()
    );
    assert!(
        three
            .configuration_from_attributes(&a, Vector::new(f64::NAN, 0.0, 0.0), LimitMode::Clamp)
            .is_err()
    );
}

#[test]
fn parallel_hint_falls_back() {
    let three = builtin::three_finger().unwrap();
    let a = GraspAttributes::new(Vector::Z, Vector::ZERO, [0.2; 3]).unwrap();
    let cfg = three
        .configuration_from_attributes(&a, Vector::Z * 3.0, LimitMode::Strict)
        .unwrap();
    let b = three.attributes(&cfg).unwrap();
    assert_abs_diff_eq!(b.palm_direction().z, 1.0, epsilon = 1e-12);
}

#[test]
fn attribute_bounds_come_from_limits_and_workspace() {
    let three = builtin::three_finger().unwrap();
    let b = three.attribute_bounds(&WorkspaceBox::default()).unwrap();
    assert_eq!(b.lower[0], -1.0);
    assert_eq!(b.upper[5], 0.35);
    // proximal 0..1.1 within [-0.2, 1.4], medial 0..1.2 within [0, 1.6]: the full [0, 1]
    assert_eq!((b.lower[CLOSURE_THUMB], b.upper[CLOSURE_THUMB]), (0.0, 1.0));
    // a description whose closed value exceeds the limit narrows the interval
    let mut d = three.description.clone();
    d.fingers[1].joints[0].closed = 2.8; // limit 1.4 -> c <= 0.5
    let narrowed = Hand::new(three.model.clone(), d).unwrap();
    let nb = narrowed.attribute_bounds(&WorkspaceBox::default()).unwrap();
    assert_abs_diff_eq!(nb.upper[CLOSURE_INDEX], 0.5, epsilon = 1e-15);
    assert_eq!(nb.upper[CLOSURE_MIDDLE], 1.0);
    let bad = WorkspaceBox {
        min: [0.0, 0.0, 1.0],
        max: [1.0, 1.0, 0.0],
    };
    assert!(matches!(
        three.attribute_bounds(&bad),
        Err(Error::InvalidBounds { .. })
    ));
}

#[test]
fn mappings_pair_roles_across_finger_counts() {
    let human = builtin::human().unwrap();
    let three = builtin::three_finger().unwrap();
    let two = builtin::two_finger().unwrap();
    let h3 = HandMapping::between(&human, &three);
    assert_eq!(h3.fingers.len(), 3);
    assert_eq!(h3.fingers[1].target, vec![1]);
    assert_eq!(h3.joints.len(), 2 + 2 + 2); // the robot fingers have 2 driven joints each
    let h2 = HandMapping::between(&human, &two);
    assert_eq!(h2.fingers[1].target, vec![1]);
    assert_eq!(
        h2.fingers[2].target,
        vec![1],
        "the 2-finger hand's finger serves the middle role too"
    );
    assert_eq!(h2.fingers[2].source, vec![2]);
    let t2 = HandMapping::between(&three, &two);
    assert_eq!(t2.fingers[2].source, vec![2]);
    // closure-normalised joint values agree when the closures agree
    let qh = human.joints_from_closures([0.5, 0.5, 0.5]);
    let qt = three.joints_from_closures([0.5, 0.5, 0.5]);
    for (a, b) in h3.joint_values(&human, &qh, &three, &qt, true).unwrap() {
        assert_abs_diff_eq!(a, b, epsilon = 1e-12);
    }
    assert!(h3.joint_values(&human, &qt, &three, &qt, true).is_err());
}

#[test]
fn role_fingertips_average_fingers_serving_a_role() {
    let two = builtin::two_finger().unwrap();
    let cfg = at_origin(two.rest_configuration());
    let tips = two.fingertips(&cfg).unwrap();
    let roles = two.role_fingertips(&cfg).unwrap();
    assert_eq!(roles[0], tips[0]);
    assert_eq!(roles[1], tips[1]);
    assert_eq!(roles[2], tips[1]);
}

fn bad_description(edit: impl FnOnce(&mut HandDescription)) -> Error {
    let three = builtin::three_finger().expect("built-in hand");
    let mut d = three.description.clone();
    edit(&mut d);
    Hand::new(three.model.clone(), d).expect_err("description should be rejected")
}

#[test]
fn bad_descriptions_name_the_field() {
    let cases: Vec<(Error, &str)> = vec![
        (
            bad_description(|d| d.palm.link = "hand".into()),
            "palm.link",
        ),
        (bad_description(|d| d.palm.normal = [0.0; 3]), "palm.normal"),
        (
            bad_description(|d| d.palm.forward = [0.0, 0.0, 2.0]),
            "palm.forward",
        ),
        (
            bad_description(|d| d.palm.centre[1] = f64::NAN),
            "palm.centre",
        ),
        (
            bad_description(|d| d.fingers[1].tip_link = "nope".into()),
            "tip_link",
        ),
        (
            bad_description(|d| d.fingers[1].joints[0].joint = "nope".into()),
            "joints.nope",
        ),
        (
            bad_description(|d| d.fingers[1].joints[1].joint = "finger_1_distal_joint".into()),
            "mimic",
        ),
        (
            bad_description(|d| d.fingers[1].joints[1].joint = "thumb_medial_joint".into()),
            "chain",
        ),
        (
            bad_description(|d| d.fingers[1].joints[0].closed = 0.0),
            "differ",
        ),
        (
            bad_description(|d| {
                d.fingers[1].joints[0].open = 5.0;
                d.fingers[1].joints[0].closed = 6.0;
            }),
            "limits",
        ),
        (
            bad_description(|d| d.fingers[2].roles = vec![FingerRole::Index]),
            "middle role",
        ),
        (
            bad_description(|d| d.fingers[2].name = "finger_1".into()),
            "unique",
        ),
        (
            bad_description(|d| d.fingers.clear()),
            "at least one finger",
        ),
        (
            bad_description(|d| {
                d.rest.insert("finger_1_proximal_joint".into(), 0.1);
            }),
            "driven",
        ),
        (
            bad_description(|d| {
                d.rest.insert("finger_1_spread".into(), 3.0);
            }),
            "limits",
        ),
    ];
    for (err, needle) in cases {
        assert!(matches!(err, Error::InvalidDescription { .. }), "{err:?}");
        assert!(
            err.to_string().contains(needle),
            "`{err}` should mention `{needle}`"
        );
    }
}

#[test]
fn description_toml_round_trips_and_rejects_garbage() {
    let three = builtin::three_finger().unwrap();
    let text = three.description.to_toml_string().unwrap();
    assert_eq!(
        HandDescription::from_toml_str(&text).unwrap(),
        three.description
    );
    assert!(matches!(
        HandDescription::from_toml_str("name = 3"),
        Err(Error::DescriptionParse { .. })
    ));
    let unknown = format!("surprise = 1\n{text}");
    assert!(HandDescription::from_toml_str(&unknown).is_err());
}

fn in_limit_configuration(hand: &Hand) -> impl Strategy<Value = Vec<f64>> + use<> {
    let limits = hand.model.dof_limits();
    limits
        .into_iter()
        .map(|l| l.lower..=l.upper)
        .collect::<Vec<_>>()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn fk_of_random_in_limit_configurations_is_finite_and_within_reach(
        (which, q) in (0usize..3).prop_flat_map(|w| {
            let hand = BuiltinHand::ALL[w].load().expect("built-in hand");
            (Just(w), in_limit_configuration(&hand))
        }),
    ) {
        let hand = BuiltinHand::ALL[which].load().unwrap();
        let cfg = at_origin(q);
        let poses = hand.link_poses(&cfg, LimitMode::Strict).unwrap();
        for p in &poses.poses {
            prop_assert!(p.is_finite());
            // every link of these hands lies within 0.3 m of the root
            prop_assert!(p.translation.length() < 0.3);
        }
        let a = hand.attributes(&cfg).unwrap();
        prop_assert!((a.palm_direction().length() - 1.0).abs() < 1e-12);
        for t in hand.fingertips(&cfg).unwrap() {
            prop_assert!(t.is_finite() && t.length() < 0.3);
        }
    }

    #[test]
    fn attributes_joints_attributes_round_trip(
        which in 0usize..3,
        dx in -1.0f64..1.0, dy in -1.0f64..1.0, dz in -1.0f64..1.0,
        cx in -0.2f64..0.2, cy in -0.2f64..0.2, cz in 0.0f64..0.3,
        thumb in 0.0f64..1.0, index in 0.0f64..1.0, middle in 0.0f64..1.0,
        hx in -1.0f64..1.0, hy in -1.0f64..1.0,
    ) {
        let hand = BuiltinHand::ALL[which].load().unwrap();
        let d = Vector::new(dx, dy, dz);
        prop_assume!(d.length() > 0.1);
        // the 2-finger hand can only realise index == middle
        let middle = if hand.fingers.len() == 2 { index } else { middle };
        let a = GraspAttributes::new(d.normalize(), Vector::new(cx, cy, cz), [thumb, index, middle]).unwrap();
        let cfg = hand.configuration_from_attributes(&a, Vector::new(hx, hy, 0.3), LimitMode::Strict).unwrap();
        let b = hand.attributes(&cfg).unwrap();
        for i in 0..9 {
            prop_assert!((a.as_slice()[i] - b.as_slice()[i]).abs() < 1e-6, "attribute {} {} vs {}", i, a.as_slice()[i], b.as_slice()[i]);
        }
    }
}

/// Forward kinematics of every link through `joints_placing` is the whole
/// model's, to the bit; a joint index out of range is a named error.
#[test]
fn partial_fk_of_every_link_is_the_whole_fk() {
    use prefgrasp_kinematics::LinkPoses;
    for hand in all_hands() {
        let m = &hand.model;
        let all: Vec<usize> = (0..m.links().len()).collect();
        let joints = m.joints_placing(&all);
        assert_eq!(joints.len(), m.joints().len(), "{}", hand.name());
        let (lo, hi): (Vec<f64>, Vec<f64>) = m
            .dof_limits()
            .iter()
            .map(|l| (l.lower.max(-3.0), l.upper.min(3.0)))
            .unzip();
        let q: Vec<f64> = lo
            .iter()
            .zip(&hi)
            .map(|(a, b)| a + 0.37 * (b - a))
            .collect();
        let base = Pose::from_translation(Vector::new(0.1, -0.2, 0.3));
        let whole = m.fk_in_world(&base, &q, LimitMode::Clamp).unwrap();
        let mut out = LinkPoses {
            poses: Vec::new(),
            clamped: Vec::new(),
        };
        let mut scratch = Vec::new();
        m.fk_links_into(&base, &q, LimitMode::Clamp, &joints, &mut scratch, &mut out)
            .unwrap();
        assert_eq!(out.poses, whole.poses, "{}", hand.name());
        let bad = m.joints().len();
        assert!(matches!(
            m.fk_links_into(&base, &q, LimitMode::Clamp, &[bad], &mut scratch, &mut out),
            Err(Error::UnknownLink { .. })
        ));
    }
}
