//! Settling and quality on mesh objects (issue 19): side grasps settle on
//! a closed prism's surface, judged by parry3d's convex-polyhedron queries
//! on the same solid (an independent reference: GJK / EPA on one convex
//! shape, not the triangle-mesh code path); grasps settled on the cup as a
//! mesh are settled on the parametric cup, within the tessellation's error
//! and the parametric cup's own prism error.

use parry3d_f64::query;
use parry3d_f64::shape::ConvexPolyhedron;
use prefgrasp_geometry::*;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Pose, Vector};

const TOL: f64 = 1e-4;
const SIDES: usize = 24;
const RADIUS: f64 = 0.035;
const HEIGHT: f64 = 0.12;
const SEGMENTS: usize = 128;
/// parry3d's GJK gap on the same pair: up to 13 um measured on a convex
/// polyhedron, the cup's wall prisms (`prefgrasp-geometry`'s `tests/object.rs`).
const GJK: f64 = 2e-5;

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

fn plan(hand: &Hand, dir: Vector, centre: Vector, closure: f64) -> HandConfiguration {
    let a = GraspAttributes::new(dir, centre, [closure; 3]).expect("valid attributes");
    hand.configuration_from_attributes(&a, Vector::Z, LimitMode::Strict)
        .expect("reachable")
}

#[test]
fn side_grasps_settle_on_the_mesh_surface() {
    let o = object();
    let mut touching = 0;
    for hand in [
        builtin::three_finger().unwrap(),
        builtin::two_finger().unwrap(),
    ] {
        let sh = HandShapes::new(&hand, &ShapeSettings::default()).unwrap();
        for (az, closure) in [(-1.2, 0.75), (2.0, 0.6), (3.1, 0.9), (0.4, 0.5)] {
            let dir = Vector::new(-f64::cos(az), -f64::sin(az), 0.0);
            // palm 5 mm off the side, fingers wrapped into the solid
            let centre = Vector::new(f64::cos(az), f64::sin(az), 0.0) * (RADIUS + 0.005)
                + Vector::new(0.0, 0.0, 0.06);
            let planned = plan(&hand, dir, centre, closure);
            let s = settle(&hand, &sh, &o, &planned, &SettleSettings::default()).unwrap();
            let posed =
                PosedHand::from_configuration(&hand, &sh, &s.configuration, LimitMode::Clamp)
                    .unwrap();
            // the reference: each shape against the convex prism
            let depth = posed
                .shapes
                .iter()
                .map(|s| -reference_distance(s))
                .fold(0.0_f64, f64::max);
            assert!(depth <= 2.0 * TOL, "az {az}: reference depth {depth}");
            for (f, r) in hand.fingers.iter().zip(&s.report.fingers) {
                if let Some(c) = r.contact {
                    touching += 1;
                    let near = posed
                        .shapes
                        .iter()
                        .filter(|s| s.link == Some(c.link))
                        .map(reference_distance)
                        .fold(f64::INFINITY, f64::min);
                    assert!(near.abs() <= TOL + 1e-9, "{}: link at {near}", f.name);
                } else {
                    assert!((r.closure - r.planned_closure).abs() < 1e-9);
                }
            }
            let q =
                object_grasp_quality(&o, &s.report.contacts, &QualitySettings::default()).unwrap();
            assert!(q.epsilon >= 0.0);
        }
    }
    assert!(touching > 4, "only {touching} finger contacts");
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
