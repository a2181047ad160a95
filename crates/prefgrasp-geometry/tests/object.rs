//! Mesh objects as grasp objects (issue 19): contacts, clearance and
//! rendering on a closed mesh (settling and quality: `prefgrasp-grasp`), against parry3d's convex-polyhedron
//! queries on the same solid (an independent reference: GJK / EPA on one
//! convex shape, not the triangle-mesh code path).

use parry3d_f64::query;
use parry3d_f64::shape::ConvexPolyhedron;
use prefgrasp_geometry::*;
use prefgrasp_kinematics::{Pose, Vector};
use proptest::prelude::*;

const SIDES: usize = 24;
const RADIUS: f64 = 0.035;
const HEIGHT: f64 = 0.12;

/// A closed regular prism standing on z = 0: `SIDES` sides, vertices on the
/// circle of `RADIUS`.
fn prism_vertices() -> Vec<Vector> {
    let mut v = Vec::new();
    for z in [0.0, HEIGHT] {
        for k in 0..SIDES {
            let a = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
            v.push(Vector::new(RADIUS * a.cos(), RADIUS * a.sin(), z));
        }
    }
    v.push(Vector::new(0.0, 0.0, 0.0));
    v.push(Vector::new(0.0, 0.0, HEIGHT));
    v
}

fn prism_mesh() -> MeshObject {
    let n = SIDES as u32;
    let (bottom, top) = (2 * n, 2 * n + 1);
    let mut t = Vec::new();
    for k in 0..n {
        let k1 = (k + 1) % n;
        t.push([k, k1, n + k1]);
        t.push([k, n + k1, n + k]);
        t.push([bottom, k1, k]);
        t.push([top, n + k, n + k1]);
    }
    MeshObject::from_triangles(prism_vertices(), t, &MeshSettings::default()).expect("prism")
}

fn object() -> GraspObject {
    GraspObject::mesh(prism_mesh()).expect("closed")
}

fn reference() -> ConvexPolyhedron {
    ConvexPolyhedron::from_convex_hull(&prism_vertices()).expect("hull")
}

/// The reference signed distance of a placed shape to the prism: the gap
/// apart, minus the EPA depth when overlapping (`-1` m when EPA gives up on
/// a deep overlap: the bisections below only need the sign there).
fn reference_distance(s: &PlacedShape) -> f64 {
    let (p, corr) = s.primitive.to_parry();
    let pose = corr.map_or(s.pose, |c| s.pose * c);
    let id = Pose::IDENTITY;
    let r = reference();
    if query::intersection_test(&id, &r, &pose, p.as_shape())
        .expect("supported")
        .intersecting
    {
        query::contact(&id, &r, &pose, p.as_shape(), 0.0)
            .expect("supported")
            .map_or(-1.0, |c| c.dist.min(0.0))
    } else {
        query::distance(&id, &r, &pose, p.as_shape())
            .expect("supported")
            .distance
    }
}

fn one_shape(s: PlacedShape) -> PosedHand {
    PosedHand {
        shapes: vec![s],
        palm: Pose::IDENTITY,
        fingertips: vec![],
    }
}

fn primitive(kind: u8, a: f64, b: f64) -> Primitive {
    match kind {
        0 => Primitive::Sphere { radius: a },
        1 => Primitive::Capsule {
            radius: a,
            half_length: b,
        },
        2 => Primitive::Box {
            half_extents: Vector::new(a, b, 0.5 * (a + b)),
        },
        _ => Primitive::Cylinder {
            radius: a,
            half_length: b,
        },
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Shapes near the prism, apart or overlapping by up to 3 mm: the mesh
    /// object's contact distance is the convex reference's.
    #[test]
    fn mesh_contacts_match_the_convex_reference(
        kind in 0u8..4,
        a in 0.004f64..0.012,
        b in 0.004f64..0.02,
        az in -3.2f64..3.2,
        z in -0.02f64..0.14,
        gap in -0.003f64..0.008,
        axis in prop::array::uniform3(-1.0f64..1.0),
        roll in -3.2f64..3.2,
    ) {
        let axis = Vector::from(axis);
        prop_assume!(axis.length() > 0.1);
        let rot = parry3d_f64::math::Rotation::from_scaled_axis(axis.normalize() * roll);
        let prim = primitive(kind, a, b);
        // place the shape along the outward radial direction, then move it
        // so that the reference gap is `gap` (bisection on the offset)
        let dir = Vector::new(az.cos(), az.sin(), 0.0);
        let base = Vector::new(0.0, 0.0, z);
        let at = |r: f64| PlacedShape::new(Pose::from_parts(base + dir * r, rot), prim, None);
        let (mut lo, mut hi) = (0.0, 0.3);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if reference_distance(&at(mid)) < gap { lo = mid } else { hi = mid }
        }
        let s = at(0.5 * (lo + hi));
        let truth = reference_distance(&s);
        prop_assume!((truth - gap).abs() < 1e-6);
        let report = hand_cup_contacts(&object(), &one_shape(s), 0.01).unwrap();
        prop_assert_eq!(report.contacts.len(), 1);
        let c = report.contacts[0];
        prop_assert_eq!(c.part, CupPart::Surface);
        prop_assert!((c.normal.length() - 1.0).abs() < 1e-9);
        if kind < 2 && truth > 1e-5 {
            // balls and capsules apart: against the exact gap, to 10 um
            // (capsules are queried by their segments, on which parry3d's
            // GJK is exact; on the rounded capsule it stopped 19 um off at
            // 2.3 mm, `a_capsule_below_an_edge_gets_the_exact_gap`)
            let half = if kind == 1 { b } else { 0.0 };
            let core = (
                s.pose.transform_point(Vector::new(0.0, 0.0, -half)),
                s.pose.transform_point(Vector::new(0.0, 0.0, half)),
            );
            let exact = exact_gap(core, a);
            prop_assert!((c.distance - exact).abs() < 1e-5, "mesh {} exact {}", c.distance, exact);
        }
        if truth > -1e-5 {
            // parry3d's GJK stops at a relative gap: its convex-polyhedron
            // answer, the reference here, was 13 um off the exact gap of a
            // capsule at 4.5 mm (4.5459 against 4.5324 mm; the mesh's was
            // 4.5325), and the two answers for a cylinder 7.28 mm away
            // differed by 25 um (0.35 %; recorded in the regressions file).
            // 20 um (a fifth of the settle tolerance) near contact, plus
            // 0.4 % of the gap
            let within = 2e-5 + 4e-3 * truth.max(0.0);
            prop_assert!((c.distance - truth).abs() < within, "mesh {} reference {}", c.distance, truth);
            prop_assert!((report.min_distance - truth).abs() < within);
            if c.distance > 0.0 {
                prop_assert!(((c.hand_point - c.cup_point).length() - c.distance).abs() < 1e-9);
            }
        } else {
            // overlapping by more than the GJK gap: an overlap, its depth
            // the deepest triangle's by parry3d's EPA (not the solid's:
            // across an edge it measured 2.0 mm for 2.6, and 2.4 mm for
            // 1.5 by the convex reference's own EPA; the exact depth of a
            // ball in a face is checked below)
            prop_assert!(c.distance < 0.0, "mesh {} reference {}", c.distance, truth);
            prop_assert!(report.penetrates());
        }
    }

    /// A ball overlapping the middle of a side face: the triangle's depth
    /// is the solid's.
    #[test]
    fn a_ball_in_a_face_gets_the_exact_depth(
        k in 0usize..SIDES,
        z in 0.03f64..0.09,
        radius in 0.002f64..0.004,
        depth in 0.0f64..0.0015,
    ) {
        let mid = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / SIDES as f64;
        let apothem = RADIUS * (std::f64::consts::PI / SIDES as f64).cos();
        let n = Vector::new(mid.cos(), mid.sin(), 0.0);
        let centre = n * (apothem + radius - depth) + Vector::Z * z;
        let s = PlacedShape::new(Pose::from_translation(centre), Primitive::Sphere { radius }, None);
        let report = hand_cup_contacts(&object(), &one_shape(s), 0.0).unwrap();
        prop_assert!((report.max_penetration - depth).abs() < 1e-9, "{} vs {}", report.max_penetration, depth);
        prop_assert!((report.contacts[0].normal - n).length() < 1e-9);
    }
}

#[test]
fn far_shapes_get_the_exact_clearance() {
    for (centre, radius) in [
        (Vector::new(0.2, 0.0, 0.05), 0.01),
        (Vector::new(0.0, 0.0, 0.3), 0.02),
        (Vector::new(-0.1, 0.1, -0.05), 0.005),
    ] {
        let s = PlacedShape::new(
            Pose::from_translation(centre),
            Primitive::Sphere { radius },
            None,
        );
        let truth = reference_distance(&s);
        let report = hand_cup_contacts(&object(), &one_shape(s), 0.001).unwrap();
        assert!(report.contacts.is_empty());
        assert!((report.min_distance - truth).abs() < 1e-5, "{centre}");
        assert_eq!(report.max_penetration, 0.0);
    }
}

#[test]
fn a_shape_deep_inside_is_at_least_as_deep_as_its_centre() {
    // a 5 mm ball 2 cm inside the side: no triangle within reach
    let centre = Vector::new(RADIUS - 0.02, 0.0, 0.06);
    let s = PlacedShape::new(
        Pose::from_translation(centre),
        Primitive::Sphere { radius: 0.005 },
        None,
    );
    let o = object();
    let centre_depth = -o.signed_distance(centre).unwrap().distance;
    assert!(centre_depth > 0.019);
    let report = hand_cup_contacts(&o, &one_shape(s), 0.0).unwrap();
    assert!(report.penetrates());
    assert!(report.max_penetration >= centre_depth - 1e-12);
    // and never deeper than the true depth (the reference's EPA depth)
    assert!(report.max_penetration <= -reference_distance(&s) + 1e-9);
}

#[test]
fn an_open_mesh_is_not_a_grasp_object() {
    let v = vec![Vector::ZERO, Vector::X, Vector::Y];
    let m = MeshObject::from_triangles(v, vec![[0, 1, 2]], &MeshSettings::default()).unwrap();
    assert!(matches!(
        GraspObject::mesh(m),
        Err(GeometryError::MeshNotClosed { .. })
    ));
}

#[test]
fn the_torque_reference_is_the_centroid_and_the_outer_radius() {
    let o = object();
    let (c, l) = o.as_ref().torque_reference();
    assert!((c - Vector::new(0.0, 0.0, 0.5 * HEIGHT)).length() < 1e-12);
    assert!((l - RADIUS.hypot(0.5 * HEIGHT)).abs() < 1e-12);
    assert_eq!(o.kind(), "mesh");
    assert!(o.as_cup().is_none());
}

#[test]
fn the_mesh_renders_at_its_analytic_depth() {
    // a camera 0.5 m above the top face, looking down
    let camera = Camera::look_at(
        Vector::new(0.0, 0.0, HEIGHT + 0.5),
        Vector::new(0.0, 0.0, 0.0),
        Vector::Y,
    )
    .unwrap();
    let mut scene = Scene::new();
    scene.add_object(&object());
    let settings = RenderSettings::default();
    let img = render_image(&settings, &scene, &camera).unwrap();
    let (u, v) = (img.width / 2, img.height / 2);
    let d = img.depth_at(u, v).expect("the centre pixel hits the top");
    // the centre ray is not exactly the axis for an even image: its depth
    // (camera z) is still the plane's, 0.5 m
    assert!((d - 0.5).abs() < 1e-9, "{d}");
    assert_eq!(img.label_at(u, v), PixelLabel::Cup);
    // a camera inside the solid is refused
    let inside = Camera::look_at(Vector::new(0.0, 0.0, 0.05), Vector::X, Vector::Z).unwrap();
    assert!(matches!(
        render_image(&settings, &scene, &inside),
        Err(GeometryError::CameraInsideObject { .. })
    ));
}

/// The exact gap of a ball or capsule apart from the prism: the distance of
/// its core (a point, a segment) to the solid, by closed-form point-triangle
/// projections over every face triangle (the solid is convex, so outside it
/// the distance to the surface is the distance to the solid) and a golden
/// section along the segment (that distance is convex along it), less the
/// radius.
fn exact_gap(core: (Vector, Vector), radius: f64) -> f64 {
    use parry3d_f64::query::PointQuery;
    let m = prism_mesh();
    let v = m.vertices();
    let tris: Vec<parry3d_f64::shape::Triangle> = m
        .triangles()
        .iter()
        .map(|t| {
            parry3d_f64::shape::Triangle::new(v[t[0] as usize], v[t[1] as usize], v[t[2] as usize])
        })
        .collect();
    let dist = |p: Vector| {
        tris.iter()
            .map(|t| t.distance_to_local_point(p, false))
            .fold(f64::INFINITY, f64::min)
    };
    let (a, b) = core;
    let at = |t: f64| dist(a + (b - a) * t);
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if at(x1) <= at(x2) { hi = x2 } else { lo = x1 }
    }
    at(0.5 * (lo + hi)).min(at(0.0)).min(at(1.0)) - radius
}

/// A case the proptest above found (its failures cannot be kept in a file
/// from an integration test): a capsule 2.3 mm below the prism's bottom
/// edge, where parry3d's GJK on the rounded capsule stopped 19 µm above
/// the exact gap. The mesh's contacts query the capsule's segment, on
/// which GJK is exact.
#[test]
fn a_capsule_below_an_edge_gets_the_exact_gap() {
    let axis = Vector::new(0.76581480725644, -0.3236695166149867, 0.8178964247923345);
    let rot = parry3d_f64::math::Rotation::from_scaled_axis(axis.normalize() * -2.7027672094777797);
    let (radius, half) = (0.00883489366301191, 0.006288154607680974);
    let az = -2.4746706766478703_f64;
    let dir = Vector::new(az.cos(), az.sin(), 0.0);
    let base = Vector::new(0.0, 0.0, -0.00481278932662437);
    let at = |r: f64| {
        PlacedShape::new(
            Pose::from_parts(base + dir * r, rot),
            primitive(1, radius, half),
            None,
        )
    };
    // where the convex reference's gap is 2.35 mm, as the proptest placed it
    let (mut lo, mut hi) = (0.0, 0.3);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if reference_distance(&at(mid)) < 0.0023466344524524447 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let s = at(0.5 * (lo + hi));
    let report = hand_cup_contacts(&object(), &one_shape(s), 0.01).expect("contacts");
    let c = report.contacts[0];
    let core = (
        s.pose.transform_point(Vector::new(0.0, 0.0, -half)),
        s.pose.transform_point(Vector::new(0.0, 0.0, half)),
    );
    let exact = exact_gap(core, radius);
    assert!(exact > 1e-3 && exact < 5e-3, "gap {exact}");
    assert!(
        (c.distance - exact).abs() < 1e-7,
        "mesh {} exact {exact}",
        c.distance
    );
    assert!(((c.hand_point - c.cup_point).length() - c.distance).abs() < 1e-9);
    assert!((report.min_distance - exact).abs() < 1e-7);
}
