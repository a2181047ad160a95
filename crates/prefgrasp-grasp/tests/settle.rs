//! Settling planned grasps on the cup (issue 13).

use prefgrasp_geometry::*;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Pose, Vector};

const TOL: f64 = 1e-4;

fn default_cup() -> (Cup, CupGeometry) {
    let c = Cup::default();
    (c, CupGeometry::new(&c).expect("valid cup"))
}

/// A narrow cup (2 cm radius) whose handle points along +x: the fingers of
/// a hand held above it with its forward axis along +y pass beside it.
fn narrow_cup() -> (Cup, CupGeometry) {
    let c = Cup {
        radius: 0.02,
        ..Cup::default()
    };
    (c, CupGeometry::new(&c).expect("valid cup"))
}

fn shapes(hand: &Hand) -> HandShapes {
    HandShapes::new(hand, &ShapeSettings::default()).expect("shapes")
}

fn plan(
    hand: &Hand,
    dir: Vector,
    centre: Vector,
    closures: [f64; 3],
    forward: Vector,
) -> HandConfiguration {
    let a = GraspAttributes::new(dir, centre, closures).expect("valid attributes");
    hand.configuration_from_attributes(&a, forward, LimitMode::Strict)
        .expect("reachable")
}

fn executed_contacts(
    hand: &Hand,
    sh: &HandShapes,
    cup: &CupGeometry,
    c: &HandConfiguration,
) -> ContactReport {
    let posed = PosedHand::from_configuration(hand, sh, c, LimitMode::Clamp).expect("posed");
    hand_cup_contacts(cup, &posed, TOL).expect("contacts")
}

/// Each finger's joints still lie on the description's coupling line.
fn assert_coupled(hand: &Hand, q: &[f64]) {
    for f in &hand.fingers {
        let c = f.closure(q);
        for j in &f.joints {
            assert!(
                (q[j.dof] - j.value(c)).abs() < 1e-9,
                "finger {} joint {} off its coupling",
                f.name,
                j.dof
            );
        }
    }
}

#[test]
fn a_hand_far_from_the_cup_keeps_its_plan() {
    let (_, cup) = default_cup();
    for hand in [
        builtin::three_finger().unwrap(),
        builtin::two_finger().unwrap(),
    ] {
        let sh = shapes(&hand);
        let planned = plan(
            &hand,
            Vector::new(0.0, 1.0, 0.0),
            Vector::new(0.0, -0.4, 0.05),
            [0.6, 0.5, 0.7],
            Vector::Z,
        );
        let s = settle(&hand, &sh, &cup, &planned, &SettleSettings::default()).unwrap();
        assert_eq!(s.report.palm_retreat, 0.0);
        assert_eq!(s.report.max_penetration, 0.0);
        assert!(s.report.contacts.is_empty());
        for (f, r) in hand.fingers.iter().zip(&s.report.fingers) {
            assert!(r.contact.is_none());
            assert!((r.closure - r.planned_closure).abs() < 1e-9, "{}", f.name);
            assert_eq!(r.progress, 1.0);
        }
        for (a, b) in s.configuration.joints.iter().zip(&planned.joints) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!((s.configuration.base.translation - planned.base.translation).length() < 1e-12);
    }
}

#[test]
fn side_grasps_settle_on_the_surface() {
    let (_, cup) = default_cup();
    let mut touching = 0;
    for hand in [
        builtin::three_finger().unwrap(),
        builtin::two_finger().unwrap(),
    ] {
        let sh = shapes(&hand);
        for (az, closure, forward) in [
            (-1.2, 0.75, Vector::Z),
            (2.0, 0.6, Vector::Z),
            (3.1, 0.9, Vector::new(0.3, 0.2, 1.0)),
            (-2.4, 0.5, Vector::Z),
        ] {
            let dir = Vector::new(-f64::cos(az), -f64::sin(az), 0.0);
            // palm 1 cm off the body, fingers wrapped into it
            let centre =
                Vector::new(f64::cos(az), f64::sin(az), 0.0) * 0.05 + Vector::new(0.0, 0.0, 0.05);
            let planned = plan(&hand, dir, centre, [closure; 3], forward);
            let before = executed_contacts(&hand, &sh, &cup, &planned);
            let s = settle(&hand, &sh, &cup, &planned, &SettleSettings::default()).unwrap();
            let after = executed_contacts(&hand, &sh, &cup, &s.configuration);
            assert!(
                after.max_penetration <= TOL + TOL,
                "az {az}: penetration {} (planned {})",
                after.max_penetration,
                before.max_penetration
            );
            assert!((s.report.max_penetration - after.max_penetration).abs() < 1e-12);
            assert!(
                s.report.planned_penetration.expect("measured") >= before.max_penetration - 1e-12
            );
            assert_coupled(&hand, &s.configuration.joints);
            for (f, r) in hand.fingers.iter().zip(&s.report.fingers) {
                assert!(r.closure <= r.planned_closure + 1e-9, "{}", f.name);
                assert!((0.0..=1.0).contains(&r.progress));
                if let Some(c) = r.contact {
                    touching += 1;
                    assert!(c.distance.abs() <= TOL, "{}: {}", f.name, c.distance);
                    // an independent query finds that link within the tolerance
                    assert!(
                        after
                            .contacts
                            .iter()
                            .any(|k| k.link == Some(c.link) && k.distance.abs() <= TOL),
                        "{}: no contact at link {}",
                        f.name,
                        c.link
                    );
                    assert!((c.normal.length() - 1.0).abs() < 1e-9);
                } else {
                    // a finger that did not touch reached its plan
                    assert!((r.closure - r.planned_closure).abs() < 1e-9);
                }
            }
        }
    }
    assert!(touching > 0, "no finger touched in any grasp");
}

#[test]
fn the_palm_retreats_out_of_the_rim() {
    let (c, cup) = narrow_cup();
    let hand = builtin::three_finger().unwrap();
    let sh = shapes(&hand);
    // palm down over the opening, its face 5 mm below the rim
    let depth = 0.005;
    let planned = plan(
        &hand,
        -Vector::Z,
        Vector::new(0.0, 0.0, c.height - depth),
        [0.4; 3],
        Vector::Y,
    );
    for approach in [Approach::OpenHand, Approach::Palm] {
        let settings = SettleSettings {
            approach,
            ..SettleSettings::default()
        };
        let s = settle(&hand, &sh, &cup, &planned, &settings).unwrap();
        // hand-worked: the palm's flat face on the flat rim: retreat = depth
        assert!(
            s.report.palm_retreat >= depth - 1e-9 && s.report.palm_retreat <= depth + TOL,
            "{approach:?}: retreat {}",
            s.report.palm_retreat
        );
        let moved = s.configuration.base.translation - planned.base.translation;
        assert!((moved - Vector::Z * s.report.palm_retreat).length() < 1e-12);
        assert!(s.report.max_penetration <= 2.0 * TOL);
        // the palm now rests on the rim: reported as a contact
        assert!(!s.report.contacts.is_empty());
    }
}

#[test]
fn open_fingers_that_straddle_the_wall_lift_the_hand() {
    // the default cup: the open fingers (13.5 cm) of a hand held palm down
    // 2 cm above the rim hang over the wall; the hand rises until their
    // ends clear the rim: retreat = 13.5 cm - 2 cm (hand-worked)
    let (c, cup) = default_cup();
    let hand = builtin::two_finger().unwrap();
    let sh = shapes(&hand);
    let planned = plan(
        &hand,
        -Vector::Z,
        Vector::new(0.0, 0.0, c.height + 0.02),
        [0.5; 3],
        Vector::X,
    );
    let open_hand = SettleSettings {
        approach: Approach::OpenHand,
        ..SettleSettings::default()
    };
    let s = settle(&hand, &sh, &cup, &planned, &open_hand).unwrap();
    let expected = 0.135 - 0.02;
    assert!(
        (s.report.palm_retreat - expected).abs() <= TOL,
        "retreat {}",
        s.report.palm_retreat
    );
    // with only the palm kept clear (the default), fingers open out of the
    // wall where they can; the palm backs off less than the open hand's
    let s = settle(&hand, &sh, &cup, &planned, &SettleSettings::default()).unwrap();
    assert!(s.report.palm_retreat < expected);
    assert!(s.report.max_penetration <= 2.0 * TOL);
}

#[test]
fn a_finger_inside_at_every_closure_cannot_open_out() {
    // a wide, tall body (30 cm radius): the palm 1 cm off its side, the
    // 5.5 cm proximal links point into it at every closure (at most 63°
    // off the palm normal: their ends stay 1.5 cm deep)
    let c = Cup {
        radius: 0.3,
        height: 0.3,
        ..Cup::default()
    };
    let cup = CupGeometry::new(&c).unwrap();
    let hand = builtin::three_finger().unwrap();
    let sh = shapes(&hand);
    let planned = plan(
        &hand,
        Vector::X,
        Vector::new(-0.31, 0.0, 0.15),
        [0.5; 3],
        Vector::Z,
    );
    // by default the palm backs off until the thumb finds a clear pose
    let s = settle(&hand, &sh, &cup, &planned, &SettleSettings::default()).unwrap();
    assert!(s.report.palm_retreat > 0.01, "{}", s.report.palm_retreat);
    assert!(s.report.max_penetration <= 2.0 * TOL);
    // allowed only 3 cm of retreat, it cannot open out
    let short = SettleSettings {
        max_retreat: 0.03,
        ..SettleSettings::default()
    };
    match settle(&hand, &sh, &cup, &planned, &short) {
        Err(GraspError::FingerStartsInside { finger, depth }) => {
            assert!(!finger.is_empty());
            assert!(depth > 0.01, "{depth}");
        }
        other => panic!("expected FingerStartsInside, got {other:?}"),
    }
}

#[test]
fn bad_input_is_rejected() {
    let (_, cup) = default_cup();
    let hand = builtin::three_finger().unwrap();
    let sh = shapes(&hand);
    let good = plan(
        &hand,
        Vector::new(0.0, 1.0, 0.0),
        Vector::new(0.0, -0.3, 0.05),
        [0.5; 3],
        Vector::Z,
    );
    let s = SettleSettings::default();
    assert!(settle(&hand, &sh, &cup, &good, &s).is_ok());

    let mut nan = good.clone();
    nan.base.translation.x = f64::NAN;
    assert!(matches!(
        settle(&hand, &sh, &cup, &nan, &s),
        Err(GraspError::Geometry(GeometryError::InvalidPose { .. }))
    ));
    let mut skew = good.clone();
    skew.base = Pose::from_parts(good.base.translation, good.base.rotation * 2.0);
    assert!(matches!(
        settle(&hand, &sh, &cup, &skew, &s),
        Err(GraspError::Geometry(GeometryError::InvalidPose { .. }))
    ));
    let mut nan_joint = good.clone();
    nan_joint.joints[1] = f64::NAN;
    assert!(matches!(
        settle(&hand, &sh, &cup, &nan_joint, &s),
        Err(GraspError::Kinematics(_))
    ));
    let mut short = good.clone();
    short.joints.pop();
    assert!(matches!(
        settle(&hand, &sh, &cup, &short, &s),
        Err(GraspError::Kinematics(_))
    ));
    let empty = HandShapes::from_model(&hand.model, &[], &ShapeSettings::default())
        .map(|mut e| {
            e.shapes.clear();
            e
        })
        .unwrap();
    assert!(matches!(
        settle(&hand, &empty, &cup, &good, &s),
        Err(GraspError::NoShapes { .. })
    ));
    for (field, bad) in [
        (
            "settle.tolerance",
            SettleSettings {
                tolerance: 0.0,
                ..s
            },
        ),
        (
            "settle.tolerance",
            SettleSettings {
                tolerance: f64::NAN,
                ..s
            },
        ),
        (
            "settle.max_retreat",
            SettleSettings {
                max_retreat: -1.0,
                ..s
            },
        ),
        ("settle.max_steps", SettleSettings { max_steps: 0, ..s }),
        (
            "settle.open_samples",
            SettleSettings {
                open_samples: 0,
                ..s
            },
        ),
    ] {
        match settle(&hand, &sh, &cup, &good, &bad) {
            Err(GraspError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    // a retreat longer than allowed
    let (c, _) = default_cup();
    let deep = plan(
        &hand,
        -Vector::Z,
        Vector::new(0.0, 0.0, c.height - 0.01),
        [0.5; 3],
        Vector::X,
    );
    let short_retreat = SettleSettings {
        max_retreat: 0.005,
        ..s
    };
    assert!(matches!(
        settle(&hand, &sh, &cup, &deep, &short_retreat),
        Err(GraspError::PalmCannotClear { .. })
    ));
}
