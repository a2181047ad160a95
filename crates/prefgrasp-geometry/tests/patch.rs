//! Contact patches (issue 35): a flat pad on the cup's wall touches along a
//! line, on a flat face over an area; the patch spans it.

#![allow(clippy::unwrap_used)]

use prefgrasp_geometry::*;
use prefgrasp_kinematics::{Pose, Rotation, Vector};

const TOL: f64 = 1e-4;

fn one_shape(s: PlacedShape) -> PosedHand {
    PosedHand {
        shapes: vec![s],
        palm: Pose::IDENTITY,
        fingertips: Vec::new(),
    }
}

/// A 2 cm x 2 cm x 6 mm pad whose face `-x` (local) touches at `at`, the
/// face's normal `-normal` (pointing into the object).
fn pad(at: Vector, normal: Vector, gap: f64) -> PlacedShape {
    let half = Vector::new(0.003, 0.01, 0.01);
    // local x along the outward normal; local z vertical
    let x = normal.normalize();
    let z = (Vector::Z - x * Vector::Z.dot(x)).normalize();
    let y = z.cross(x);
    let rot = Rotation::from_mat3(&prefgrasp_kinematics::parry3d_f64::math::Matrix::from_cols(
        x, y, z,
    ));
    let centre = at + x * (half.x + gap);
    PlacedShape::new(
        Pose::from_parts(centre, rot),
        Primitive::Box { half_extents: half },
        Some(0),
    )
}

#[test]
fn a_flat_pad_on_the_cups_wall_touches_along_a_vertical_line() {
    let cup = CupGeometry::new(&Cup::default()).unwrap();
    // the wall at azimuth 120°, mid-height, away from the handle
    let az = 120f64.to_radians();
    let n = Vector::new(az.cos(), az.sin(), 0.0);
    let hand = one_shape(pad(n * 0.04 + Vector::new(0.0, 0.0, 0.05), n, 0.3 * TOL));
    let report = hand_cup_contacts(&cup, &hand, TOL).unwrap();
    assert_eq!(report.contacts.len(), 1);
    let patches = contact_patches(&cup, &hand, &report.contacts, TOL, 4).unwrap();
    let patch = &patches[0];
    assert!(patch.len() >= 2, "{patch:?}");
    for p in patch {
        // on the cup's surface (the wall prisms: within their error)
        assert!(
            cup.solid.sdf(p.point).abs() <= cup.wall_error + TOL,
            "{:?} at {}",
            p.point,
            cup.solid.sdf(p.point)
        );
        assert!((p.normal.length() - 1.0).abs() < 1e-9);
        assert!(p.normal.dot(n) > 0.99, "{:?}", p.normal);
        assert!(p.distance <= TOL);
    }
    // the line spans the pad's height (2 cm), not one point
    let (lo, hi) = patch
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.point.z), b.max(p.point.z))
        });
    assert!(hi - lo > 0.018, "vertical span {}", hi - lo);
}

#[test]
fn a_flat_pad_on_a_flat_face_spans_its_area_and_a_far_pad_has_none() {
    // a box object, 6 cm wide: the pad on its +x face
    let v: Vec<Vector> = (0..8)
        .map(|k| {
            Vector::new(
                if k & 1 == 0 { -0.03 } else { 0.03 },
                if k & 2 == 0 { -0.03 } else { 0.03 },
                if k & 4 == 0 { 0.0 } else { 0.06 },
            )
        })
        .collect();
    let t = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let mesh = MeshObject::from_triangles(v, t, &MeshSettings::default()).unwrap();
    let object = GraspObject::mesh(mesh).unwrap();
    let face = Vector::new(0.03, 0.0, 0.03);
    let hand = one_shape(pad(face, Vector::X, 0.3 * TOL));
    let report = hand_cup_contacts(&object, &hand, TOL).unwrap();
    assert_eq!(report.contacts.len(), 1);
    let patches = contact_patches(&object, &hand, &report.contacts, TOL, 8).unwrap();
    let patch = &patches[0];
    assert!(patch.len() >= 4, "{patch:?}");
    for p in patch {
        assert!((p.point.x - 0.03).abs() < TOL, "{:?}", p.point);
        assert!(p.normal.dot(Vector::X) > 1.0 - 1e-9);
    }
    // the corners of the 2 cm square: y and z each span 2 cm
    let span = |f: fn(&PatchPoint) -> f64| {
        let vals: Vec<f64> = patch.iter().map(f).collect();
        vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - vals.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    assert!(span(|p| p.point.y) > 0.019, "{}", span(|p| p.point.y));
    assert!(span(|p| p.point.z) > 0.019, "{}", span(|p| p.point.z));
    // at most the points asked, the contact's own first
    let two = contact_patches(&object, &hand, &report.contacts, TOL, 2).unwrap();
    assert_eq!(two[0].len(), 2);
    assert_eq!(two[0][0].point, report.contacts[0].cup_point);
    // a pad beyond the tolerance: no patch
    let far = one_shape(pad(face, Vector::X, 0.01));
    let far_report = hand_cup_contacts(&object, &far, 0.02).unwrap();
    let none = contact_patches(&object, &far, &far_report.contacts, TOL, 4).unwrap();
    assert!(none.iter().all(Vec::is_empty));
}
