//! The six-direction physics hold test on grasps whose verdict is known
//! (issue 30): a box squeezed between two paddles holds every way, one
//! paddle alone drops it, a hook through the cup's handle holds it against
//! its weight only; and the mechanism broken (no friction, no stall torque)
//! drops the held box.

use parry3d_f64::math::Matrix;
use parry3d_f64::shape::SharedShape;
use prefgrasp_geometry::{Cup, CupGeometry, HandShapes, MeshGeometry, ShapeSettings};
use prefgrasp_grasp::*;
use prefgrasp_kinematics::model::HandModel;
use prefgrasp_kinematics::{HandConfiguration, Pose, Rotation, Vector};

mod common;
use common::{Scene, box_mesh, paddles};

/// A rigid hook: one bar (along y, radius 5 mm) at the origin.
const HOOK: &str = r#"<robot name="hook">
  <link name="hook">
    <collision><origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.005" length="0.06"/></geometry></collision>
  </link>
</robot>"#;

/// The bar's centre in the default cup's frame: in the corner of the
/// handle's hole, touching the underside of its upper bar (`z = 0.073`) and
/// the inside of its upright (`x = 0.058`).
const HOOK_IN_CUP: Vector = Vector::new(0.053, 0.0, 0.068);

/// The default mug hung on [`HOOK`] as a mug hangs on a hook: the object
/// frame is the cup's turned about y and moved so that the bar sits in the
/// handle's corner at the origin and the cup's centre of mass is straight
/// below it (the cup tips about 65°). Its shape is the cup's exact pieces,
/// its mass properties the cup's, turned with it. Also the cup-frame map.
fn hung_mug() -> (CupGeometry, PhysicsObject, Pose) {
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let mass = ObjectMass::of_cup(&cup, CERAMIC_DENSITY).expect("mass");
    let down = (mass.centre_of_mass - HOOK_IN_CUP).normalize();
    let turn = Rotation::from_rotation_arc(down, Vector::NEG_Z);
    let to_object = Pose::from_rotation(turn) * Pose::from_translation(-HOOK_IN_CUP);
    let parts: Vec<(Pose, SharedShape)> = cup
        .pieces
        .iter()
        .map(|p| (to_object * p.pose, p.shape.clone()))
        .collect();
    let m = Matrix::from_quat(turn);
    let inertia = m * Matrix::from_cols_array_2d(&mass.inertia).transpose() * m.transpose();
    let turned = ObjectMass::new(
        mass.mass,
        to_object.transform_point(mass.centre_of_mass),
        inertia.transpose().to_cols_array_2d(),
    )
    .expect("a turned inertia is valid");
    let object =
        PhysicsObject::from_shape(SharedShape::compound(parts), turned).expect("the hung mug");
    (cup, object, to_object)
}

fn run(scene: &Scene, executed: [f64; 2], squeeze: [f64; 2], s: &PhysicsSettings) -> PhysicsHold {
    let executed = HandConfiguration {
        base: Pose::IDENTITY,
        joints: executed.to_vec(),
    };
    physics_hold(
        &scene.model,
        &scene.shapes,
        &scene.object,
        &executed,
        &squeeze,
        s,
    )
    .expect("valid scene")
}

fn summary(h: &PhysicsHold) -> String {
    h.directions
        .iter()
        .map(|d| {
            format!(
                "{:+.0}{:+.0}{:+.0}: {} {:.1} mm {:.1}° {:.2} s",
                d.direction.x,
                d.direction.y,
                d.direction.z,
                if d.held { "held" } else { "FAILED" },
                1e3 * d.displacement,
                d.rotation.to_degrees(),
                d.time
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

#[test]
fn a_box_squeezed_between_two_paddles_holds_every_way() {
    let scene = paddles();
    assert!(scene.object.pieces() >= 1);
    // touching at 0.02, the target 1 cm past contact
    let s = PhysicsSettings::default();
    let h = run(&scene, [0.02, 0.02], [0.03, 0.03], &s);
    eprintln!("paddles: {}; squeeze {:?}", summary(&h), h.squeeze);
    assert!(h.holds(), "{}", summary(&h));
    assert!(h.lift());
    assert_eq!(h.held_share(), 1.0);
    let left = scene.model.link_index("left").expect("left");
    let right = scene.model.link_index("right").expect("right");
    assert_eq!(h.squeeze.links_touching, vec![left, right]);
    for d in &h.directions {
        assert!(d.displacement < s.max_displacement && d.rotation < s.max_rotation);
        assert!((d.time - s.test_time).abs() < 1e-9);
    }
    // the same inputs, the same verdict to the bit
    let again = run(&scene, [0.02, 0.02], [0.03, 0.03], &s);
    assert_eq!(h, again);
    // and through the object-taking entry point (the box mesh decomposed
    // again: the same pieces, the same verdict)
    let mesh = MeshGeometry::new(box_mesh(Vector::new(0.025, 0.02, 0.03), Vector::ZERO))
        .expect("closed box");
    let executed = HandConfiguration {
        base: Pose::IDENTITY,
        joints: vec![0.02, 0.02],
    };
    let via_object = physics_hold_object(
        &scene.model,
        &scene.shapes,
        &mesh,
        scene.object.mass(),
        &executed,
        &[0.03, 0.03],
        &s,
    )
    .expect("valid scene");
    assert_eq!(h, via_object);
}

#[test]
fn the_held_box_drops_once_the_mechanism_is_broken() {
    let scene = paddles();
    // no friction: only the normal forces along x remain
    let slippery = PhysicsSettings {
        friction: 0.0,
        ..PhysicsSettings::default()
    };
    let h = run(&scene, [0.02, 0.02], [0.03, 0.03], &slippery);
    eprintln!("no friction: {}", summary(&h));
    assert!(!h.holds && !h.lift, "{}", summary(&h));
    for d in &h.directions[2..] {
        assert!(!d.held, "{:?} held without friction", d.direction);
    }
    // no stall force: the paddles do not squeeze
    let limp = PhysicsSettings {
        stall_force: 0.0,
        ..PhysicsSettings::default()
    };
    let h = run(&scene, [0.02, 0.02], [0.03, 0.03], &limp);
    eprintln!("no stall force: {}", summary(&h));
    assert!(!h.holds && !h.lift, "{}", summary(&h));
    // a target short of contact does not squeeze either
    let h = run(
        &scene,
        [0.02, 0.02],
        [0.02, 0.02],
        &PhysicsSettings::default(),
    );
    eprintln!("no squeeze: {}", summary(&h));
    assert!(!h.lift, "{}", summary(&h));
}

#[test]
fn one_paddle_touching_drops_the_box() {
    let scene = paddles();
    // the right paddle stays open
    let h = run(
        &scene,
        [0.02, 0.0],
        [0.03, 0.0],
        &PhysicsSettings::default(),
    );
    eprintln!("one paddle: {}; squeeze {:?}", summary(&h), h.squeeze);
    assert!(!h.lift && !h.holds, "{}", summary(&h));
    // the analytic verdict agrees: one contact resists nothing but a push
    // into it
    let c = [ContactPoint {
        point: Vector::new(-0.025, 0.0, 0.0),
        normal: Vector::NEG_X,
        patch: None,
        link: None,
    }];
    let r = wrench_resistance(
        &c,
        scene.object.mass(),
        0.05,
        &ResistanceSettings::default(),
    )
    .expect("valid");
    assert!(!r.lifts() && !r.holds);
}

#[test]
fn a_hook_through_the_handle_holds_the_cup_against_its_weight_only() {
    let (cup, object, to_object) = hung_mug();
    assert_eq!(object.pieces(), cup.pieces.len());
    // the centre of mass straight below the bar
    let c = object.mass().centre_of_mass;
    assert!(
        c.x.abs() < 1e-12 && c.y.abs() < 1e-12 && c.z < -0.04,
        "{c:?}"
    );
    let model = HandModel::from_urdf_str(HOOK).expect("hook");
    let shapes = HandShapes::from_model(&model, &[], &ShapeSettings::default()).expect("shapes");
    let executed = HandConfiguration {
        base: Pose::IDENTITY,
        joints: Vec::new(),
    };
    let h = physics_hold(
        &model,
        &shapes,
        &object,
        &executed,
        &[],
        &PhysicsSettings::default(),
    )
    .expect("valid scene");
    eprintln!("hook: {}", summary(&h));
    // without gravity and without motors nothing pushes the cup during the
    // squeeze: it stays where it hangs (its centre of mass is 4 cm from the
    // object frame's origin, so a squeeze measured from the origin instead
    // of the centre would report 4 cm)
    assert!(
        h.squeeze.displacement < 1e-3 && h.squeeze.rotation < 1e-2,
        "{:?}",
        h.squeeze
    );
    assert!(h.lift, "{}", summary(&h));
    assert!(!h.holds);
    assert!((h.held_share() - 1.0 / 6.0).abs() < 1e-12);
    for (k, d) in h.directions.iter().enumerate() {
        if k != LIFT_DIRECTION {
            assert!(
                !d.held,
                "{:?} held by a rigid hook: {}",
                d.direction,
                summary(&h)
            );
        }
    }
    // the analytic verdict on the hook's two contacts (the handle's
    // underside and upright), reported, not tuned: the support passes
    // through the bar's centre, straight above the centre of mass
    let contacts: Vec<ContactPoint> = [
        (Vector::new(0.053, 0.0, 0.073), Vector::NEG_Z),
        (Vector::new(0.058, 0.0, 0.068), Vector::NEG_X),
    ]
    .into_iter()
    .map(|(p, n)| ContactPoint {
        point: to_object.transform_point(p),
        normal: to_object.rotation * n,
        patch: None,
        link: None,
    })
    .collect();
    let r = wrench_resistance(
        &contacts,
        object.mass(),
        0.05,
        &ResistanceSettings::default(),
    )
    .expect("valid");
    eprintln!(
        "hook, analytic scales: {:?}",
        r.directions.iter().map(|d| d.scale).collect::<Vec<_>>()
    );
    assert!(r.lift(), "the analytic test drops the hung cup");
    assert!(!r.holds());
}

#[test]
fn in_free_air_the_motors_take_a_built_in_hand_to_its_squeeze_target() {
    // the joints' frames, signs and mimic couplings: away from the object
    // the squeezed hand's links lie where forward kinematics puts the
    // target, and away from the start
    let (_, object, _) = hung_mug();
    for hand in [
        prefgrasp_kinematics::builtin::three_finger().expect("hand"),
        prefgrasp_kinematics::builtin::two_finger().expect("hand"),
    ] {
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let base = Pose::from_translation(Vector::new(1.0, 0.0, 0.0));
        let limits = hand.model.dof_limits();
        let start: Vec<f64> = limits
            .iter()
            .map(|l| l.clamp(l.lower + 0.2 * (l.upper - l.lower)))
            .collect();
        let target: Vec<f64> = limits
            .iter()
            .map(|l| l.clamp(l.lower + 0.7 * (l.upper - l.lower)))
            .collect();
        let executed = HandConfiguration {
            base,
            joints: start.clone(),
        };
        let mut sim = HoldSimulation::new(
            &hand.model,
            &shapes,
            &object,
            &executed,
            &target,
            &PhysicsSettings::default(),
        )
        .expect("valid scene");
        let before: Vec<Pose> = (0..hand.model.links().len())
            .map(|l| sim.link_pose(l).expect("a link"))
            .collect();
        let squeeze = sim.squeeze();
        assert!(squeeze.links_touching.is_empty());
        let want = hand
            .model
            .fk_in_world(&base, &target, prefgrasp_kinematics::LimitMode::Clamp)
            .expect("fk");
        let from = hand
            .model
            .fk_in_world(&base, &start, prefgrasp_kinematics::LimitMode::Clamp)
            .expect("fk");
        let mut moved = 0.0f64;
        for (l, start_pose) in before.iter().enumerate() {
            let got = sim.link_pose(l).expect("a link");
            assert!(
                (start_pose.translation - from.poses[l].translation).length() < 1e-9,
                "link {l} starts off its executed pose"
            );
            let err = (got.translation - want.poses[l].translation).length();
            assert!(
                err < 1e-3,
                "{}: link {l} is {err} m from its target pose",
                hand.model.name()
            );
            // the rotation as well: a distal joint turns its link about the
            // link's own origin
            let turn = got.rotation.inverse() * want.poses[l].rotation;
            let angle = 2.0 * turn.xyz().length().atan2(turn.w.abs());
            assert!(
                angle < 0.01,
                "{}: link {l} is turned {angle} rad from its target pose",
                hand.model.name()
            );
            moved = moved.max((got.translation - start_pose.translation).length());
        }
        assert!(
            moved > 0.01,
            "{}: the fingers did not move ({moved} m)",
            hand.model.name()
        );
    }
}

#[test]
fn bad_settings_and_inputs_are_rejected() {
    let scene = paddles();
    let executed = HandConfiguration {
        base: Pose::IDENTITY,
        joints: vec![0.02, 0.02],
    };
    type Breaker = fn(&mut PhysicsSettings);
    let cases: [(Breaker, &str); 6] = [
        (|s| s.dt = 0.0, "physics.dt"),
        (|s| s.test_time = f64::NAN, "physics.test_time"),
        (|s| s.stall_torque = -1.0, "physics.stall_torque"),
        (|s| s.friction = f64::INFINITY, "physics.friction"),
        (|s| s.max_rotation = 0.0, "physics.max_rotation"),
        (|s| s.solver_iterations = 0, "physics.solver_iterations"),
    ];
    for (break_it, field) in cases {
        let mut s = PhysicsSettings::default();
        break_it(&mut s);
        match physics_hold(
            &scene.model,
            &scene.shapes,
            &scene.object,
            &executed,
            &[0.03, 0.03],
            &s,
        ) {
            Err(GraspError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let s = PhysicsSettings::default();
    // a squeeze target of the wrong length, or not finite
    assert!(
        physics_hold(
            &scene.model,
            &scene.shapes,
            &scene.object,
            &executed,
            &[0.03],
            &s
        )
        .is_err()
    );
    assert!(
        physics_hold(
            &scene.model,
            &scene.shapes,
            &scene.object,
            &executed,
            &[f64::NAN, 0.0],
            &s
        )
        .is_err()
    );
    let bad = HandConfiguration {
        base: Pose::IDENTITY,
        joints: vec![0.02],
    };
    assert!(
        physics_hold(
            &scene.model,
            &scene.shapes,
            &scene.object,
            &bad,
            &[0.03, 0.03],
            &s
        )
        .is_err()
    );
}
