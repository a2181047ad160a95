//! The cup as a mesh against the parametric cup (issue 19): contacts,
//! settled grasps and renders agree within the tessellation's error
//! ([`CupSolid::tessellation_error`]) and the parametric cup's own prism
//! error ([`CupGeometry::wall_error`]).

use prefgrasp_geometry::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Pose, Vector};
use proptest::prelude::*;

const SEGMENTS: usize = 128;
const TOL: f64 = 1e-4;
/// parry3d's GJK gap on the same pair: up to 13 um measured on a convex
/// polyhedron, the cup's wall prisms (`tests/object.rs`).
const GJK: f64 = 2e-5;

fn cup() -> CupGeometry {
    CupGeometry::new(&Cup::default()).expect("the default cup")
}

/// Built once (50k triangles, about half a second).
fn cup_mesh() -> &'static GraspObject {
    static MESH: std::sync::OnceLock<GraspObject> = std::sync::OnceLock::new();
    MESH.get_or_init(|| {
        let mesh = cup().solid.to_mesh(SEGMENTS).expect("tessellates");
        GraspObject::mesh(mesh).expect("closed")
    })
}

/// How far the two objects' contact distances may differ: the mesh lies
/// within the tessellation error inside the true surface, the cup's
/// prisms within the wall error outside it.
fn slack() -> f64 {
    let c = cup();
    c.solid.tessellation_error(SEGMENTS) + c.wall_error + GJK
}

fn one_shape(s: PlacedShape) -> PosedHand {
    PosedHand {
        shapes: vec![s],
        palm: Pose::IDENTITY,
        fingertips: vec![],
    }
}

#[test]
fn the_tessellation_is_fine_enough_to_compare() {
    let c = cup();
    let err = c.solid.tessellation_error(SEGMENTS);
    assert!(err < 2e-5, "{err}");
    assert!(slack() < 1.2e-4);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 150,
        max_global_rejects: 4096,
        ..ProptestConfig::default()
    })]

    /// Shapes around the cup, 0.2-8 mm from it by the parametric cup: the
    /// mesh's gap agrees within the two objects' errors.
    #[test]
    fn gaps_agree(
        kind in 0u8..3,
        a in 0.004f64..0.012,
        b in 0.004f64..0.02,
        az in -3.2f64..3.2,
        z in -0.03f64..0.14,
        reach in 0.0f64..0.04,
        axis in prop::array::uniform3(-1.0f64..1.0),
        roll in -3.2f64..3.2,
    ) {
        let axis = Vector::from(axis);
        prop_assume!(axis.length() > 0.1);
        let prim = match kind {
            0 => Primitive::Sphere { radius: a },
            1 => Primitive::Capsule { radius: a, half_length: b },
            _ => Primitive::Box { half_extents: Vector::new(a, b, 0.5 * (a + b)) },
        };
        let rot = parry3d_f64::math::Rotation::from_scaled_axis(axis.normalize() * roll);
        let centre = Vector::new(az.cos(), az.sin(), 0.0) * (0.05 + reach) + Vector::Z * z;
        let s = PlacedShape::new(Pose::from_parts(centre, rot), prim, None);
        let c = hand_cup_contacts(&cup(), &one_shape(s), 0.01).unwrap();
        prop_assume!(c.min_distance > 2e-4 && c.min_distance < 8e-3);
        let m = hand_cup_contacts(cup_mesh(), &one_shape(s), 0.01).unwrap();
        prop_assert!(
            (m.min_distance - c.min_distance).abs() <= slack(),
            "mesh {} cup {}", m.min_distance, c.min_distance
        );
        prop_assert_eq!(m.max_penetration, 0.0);
    }
}

fn plan(hand: &Hand, dir: Vector, centre: Vector, closure: f64) -> HandConfiguration {
    let a = GraspAttributes::new(dir, centre, [closure; 3]).expect("valid attributes");
    hand.configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
        .expect("reachable")
}

#[test]
fn grasps_settled_on_the_mesh_are_settled_on_the_cup() {
    let (c, m) = (cup(), cup_mesh());
    let bound = TOL + slack();
    let (mut grasps, mut same_fingers) = (0, 0);
    let mut worst_retreat: f64 = 0.0;
    for hand in [
        builtin::three_finger().unwrap(),
        builtin::two_finger().unwrap(),
    ] {
        let sh = HandShapes::new(&hand, &ShapeSettings::default()).unwrap();
        for (az, z, closure) in [
            (-1.2, 0.05, 0.75),
            (2.0, 0.04, 0.6),
            (3.1, 0.06, 0.9),
            (-2.4, 0.05, 0.5),
            (0.9, 0.07, 0.8),
            (-0.6, 0.03, 0.7),
        ] {
            let dir = Vector::new(-f64::cos(az), -f64::sin(az), 0.0);
            let centre = Vector::new(f64::cos(az), f64::sin(az), 0.0) * 0.05 + Vector::Z * z;
            let planned = plan(&hand, dir, centre, closure);
            let on_cup = settle(&hand, &sh, &c, &planned, &SettleSettings::default()).unwrap();
            let on_mesh = settle(&hand, &sh, m, &planned, &SettleSettings::default()).unwrap();
            // the mesh's grasp, judged by the parametric cup
            let posed =
                PosedHand::from_configuration(&hand, &sh, &on_mesh.configuration, LimitMode::Clamp)
                    .unwrap();
            let judged = hand_cup_contacts(&c, &posed, 0.01).unwrap();
            assert!(
                judged.max_penetration <= bound,
                "az {az}: {} mm into the cup",
                judged.max_penetration * 1e3
            );
            for r in &on_mesh.report.fingers {
                if let Some(k) = r.contact {
                    let gap = judged
                        .contacts
                        .iter()
                        .filter(|x| x.link == Some(k.link))
                        .map(|x| x.distance)
                        .fold(f64::INFINITY, f64::min);
                    assert!(gap.abs() <= bound, "az {az}: link {} at {gap}", k.link);
                }
            }
            grasps += 1;
            let touching = |s: &SettledGrasp| -> Vec<bool> {
                s.report
                    .fingers
                    .iter()
                    .map(|f| f.contact.is_some())
                    .collect()
            };
            if touching(&on_cup) == touching(&on_mesh) {
                same_fingers += 1;
            }
            worst_retreat =
                worst_retreat.max((on_cup.report.palm_retreat - on_mesh.report.palm_retreat).abs());
        }
    }
    // the same fingers touch in (almost) every grasp, and the palm stops
    // within the tolerance and the objects' errors of where it stops on
    // the cup (the scan resolves the retreat to a quarter of the tolerance)
    println!(
        "{grasps} grasps: the same fingers touch in {same_fingers}; retreats differ by at most {:.1} um",
        worst_retreat * 1e6
    );
    assert!(same_fingers + 1 >= grasps, "{same_fingers} of {grasps}");
    assert!(
        worst_retreat <= TOL + slack(),
        "retreats differ by {worst_retreat}"
    );
}

#[test]
fn renders_agree() {
    let (c, m) = (cup(), cup_mesh());
    // 160 x 120 pixels over 30 degrees: the cup fills a good part of it
    let settings = RenderSettings::with_fov(160, 120, 30f64.to_radians()).unwrap();
    let renderer = Renderer::new(settings).unwrap();
    for eye in [
        Vector::new(0.35, -0.35, 0.3),
        Vector::new(0.02, 0.01, 0.5),
        Vector::new(-0.4, 0.1, 0.05),
    ] {
        let camera = Camera::look_at(eye, Vector::new(0.0, 0.0, 0.05), Vector::Z).unwrap();
        let mut a = Scene::new();
        a.add_object(&c);
        let mut b = Scene::new();
        b.add_object(m);
        let (ia, ib) = (
            renderer.render(&a, &camera).unwrap(),
            renderer.render(&b, &camera).unwrap(),
        );
        let n = ia.labels.len();
        let differ = ia
            .labels
            .iter()
            .zip(&ib.labels)
            .filter(|(x, y)| x != y)
            .count();
        // only silhouette pixels may change label
        assert!(
            differ * 100 <= n,
            "{differ} of {n} pixels change label from {eye}"
        );
        let mut diffs: Vec<f64> = ia
            .depth
            .iter()
            .zip(&ib.depth)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| (x - y).abs())
            .collect();
        assert!(
            diffs.len() > n / 20,
            "the cup fills {} of {n} pixels",
            diffs.len()
        );
        diffs.sort_by(f64::total_cmp);
        let median = diffs[diffs.len() / 2];
        let p95 = diffs[diffs.len() * 95 / 100];
        let err = c.solid.tessellation_error(SEGMENTS);
        println!(
            "from {eye}: {differ} of {n} labels differ; depth median {:.2} um, 95th {:.2} um (err {:.2} um)",
            median * 1e6,
            p95 * 1e6,
            err * 1e6
        );
        // depth differences of a surface `err` away grow as 1/cos of the
        // incidence: tiny at the median, a few err at grazing pixels
        assert!(median <= 2.0 * err, "median {median} from {eye}");
        assert!(p95 <= 20.0 * err, "95th percentile {p95} from {eye}");
    }
}
