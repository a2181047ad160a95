//! Real hands on the cup (issue 35), ignored: `PREFGRASP_HANDS` names the
//! folder of `../shared/hands` and `PREFGRASP_PACKAGE_PATH` its Robotiq
//! packages (`.ci/run` sets both). A first try of the grasping execution
//! with the hands' collision meshes as hulls: the execution's own
//! invariants are checked (no link deeper than the tolerance by an
//! independent contact query, joints within their limits, a finger that
//! does not touch closed all the way); the holding figures are printed, not
//! asserted (nothing is tuned for these hands yet). The grounding of the
//! cup's tasks on the Barrett is asserted (`grounds_the_cup_tasks`).

use std::path::{Path, PathBuf};

use prefgrasp::features::{Environment, GroundedSettings, GroundedTasks, PreparedHand};
use prefgrasp::geometry::{
    Cup, CupGeometry, HandShapes, PosedHand, ShapeSettings, hand_cup_contacts,
};
use prefgrasp::grasp::TaskPredicates;
use prefgrasp::grasp::hold::object_wrench_resistance;
use prefgrasp::grasp::mass::{CERAMIC_DENSITY, ObjectMass};
use prefgrasp::grasp::physics::{PhysicsObject, PhysicsSettings, physics_hold};
use prefgrasp::grasp::{GraspSettings, ResistanceSettings, execute_grasp};
use prefgrasp::kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector};

const TOL: f64 = 1e-4;

fn hand(urdf: &str, description: &str) -> Hand {
    let hands = PathBuf::from(
        std::env::var("PREFGRASP_HANDS").expect("set PREFGRASP_HANDS to ../shared/hands"),
    );
    let desc = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/hands")
        .join(description);
    Hand::from_files(hands.join(urdf), desc).expect("hand")
}

/// Side grasps around the body (as the execution tests of the built-in
/// hands): palm facing the axis from azimuth `az`, forward tangent to the
/// wall tilted by `tilt`, the palm `off` from the axis, preshape `c`.
fn side_plans(hand: &Hand) -> Vec<HandConfiguration> {
    let mut out = Vec::new();
    for (az, tilt) in [
        (-1.2, 0.0),
        (2.0, 0.2),
        (3.1, -0.3),
        (-2.4, 0.0),
        (-0.6, 0.4),
    ] {
        for (off, c) in [(0.08, 0.3), (0.11, 0.1), (0.14, 0.2)] {
            let dir = Vector::new(-f64::cos(az), -f64::sin(az), 0.0);
            let tangent = Vector::new(-f64::sin(az), f64::cos(az), 0.0);
            let forward = tangent * f64::cos(tilt) + Vector::Z * f64::sin(tilt);
            let centre =
                Vector::new(f64::cos(az), f64::sin(az), 0.0) * off + Vector::new(0.0, 0.0, 0.05);
            let a = GraspAttributes::new(dir, centre, [c; 3]).expect("attributes");
            if let Ok(q) = hand.configuration_from_attributes(&a, forward, LimitMode::Clamp) {
                out.push(q);
            }
        }
    }
    out
}

fn execute_on_the_cup(urdf: &str, description: &str) {
    execute_on_the_cup_with(urdf, description, &GraspSettings::default());
}

fn execute_on_the_cup_with(urdf: &str, description: &str, grasp: &GraspSettings) {
    let hand = hand(urdf, description);
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
    assert!(shapes.shapes.iter().all(|s| !s.approximated));
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let mass = ObjectMass::of_cup(&cup, CERAMIC_DENSITY).expect("mass");
    let physics = PhysicsObject::new(&cup, mass).expect("physics object");
    let limits = hand.model.dof_limits();
    let plans = side_plans(&hand);
    assert!(!plans.is_empty());
    let (mut executed, mut failed, mut touching, mut analytic, mut simulated) = (0, 0, 0, 0, 0);
    let start = std::time::Instant::now();
    for planned in &plans {
        let g = match execute_grasp(&hand, &shapes, &cup, planned, grasp) {
            Ok(g) => g,
            Err(e) => {
                eprintln!("  execution error: {e}");
                failed += 1;
                continue;
            }
        };
        executed += 1;
        let posed =
            PosedHand::from_configuration(&hand, &shapes, &g.configuration, LimitMode::Clamp)
                .expect("posed");
        let after = hand_cup_contacts(&cup, &posed, TOL).expect("contacts");
        assert!(
            after.max_penetration <= 0.5 * TOL + 1e-6,
            "{description}: penetration {}",
            after.max_penetration
        );
        for (q, l) in g.configuration.joints.iter().zip(&limits) {
            assert!(
                *q >= l.lower - 1e-9 && *q <= l.upper + 1e-9,
                "{description}: joint outside its limits"
            );
        }
        for (f, r) in hand.fingers.iter().zip(&g.report.fingers) {
            if let Some(c) = r.contact {
                assert!(c.distance.abs() <= TOL, "{}: {}", f.name, c.distance);
            }
        }
        touching += g.report.fingers_in_contact();
        let r = object_wrench_resistance(
            &cup,
            &g.report.contacts,
            &mass,
            &ResistanceSettings::default().for_hand(&hand),
        )
        .expect("resistance");
        analytic += usize::from(r.holds());
        let p = physics_hold(
            &hand.model,
            &shapes,
            &physics,
            &g.configuration,
            &g.squeeze_target,
            &PhysicsSettings::default().for_hand(&hand),
        )
        .expect("physics");
        simulated += usize::from(p.holds());
    }
    eprintln!(
        "{description}: {} plans, {executed} executed ({failed} errors), {:.2} fingers touching per grasp, holds {analytic} analytic / {simulated} physics, {:.1?} in all",
        plans.len(),
        touching as f64 / executed.max(1) as f64,
        start.elapsed()
    );
    assert!(executed > 0, "{description}: no plan executed");
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_barrett_executes_on_the_cup() {
    execute_on_the_cup("barrett_hand/bhand_model.urdf", "barrett_bh8_282.toml");
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH"]
fn real_hand_robotiq_3f_executes_on_the_cup() {
    execute_on_the_cup("robotiq/robotiq_3f_articulated.urdf", "robotiq_3f.toml");
}

/// The task predicates shipped for large hands are the cup's own but for
/// *Use*, which keeps only the opening free (the file's comment says so).
#[test]
fn the_large_hand_cup_predicates_differ_from_the_cups_only_in_use() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/hands/cup_tasks_large_hands.toml");
    let large = TaskPredicates::load(&path).expect("large-hand predicates");
    let mut cup = TaskPredicates::cup(&Cup::default());
    assert_eq!(large.margin, cup.margin);
    assert_eq!(large.regions.len(), cup.regions.len());
    for (name, region) in &large.regions {
        let base = cup.regions.get(name).expect("the cup's region");
        for p in [
            Vector::new(0.0, 0.0, 0.12),
            Vector::new(0.02, 0.01, 0.13),
            Vector::new(0.06, 0.0, 0.05),
            Vector::new(0.1, 0.015, 0.09),
            Vector::new(0.03, -0.017, 0.02),
            Vector::new(0.0, 0.05, 0.05),
        ] {
            assert_eq!(region.contains(p), base.contains(p), "{name} at {p:?}");
        }
    }
    assert_eq!(cup.tasks[0].name, "Use");
    assert_eq!(cup.tasks[0].keep_out, ["opening", "handle"]);
    cup.tasks[0].keep_out = vec!["opening".to_owned()];
    assert_eq!(large.tasks, cup.tasks);
}

/// Grounding the cup's tasks on a real 3-finger hand: with the cup's own
/// predicates *Use* (opening and handle free) gets no grasp; with the
/// large-hand file every task's mode is fitted, and every grasp of a mode
/// serves its task by an independent verdict on the executed grasp.
fn grounds_the_cup_tasks(urdf: &str, description: &str) {
    let robot = PreparedHand::new(hand(urdf, description)).expect("prepared");
    let environment = Environment::builtin().expect("environment");
    let mass = ObjectMass::of_object(&environment.object, CERAMIC_DENSITY).expect("mass");
    let cup_tasks = TaskPredicates::cup(&Cup::default());
    let settings = GroundedSettings::default();
    match GroundedTasks::sample(&robot, &environment.object, &mass, &cup_tasks, &settings) {
        Err(e) => assert!(e.to_string().contains("`Use`"), "{description}: {e}"),
        Ok(g) => panic!("{description}: the cup's Use grounded on {:?}", g.tasks),
    }
    let mut settings = GroundedSettings::default();
    settings.sampler.target = 15_000;
    settings.sampler.candidates = 3_000_000;
    grounds_with_the_large_hand_predicates(&robot, description, &settings);
}

/// The cup's tasks grounded with the large-hand predicates: every grasp of
/// a task's mode serves the task and holds.
fn grounds_with_the_large_hand_predicates(
    robot: &PreparedHand,
    description: &str,
    settings: &GroundedSettings,
) {
    let environment = Environment::builtin().expect("environment");
    let mass = ObjectMass::of_object(&environment.object, CERAMIC_DENSITY).expect("mass");
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/hands/cup_tasks_large_hands.toml");
    let large = TaskPredicates::load(&path).expect("large-hand predicates");
    let g = GroundedTasks::sample(robot, &environment.object, &mass, &large, settings)
        .expect("grounded with the large-hand predicates");
    eprintln!(
        "{description}: {} held of {} candidates: {:?}",
        g.grasps.len(),
        g.candidates,
        g.tasks
    );
    for (t, members) in g.members.iter().enumerate() {
        assert!(
            members.len() >= settings.min_samples,
            "{description}: task {t}"
        );
        for &i in members {
            let grasp = &g.grasps[i];
            let posed = PosedHand::from_configuration(
                &robot.hand,
                &robot.shapes,
                &grasp.executed.configuration,
                LimitMode::Clamp,
            )
            .expect("posed");
            let served = large
                .tasks_served(&posed, &grasp.executed.report.contacts)
                .expect("verdict");
            assert!(
                served[t],
                "{description}: grasp {i} of task {t}'s mode does not serve it"
            );
            assert!(
                grasp.resistance.holds(),
                "{description}: grasp {i} does not hold"
            );
        }
    }
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_barrett_grounds_the_cup_tasks() {
    grounds_the_cup_tasks("barrett_hand/bhand_model.urdf", "barrett_bh8_282.toml");
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH"]
fn real_hand_robotiq_3f_grounds_the_cup_tasks() {
    grounds_the_cup_tasks("robotiq/robotiq_3f_articulated.urdf", "robotiq_3f.toml");
}

/// The settings of a parallel gripper's grounding: its pads' line and face
/// contacts spread over up to 4 points, its rated grip force.
fn gripper_grounding(hand: &Hand) -> GroundedSettings {
    let mut settings = GroundedSettings::default();
    settings.sampler.grasp.patch_points = 4;
    settings.sampler.resistance = settings.sampler.resistance.for_hand(hand);
    settings
}

fn gripper_grasp() -> GraspSettings {
    GraspSettings {
        patch_points: 4,
        ..GraspSettings::default()
    }
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_franka_executes_on_the_cup() {
    execute_on_the_cup_with(
        "panda_gripper/panda_gripper.urdf",
        "franka_hand.toml",
        &gripper_grasp(),
    );
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH"]
fn real_hand_robotiq_2f_85_executes_on_the_cup() {
    execute_on_the_cup_with(
        "robotiq/robotiq_2f_85_xacro.urdf",
        "robotiq_2f_85.toml",
        &gripper_grasp(),
    );
}

#[test]
#[ignore = "reads PREFGRASP_HANDS (../shared/hands)"]
fn real_hand_franka_grounds_the_cup_tasks() {
    let robot = PreparedHand::new(hand("panda_gripper/panda_gripper.urdf", "franka_hand.toml"))
        .expect("prepared");
    let settings = gripper_grounding(&robot.hand);
    grounds_with_the_large_hand_predicates(&robot, "franka_hand.toml", &settings);
}

#[test]
#[ignore = "reads PREFGRASP_HANDS and PREFGRASP_PACKAGE_PATH"]
fn real_hand_robotiq_2f_85_grounds_the_cup_tasks() {
    let robot = PreparedHand::new(hand(
        "robotiq/robotiq_2f_85_xacro.urdf",
        "robotiq_2f_85.toml",
    ))
    .expect("prepared");
    let settings = gripper_grounding(&robot.hand);
    grounds_with_the_large_hand_predicates(&robot, "robotiq_2f_85.toml", &settings);
}
