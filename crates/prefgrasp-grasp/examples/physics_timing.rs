//! How long the physics hold test takes per grasp, and what it and the
//! analytic test say, on settled side grasps of the cup by both built-in
//! hands (issue 30). Run in release:
//!
//! ```text
//! cargo run --release -p prefgrasp-grasp --example physics_timing
//! ```
//!
//! The squeeze target is BODex's `2 q_grasp - q_pregrasp` with the rest
//! configuration as the pregrasp (clamped into the limits by the test).

use std::time::Instant;

use parry3d_f64::shape::SharedShape;
use prefgrasp_geometry::{Cup, CupGeometry, HandShapes, ShapeSettings};
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::model::HandModel;
use prefgrasp_kinematics::{HandConfiguration, Pose, Rotation, Vector};

/// The physics tests' gripper: two prismatic paddles closing along x.
const PADDLES: &str = r#"<robot name="paddles">
  <link name="palm">
    <collision><origin xyz="0 0 0.04"/><geometry><box size="0.12 0.04 0.01"/></geometry></collision>
  </link>
  <link name="left">
    <collision><geometry><box size="0.01 0.04 0.06"/></geometry></collision>
  </link>
  <link name="right">
    <collision><geometry><box size="0.01 0.04 0.06"/></geometry></collision>
  </link>
  <joint name="left_slide" type="prismatic">
    <parent link="palm"/><child link="left"/>
    <origin xyz="-0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="1"/>
  </joint>
  <joint name="right_slide" type="prismatic">
    <parent link="palm"/><child link="right"/>
    <origin xyz="0.05 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="1"/>
  </joint>
</robot>"#;

fn main() -> Result<()> {
    let cup = CupGeometry::new(&Cup::default())?;
    let mass = ObjectMass::of_cup(&cup, CERAMIC_DENSITY)?;
    println!("cup: {:.3} kg, centre {:?}", mass.mass, mass.centre_of_mass);
    let t = Instant::now();
    let object = PhysicsObject::new(&cup, mass)?;
    println!(
        "physics object: {} pieces in {:.2} ms",
        object.pieces(),
        1e3 * t.elapsed().as_secs_f64()
    );
    let settings = PhysicsSettings::default();
    let mut times = Vec::new();
    let mut full_times = Vec::new();
    for (name, hand) in [
        ("three_finger", builtin::three_finger()?),
        ("two_finger", builtin::two_finger()?),
    ] {
        let shapes = HandShapes::new(&hand, &ShapeSettings::default())?;
        for k in 0..4 {
            let z = 0.03 + 0.015 * k as f64;
            // a side grasp of the body, palm facing -x
            let base = Pose::from_parts(
                Vector::new(0.1, 0.0, z),
                Rotation::from_rotation_y(-std::f64::consts::FRAC_PI_2),
            );
            let mut joints = hand.rest_configuration();
            for (j, l) in joints.iter_mut().zip(hand.model.dof_limits()) {
                *j = l.clamp(0.5 * (l.lower + l.upper));
            }
            let plan = HandConfiguration { base, joints };
            let Ok(settled) = settle(&hand, &shapes, &cup, &plan, &SettleSettings::default())
            else {
                println!("{name} z {z:.3}: does not settle");
                continue;
            };
            let rest = hand.rest_configuration();
            let squeeze: Vec<f64> = settled
                .configuration
                .joints
                .iter()
                .zip(&rest)
                .map(|(q, r)| 2.0 * q - r)
                .collect();
            let contacts = &settled.report.contacts;
            let analytic =
                object_wrench_resistance(&cup, contacts, &mass, &ResistanceSettings::default())?;
            let t = Instant::now();
            let h = physics_hold(
                &hand.model,
                &shapes,
                &object,
                &settled.configuration,
                &squeeze,
                &settings,
            )?;
            let dt = t.elapsed().as_secs_f64();
            times.push(dt);
            let held: String = h
                .directions
                .iter()
                .map(|d| if d.held { 'H' } else { '.' })
                .collect();
            // the full length: thresholds never reached, all six directions
            // simulated for their 2 s (a grasp that holds costs this)
            let full = PhysicsSettings {
                max_displacement: 1e9,
                max_rotation: 10.0,
                ..settings
            };
            let t = Instant::now();
            let f = physics_hold(
                &hand.model,
                &shapes,
                &object,
                &settled.configuration,
                &squeeze,
                &full,
            )?;
            let dt_full = t.elapsed().as_secs_f64();
            assert!(f.directions.iter().all(|d| d.held));
            full_times.push(dt_full);
            println!(
                "{name} z {z:.3}: {} contacts, analytic min scale {:.2} (holds {}, lifts {}); \
                 physics {held} (holds {}, lift {}), links touching {:?}; {:.0} ms, full length {:.0} ms",
                contacts.len(),
                analytic.min_scale,
                analytic.holds,
                analytic.lifts(),
                h.holds,
                h.lift,
                h.squeeze.links_touching,
                1e3 * dt,
                1e3 * dt_full
            );
        }
    }
    // a grasp that holds, with contact throughout: a 0.12 kg box between
    // two prismatic paddles (the physics tests' scene)
    let paddles = HandModel::from_urdf_str(PADDLES)?;
    let paddle_shapes = HandShapes::from_model(&paddles, &[], &ShapeSettings::default())?;
    let h = Vector::new(0.025, 0.02, 0.03);
    let m = 1000.0 * 8.0 * h.x * h.y * h.z;
    let inertia = [
        [m * (h.y * h.y + h.z * h.z) / 3.0, 0.0, 0.0],
        [0.0, m * (h.x * h.x + h.z * h.z) / 3.0, 0.0],
        [0.0, 0.0, m * (h.x * h.x + h.y * h.y) / 3.0],
    ];
    let boxed = PhysicsObject::from_shape(
        SharedShape::cuboid(h.x, h.y, h.z),
        ObjectMass::new(m, Vector::ZERO, inertia)?,
    )?;
    let executed = HandConfiguration {
        base: Pose::IDENTITY,
        joints: vec![0.02, 0.02],
    };
    let mut held_times = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let v = physics_hold(
            &paddles,
            &paddle_shapes,
            &boxed,
            &executed,
            &[0.03, 0.03],
            &settings,
        )?;
        held_times.push(t.elapsed().as_secs_f64());
        assert!(v.holds, "the paddles drop the box");
    }
    report(
        "a held box between two paddles (full length, in contact)",
        held_times,
    );
    report(
        "physics test per grasp (as run, stopping at a failure)",
        times,
    );
    report(
        "physics test per grasp at full length (0.5 s squeeze + 6 x 2 s)",
        full_times,
    );
    Ok(())
}

fn report(what: &str, mut times: Vec<f64>) {
    if !times.is_empty() {
        times.sort_by(f64::total_cmp);
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        println!(
            "{what}, {} grasps: mean {:.0} ms, median {:.0} ms, max {:.0} ms",
            times.len(),
            1e3 * mean,
            1e3 * times[times.len() / 2],
            1e3 * times[times.len() - 1]
        );
    }
}
