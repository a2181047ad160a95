//! The hold test's joint rows: each joint's lever on a contact is the
//! contact point's velocity per unit of the joint (checked against finite
//! differences of FK), the loads they bound give the hand-worked scales, and
//! with the simulated motors' limits the analytic verdict drops the grasp
//! the simulation drops.

use prefgrasp_geometry::MeshGeometry;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::model::{HandModel, LimitMode};
use prefgrasp_kinematics::{HandConfiguration, Pose, Rotation, Vector};

mod common;
use common::{Scene, box_mesh, paddles};

/// A finger of two revolute joints about y (a knuckle at the root, a
/// middle joint 5 cm out along x), a prismatic slide along z under the
/// root link's child, and a fixed tip.
const FINGER: &str = r#"<robot name="finger">
  <link name="palm"/>
  <link name="slider"/>
  <link name="proximal"/>
  <link name="distal"/>
  <link name="tip"/>
  <joint name="slide" type="prismatic">
    <parent link="palm"/><child link="slider"/>
    <origin xyz="0 0 0.01"/><axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="0.05" effort="10" velocity="1"/>
  </joint>
  <joint name="knuckle" type="revolute">
    <parent link="slider"/><child link="proximal"/>
    <origin xyz="0.01 0 0" rpy="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="middle" type="revolute">
    <parent link="proximal"/><child link="distal"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="tip_fixed" type="fixed">
    <parent link="distal"/><child link="tip"/>
    <origin xyz="0.03 0 0"/>
  </joint>
</robot>"#;

fn contact_on(link: usize, point: Vector, normal: Vector) -> ContactPoint {
    ContactPoint {
        point,
        normal,
        patch: None,
        link: Some(link),
    }
}

#[test]
fn a_lever_is_the_contact_points_velocity_per_unit_of_its_joint() {
    let model = HandModel::from_urdf_str(FINGER).expect("finger");
    let base = Pose::from_parts(
        Vector::new(0.1, -0.2, 0.3),
        Rotation::from_axis_angle(Vector::new(1.0, 2.0, -0.5).normalize(), 0.7),
    );
    let q = [0.02, 0.4, 0.9];
    let poses = model.fk_in_world(&base, &q, LimitMode::Strict).expect("fk");
    let tip = model.link_index("tip").expect("tip");
    let distal = model.link_index("distal").expect("distal");
    let palm = model.link_index("palm").expect("palm");
    // points fixed on the links (link frame), placed by FK
    let on_tip = poses.poses[tip].transform_point(Vector::new(0.004, 0.003, -0.006));
    let on_distal = poses.poses[distal].transform_point(Vector::new(0.01, -0.002, 0.005));
    let on_palm = poses.poses[palm].transform_point(Vector::new(0.0, 0.01, 0.0));
    let contacts = [
        contact_on(tip, on_tip, Vector::X),
        contact_on(distal, on_distal, Vector::X),
        contact_on(palm, on_palm, Vector::X),
        ContactPoint {
            link: None,
            ..contact_on(palm, on_tip, Vector::X)
        },
    ];
    let config = HandConfiguration {
        base,
        joints: q.to_vec(),
    };
    let levers = joint_levers(&model, &config, &contacts).expect("levers");
    // three moving joints, each loading the two finger contacts; the palm
    // contact and the contact without a link load none
    assert_eq!(levers.len(), 3);
    let slide = model.joint_index("slide").expect("slide");
    for l in &levers {
        assert_eq!(l.prismatic, l.joint == slide);
        let used: Vec<usize> = l.levers.iter().map(|(i, _)| *i).collect();
        assert_eq!(used, vec![0, 1], "joint {}", l.joint);
        let k = model.dof_of_joint(l.joint).expect("a dof");
        let h = 1e-6;
        let mut qp = q;
        qp[k] += h;
        let mut qm = q;
        qm[k] -= h;
        let moved = |qq: &[f64]| model.fk_in_world(&base, qq, LimitMode::Strict).expect("fk");
        let (pp, pm) = (moved(&qp), moved(&qm));
        for &(i, lever) in &l.levers {
            let link = contacts[i].link.expect("a link");
            let local = poses.poses[link].inverse_transform_point(contacts[i].point);
            let fd = (pp.poses[link].transform_point(local)
                - pm.poses[link].transform_point(local))
                / (2.0 * h);
            assert!(
                (fd - lever).length() < 1e-7,
                "joint {} contact {i}: lever {lever:?}, finite difference {fd:?}",
                l.joint
            );
        }
    }
    // a bad link index or poses of another hand are named errors
    let bad = [contact_on(99, on_tip, Vector::X)];
    assert!(matches!(
        joint_levers(&model, &config, &bad),
        Err(GraspError::InvalidSetting {
            field: "contacts.link",
            ..
        })
    ));
    let short = HandConfiguration {
        base,
        joints: vec![0.0; 2],
    };
    assert!(joint_levers(&model, &short, &contacts).is_err());
    // no joint rests on a limit here; the knuckle within 0.02 rad of its
    // lower one, the slide at its upper one do
    assert!(levers.iter().all(|l| l.stop == JointStop::Free));
    let knuckle = model.joint_index("knuckle").expect("knuckle");
    let at = HandConfiguration {
        base,
        joints: vec![0.05, -2.0 + 0.5 * AT_LIMIT_ANGLE, 0.9],
    };
    let stops: Vec<(usize, JointStop)> = joint_levers(&model, &at, &contacts)
        .expect("levers")
        .iter()
        .map(|l| (l.joint, l.stop))
        .collect();
    let middle = model.joint_index("middle").expect("middle");
    let mut want = vec![
        (slide, JointStop::Upper),
        (knuckle, JointStop::Lower),
        (middle, JointStop::Free),
    ];
    want.sort();
    assert_eq!(stops, want);
}

/// A 0.1 kg box between two contacts at `x = ±0.02`.
fn pinched_box() -> (MeshGeometry, ObjectMass, [ContactPoint; 2]) {
    let mesh = MeshGeometry::new(box_mesh(Vector::new(0.02, 0.02, 0.03), Vector::ZERO))
        .expect("closed box");
    let mass = ObjectMass::new(
        0.1,
        Vector::ZERO,
        [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]],
    )
    .expect("mass");
    let c = [
        contact_on(1, Vector::new(-0.02, 0.0, 0.0), Vector::NEG_X),
        contact_on(2, Vector::new(0.02, 0.0, 0.0), Vector::X),
    ];
    (mesh, mass, c)
}

#[test]
fn bounded_joint_loads_give_the_hand_worked_lift() {
    let (mesh, mass, c) = pinched_box();
    let w = 0.1 * GRAVITY;
    // two prismatic paddles pushing along ±x: the load of each is its
    // normal force, so lifting needs 2 μ f_n >= m g
    let paddles = [
        JointLever {
            joint: 0,
            prismatic: true,
            stop: JointStop::Free,
            levers: vec![(0, Vector::X)],
        },
        JointLever {
            joint: 1,
            prismatic: true,
            stop: JointStop::Free,
            levers: vec![(1, Vector::NEG_X)],
        },
    ];
    let free = ResistanceSettings::default();
    let r = hand_wrench_resistance(&mesh, &c, &paddles, &mass, &free).expect("valid");
    // no joint limit: the 10 N contact budgets
    assert!((r.lift_scale() - 2.0 * 0.5 * 10.0 / w).abs() < 1e-4 * r.lift_scale());
    let plain = object_wrench_resistance(&mesh, &c, &mass, &free).expect("valid");
    assert!((plain.lift_scale() - r.lift_scale()).abs() < 1e-6 * r.lift_scale());
    for f in [0.3, 2.0] {
        let s = ResistanceSettings {
            max_joint_force: Some(f),
            ..free
        };
        let r = hand_wrench_resistance(&mesh, &c, &paddles, &mass, &s).expect("valid");
        let want = 2.0 * 0.5 * f / w;
        assert!(
            (r.lift_scale() - want).abs() < 1e-4 * want,
            "stall {f} N: lift scale {} against {want}",
            r.lift_scale()
        );
        assert_eq!(r.lifts(), want >= 1.0);
        // the returned forces keep the load within the limit
        let d = &r.directions[LIFT_DIRECTION];
        for (k, p) in paddles.iter().enumerate() {
            let load = p.levers[0].1.dot(d.forces[k]);
            assert!(load.abs() <= f * (1.0 + 1e-6), "load {load} over {f}");
        }
        assert!(d.violation < 1e-6);
        // paddles resting on their lower (open) stops: the stops hold the
        // squeeze, up to the contacts' 10 N; one paddle on its stop is not
        // enough (the other's normal force balances it), and on the upper
        // stop the motor holds the same load as before
        for (stops, want) in [
            ([JointStop::Lower, JointStop::Lower], 2.0 * 0.5 * 10.0 / w),
            ([JointStop::Lower, JointStop::Free], 2.0 * 0.5 * f / w),
            ([JointStop::Upper, JointStop::Upper], 2.0 * 0.5 * f / w),
        ] {
            let mut rested = paddles.clone();
            for (p, stop) in rested.iter_mut().zip(stops) {
                p.stop = stop;
            }
            let r = hand_wrench_resistance(&mesh, &c, &rested, &mass, &s).expect("valid");
            assert!(
                (r.lift_scale() - want).abs() < 1e-4 * want,
                "{stops:?}: lift scale {} against {want}",
                r.lift_scale()
            );
            assert!(r.directions[LIFT_DIRECTION].violation < 1e-6);
        }
        // a torque limit bounds only revolute joints
        let s = ResistanceSettings {
            max_joint_torque: Some(1e-3),
            ..free
        };
        let r = hand_wrench_resistance(&mesh, &c, &paddles, &mass, &s).expect("valid");
        assert!((r.lift_scale() - plain.lift_scale()).abs() < 1e-4 * plain.lift_scale());
    }
    // two revolute fingers about y through (∓0.02, 0, 0.1): the contact's
    // normal force acts 0.1 m below the axis, so f_n <= τ / 0.1 (its
    // friction along z passes through the axis line's plane and loads
    // nothing)
    let fingers: Vec<JointLever> = c
        .iter()
        .enumerate()
        .map(|(i, ct)| {
            let o = Vector::new(ct.point.x, 0.0, 0.1);
            JointLever {
                joint: i,
                prismatic: false,
                stop: JointStop::Free,
                levers: vec![(i, Vector::Y.cross(ct.point - o))],
            }
        })
        .collect();
    let tau = 0.05;
    let s = ResistanceSettings {
        max_joint_torque: Some(tau),
        ..free
    };
    let r = hand_wrench_resistance(&mesh, &c, &fingers, &mass, &s).expect("valid");
    let want = 2.0 * 0.5 * (tau / 0.1) / w;
    assert!(
        (r.lift_scale() - want).abs() < 1e-4 * want,
        "lift scale {} against {want}",
        r.lift_scale()
    );
    // bad levers and limits are named errors
    let stray = [JointLever {
        joint: 0,
        prismatic: true,
        stop: JointStop::Free,
        levers: vec![(5, Vector::X)],
    }];
    assert!(matches!(
        hand_wrench_resistance(&mesh, &c, &stray, &mass, &free),
        Err(GraspError::InvalidSetting {
            field: "levers",
            ..
        })
    ));
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        let s = ResistanceSettings {
            max_joint_torque: Some(bad),
            ..free
        };
        assert!(matches!(
            s.validate(),
            Err(GraspError::InvalidSetting {
                field: "resistance.max_joint_torque",
                ..
            })
        ));
    }
}

#[test]
fn with_the_motors_limits_the_analytic_verdict_drops_what_the_simulation_drops() {
    let Scene {
        model,
        shapes,
        mesh,
        object,
    } = paddles();
    let mass = *object.mass();
    let executed = HandConfiguration {
        base: Pose::IDENTITY,
        joints: vec![0.02, 0.02],
    };
    let (left, right) = (
        model.link_index("left").expect("left"),
        model.link_index("right").expect("right"),
    );
    // the paddles' inner faces on the box's faces x = ±0.025
    let c = [
        contact_on(left, Vector::new(-0.025, 0.0, 0.0), Vector::NEG_X),
        contact_on(right, Vector::new(0.025, 0.0, 0.0), Vector::X),
    ];
    let levers = joint_levers(&model, &executed, &c).expect("levers");
    assert_eq!(levers.len(), 2);
    // the box weighs 0.06 kg x 9.81: a paddle must squeeze with at least
    // m g / (2 μ) ≈ 0.59 N to lift it
    let need = mass.weight() / (2.0 * 0.5);
    for (stall, holds) in [(10.0, true), (0.3 * need, false)] {
        let physics = PhysicsSettings {
            stall_force: stall,
            ..PhysicsSettings::default()
        };
        let simulated = physics_hold(&model, &shapes, &object, &executed, &[0.03, 0.03], &physics)
            .expect("valid scene");
        let limited = ResistanceSettings::default().with_motors(&physics);
        assert!(limited.limits_joints());
        let analytic = hand_wrench_resistance(&mesh, &c, &levers, &mass, &limited).expect("valid");
        let unlimited =
            hand_wrench_resistance(&mesh, &c, &levers, &mass, &ResistanceSettings::default())
                .expect("valid");
        assert_eq!(simulated.lift(), holds, "stall {stall} N: simulation");
        assert_eq!(
            analytic.lifts(),
            holds,
            "stall {stall} N: analytic, limited"
        );
        // without the joint rows the analytic verdict holds either way
        assert!(unlimited.lifts());
    }
}
