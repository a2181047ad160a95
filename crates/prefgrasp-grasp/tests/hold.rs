//! The analytic wrench resistance against hand-worked cases, and the
//! object's mass properties against independent integrals (issue 30).

use prefgrasp_geometry::{Cup, CupGeometry, HandShapes, MeshGeometry, ShapeSettings};
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{HandConfiguration, Pose, Rotation, Vector};

mod common;
use common::box_mesh;

/// A 0.3 kg object centred at the origin with a unit-ish inertia.
fn point_mass(centre: Vector) -> ObjectMass {
    ObjectMass::new(
        0.3,
        centre,
        [[1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 1e-3]],
    )
    .expect("valid mass")
}

fn settings(mu: f64, fmax: f64) -> ResistanceSettings {
    ResistanceSettings {
        friction: mu,
        max_normal_force: fmax,
        ..ResistanceSettings::default()
    }
}

fn contact(point: Vector, normal: Vector) -> ContactPoint {
    ContactPoint {
        point,
        normal,
        patch: None,
        link: None,
    }
}

/// The two faces `x = ±a` of a box squeezed between two fingers.
fn pinch(a: f64) -> Vec<ContactPoint> {
    vec![
        contact(Vector::new(a, 0.0, 0.0), Vector::X),
        contact(Vector::new(-a, 0.0, 0.0), Vector::NEG_X),
    ]
}

fn resistance(c: &[ContactPoint], m: &ObjectMass, s: &ResistanceSettings) -> WrenchResistance {
    wrench_resistance(c, m, 0.05, s).expect("valid input")
}

/// Checks the returned forces against the problem's constraints, computed
/// here independently of the solver module.
fn assert_feasible(
    c: &[ContactPoint],
    m: &ObjectMass,
    s: &ResistanceSettings,
    r: &WrenchResistance,
) {
    for d in &r.directions {
        if d.status != ResistanceStatus::Solved {
            continue;
        }
        assert_eq!(d.forces.len(), c.len());
        let mut force = d.scale * m.weight() * d.direction;
        let mut torque = Vector::ZERO;
        for (ct, f) in c.iter().zip(&d.forces) {
            force += *f;
            torque += (ct.point - m.centre_of_mass).cross(*f);
            let inward = -ct.normal;
            let fn_ = f.dot(inward);
            let ft = (*f - fn_ * inward).length();
            assert!(fn_ >= -1e-6, "normal force {fn_} pulls");
            assert!(
                fn_ <= s.max_normal_force + 1e-6,
                "normal force {fn_} over the bound"
            );
            assert!(
                ft <= s.friction * fn_ + 1e-6,
                "outside the cone: {ft} > μ {fn_}"
            );
        }
        assert!(
            force.length() < 1e-6,
            "force residual {force:?} along {:?}",
            d.direction
        );
        assert!(torque.length() < 1e-7, "torque residual {torque:?}");
        assert!(d.violation < 1e-6, "reported violation {}", d.violation);
    }
}

fn scale(r: &WrenchResistance, d: Vector) -> f64 {
    r.directions
        .iter()
        .find(|x| x.direction == d)
        .expect("a direction")
        .scale
}

#[test]
fn two_opposing_contacts_resist_the_tangential_weight_by_friction() {
    let m = point_mass(Vector::ZERO);
    let s = settings(0.3, 10.0);
    let c = pinch(0.03);
    let r = resistance(&c, &m, &s);
    assert_feasible(&c, &m, &s, &r);
    let w = m.weight();
    // tangential: both frictions at their largest, 2 μ f_max
    for d in [Vector::Y, Vector::NEG_Y, Vector::Z, Vector::NEG_Z] {
        let expect = 2.0 * 0.3 * 10.0 / w;
        assert!(
            (scale(&r, d) - expect).abs() < 1e-5 * expect,
            "{d:?}: {}",
            scale(&r, d)
        );
    }
    // along the pinch axis: one finger pushes at f_max, the other not at all
    for d in [Vector::X, Vector::NEG_X] {
        let expect = 10.0 / w;
        assert!(
            (scale(&r, d) - expect).abs() < 1e-5 * expect,
            "{d:?}: {}",
            scale(&r, d)
        );
    }
    assert!(r.holds);
    assert!((r.min_scale - 6.0 / w).abs() < 1e-5);
    assert!(r.lifts());
    assert!((r.lift_scale() - 6.0 / w).abs() < 1e-5);
}

#[test]
fn the_scale_is_linear_in_the_force_bound_and_needs_friction() {
    let m = point_mass(Vector::ZERO);
    let c = pinch(0.03);
    let a = resistance(&c, &m, &settings(0.5, 4.0));
    let b = resistance(&c, &m, &settings(0.5, 8.0));
    for (x, y) in a.directions.iter().zip(&b.directions) {
        assert!((2.0 * x.scale - y.scale).abs() < 1e-5 * y.scale.max(1.0));
    }
    // without friction nothing resists a tangential pull
    let s0 = settings(0.0, 10.0);
    let r0 = resistance(&c, &m, &s0);
    assert_feasible(&c, &m, &s0, &r0);
    assert!(scale(&r0, Vector::Z) < 1e-6);
    assert!(scale(&r0, Vector::Y) < 1e-6);
    assert!(!r0.holds);
    // and along the axis it still pushes
    assert!((scale(&r0, Vector::X) - 10.0 / m.weight()).abs() < 1e-4);
}

#[test]
fn one_contact_resists_only_a_pull_into_it() {
    let m = point_mass(Vector::ZERO);
    let s = settings(0.5, 10.0);
    // a finger on the +x face pushes toward -x: it resists a pull toward +x
    let c = [contact(Vector::new(0.03, 0.0, 0.0), Vector::X)];
    let r = resistance(&c, &m, &s);
    assert_feasible(&c, &m, &s, &r);
    assert!((scale(&r, Vector::X) - 10.0 / m.weight()).abs() < 1e-4);
    // a pull away from it, and sideways (friction off the centre's line
    // would turn the object), resist nothing
    for d in [
        Vector::NEG_X,
        Vector::Y,
        Vector::NEG_Y,
        Vector::Z,
        Vector::NEG_Z,
    ] {
        assert!(scale(&r, d) < 1e-6, "{d:?}: {}", scale(&r, d));
    }
    assert!(!r.holds && !r.lifts());
}

#[test]
fn contacts_under_the_object_carry_its_weight_and_nothing_else() {
    let m = point_mass(Vector::ZERO);
    let s = settings(0.5, 10.0);
    // three fingertips under a plate at z = -0.02
    let c: Vec<ContactPoint> = (0..3)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 3.0;
            contact(
                Vector::new(0.03 * a.cos(), 0.03 * a.sin(), -0.02),
                Vector::NEG_Z,
            )
        })
        .collect();
    let r = resistance(&c, &m, &s);
    assert_feasible(&c, &m, &s, &r);
    let lift = scale(&r, Vector::NEG_Z);
    assert!((lift - 30.0 / m.weight()).abs() < 1e-4, "{lift}");
    assert!(r.lifts());
    // no normal force can pull down, and without a vertical load there is
    // no normal force for friction to act with
    for d in [
        Vector::Z,
        Vector::X,
        Vector::NEG_X,
        Vector::Y,
        Vector::NEG_Y,
    ] {
        assert!(scale(&r, d) < 1e-6, "{d:?}: {}", scale(&r, d));
    }
    assert!(!r.holds);
}

#[test]
fn a_pinch_off_the_centre_of_mass_cannot_stop_the_object_turning_about_it() {
    let s = settings(0.5, 10.0);
    let c = pinch(0.03);
    // the centre 2 cm below the pinch axis: a pull along y turns the object
    // about the axis (point contacts have no torsional friction)
    let m = point_mass(Vector::new(0.0, 0.0, -0.02));
    let r = resistance(&c, &m, &s);
    assert_feasible(&c, &m, &s, &r);
    assert!(scale(&r, Vector::Y) < 1e-6, "{}", scale(&r, Vector::Y));
    // a pull along z passes through the axis' plane: friction still holds it
    let expect = 2.0 * 0.5 * 10.0 / m.weight();
    assert!((scale(&r, Vector::NEG_Z) - expect).abs() < 1e-4 * expect);
    assert!(r.lifts() && !r.holds);
}

#[test]
fn four_fingers_around_a_box_hold_it_every_way() {
    let m = point_mass(Vector::ZERO);
    let s = settings(0.5, 10.0);
    let c = [
        contact(Vector::new(0.03, 0.0, 0.01), Vector::X),
        contact(Vector::new(-0.03, 0.0, 0.01), Vector::NEG_X),
        contact(Vector::new(0.0, 0.03, -0.01), Vector::Y),
        contact(Vector::new(0.0, -0.03, -0.01), Vector::NEG_Y),
    ];
    let r = resistance(&c, &m, &s);
    assert_feasible(&c, &m, &s, &r);
    assert!(
        r.holds,
        "{:?}",
        r.directions.iter().map(|d| d.scale).collect::<Vec<_>>()
    );
    // more force never holds less
    let r2 = resistance(&c, &m, &settings(0.5, 20.0));
    assert!(r2.min_scale >= r.min_scale);
}

#[test]
fn no_contacts_and_bad_input() {
    let m = point_mass(Vector::ZERO);
    let r = wrench_resistance(&[], &m, 0.05, &ResistanceSettings::default()).expect("no contacts");
    assert_eq!(r.directions.len(), 6);
    assert!(
        r.directions
            .iter()
            .all(|d| d.status == ResistanceStatus::NoContacts && d.scale == 0.0)
    );
    assert!(!r.holds && !r.lifts());
    assert_eq!(r.min_scale, 0.0);

    let good = pinch(0.03);
    let bad_settings = [
        (settings(-0.1, 10.0), "resistance.friction"),
        (settings(f64::NAN, 10.0), "resistance.friction"),
        (settings(0.5, 0.0), "resistance.max_normal_force"),
        (settings(0.5, f64::INFINITY), "resistance.max_normal_force"),
    ];
    for (s, field) in bad_settings {
        match wrench_resistance(&good, &m, 0.05, &s) {
            Err(GraspError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let s = ResistanceSettings::default();
    assert!(matches!(
        wrench_resistance(&good, &m, 0.0, &s),
        Err(GraspError::InvalidSetting {
            field: "resistance.length",
            ..
        })
    ));
    let nan = [contact(Vector::new(f64::NAN, 0.0, 0.0), Vector::X)];
    assert!(matches!(
        wrench_resistance(&nan, &m, 0.05, &s),
        Err(GraspError::NonFinitePoint { .. })
    ));
    let long = [contact(Vector::ZERO, 2.0 * Vector::X)];
    assert!(matches!(
        wrench_resistance(&long, &m, 0.05, &s),
        Err(GraspError::NonFinitePoint { .. })
    ));
    let bad_mass = ObjectMass { mass: -1.0, ..m };
    assert!(matches!(
        wrench_resistance(&good, &bad_mass, 0.05, &s),
        Err(GraspError::InvalidSetting {
            field: "mass.mass",
            ..
        })
    ));
}

#[test]
fn overridden_masses_are_checked_and_scale() {
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let m = ObjectMass::of_cup(&cup, CERAMIC_DENSITY).expect("mass");
    let heavier = m.with_mass(2.0 * m.mass).expect("heavier");
    assert!((heavier.inertia[0][0] - 2.0 * m.inertia[0][0]).abs() < 1e-15);
    assert_eq!(heavier.centre_of_mass, m.centre_of_mass);
    assert!(m.with_mass(0.0).is_err());
    let moved = m
        .with_centre_of_mass(Vector::new(0.0, 0.0, 0.02))
        .expect("moved");
    assert_eq!(moved.centre_of_mass.z, 0.02);
    assert!(m.with_centre_of_mass(Vector::splat(f64::NAN)).is_err());
    assert!(matches!(
        ObjectMass::new(
            0.3,
            Vector::ZERO,
            [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]
        ),
        Err(GraspError::InvalidSetting {
            field: "mass.inertia",
            ..
        })
    ));
    assert!(matches!(
        ObjectMass::new(
            0.3,
            Vector::ZERO,
            [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        ),
        Err(GraspError::InvalidSetting {
            field: "mass.inertia",
            ..
        })
    ));
    assert!(matches!(
        ObjectMass::of_cup(&cup, 0.0),
        Err(GraspError::InvalidSetting {
            field: "mass.density",
            ..
        })
    ));
    // twice the density, twice everything but the centre
    let m2 = ObjectMass::of_cup(&cup, 2.0 * CERAMIC_DENSITY).expect("mass");
    assert!((m2.mass - 2.0 * m.mass).abs() < 1e-12);
    assert!((m2.centre_of_mass - m.centre_of_mass).length() < 1e-12);
}

#[test]
fn the_cup_mass_matches_a_voxel_count_of_its_exact_solid() {
    // an independent integral: 0.5 mm voxels of the exact signed distance
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let m = ObjectMass::of_cup(&cup, CERAMIC_DENSITY).expect("mass");
    let h = 5e-4;
    let (lo, hi) = (
        Vector::new(-0.045, -0.045, -0.001),
        Vector::new(0.075, 0.045, 0.101),
    );
    let n = ((hi - lo) / h).ceil();
    let (mut vol, mut first, mut izz) = (0.0, Vector::ZERO, 0.0);
    for i in 0..n.x as usize {
        for j in 0..n.y as usize {
            for k in 0..n.z as usize {
                let p = lo + h * Vector::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                if cup.solid.sdf(p) < 0.0 {
                    vol += h * h * h;
                    first += h * h * h * p;
                    izz += h * h * h * (p.x * p.x + p.y * p.y);
                }
            }
        }
    }
    let mass = CERAMIC_DENSITY * vol;
    let com = first / vol;
    assert!(
        (m.mass - mass).abs() < 5e-3 * mass,
        "{} vs voxels {mass}",
        m.mass
    );
    assert!(
        (m.centre_of_mass - com).length() < 3e-4,
        "{:?} vs {com:?}",
        m.centre_of_mass
    );
    // Izz about the centre: the voxels' about the axis, shifted
    let izz_c = CERAMIC_DENSITY * izz - mass * (com.x * com.x + com.y * com.y);
    assert!(
        (m.inertia[2][2] - izz_c).abs() < 1e-2 * izz_c,
        "{} vs {izz_c}",
        m.inertia[2][2]
    );
}

#[test]
fn a_box_mesh_has_the_textbook_mass_properties() {
    let h = Vector::new(0.025, 0.02, 0.03);
    let c = Vector::new(0.01, -0.02, 0.03);
    let mesh = MeshGeometry::new(box_mesh(h, c)).expect("closed");
    let m = ObjectMass::of_object(&mesh, 1000.0).expect("mass");
    let mass = 1000.0 * 8.0 * h.x * h.y * h.z;
    assert!((m.mass - mass).abs() < 1e-9 * mass);
    assert!((m.centre_of_mass - c).length() < 1e-12);
    let (a, b, d) = (2.0 * h.x, 2.0 * h.y, 2.0 * h.z);
    let expect = [
        mass * (b * b + d * d) / 12.0,
        mass * (a * a + d * d) / 12.0,
        mass * (a * a + b * b) / 12.0,
    ];
    for (i, e) in expect.iter().enumerate() {
        assert!(
            (m.inertia[i][i] - e).abs() < 1e-9 * e,
            "{i}: {} vs {e}",
            m.inertia[i][i]
        );
    }
    assert!(m.inertia[0][1].abs() < 1e-12);
}

#[test]
fn settled_grasps_of_the_built_in_hands_give_feasible_forces() {
    // the analytic resistance on real contacts: whatever it finds must
    // satisfy its constraints, and force closure (ε > 0, pyramids
    // inscribed in the cones) implies a positive scale in every direction
    let cup = CupGeometry::new(&Cup::default()).expect("cup");
    let m = ObjectMass::of_cup(&cup, CERAMIC_DENSITY).expect("mass");
    let s = ResistanceSettings::default();
    let mut tested = 0;
    for hand in [
        builtin::three_finger().expect("hand"),
        builtin::two_finger().expect("hand"),
    ] {
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        for (k, z) in [0.03, 0.05, 0.07].into_iter().enumerate() {
            // a side grasp of the body, palm facing -x at x = 0.1
            let base = Pose::from_parts(
                Vector::new(0.1 + 0.01 * k as f64, 0.0, z),
                Rotation::from_rotation_y(-std::f64::consts::FRAC_PI_2),
            );
            let mut joints = hand.rest_configuration();
            for (j, l) in joints.iter_mut().zip(hand.model.dof_limits()) {
                *j = l.clamp(0.5 * (l.lower + l.upper));
            }
            let plan = HandConfiguration { base, joints };
            let Ok(settled) = settle(&hand, &shapes, &cup, &plan, &SettleSettings::default())
            else {
                continue;
            };
            let c = &settled.report.contacts;
            tested += usize::from(!c.is_empty());
            let r = object_wrench_resistance(&cup, c, &m, &s).expect("valid");
            assert_feasible(c, &m, &s, &r);
            let q = cup_grasp_quality(&cup, c, &QualitySettings::default()).expect("quality");
            if q.force_closure {
                assert!(
                    r.min_scale > 0.0,
                    "force closure but a direction unresisted"
                );
            }
        }
    }
    assert!(tested >= 4, "only {tested} settled grasps touched the cup");
}

/// Two square pads (corners `±h` about the pinch points `x = ±a`), each
/// one patch when `patches`, every corner its own contact otherwise.
fn pad_pinch(a: f64, h: f64, patches: bool) -> Vec<ContactPoint> {
    let mut out = Vec::new();
    for (k, (x, n)) in [(a, Vector::X), (-a, Vector::NEG_X)]
        .into_iter()
        .enumerate()
    {
        for (dy, dz) in [(h, h), (h, -h), (-h, h), (-h, -h)] {
            out.push(ContactPoint {
                point: Vector::new(x, dy, dz),
                normal: n,
                patch: patches.then_some(k as u32),
                link: None,
            });
        }
    }
    out
}

#[test]
fn the_points_of_a_patch_share_one_force_budget() {
    let m = point_mass(Vector::ZERO);
    let s = settings(0.3, 10.0);
    let w = m.weight();
    let shared = resistance(&pad_pinch(0.03, 0.01, true), &m, &s);
    let own = resistance(&pad_pinch(0.03, 0.01, false), &m, &s);
    // tangential: two pads at f_max each, whatever the points: 2 μ f_max,
    // as the two-point pinch; eight own budgets give four times that
    for d in [Vector::Y, Vector::NEG_Z] {
        let expect = 2.0 * 0.3 * 10.0 / w;
        assert!((scale(&shared, d) - expect).abs() < 1e-5 * expect, "{d:?}");
        assert!(
            (scale(&own, d) - 4.0 * expect).abs() < 1e-5 * expect,
            "{d:?}"
        );
    }
    // the forces returned keep each pad's sum within the budget
    for d in &shared.directions {
        for k in 0..2 {
            let sum: f64 = d.forces[4 * k..4 * k + 4]
                .iter()
                .map(|f| f.dot(if k == 0 { Vector::NEG_X } else { Vector::X }))
                .sum();
            assert!(sum <= 10.0 + 1e-6, "pad {k}: {sum} N");
        }
        assert!(d.violation < 1e-6);
    }
}

#[test]
fn pads_resist_a_turn_about_the_pinch_axis_that_two_points_cannot() {
    // the centre of mass 5 cm below the pinch axis: a weight along y turns
    // the object about x, which forces at two points on x cannot balance
    let m = point_mass(Vector::new(0.0, 0.0, -0.05));
    let s = settings(0.5, 40.0);
    let points = resistance(&pinch(0.03), &m, &s);
    let pads = resistance(&pad_pinch(0.03, 0.01, true), &m, &s);
    for d in [Vector::Y, Vector::NEG_Y] {
        assert!(scale(&points, d) < 1e-6, "{d:?}: {}", scale(&points, d));
        // the turn: 0.05 m x weight; the pads' friction couple resists it
        assert!(scale(&pads, d) > 1.0, "{d:?}: {}", scale(&pads, d));
    }
    assert!(!points.holds);
    assert!(pads.holds);
}
