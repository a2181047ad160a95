//! Task predicates (issue 31): the vocabulary on hand-worked hands and
//! contacts, the cup's tasks rejecting hand-made counter-examples, files
//! read back as written, and named errors for bad files.

use prefgrasp_geometry::*;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, LimitMode, Pose, Rotation, Vector};

const USE: usize = 0;
const MOVE: usize = 1;
const HAND_OVER: usize = 2;

/// A hand of one sphere at `at`, the palm at `palm` facing `dir`.
fn ball_hand(at: Vector, radius: f64, palm: Vector, dir: Vector) -> PosedHand {
    PosedHand {
        shapes: vec![PlacedShape::new(
            Pose::from_translation(at),
            Primitive::Sphere { radius },
            None,
        )],
        palm: Pose::from_parts(
            palm,
            Rotation::from_rotation_arc(Vector::Z, dir.normalize()),
        ),
        fingertips: Vec::new(),
    }
}

#[test]
fn the_vocabulary_on_hand_worked_cases() {
    let text = r#"
        margin = 0.01
        [regions.neck]
        shape = "cylinder"
        base = [0.0, 0.0, 0.2]
        axis = [0.0, 0.0, 2.0]
        radius = 0.02
        length = 0.05
        [regions.label]
        shape = "box"
        centre = [0.05, 0.0, 0.1]
        half_extents = [0.01, 0.03, 0.03]
        yaw = 0.0
        [regions.cap]
        shape = "sphere"
        centre = [0.0, 0.0, 0.26]
        radius = 0.015
        [[tasks]]
        name = "pour"
        keep_out = ["neck"]
        contact_in = ["label"]
        palm_angle = [{ axis = [0.0, 0.0, 1.0], min_deg = 80.0, max_deg = 100.0 }]
        palm_position = [{ axis = [1.0, 0.0, 0.0], min = 0.06 }]
        [[tasks]]
        name = "open"
        contact_in = ["cap"]
    "#;
    let p = TaskPredicates::from_toml(text).expect("valid file");
    assert_eq!(p.task_names(), ["pour", "open"]);
    let side = Vector::new(-1.0, 0.0, 0.0);
    let on_label = [ContactPoint {
        point: Vector::new(0.045, 0.0, 0.1),
        normal: Vector::X,
        patch: None,
        link: None,
    }];
    // a hand 1.5 cm beside the neck's surface (margin 1 cm): clear
    let ok = ball_hand(
        Vector::new(0.045, 0.0, 0.22),
        0.01,
        Vector::new(0.08, 0.0, 0.1),
        side,
    );
    let v = p.verdict(0, &ok, &on_label).expect("valid test input");
    assert!(v.satisfied, "{:?}", v.failed);
    // 0.5 cm beside it: inside the margin
    let near = ball_hand(
        Vector::new(0.035, 0.0, 0.22),
        0.01,
        Vector::new(0.08, 0.0, 0.1),
        side,
    );
    assert_eq!(
        p.verdict(0, &near, &on_label)
            .expect("valid test input")
            .failed,
        ["keep_out neck"]
    );
    // no contact on the label
    let off_label = [ContactPoint {
        point: Vector::new(0.045, 0.0, 0.15),
        normal: Vector::X,
        patch: None,
        link: None,
    }];
    assert_eq!(
        p.verdict(0, &ok, &off_label)
            .expect("valid test input")
            .failed,
        ["contact_in label"]
    );
    // the palm facing down: 180° from z, outside 80-100°
    let down = ball_hand(
        Vector::new(0.2, 0.0, 0.0),
        0.01,
        Vector::new(0.08, 0.0, 0.1),
        -Vector::Z,
    );
    assert_eq!(
        p.verdict(0, &down, &on_label)
            .expect("valid test input")
            .failed,
        ["palm_angle 0"]
    );
    // the palm centre at x = 0.05 < 0.06
    let close = ball_hand(
        Vector::new(0.2, 0.0, 0.0),
        0.01,
        Vector::new(0.05, 0.0, 0.1),
        side,
    );
    assert_eq!(
        p.verdict(0, &close, &on_label)
            .expect("valid test input")
            .failed,
        ["palm_position 0"]
    );
    // the second task
    let cap = [ContactPoint {
        point: Vector::new(0.0, 0.01, 0.26),
        normal: Vector::Y,
        patch: None,
        link: None,
    }];
    assert!(p.verdict(1, &ok, &cap).expect("valid test input").satisfied);
    assert!(
        !p.verdict(1, &ok, &on_label)
            .expect("valid test input")
            .satisfied
    );
    assert_eq!(
        p.tasks_served(&ok, &on_label).expect("valid test input"),
        [true, false]
    );
    assert!(p.verdict(2, &ok, &cap).is_err());
    // read back as written, TOML and JSON
    let toml_text = toml::to_string(&p).expect("valid test input");
    assert_eq!(
        TaskPredicates::from_toml(&toml_text).expect("valid test input"),
        p
    );
    let json = serde_json::to_string(&p).expect("valid test input");
    assert_eq!(
        TaskPredicates::from_json(&json).expect("valid test input"),
        p
    );
}

#[test]
fn bad_files_are_named() {
    let named = |text: &str, field: &str| match TaskPredicates::from_toml(text) {
        Err(GraspError::InvalidSetting { field: f, reason }) => {
            assert_eq!(f, field, "{reason}");
            reason
        }
        other => panic!("{text}: {other:?}"),
    };
    let r = named(
        "[[tasks]]\nname = \"a\"\nkeep_out = [\"lid\"]\n",
        "predicates.tasks",
    );
    assert!(r.contains("`lid`"), "{r}");
    named(
        "[regions.b]\nshape = \"sphere\"\ncentre = [0.0, 0.0, 0.0]\nradius = -1.0\n[[tasks]]\nname = \"a\"\n",
        "predicates.regions",
    );
    named(
        "[[tasks]]\nname = \"a\"\npalm_angle = [{ axis = [0.0, 0.0, 1.0], min_deg = 90.0, max_deg = 10.0 }]\n",
        "predicates.tasks.palm_angle",
    );
    named("[[tasks]]\nname = \"a\"\nkeep_outt = []\n", "predicates");
    named("tasks = []\n", "predicates.tasks");
    named(
        "margin = -0.1\n[[tasks]]\nname = \"a\"\n",
        "predicates.margin",
    );
    match TaskPredicates::load(std::path::Path::new("tasks.yaml")) {
        Err(GraspError::InvalidSetting { field, .. }) => assert_eq!(field, "predicates.path"),
        other => panic!("{other:?}"),
    }
}

fn execute(
    hand: &Hand,
    dir: Vector,
    centre: Vector,
    forward: Vector,
) -> (PosedHand, ExecutedGrasp) {
    let cup = CupGeometry::new(&Cup::default()).expect("valid test input");
    let shapes = HandShapes::new(hand, &ShapeSettings::default()).expect("valid test input");
    let a = GraspAttributes::new(dir, centre, [0.2; 3]).expect("valid test input");
    let plan = hand
        .configuration_from_attributes(&a, forward, LimitMode::Clamp)
        .expect("valid test input");
    let g = execute_grasp(hand, &shapes, &cup, &plan, &GraspSettings::default())
        .expect("valid test input");
    let posed = PosedHand::from_configuration(hand, &shapes, &g.configuration, LimitMode::Clamp)
        .expect("valid test input");
    (posed, g)
}

#[test]
fn the_cup_rejects_hand_made_counter_examples() {
    let cup = Cup::default();
    let p = TaskPredicates::cup(&cup);
    assert_eq!(p.task_names(), ["Use", "Move", "HandOver"]);
    let hand = builtin::three_finger().expect("valid test input");
    // a palm over the opening: not Use, but Move
    let (top, g) = execute(
        &hand,
        -Vector::Z,
        Vector::new(0.0, 0.0, cup.height + 0.03),
        Vector::X,
    );
    let v = p
        .verdict(USE, &top, &g.report.contacts)
        .expect("valid test input");
    assert!(v.failed.contains(&"keep_out opening".to_owned()), "{v:?}");
    assert!(
        p.verdict(MOVE, &top, &g.report.contacts)
            .expect("valid test input")
            .satisfied
    );
    // a hand on the handle: not Hand Over (the handle is taken, and the palm
    // stands on the handle's side)
    let (on_handle, g) = execute(
        &hand,
        -Vector::X,
        Vector::new(cup.radius + cup.handle_reach + 0.01, 0.0, cup.handle_height),
        Vector::Y,
    );
    let v = p
        .verdict(HAND_OVER, &on_handle, &g.report.contacts)
        .expect("valid test input");
    assert!(v.failed.contains(&"keep_out handle".to_owned()), "{v:?}");
    assert!(v.failed.contains(&"palm_position 0".to_owned()), "{v:?}");
    assert!(
        !p.verdict(USE, &on_handle, &g.report.contacts)
            .expect("valid test input")
            .satisfied
    );
    // a palm facing the body from the side away from the handle stands
    // where Hand Over wants it
    let (far, g) = execute(
        &hand,
        Vector::X,
        Vector::new(-cup.radius - 0.02, 0.0, 0.07),
        Vector::Y,
    );
    let v = p
        .verdict(HAND_OVER, &far, &g.report.contacts)
        .expect("valid test input");
    assert!(!v.failed.contains(&"palm_position 0".to_owned()), "{v:?}");
}
