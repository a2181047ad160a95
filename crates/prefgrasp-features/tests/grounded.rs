//! Grounded task models (issue 31): every sample of a task satisfies its
//! predicates, the fitted model's mean is where its samples are, the
//! densest mode on hand-worked clusters, and the shipped grasps load.

use prefgrasp_control::cup::{CupModels, CupTaskData, GroundedGrasps, TaskGrounding};
use prefgrasp_control::roll::RollLibrary;
use prefgrasp_features::grounded::densest_mode;
use prefgrasp_features::{
    Environment, FeatureError, GroundedSettings, GroundedTasks, PreparedHand,
};
use prefgrasp_geometry::PosedHand;
use prefgrasp_grasp::{CERAMIC_DENSITY, ObjectMass, SamplerSettings, TaskPredicates};
use prefgrasp_kinematics::builtin::{self, BuiltinHand};
use prefgrasp_kinematics::{LimitMode, Vector};

#[test]
fn samples_satisfy_their_tasks_and_the_model_sits_on_them() {
    let robot = PreparedHand::new(builtin::three_finger().expect("hand")).expect("robot");
    let environment = Environment::builtin().expect("environment");
    let mass = ObjectMass::of_object(&environment.object, CERAMIC_DENSITY).expect("mass");
    let predicates = TaskPredicates::cup(&Default::default());
    let settings = GroundedSettings {
        sampler: SamplerSettings {
            target: 120,
            candidates: 20_000,
            ..GroundedSettings::default().sampler
        },
        min_samples: 3,
        ..GroundedSettings::default()
    };
    let g = GroundedTasks::sample(&robot, &environment.object, &mass, &predicates, &settings)
        .expect("grounded");
    assert_eq!(g.grasps.len(), 120);
    for (t, members) in g.members.iter().enumerate() {
        assert_eq!(members.len(), g.samples.samples(t).len());
        assert_eq!(g.forwards[t].len(), members.len());
        let mut mean = [0.0; 9];
        for &i in members {
            // the predicates hold on the executed grasp, evaluated afresh
            let grasp = &g.grasps[i];
            assert!(grasp.resistance.holds);
            let posed = PosedHand::from_configuration(
                &robot.hand,
                &robot.shapes,
                &grasp.executed.configuration,
                LimitMode::Clamp,
            )
            .expect("posed");
            let v = predicates
                .verdict(t, &posed, &grasp.executed.report.contacts)
                .expect("verdict");
            assert!(v.satisfied, "task {t}: {:?}", v.failed);
        }
        for s in g.samples.samples(t) {
            for (m, x) in mean.iter_mut().zip(s) {
                *m += x / members.len() as f64;
            }
        }
        // eq. 7's mean is the samples' mean, and its own task wins there
        // unless another task's samples are the same grasps
        for (a, b) in g.model.means()[t].iter().zip(&mean) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }
    // the three tasks' counts add up: a task's mode is part of its grasps
    for t in &g.tasks {
        assert!(t.mode <= t.specific && t.specific <= t.held && t.held <= 120);
    }
    // the anchors: each task's sample nearest its mean by default, the
    // given ones when asked, and indices outside a task's samples refused
    let operator = CupTaskData::default()
        .human_samples(10, 3)
        .expect("operator samples");
    let intent = CupModels::builtin().expect("models").intent;
    let rolls = |m: &CupModels| m.rolls.clone().expect("a roll library");
    let by_default = rolls(&g.models(&operator, &intent).expect("models"));
    let last: Vec<usize> = (0..g.tasks.len())
        .map(|t| g.samples.samples(t).len() - 1)
        .collect();
    let given = rolls(
        &g.models_with_anchors(&operator, &intent, Some(&last))
            .expect("models"),
    );
    for (t, &i) in last.iter().enumerate() {
        let nearest = RollLibrary::nearest_the_mean(g.samples.samples(t))[0];
        assert_eq!(by_default.anchor(t), Some(&g.samples.samples(t)[nearest]));
        assert_eq!(given.anchor(t), Some(&g.samples.samples(t)[i]));
    }
    let mut outside = last.clone();
    outside[0] = g.samples.samples(0).len();
    assert!(matches!(
        g.models_with_anchors(&operator, &intent, Some(&outside)),
        Err(FeatureError::Grounding { .. })
    ));
    assert!(
        g.models_with_anchors(&operator, &intent, Some(&last[..1]))
            .is_err()
    );
}

#[test]
fn the_densest_mode_of_two_clusters() {
    let at = |x: f64, c: f64| [1.0, 0.0, 0.0, x, 0.0, 0.1, c, c, c];
    // five grasps near x = 0, three near x = 0.2 (10 scaled units away)
    let points = vec![
        at(0.2, 0.5),
        at(0.0, 0.50),
        at(0.002, 0.52),
        at(0.201, 0.51),
        at(-0.002, 0.49),
        at(0.001, 0.5),
        at(0.0, 0.48),
        at(0.199, 0.5),
    ];
    assert_eq!(densest_mode(&points, 1.5), vec![1, 2, 4, 5, 6]);
    assert!(densest_mode(&[], 1.5).is_empty());
}

#[test]
fn the_shipped_grasps_load_and_give_the_built_in_hands_their_models() {
    for which in BuiltinHand::ROBOTS {
        let g = GroundedGrasps::shipped(which)
            .expect("file")
            .expect("a robot hand");
        assert_eq!(g.hand, which.load().expect("hand").name());
        assert_eq!(g.samples.tasks().names(), ["Use", "Move", "HandOver"]);
        let m = CupModels::for_builtin_hand(which, TaskGrounding::Grounded).expect("models");
        let rolls = m.rolls.as_ref().expect("rolls");
        assert_eq!(rolls.len(), g.samples.len());
        let written = CupModels::for_builtin_hand(which, TaskGrounding::Written).expect("models");
        assert!(written.rolls.is_none());
        assert_ne!(written.robot.means(), m.robot.means());
    }
    assert!(
        GroundedGrasps::shipped(BuiltinHand::Human)
            .expect("none")
            .is_none()
    );
    assert!(GroundedGrasps::from_json("{\"hand\": 1}").is_err());
}

#[test]
fn a_roll_comes_from_the_nearest_grasps() {
    let a = |x: f64| [1.0, 0.0, 0.0, x, 0.0, 0.1, 0.5, 0.5, 0.5];
    let lib = RollLibrary::new(
        vec![
            a(-0.002),
            a(0.002),
            a(0.3),
            a(0.301),
            a(0.302),
            a(0.303),
            a(0.304),
        ],
        vec![
            Vector::Z,
            -Vector::Y,
            Vector::Y,
            Vector::Y,
            Vector::Y,
            Vector::Y,
            Vector::Y,
        ],
    )
    .expect("library");
    // at x = 0, 2 mm from two grasps (beyond RollLibrary::SAME): of the 5
    // nearest (both and three of the far ones), the axis closest to the
    // hint
    assert_eq!(lib.forward(&a(0.0), Vector::Z), Vector::Z);
    assert_eq!(lib.forward(&a(0.0), -Vector::Y), -Vector::Y);
    // near x = 0.3 every one of the 5 nearest says +y
    assert_eq!(lib.forward(&a(0.3), Vector::Z), Vector::Y);
    // at a grasp of the library: its own axis, whatever the hint
    assert_eq!(lib.forward(&a(-0.002), -Vector::Y), Vector::Z);
    assert!(RollLibrary::new(vec![a(0.0)], vec![]).is_err());
    assert!(RollLibrary::new(vec![a(0.0)], vec![Vector::ZERO]).is_err());
}

/// Each built-in hand's shipped anchors, executed as C1 proposes them (the
/// anchor's attributes as a plan with its own roll, the default grasping
/// execution): the executed grasp holds analytically and, in a release
/// build, in the physics hold test (in a debug build the simulation takes
/// minutes, so that half runs with `--release`).
fn shipped_anchors_hold(physics: bool) {
    use prefgrasp_features::ExecutionSettings;
    use prefgrasp_grasp::{
        GraspExecution, PhysicsObject, PhysicsSettings, ResistanceSettings,
        object_wrench_resistance, physics_hold,
    };
    use prefgrasp_kinematics::GraspAttributes;
    let environment = Environment::builtin().expect("environment");
    let mass = ObjectMass::of_object(&environment.object, CERAMIC_DENSITY).expect("mass");
    let object = PhysicsObject::new(&environment.object, mass).expect("physics object");
    for hand in BuiltinHand::ROBOTS {
        let robot = PreparedHand::new(hand.load().expect("hand")).expect("robot");
        let g = GroundedGrasps::shipped(hand)
            .expect("valid")
            .expect("robot");
        for (t, &j) in g.anchors.iter().enumerate() {
            let a = GraspAttributes::from_array_normalised(g.samples.samples(t)[j]).expect("attrs");
            let f = g.forwards[t][j];
            let planned = robot
                .hand
                .configuration_from_attributes(&a, Vector::new(f[0], f[1], f[2]), LimitMode::Clamp)
                .expect("plan");
            let e = GraspExecution::new(
                &robot.hand,
                &robot.shapes,
                (&environment.object).into(),
                &planned,
                &ExecutionSettings::default().grasp,
            )
            .expect("valid")
            .run()
            .expect("executed");
            let r = object_wrench_resistance(
                &environment.object,
                &e.report.contacts,
                &mass,
                &ResistanceSettings::default(),
            )
            .expect("valid");
            assert!(
                r.holds(),
                "{hand:?} task {t}: anchor {j} drops analytically"
            );
            if physics {
                let h = physics_hold(
                    &robot.hand.model,
                    &robot.shapes,
                    &object,
                    &e.configuration,
                    &e.squeeze_target,
                    &PhysicsSettings::default(),
                )
                .expect("valid scene");
                assert!(
                    h.holds(),
                    "{hand:?} task {t}: anchor {j} drops in physics: {h:?}"
                );
            }
        }
    }
}

#[test]
fn the_shipped_anchors_hold_as_c1_executes_them() {
    shipped_anchors_hold(false);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "the physics hold test takes minutes in a debug build: run with --release"
)]
fn the_shipped_anchors_hold_in_physics_as_c1_executes_them() {
    shipped_anchors_hold(true);
}
