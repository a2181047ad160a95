//! The cup as a mesh against the parametric cup (issue 19): contacts and
//! renders agree (settled grasps: `prefgrasp-grasp`'s `tests/mesh_objects.rs`) within the tessellation's error
//! ([`CupSolid::tessellation_error`]) and the parametric cup's own prism
//! error ([`CupGeometry::wall_error`]).

use prefgrasp_geometry::*;
use prefgrasp_kinematics::{Pose, Vector};
use proptest::prelude::*;

const SEGMENTS: usize = 128;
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
