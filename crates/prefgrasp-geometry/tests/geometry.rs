//! Object geometry, hand-cup queries and depth rendering (issue 3).

use std::f64::consts::{FRAC_PI_2, PI};

use approx::assert_abs_diff_eq;
use prefgrasp_geometry::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::model::LinkPoses;
use prefgrasp_kinematics::{
    GraspAttributes, Hand, HandConfiguration, LimitMode, Pose, Rotation, Vector,
};
use proptest::prelude::*;

const TOL: f64 = 1e-9;

fn cup() -> Cup {
    Cup::default()
}

fn geometry() -> CupGeometry {
    CupGeometry::new(&cup()).expect("default cup is valid")
}

fn assert_vec(a: Vector, b: Vector, tol: f64) {
    assert_abs_diff_eq!(a.x, b.x, epsilon = tol);
    assert_abs_diff_eq!(a.y, b.y, epsilon = tol);
    assert_abs_diff_eq!(a.z, b.z, epsilon = tol);
}

/// A posed "hand" made of given primitives, palm frame at the identity.
fn shapes_hand(shapes: Vec<PlacedShape>) -> PosedHand {
    PosedHand {
        shapes,
        palm: Pose::IDENTITY,
        fingertips: Vec::new(),
    }
}

// Default cup, by hand: R = 0.04, H = 0.10, wall 0.004 -> inner radius 0.036,
// floor at z = 0.004. Handle along +x, bar radius t = 0.006: bars start at
// r0 = 0.036 + 0.006 = 0.042, the vertical bar's centre line is at
// r1 = 0.04 + 0.03 - 0.006 = 0.064, upper bar at z = 0.055 + 0.03 - 0.006 =
// 0.079, lower bar at z = 0.055 - 0.03 + 0.006 = 0.031.

#[test]
fn point_distances_to_body_rim_floor_and_handle_are_exact() {
    let g = geometry();
    let d = 0.0123;
    // outside the body, opposite the handle
    let s = g
        .signed_distance(Vector::new(-(0.04 + d), 0.0, 0.05))
        .unwrap();
    assert_abs_diff_eq!(s.distance, d, epsilon = TOL);
    assert_eq!(s.part, CupPart::Outside);
    assert_vec(s.point, Vector::new(-0.04, 0.0, 0.05), TOL);
    assert_vec(s.normal, Vector::new(-1.0, 0.0, 0.0), TOL);
    // outside the body at an arbitrary azimuth
    let a: f64 = 2.3;
    let p = Vector::new(a.cos(), a.sin(), 0.0) * (0.04 + d) + Vector::Z * 0.02;
    let s = g.signed_distance(p).unwrap();
    assert_abs_diff_eq!(s.distance, d, epsilon = TOL);
    assert_eq!(s.part, CupPart::Outside);
    // above the rim, midway across the wall
    let s = g
        .signed_distance(Vector::new(0.0, -0.038, 0.10 + 0.002))
        .unwrap();
    assert_abs_diff_eq!(s.distance, 0.002, epsilon = TOL);
    assert_eq!(s.part, CupPart::Rim);
    assert_vec(s.point, Vector::new(0.0, -0.038, 0.10), TOL);
    assert_vec(s.normal, Vector::Z, TOL);
    // above the outer rim edge and outward: the distance to the corner
    let s = g.signed_distance(Vector::new(-0.043, 0.0, 0.104)).unwrap();
    assert_abs_diff_eq!(s.distance, 0.005, epsilon = TOL);
    assert_vec(s.point, Vector::new(-0.04, 0.0, 0.10), TOL);
    // inside the cavity, 6 mm from the inner wall
    let s = g.signed_distance(Vector::new(0.0, 0.03, 0.06)).unwrap();
    assert_abs_diff_eq!(s.distance, 0.006, epsilon = TOL);
    assert_eq!(s.part, CupPart::Inside);
    assert_vec(s.normal, Vector::new(0.0, -1.0, 0.0), TOL);
    // above the floor
    let s = g.signed_distance(Vector::new(0.0, 0.0, 0.02)).unwrap();
    assert_abs_diff_eq!(s.distance, 0.016, epsilon = TOL);
    assert_eq!(s.part, CupPart::Floor);
    // below the bottom
    let s = g.signed_distance(Vector::new(0.01, 0.0, -0.003)).unwrap();
    assert_abs_diff_eq!(s.distance, 0.003, epsilon = TOL);
    assert_eq!(s.part, CupPart::Bottom);
    assert_vec(s.normal, -Vector::Z, TOL);
    // inside the wall: negative, the depth below the nearer face
    let s = g.signed_distance(Vector::new(-0.039, 0.0, 0.05)).unwrap();
    assert_abs_diff_eq!(s.distance, -0.001, epsilon = TOL);
    assert_eq!(s.part, CupPart::Outside);
    assert_vec(s.normal, Vector::new(-1.0, 0.0, 0.0), TOL);
    // outside the handle's vertical bar
    let s = g
        .signed_distance(Vector::new(0.064 + 0.006 + d, 0.0, 0.055))
        .unwrap();
    assert_abs_diff_eq!(s.distance, d, epsilon = TOL);
    assert_eq!(s.part, CupPart::Handle);
    assert_vec(s.point, Vector::new(0.07, 0.0, 0.055), TOL);
    assert_vec(s.normal, Vector::X, TOL);
    // above the upper bar
    let s = g
        .signed_distance(Vector::new(0.05, 0.0, 0.079 + 0.006 + 0.002))
        .unwrap();
    assert_abs_diff_eq!(s.distance, 0.002, epsilon = TOL);
    assert_eq!(s.part, CupPart::Handle);
    // beside the upper bar, in y
    let s = g.signed_distance(Vector::new(0.05, 0.01, 0.079)).unwrap();
    assert_abs_diff_eq!(s.distance, 0.004, epsilon = TOL);
    // inside the handle's hole: 0.064 - 0.006 - 0.04 = 18 mm wide
    let s = g.signed_distance(Vector::new(0.049, 0.0, 0.055)).unwrap();
    assert_abs_diff_eq!(s.distance, 0.009, epsilon = TOL);
}

#[test]
fn a_rotated_handle_moves_with_its_azimuth() {
    let mut c = cup();
    c.handle_azimuth = FRAC_PI_2;
    let g = CupGeometry::new(&c).unwrap();
    assert_vec(g.solid.handle_direction, Vector::Y, 1e-15);
    let s = g
        .signed_distance(Vector::new(0.0, 0.07 + 0.001, 0.055))
        .unwrap();
    assert_eq!(s.part, CupPart::Handle);
    assert_abs_diff_eq!(s.distance, 0.001, epsilon = TOL);
}

fn hand_at_tip(hand: &Hand, finger: usize, tip: Vector) -> HandConfiguration {
    let joints = hand.rest_configuration();
    let at_origin = HandConfiguration {
        base: Pose::IDENTITY,
        joints: joints.clone(),
    };
    let t0 = hand.fingertips(&at_origin).expect("test setup")[finger];
    HandConfiguration {
        base: Pose::from_translation(tip - t0),
        joints,
    }
}

#[test]
fn fingertip_distances_of_a_placed_hand_are_exact() {
    let hand = builtin::three_finger().unwrap();
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).unwrap();
    let g = geometry();
    // thumb tip 7 mm outside the body opposite the handle
    let cfg = hand_at_tip(&hand, 0, Vector::new(-0.047, 0.0, 0.05));
    let posed = PosedHand::from_configuration(&hand, &shapes, &cfg, LimitMode::Strict).unwrap();
    let d = fingertip_distances(&g, &posed).unwrap();
    assert_eq!(d.len(), 3);
    assert_eq!(d[0].finger, 0);
    assert_abs_diff_eq!(d[0].surface.distance, 0.007, epsilon = TOL);
    assert_eq!(d[0].surface.part, CupPart::Outside);
    // index tip 3 mm above the rim
    let cfg = hand_at_tip(&hand, 1, Vector::new(0.0, 0.038, 0.103));
    let posed = PosedHand::from_configuration(&hand, &shapes, &cfg, LimitMode::Strict).unwrap();
    let d = fingertip_distances(&g, &posed).unwrap();
    assert_abs_diff_eq!(d[1].surface.distance, 0.003, epsilon = TOL);
    assert_eq!(d[1].surface.part, CupPart::Rim);
    // middle tip 2 mm from the handle's outer bar
    let cfg = hand_at_tip(&hand, 2, Vector::new(0.072, 0.0, 0.05));
    let posed = PosedHand::from_configuration(&hand, &shapes, &cfg, LimitMode::Strict).unwrap();
    let d = fingertip_distances(&g, &posed).unwrap();
    assert_abs_diff_eq!(d[2].surface.distance, 0.002, epsilon = TOL);
    assert_eq!(d[2].surface.part, CupPart::Handle);
}

#[test]
fn contacts_with_body_rim_and_handle_are_exact() {
    let g = geometry();
    let rho = 0.01;
    // a ball 3 mm outside the body opposite the handle (a prism's middle)
    let ball = |c: Vector| {
        PlacedShape::new(
            Pose::from_translation(c),
            Primitive::Sphere { radius: rho },
            Some(0),
        )
    };
    let h = shapes_hand(vec![ball(Vector::new(-(0.04 + rho + 0.003), 0.0, 0.05))]);
    let r = hand_cup_contacts(&g, &h, 0.005).unwrap();
    assert_eq!(r.contacts.len(), 1);
    let c = r.contacts[0];
    assert_abs_diff_eq!(c.distance, 0.003, epsilon = TOL);
    assert_eq!(c.part, CupPart::Outside);
    assert_eq!(c.link, Some(0));
    assert_vec(c.normal, Vector::new(-1.0, 0.0, 0.0), TOL);
    assert_vec(c.cup_point, Vector::new(-0.04, 0.0, 0.05), TOL);
    assert_vec(c.hand_point, Vector::new(-0.043, 0.0, 0.05), TOL);
    assert_abs_diff_eq!(r.min_distance, 0.003, epsilon = TOL);
    assert_eq!(r.max_penetration, 0.0);
    assert!(!r.penetrates());
    // the same ball pressed 2 mm into the wall
    let h = shapes_hand(vec![ball(Vector::new(-(0.04 + rho - 0.002), 0.0, 0.05))]);
    let r = hand_cup_contacts(&g, &h, 0.005).unwrap();
    assert_abs_diff_eq!(r.max_penetration, 0.002, epsilon = TOL);
    assert_abs_diff_eq!(r.min_distance, -0.002, epsilon = TOL);
    assert!(r.penetrates());
    // a ball resting 1 mm above the rim (prism middle at -y)
    let h = shapes_hand(vec![ball(Vector::new(0.0, -0.038, 0.10 + rho + 0.001))]);
    let r = hand_cup_contacts(&g, &h, 0.005).unwrap();
    assert_eq!(r.contacts.len(), 1);
    assert_eq!(r.contacts[0].part, CupPart::Rim);
    assert_abs_diff_eq!(r.contacts[0].distance, 0.001, epsilon = TOL);
    assert_vec(r.contacts[0].normal, Vector::Z, TOL);
    // a box 2 mm outside the handle's vertical bar
    let half = Vector::new(0.01, 0.02, 0.01);
    let bx = PlacedShape::new(
        Pose::from_translation(Vector::new(0.07 + 0.002 + half.x, 0.0, 0.055)),
        Primitive::Box { half_extents: half },
        Some(3),
    );
    let r = hand_cup_contacts(&g, &shapes_hand(vec![bx]), 0.005).unwrap();
    assert_eq!(r.contacts.len(), 1);
    assert_eq!(r.contacts[0].part, CupPart::Handle);
    assert_abs_diff_eq!(r.contacts[0].distance, 0.002, epsilon = TOL);
    assert_vec(r.contacts[0].normal, Vector::X, 1e-7);
    // a capsule lying across the opening, 1 mm into the rim on both sides
    let cap = PlacedShape::new(
        Pose::from_parts(
            Vector::new(0.0, 0.0, 0.10 + 0.004 - 0.001),
            Rotation::from_rotation_x(FRAC_PI_2),
        ),
        Primitive::Capsule {
            radius: 0.004,
            half_length: 0.05,
        },
        None,
    );
    let r = hand_cup_contacts(&g, &shapes_hand(vec![cap]), 0.0).unwrap();
    assert_eq!(r.contacts.len(), 1);
    assert_eq!(r.contacts[0].part, CupPart::Rim);
    assert_abs_diff_eq!(r.max_penetration, 0.001, epsilon = TOL);
}

#[test]
fn far_shapes_give_no_contact_but_a_clearance() {
    let g = geometry();
    let h = shapes_hand(vec![PlacedShape::new(
        Pose::from_translation(Vector::new(-0.2, 0.0, 0.05)),
        Primitive::Sphere { radius: 0.01 },
        None,
    )]);
    let r = hand_cup_contacts(&g, &h, 0.005).unwrap();
    assert!(r.contacts.is_empty());
    assert_abs_diff_eq!(r.min_distance, 0.2 - 0.04 - 0.01, epsilon = TOL);
    assert_eq!(r.max_penetration, 0.0);
}

/// A 3-finger grasp by attributes: palm direction, palm centre, closures.
fn grasp(hand: &Hand, dir: Vector, centre: Vector, forward: Vector) -> PosedHand {
    let shapes = HandShapes::new(hand, &ShapeSettings::default()).expect("test setup");
    let a = GraspAttributes::new(dir, centre, [0.0; 3]).expect("test setup");
    let cfg = hand
        .configuration_from_attributes(&a, forward, LimitMode::Strict)
        .expect("test setup");
    PosedHand::from_configuration(hand, &shapes, &cfg, LimitMode::Strict).expect("test setup")
}

#[test]
fn opening_and_handle_predicates_on_top_side_and_handle_grasps() {
    let hand = builtin::three_finger().unwrap();
    let g = geometry();
    let settings = QuerySettings::default();
    // the 3-finger hand's open fingers reach 0.135 m along the palm direction

    // top grasp: palm 14 cm above the rim, facing down
    let top = grasp(&hand, -Vector::Z, Vector::new(0.0, 0.0, 0.24), Vector::Y);
    let r = analyse_grasp(&g, &top, &settings).unwrap();
    assert!(r.opening.covered);
    assert_eq!(r.opening.fraction, 1.0);
    assert_eq!(r.opening.samples, 69);
    // the thumb (over the opening) ends 0.135 m below the palm: 5 mm above the rim
    assert_abs_diff_eq!(r.opening.lowest, 0.005, epsilon = TOL);
    // the thumb's flat end hovers 5 mm over the rim (thumb at radius 0.04)
    assert!(!r.contacts.penetrates());
    assert_abs_diff_eq!(r.contacts.min_distance, 0.005, epsilon = 1e-7);
    assert!(r.contacts.contacts.iter().all(|c| c.part == CupPart::Rim));
    assert_abs_diff_eq!(r.handle.palm_angle, FRAC_PI_2, epsilon = TOL);
    assert_eq!(r.handle.away_angle, None);
    assert!(r.handle.free);
    // the handle (+x) in the palm frame of a palm facing down, forward +y
    assert_vec(r.handle.direction_in_palm, Vector::new(0.0, 1.0, 0.0), TOL);

    // the same hand with its fingertips higher than max_height over the rim
    let high = grasp(&hand, -Vector::Z, Vector::new(0.0, 0.0, 0.40), Vector::Y);
    let r = opening_coverage(&g, &high, &settings.opening).unwrap();
    assert!(!r.covered);
    assert_eq!(r.fraction, 0.0);
    assert!(r.lowest.is_infinite());

    // side grasp of the body opposite the handle: the handle points away
    let side = grasp(&hand, Vector::X, Vector::new(-0.18, 0.0, 0.05), Vector::Z);
    let r = analyse_grasp(&g, &side, &settings).unwrap();
    assert!(!r.opening.covered);
    assert_eq!(r.opening.fraction, 0.0);
    assert_abs_diff_eq!(r.handle.palm_angle, 0.0, epsilon = 1e-7);
    assert_abs_diff_eq!(r.handle.away_angle.unwrap(), PI, epsilon = 1e-7);
    assert!(r.handle.free);
    assert!(r.handle.clearance > 0.08, "{}", r.handle.clearance);
    assert_vec(r.handle.direction_in_palm, Vector::Z, TOL);
    // fingertips 5 mm short of the body, no penetration
    assert!(r.contacts.min_distance > 0.0);
    assert!(r.fingertips.iter().all(|f| f.surface.distance > 0.0));

    // side grasp at 90 degrees to the handle
    let quarter = grasp(&hand, Vector::Y, Vector::new(0.0, -0.18, 0.05), Vector::Z);
    let r = analyse_grasp(&g, &quarter, &settings).unwrap();
    assert_abs_diff_eq!(r.handle.palm_angle, FRAC_PI_2, epsilon = 1e-7);
    assert_abs_diff_eq!(r.handle.away_angle.unwrap(), FRAC_PI_2, epsilon = 1e-7);
    assert!(r.handle.free);

    // handle grasp: palm facing the handle, fingertips 3 mm from its bar
    let handle = grasp(
        &hand,
        -Vector::X,
        Vector::new(0.07 + 0.135 + 0.003, 0.0, 0.055),
        Vector::Z,
    );
    let r = analyse_grasp(&g, &handle, &settings).unwrap();
    assert!(!r.opening.covered);
    assert_abs_diff_eq!(r.handle.palm_angle, PI, epsilon = 1e-7);
    assert_abs_diff_eq!(r.handle.away_angle.unwrap(), 0.0, epsilon = 1e-7);
    assert!(!r.handle.free);
    assert!(r.handle.clearance < 0.01 && r.handle.clearance > 0.0);
    assert_vec(r.handle.direction_in_palm, -Vector::Z, TOL);
}

#[test]
fn a_hand_reaching_into_the_cavity_covers_the_opening_from_below_the_rim() {
    let g = geometry();
    let h = shapes_hand(vec![PlacedShape::new(
        Pose::from_translation(Vector::new(0.0, 0.0, 0.06)),
        Primitive::Box {
            half_extents: Vector::new(0.05, 0.05, 0.01),
        },
        None,
    )]);
    let r = opening_coverage(&g, &h, &OpeningSettings::default()).unwrap();
    assert_eq!(r.fraction, 1.0);
    assert_abs_diff_eq!(r.lowest, 0.05 - 0.10, epsilon = TOL);
    // half the opening covered by a box over x < 0, from 4 mm above the rim
    let h = shapes_hand(vec![PlacedShape::new(
        Pose::from_translation(Vector::new(-0.05, 0.0, 0.11)),
        Primitive::Box {
            half_extents: Vector::new(0.05, 0.05, 0.006),
        },
        None,
    )]);
    let s = OpeningSettings {
        grid: 10,
        ..OpeningSettings::default()
    };
    let r = opening_coverage(&g, &h, &s).unwrap();
    assert_abs_diff_eq!(r.fraction, 0.5, epsilon = 1e-12);
    assert!(r.covered);
    assert_abs_diff_eq!(r.lowest, 0.004, epsilon = TOL);
    let strict = OpeningSettings {
        covered_fraction: 0.6,
        ..s
    };
    assert!(!opening_coverage(&g, &h, &strict).unwrap().covered);
}

fn straight_camera() -> Camera {
    Camera {
        pose: Pose::IDENTITY,
    }
}

fn pixel_dir(k: &Intrinsics, u: usize, v: usize) -> Vector {
    Vector::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0)
}

#[test]
fn a_sphere_renders_at_its_analytic_depth() {
    let settings = RenderSettings {
        width: 40,
        height: 30,
        intrinsics: Intrinsics {
            fx: 50.0,
            fy: 45.0,
            cx: 19.3,
            cy: 14.1,
        },
    };
    let c = Vector::new(0.05, -0.03, 0.6);
    let r = 0.12;
    let mut scene = Scene::new();
    scene
        .add_primitive(Pose::from_translation(c), Primitive::Sphere { radius: r })
        .unwrap();
    let img = Renderer::new(settings)
        .unwrap()
        .render(&scene, &straight_camera())
        .unwrap();
    let (mut hits, mut misses) = (0, 0);
    for v in 0..30 {
        for u in 0..40 {
            let d = pixel_dir(&settings.intrinsics, u, v);
            // |t d - c|^2 = r^2
            let a = d.dot(d);
            let b = -2.0 * d.dot(c);
            let cc = c.dot(c) - r * r;
            let disc = b * b - 4.0 * a * cc;
            if disc.abs() < 1e-9 {
                continue; // grazing ray: skip the ambiguous pixel
            }
            if disc > 0.0 {
                let t = (-b - disc.sqrt()) / (2.0 * a);
                let got = img.depth_at(u, v).expect("hit");
                assert_abs_diff_eq!(got, t, epsilon = TOL);
                assert_eq!(img.label_at(u, v), PixelLabel::Other);
                hits += 1;
            } else {
                assert_eq!(img.depth_at(u, v), None);
                assert_eq!(img.label_at(u, v), PixelLabel::Background);
                misses += 1;
            }
        }
    }
    assert!(hits > 100 && misses > 100, "{hits} hits, {misses} misses");
    assert_eq!(img.hit_count(), hits);
}

#[test]
fn a_rotated_box_renders_at_its_analytic_depth() {
    let settings = RenderSettings::with_fov(48, 48, 0.9).unwrap();
    // camera 1 m above the origin looking down, image up = +y
    let cam = Camera::look_at(Vector::new(0.0, 0.0, 1.0), Vector::ZERO, Vector::Y).unwrap();
    let half = Vector::new(0.1, 0.2, 0.05);
    let box_pose = Pose::from_parts(Vector::new(0.02, 0.01, 0.0), Rotation::from_rotation_z(0.5));
    let mut scene = Scene::new();
    scene
        .add_primitive(box_pose, Primitive::Box { half_extents: half })
        .unwrap();
    let img = Renderer::new(settings)
        .unwrap()
        .render(&scene, &cam)
        .unwrap();
    let mut hits = 0;
    for v in 0..48 {
        for u in 0..48 {
            let dc = pixel_dir(&settings.intrinsics, u, v);
            let dw = cam.pose.rotation * dc;
            // the top face z = 0.05 is met at t with 1 - t = 0.05 (dw.z = -1)
            assert_abs_diff_eq!(dw.z, -1.0, epsilon = 1e-15);
            let t = 0.95;
            let p = box_pose.inverse_transform_point(cam.pose.translation + dw * t);
            let inside = p.x.abs() <= half.x && p.y.abs() <= half.y;
            let margin = (half.x - p.x.abs()).abs().min((half.y - p.y.abs()).abs());
            if margin < 1e-9 {
                continue;
            }
            if inside {
                assert_abs_diff_eq!(img.depth_at(u, v).expect("hit"), t, epsilon = TOL);
                hits += 1;
            } else {
                // seen from inside the footprint, the sides are hidden
                assert_eq!(img.depth_at(u, v), None, "pixel {u},{v}");
            }
        }
    }
    assert!(hits > 200 && hits < 48 * 48 - 200, "{hits}");
}

#[test]
fn the_cup_renders_rim_floor_and_outside_at_analytic_depths() {
    let g = geometry();
    let mut scene = Scene::new();
    scene.add_cup(&g);
    let settings = RenderSettings::with_fov(33, 33, 0.6).unwrap();
    let renderer = Renderer::new(settings).unwrap();
    // from above: the centre pixel sees the floor, rim pixels the rim
    let eye = Vector::new(0.0, 0.0, 0.5);
    let cam = Camera::look_at(eye, Vector::ZERO, Vector::Y).unwrap();
    let img = renderer.render(&scene, &cam).unwrap();
    assert_abs_diff_eq!(img.depth_at(16, 16).unwrap(), 0.5 - 0.004, epsilon = TOL);
    let mut rim = 0;
    for v in 0..33 {
        for u in 0..33 {
            let dw = cam.pose.rotation * pixel_dir(&settings.intrinsics, u, v);
            let at_rim = eye + dw * 0.4;
            let r = at_rim.x.hypot(at_rim.y);
            if r > 0.0361 && r < 0.0399 {
                assert_abs_diff_eq!(img.depth_at(u, v).unwrap(), 0.4, epsilon = TOL);
                assert_eq!(img.label_at(u, v), PixelLabel::Cup);
                rim += 1;
            }
        }
    }
    assert!(rim > 4);
    // from the side, opposite the handle: the middle row sees the outer wall
    let eye = Vector::new(-0.5, 0.0, 0.05);
    let cam = Camera::look_at(eye, Vector::new(0.0, 0.0, 0.05), Vector::Z).unwrap();
    let img = renderer.render(&scene, &cam).unwrap();
    for u in 0..33 {
        let dw = cam.pose.rotation * pixel_dir(&settings.intrinsics, u, 16);
        // |eye_xy + t dw_xy| = 0.04, nearer root
        let (a, b, c) = (
            dw.x * dw.x + dw.y * dw.y,
            2.0 * (eye.x * dw.x + eye.y * dw.y),
            eye.x * eye.x + eye.y * eye.y - 0.04 * 0.04,
        );
        let disc = b * b - 4.0 * a * c;
        if disc > 1e-12 {
            let t = (-b - disc.sqrt()) / (2.0 * a);
            assert_abs_diff_eq!(img.depth_at(u, 16).unwrap(), t, epsilon = TOL);
        } else if disc < -1e-12 {
            assert_eq!(img.depth_at(u, 16), None);
        }
    }
}

#[test]
fn an_empty_scene_has_no_hit_anywhere() {
    let img = Renderer::new(RenderSettings::default())
        .unwrap()
        .render(&Scene::new(), &straight_camera())
        .unwrap();
    assert_eq!(img.depth.len(), 64 * 64);
    assert!(img.depth.iter().all(|d| d.is_infinite()));
    assert!(img.labels.iter().all(|l| *l == PixelLabel::Background));
    assert_eq!(img.hit_count(), 0);
    assert!(img.silhouette().iter().all(|s| !s));
}

fn hand_scene(hand: &Hand, closure: f64, with_cup: bool) -> Scene {
    let shapes = HandShapes::new(hand, &ShapeSettings::default()).expect("test setup");
    let a = GraspAttributes::new(Vector::X, Vector::new(-0.18, 0.0, 0.05), [closure; 3])
        .expect("test setup");
    let cfg = hand
        .configuration_from_attributes(&a, Vector::Z, LimitMode::Clamp)
        .expect("test setup");
    let posed =
        PosedHand::from_configuration(hand, &shapes, &cfg, LimitMode::Clamp).expect("test setup");
    let mut scene = Scene::new();
    scene.add_hand(&posed).expect("test setup");
    if with_cup {
        scene.add_cup(&geometry());
    }
    scene
}

#[test]
fn a_hand_in_two_poses_gives_two_images() {
    let hand = builtin::three_finger().unwrap();
    let cam = Camera::look_at(
        Vector::new(-0.1, -0.4, 0.15),
        Vector::new(-0.1, 0.0, 0.05),
        Vector::Z,
    )
    .unwrap();
    let r = Renderer::new(RenderSettings::with_fov(32, 32, 0.9).unwrap()).unwrap();
    let open = r.render(&hand_scene(&hand, 0.0, false), &cam).unwrap();
    let closed = r.render(&hand_scene(&hand, 0.8, false), &cam).unwrap();
    assert!(open.hit_count() > 20, "{}", open.hit_count());
    assert!(closed.hit_count() > 20);
    assert!(
        open.labels
            .iter()
            .all(|l| matches!(l, PixelLabel::Hand | PixelLabel::Background))
    );
    let differing = open
        .depth
        .iter()
        .zip(&closed.depth)
        .filter(|(a, b)| a != b)
        .count();
    assert!(differing > 10, "{differing} pixels differ");
    // rendering is deterministic
    let again = r.render(&hand_scene(&hand, 0.0, false), &cam).unwrap();
    assert_eq!(open, again);
    // with the cup, both labels appear and the hand mask is unchanged where
    // the hand is in front of the cup
    let both = r.render(&hand_scene(&hand, 0.0, true), &cam).unwrap();
    assert!(both.mask(PixelLabel::Cup).iter().any(|m| *m));
    assert!(both.mask(PixelLabel::Hand).iter().any(|m| *m));
    assert!(both.hit_count() > open.hit_count());
}

#[test]
fn image_size_and_intrinsics_are_settings() {
    let mut scene = Scene::new();
    scene
        .add_primitive(
            Pose::from_translation(Vector::new(0.0, 0.0, 1.0)),
            Primitive::Sphere { radius: 0.1 },
        )
        .unwrap();
    let cam = straight_camera();
    for (w, h) in [(32, 32), (64, 64), (20, 10)] {
        let img =
            render_image(&RenderSettings::with_fov(w, h, 0.8).unwrap(), &scene, &cam).unwrap();
        assert_eq!((img.width, img.height), (w, h));
        assert_eq!(img.depth.len(), w * h);
    }
    let base = RenderSettings::with_fov(32, 32, 0.8).unwrap();
    let mut zoom = base;
    zoom.intrinsics.fx *= 2.0;
    zoom.intrinsics.fy *= 2.0;
    let a = render_image(&base, &scene, &cam).unwrap();
    let b = render_image(&zoom, &scene, &cam).unwrap();
    assert!(
        b.hit_count() > 3 * a.hit_count(),
        "{} vs {}",
        b.hit_count(),
        a.hit_count()
    );
    // moving the principal point moves the sphere in the image
    let mut shifted = base;
    shifted.intrinsics.cx = 5.0;
    let s = render_image(&shifted, &scene, &cam).unwrap();
    assert!(s.depth_at(5, 16).is_some());
    assert!(s.depth_at(28, 16).is_none());
    assert!(a.depth_at(28, 16).is_none() || a.depth_at(5, 16).is_none());
}

#[test]
fn orbit_cameras_look_at_their_target_and_images_normalise() {
    let target = Vector::new(0.0, 0.0, 0.05);
    let cam = Camera::orbit(target, 0.5, FRAC_PI_2, 0.3).unwrap();
    assert_vec(
        cam.pose.translation,
        target + Vector::new(0.0, 0.3f64.cos(), 0.3f64.sin()) * 0.5,
        1e-15,
    );
    // the optical axis (camera z) points at the target, image y down
    let z = cam.pose.rotation * Vector::Z;
    assert_vec(z, (target - cam.pose.translation).normalize(), 1e-12);
    assert!((cam.pose.rotation * Vector::Y).z < 0.0);
    assert!(Camera::orbit(target, 0.0, 0.0, 0.0).is_err());
    assert!(Camera::orbit(target, 0.5, 0.0, FRAC_PI_2).is_err());
    assert!(Camera::orbit(target, 0.5, f64::NAN, 0.0).is_err());

    // the cup seen along the orbit's axis: the centre pixel hits the outer
    // wall at distance 0.5 - 0.04 (elevation 0, handle behind the cup)
    let cam = Camera::orbit(target, 0.5, PI, 0.0).unwrap();
    let mut scene = Scene::new();
    scene.add_cup(&geometry());
    let img = Renderer::new(RenderSettings::with_fov(31, 31, 0.5).unwrap())
        .unwrap()
        .render(&scene, &cam)
        .unwrap();
    assert_abs_diff_eq!(img.depth_at(15, 15).unwrap(), 0.46, epsilon = TOL);
    let n = img.normalised(0.4, 0.6).unwrap();
    assert_abs_diff_eq!(n[15 * 31 + 15], 0.7, epsilon = 1e-9);
    assert_eq!(n[0], 0.0); // background
    assert!(n.iter().all(|x| (0.0..=1.0).contains(x)));
    assert!(img.normalised(0.6, 0.4).is_err());
    assert!(img.normalised(-1.0, 0.4).is_err());
}

#[test]
fn settings_round_trip_through_serde() {
    let r = RenderSettings::with_fov(32, 24, 0.7).unwrap();
    let back: RenderSettings = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert_eq!(back, r);
    let q = QuerySettings {
        contact_margin: 0.002,
        ..QuerySettings::default()
    };
    let back: QuerySettings = serde_json::from_str(&serde_json::to_string(&q).unwrap()).unwrap();
    assert_eq!(back, q);
    let s = ShapeSettings::default();
    let back: ShapeSettings = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
    assert!(
        serde_json::from_str::<ShapeSettings>(r#"{"mesh_capsule_radius": 0.01, "x": 1}"#).is_err()
    );
}

#[test]
fn bad_render_input_is_rejected() {
    let scene = Scene::new();
    let cam = straight_camera();
    let s = RenderSettings {
        width: 0,
        ..RenderSettings::default()
    };
    assert!(matches!(
        Renderer::new(s),
        Err(GeometryError::InvalidSetting {
            field: "render.width",
            ..
        })
    ));
    let s = RenderSettings {
        height: 0,
        ..RenderSettings::default()
    };
    assert!(matches!(
        render_image(&s, &scene, &cam),
        Err(GeometryError::InvalidSetting {
            field: "render.height",
            ..
        })
    ));
    let mut s = RenderSettings::default();
    s.intrinsics.fx = 0.0;
    assert!(matches!(
        Renderer::new(s),
        Err(GeometryError::InvalidSetting {
            field: "render.fx",
            ..
        })
    ));
    s.intrinsics.fx = 10.0;
    s.intrinsics.cy = f64::NAN;
    assert!(Renderer::new(s).is_err());
    assert!(RenderSettings::with_fov(0, 10, 1.0).is_err());
    assert!(RenderSettings::with_fov(10, 10, 0.0).is_err());
    assert!(RenderSettings::with_fov(10, 10, PI).is_err());

    let r = Renderer::new(RenderSettings::default()).unwrap();
    // NaN camera pose
    let bad = Camera {
        pose: Pose::from_translation(Vector::new(f64::NAN, 0.0, 0.0)),
    };
    assert!(matches!(
        r.render(&scene, &bad),
        Err(GeometryError::InvalidPose { what: "camera", .. })
    ));
    let not_unit = Camera {
        pose: Pose::from_parts(Vector::ZERO, Rotation::from_xyzw(0.0, 0.0, 0.0, 2.0)),
    };
    assert!(r.render(&scene, &not_unit).is_err());
    assert!(Camera::look_at(Vector::ZERO, Vector::ZERO, Vector::Z).is_err());
    assert!(Camera::look_at(Vector::ZERO, Vector::Z, Vector::Z).is_err());
    assert!(Camera::look_at(Vector::splat(f64::NAN), Vector::Z, Vector::Y).is_err());

    // camera inside the cup's wall, inside the handle, inside a shape
    let mut with_cup = Scene::new();
    with_cup.add_cup(&geometry());
    for eye in [
        Vector::new(-0.038, 0.0, 0.05),
        Vector::new(0.064, 0.0, 0.055),
        Vector::new(0.0, 0.0, 0.002),
    ] {
        let cam = Camera {
            pose: Pose::from_translation(eye),
        };
        assert!(
            matches!(
                r.render(&with_cup, &cam),
                Err(GeometryError::CameraInsideObject { .. })
            ),
            "{eye:?}"
        );
    }
    // inside the cavity is not inside the cup
    let cam = Camera {
        pose: Pose::from_translation(Vector::new(0.0, 0.0, 0.05)),
    };
    assert!(r.render(&with_cup, &cam).is_ok());
    let mut ball = Scene::new();
    ball.add_primitive(Pose::IDENTITY, Primitive::Sphere { radius: 0.1 })
        .unwrap();
    assert!(matches!(
        r.render(&ball, &straight_camera()),
        Err(GeometryError::CameraInsideObject { .. })
    ));
    // invalid primitives and poses in a scene
    let mut sc = Scene::new();
    assert!(matches!(
        sc.add_primitive(Pose::IDENTITY, Primitive::Sphere { radius: -1.0 }),
        Err(GeometryError::InvalidShape {
            field: "radius",
            ..
        })
    ));
    assert!(
        sc.add_primitive(
            Pose::from_translation(Vector::new(0.0, f64::INFINITY, 0.0)),
            Primitive::Sphere { radius: 1.0 }
        )
        .is_err()
    );
    assert!(
        sc.add_primitive(
            Pose::IDENTITY,
            Primitive::Box {
                half_extents: Vector::new(1.0, 0.0, 1.0)
            }
        )
        .is_err()
    );
    assert!(sc.is_empty());
}

#[test]
fn degenerate_cups_are_rejected() {
    type Change = fn(&mut Cup);
    let cases: [(&str, Change); 9] = [
        ("cup.radius", |c| c.radius = 0.0),
        ("cup.height", |c| c.height = -0.1),
        ("cup.wall", |c| c.wall = c.radius),
        ("cup.wall", |c| c.wall = f64::NAN),
        ("cup.handle_azimuth", |c| c.handle_azimuth = f64::INFINITY),
        ("cup.handle_height", |c| c.handle_height = 0.0),
        ("cup.handle_thickness", |c| {
            c.handle_thickness = 0.5 * c.handle_span
        }),
        ("cup.handle_thickness", |c| {
            c.handle_thickness = c.handle_reach
        }),
        ("cup.wall", |c| {
            c.wall = 0.05;
            c.radius = 0.1;
            c.height = 0.05;
            c.handle_height = 0.025;
            c.handle_span = 0.04;
        }),
    ];
    for (field, change) in cases {
        let mut c = cup();
        change(&mut c);
        match CupGeometry::new(&c) {
            Err(GeometryError::InvalidCup { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: expected an error, got {other:?}"),
        }
    }
    assert!(CupGeometry::with_segments(&cup(), 4).is_err());
    assert!(CupGeometry::with_segments(&cup(), 8).is_ok());
}

#[test]
fn bad_query_input_is_rejected() {
    let g = geometry();
    assert!(matches!(
        g.signed_distance(Vector::new(f64::NAN, 0.0, 0.0)),
        Err(GeometryError::NonFinitePoint { .. })
    ));
    let hand = builtin::three_finger().unwrap();
    let shapes = HandShapes::new(&hand, &ShapeSettings::default()).unwrap();
    let cfg = HandConfiguration {
        base: Pose::IDENTITY,
        joints: hand.rest_configuration(),
    };
    let mut poses: LinkPoses = hand.link_poses(&cfg, LimitMode::Strict).unwrap();
    assert!(PosedHand::new(&hand, &shapes, &poses).is_ok());
    poses.poses[2].translation.y = f64::NAN;
    assert!(matches!(
        PosedHand::new(&hand, &shapes, &poses),
        Err(GeometryError::InvalidPose { .. })
    ));
    poses.poses.pop();
    assert!(PosedHand::new(&hand, &shapes, &poses).is_err());
    let nan_base = HandConfiguration {
        base: Pose::from_translation(Vector::new(0.0, f64::NAN, 0.0)),
        joints: hand.rest_configuration(),
    };
    assert!(PosedHand::from_configuration(&hand, &shapes, &nan_base, LimitMode::Strict).is_err());

    let posed = PosedHand::from_configuration(&hand, &shapes, &cfg, LimitMode::Strict).unwrap();
    assert!(hand_cup_contacts(&g, &posed, -1.0).is_err());
    assert!(hand_cup_contacts(&g, &posed, f64::NAN).is_err());
    assert!(handle_relation(&g, &posed, f64::INFINITY).is_err());
    for s in [
        OpeningSettings {
            grid: 0,
            ..OpeningSettings::default()
        },
        OpeningSettings {
            max_height: 0.0,
            ..OpeningSettings::default()
        },
        OpeningSettings {
            covered_fraction: 1.5,
            ..OpeningSettings::default()
        },
    ] {
        assert!(matches!(
            opening_coverage(&g, &posed, &s),
            Err(GeometryError::InvalidSetting { .. })
        ));
    }
    assert!(
        HandShapes::new(
            &hand,
            &ShapeSettings {
                mesh_capsule_radius: 0.0,
                ..ShapeSettings::default()
            }
        )
        .is_err()
    );
}

#[test]
fn built_in_hands_get_one_shape_per_urdf_primitive() {
    for (hand, count) in [
        (builtin::human().unwrap(), 10),
        (builtin::three_finger().unwrap(), 10),
        (builtin::two_finger().unwrap(), 7),
    ] {
        let shapes = HandShapes::new(&hand, &ShapeSettings::default()).unwrap();
        assert_eq!(shapes.shapes.len(), count, "{}", hand.name());
        assert!(shapes.shapes.iter().all(|s| !s.approximated));
        let urdf: usize = hand.model.links().iter().map(|l| l.collisions.len()).sum();
        assert_eq!(urdf, count);
    }
}

const MESH_URDF: &str = r#"<?xml version="1.0"?>
<robot name="meshy">
  <link name="palm">
    <collision><geometry><mesh filename="palm.stl"/></geometry></collision>
  </link>
  <link name="a"><collision><geometry><mesh filename="a.stl"/></geometry></collision></link>
  <link name="b"><collision><geometry><mesh filename="b.stl"/></geometry></collision></link>
  <link name="c"><collision><geometry><mesh filename="c.stl"/></geometry></collision></link>
  <link name="d">
    <collision><geometry><mesh filename="d.stl"/></geometry></collision>
    <collision><origin xyz="0 0 0.01"/><geometry><sphere radius="0.005"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="palm"/><child link="a"/><origin xyz="0.03 0 0.04"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="palm"/><child link="c"/><origin xyz="-0.03 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="fixed">
    <parent link="a"/><child link="b"/><origin xyz="0 0 0.05"/>
  </joint>
  <joint name="j4" type="fixed">
    <parent link="c"/><child link="d"/><origin xyz="0 0 0.02"/>
  </joint>
</robot>"#;

#[test]
fn mesh_only_links_become_capsules_along_their_chains() {
    let model = prefgrasp_kinematics::HandModel::from_urdf_str(MESH_URDF).unwrap();
    let b = model.link_index("b").unwrap();
    let tips = [(b, Vector::new(0.0, 0.0, 0.03))];
    let settings = ShapeSettings {
        mesh_capsule_radius: 0.008,
        ..ShapeSettings::capsules()
    };
    let shapes = HandShapes::from_model(&model, &tips, &settings).unwrap();
    let of = |name: &str| -> Vec<LinkShape> {
        let i = model.link_index(name).unwrap();
        shapes
            .shapes
            .iter()
            .filter(|s| s.link == i)
            .copied()
            .collect()
    };
    // palm: one capsule per child joint
    let palm = of("palm");
    assert_eq!(palm.len(), 2);
    assert!(palm.iter().all(|s| s.approximated));
    match palm[0].primitive {
        Primitive::Capsule {
            radius,
            half_length,
        } => {
            assert_eq!(radius, 0.008);
            assert_abs_diff_eq!(half_length, 0.025, epsilon = 1e-15);
        }
        p => panic!("{p:?}"),
    }
    // the capsule's axis runs from the link origin to the joint origin
    let a_end = palm[0].origin.transform_point(Vector::new(0.0, 0.0, 0.025));
    assert_vec(a_end, Vector::new(0.03, 0.0, 0.04), 1e-12);
    let a_start = palm[0]
        .origin
        .transform_point(Vector::new(0.0, 0.0, -0.025));
    assert_vec(a_start, Vector::ZERO, 1e-12);
    // a: to its child b; b: to the fingertip; c: to d
    assert_eq!(of("a").len(), 1);
    let bs = of("b");
    assert_eq!(bs.len(), 1);
    assert_vec(
        bs[0].origin.transform_point(Vector::new(0.0, 0.0, 0.015)),
        Vector::new(0.0, 0.0, 0.03),
        1e-12,
    );
    assert_eq!(of("c").len(), 1);
    // d has a primitive besides its mesh: only the primitive is used
    let ds = of("d");
    assert_eq!(ds.len(), 1);
    assert!(!ds[0].approximated);
    assert_eq!(ds[0].primitive, Primitive::Sphere { radius: 0.005 });
    // without fingertip targets, the leaf b becomes a sphere
    let shapes = HandShapes::from_model(&model, &[], &settings).unwrap();
    let bs: Vec<_> = shapes.shapes.iter().filter(|s| s.link == b).collect();
    assert_eq!(bs.len(), 1);
    assert_eq!(bs[0].primitive, Primitive::Sphere { radius: 0.008 });
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The bare signed distance is the surface point's, everywhere (the
    /// hand-worked cases above check the latter), and its sign is the
    /// body's containment test outside the handle.
    #[test]
    fn the_bare_signed_distance_is_the_surface_points(
        x in -0.12f64..0.12, y in -0.12f64..0.12, z in -0.03f64..0.14,
    ) {
        let g = geometry();
        let p = Vector::new(x, y, z);
        let full = g.solid.surface_point(p).distance;
        prop_assert!((g.solid.sdf(p) - full).abs() < 1e-12, "{} vs {}", g.solid.sdf(p), full);
        if g.solid.handle_surface_point(p).distance > 0.0 {
            prop_assert_eq!(g.solid.sdf(p) <= 0.0, g.solid.body_contains(p) || full == 0.0);
        }
    }

    /// The first hit of a ray lies on the cup's surface, and the ray's
    /// points before it are outside the cup.
    #[test]
    fn cup_ray_hits_lie_on_the_surface(
        ox in -0.3f64..0.3, oy in -0.3f64..0.3, oz in -0.2f64..0.4,
        tx in -0.08f64..0.08, ty in -0.08f64..0.08, tz in -0.01f64..0.11,
    ) {
        let g = geometry();
        let o = Vector::new(ox, oy, oz);
        prop_assume!(g.solid.surface_point(o).distance > 1e-3);
        let d = Vector::new(tx, ty, tz) - o;
        if let Some(t) = g.solid.cast(o, d) {
            let p = o + d * t;
            prop_assert!(g.solid.surface_point(p).distance.abs() < 1e-9,
                "hit at {p:?} is {} off the surface", g.solid.surface_point(p).distance);
            for k in 1..20 {
                let q = o + d * (t * k as f64 / 20.0);
                prop_assert!(g.solid.surface_point(q).distance > -1e-12);
            }
        } else {
            for k in 0..=50 {
                let q = o + d * (k as f64 / 50.0 * 3.0);
                prop_assert!(g.solid.surface_point(q).distance > -1e-12);
            }
        }
    }

    /// Primitive ray casts agree with the primitives' signed distances.
    #[test]
    fn primitive_ray_hits_lie_on_the_surface(
        kind in 0usize..4, ox in -1.0f64..1.0, oy in -1.0f64..1.0, oz in -1.0f64..1.0,
        tx in -0.05f64..0.05, ty in -0.05f64..0.05, tz in -0.05f64..0.05,
        rx in -3.0f64..3.0, ry in -3.0f64..3.0,
    ) {
        let prim = match kind {
            0 => Primitive::Box { half_extents: Vector::new(0.1, 0.15, 0.2) },
            1 => Primitive::Cylinder { radius: 0.12, half_length: 0.2 },
            2 => Primitive::Capsule { radius: 0.1, half_length: 0.15 },
            _ => Primitive::Sphere { radius: 0.18 },
        };
        let rot = Rotation::from_rotation_x(rx) * Rotation::from_rotation_y(ry);
        let pose = Pose::from_parts(Vector::new(0.01, -0.02, 0.03), rot);
        let s = PlacedShape::new(pose, prim, None);
        let o = Vector::new(ox, oy, oz);
        prop_assume!(s.signed_distance(o) > 1e-3);
        // a target inside the primitive, so the ray must hit
        let d = pose.transform_point(Vector::new(tx, ty, tz)) - o;
        let t = s.cast(o, d);
        prop_assert!(t.is_some(), "a ray through a point inside {prim:?} missed");
        let t = t.unwrap();
        prop_assert!(s.signed_distance(o + d * t).abs() < 1e-9);
    }

    /// The culled contact and clearance search finds what checking every
    /// hand shape against every cup piece finds.
    #[test]
    fn culled_contacts_match_brute_force(
        kind in 0usize..4, x in -0.12f64..0.12, y in -0.12f64..0.12, z in -0.03f64..0.14,
        rx in -3.0f64..3.0, ry in -3.0f64..3.0, margin in 0.0f64..0.01,
    ) {
        use prefgrasp_kinematics::parry3d_f64::query;
        let g = geometry();
        let prim = match kind {
            0 => Primitive::Box { half_extents: Vector::new(0.01, 0.015, 0.02) },
            1 => Primitive::Cylinder { radius: 0.009, half_length: 0.02 },
            2 => Primitive::Capsule { radius: 0.008, half_length: 0.015 },
            _ => Primitive::Sphere { radius: 0.012 },
        };
        let rot = Rotation::from_rotation_x(rx) * Rotation::from_rotation_y(ry);
        let s = PlacedShape::new(Pose::from_parts(Vector::new(x, y, z), rot), prim, None);
        let (hp, corr) = prim.to_parry();
        let hpose = corr.map_or(s.pose, |c| s.pose * c);
        let mut brute = f64::INFINITY;
        for p in &g.pieces {
            // the same parry queries the implementation makes
            let d = match query::contact(&p.pose, &*p.shape, &hpose, hp.as_shape(), margin).unwrap() {
                Some(c) => c.dist,
                None => query::distance(&p.pose, &*p.shape, &hpose, hp.as_shape()).unwrap().distance,
            };
            brute = brute.min(d);
        }
        let r = hand_cup_contacts(&g, &shapes_hand(vec![s]), margin).unwrap();
        // pieces sharing a nearest edge differ by GJK round-off only: a
        // piece culled by its lower bound may be 1e-9 m nearer by parry3d's
        // GJK on a cylinder (found by a random case: 1.04e-9 at 65 mm)
        prop_assert!((r.min_distance - brute).abs() < 1e-8,
            "culled {} vs brute force {}", r.min_distance, brute);
        prop_assert_eq!(r.contacts.is_empty(), brute > margin);
    }

    /// Every pixel of a rendered image equals the nearest hit of its own
    /// ray over all solids, cast one by one (the pixel windows and depth
    /// tests drop nothing), including solids beside and behind the camera.
    #[test]
    fn renders_match_per_pixel_brute_force(
        ex in -0.4f64..0.4, ey in -0.4f64..0.4, ez in -0.2f64..0.5,
        tx in -0.05f64..0.05, ty in -0.05f64..0.05, tz in 0.0f64..0.1,
        px in -0.1f64..0.1, py in -0.1f64..0.1, pz in -0.1f64..0.2, rx in -3.0f64..3.0,
    ) {
        let g = geometry();
        let eye = Vector::new(ex, ey, ez);
        prop_assume!(g.solid.surface_point(eye).distance > 1e-3);
        let cam = Camera::look_at(eye, Vector::new(tx, ty, tz), Vector::new(0.3, 0.1, 1.0));
        prop_assume!(cam.is_ok());
        let cam = cam.unwrap();
        let shapes = [
            PlacedShape::new(Pose::from_parts(Vector::new(px, py, pz), Rotation::from_rotation_x(rx)),
                Primitive::Box { half_extents: Vector::new(0.03, 0.01, 0.02) }, None),
            PlacedShape::new(Pose::from_parts(Vector::new(py, pz, px), Rotation::from_rotation_y(rx)),
                Primitive::Cylinder { radius: 0.02, half_length: 0.04 }, None),
            PlacedShape::new(Pose::from_translation(Vector::new(pz, px, py)),
                Primitive::Capsule { radius: 0.015, half_length: 0.03 }, None),
            // a sphere enclosing the eye's side: partly behind the camera
            PlacedShape::new(Pose::from_translation(eye + Vector::new(0.0, 0.0, 0.05)),
                Primitive::Sphere { radius: 0.045 }, None),
        ];
        prop_assume!(shapes.iter().all(|s| s.signed_distance(eye) > 1e-6));
        let mut scene = Scene::new();
        scene.add_cup(&g);
        for s in &shapes {
            scene.add_primitive(s.pose, s.primitive).unwrap();
        }
        let settings = RenderSettings::with_fov(24, 20, 1.2).unwrap();
        let img = Renderer::new(settings).unwrap().render(&scene, &cam).unwrap();
        for v in 0..20 {
            for u in 0..24 {
                let dw = cam.pose.rotation * pixel_dir(&settings.intrinsics, u, v);
                let mut best = g.solid.cast(eye, dw).unwrap_or(f64::INFINITY);
                for s in &shapes {
                    if let Some(t) = s.cast(eye, dw) {
                        best = best.min(t);
                    }
                }
                let got = img.depth[v * 24 + u];
                prop_assert!(got == best || (got - best).abs() < 1e-12,
                    "pixel {u},{v}: rendered {got}, brute force {best}");
            }
        }
    }
}

/// A renderer keeps the casts of the last object it saw: a stream of
/// images of primitives moving in front of, into and behind one cup, from
/// two cameras, each the same (depth and labels, to the bit) as a fresh
/// renderer's, and as the nearer of the shapes' image without the cup and
/// the cup's image alone, pixel by pixel.
#[test]
fn kept_object_casts_render_what_fresh_casts_render() {
    let g = geometry();
    let settings = RenderSettings::with_fov(40, 30, 0.7).unwrap();
    let kept = Renderer::new(settings).unwrap();
    let cams = [
        Camera::look_at(
            Vector::new(0.3, -0.25, 0.2),
            Vector::new(0.0, 0.0, 0.05),
            Vector::Z,
        )
        .unwrap(),
        Camera::look_at(
            Vector::new(-0.2, 0.1, 0.45),
            Vector::new(0.0, 0.0, 0.04),
            Vector::Z,
        )
        .unwrap(),
    ];
    let (mut in_front, mut behind) = (0, 0);
    for (c, cam) in cams.iter().enumerate() {
        let mut alone = Scene::new();
        alone.add_cup(&g);
        let cup = Renderer::new(settings)
            .unwrap()
            .render(&alone, cam)
            .unwrap();
        for k in 0..12 {
            let t = k as f64 / 11.0;
            let mut shapes = Scene::new();
            shapes
                .add_primitive(
                    Pose::from_translation(Vector::new(
                        0.06 - 0.12 * t,
                        -0.05 + 0.1 * t,
                        0.03 + 0.06 * t,
                    )),
                    Primitive::Capsule {
                        radius: 0.01,
                        half_length: 0.05,
                    },
                )
                .unwrap()
                .add_primitive(
                    Pose::from_translation(Vector::new(0.0, 0.02 * t, 0.12 - 0.08 * t)),
                    Primitive::Sphere { radius: 0.015 },
                )
                .unwrap();
            let front = Renderer::new(settings)
                .unwrap()
                .render(&shapes, cam)
                .unwrap();
            let mut scene = shapes.clone();
            scene.add_cup(&g);
            let a = kept.render(&scene, cam).unwrap();
            let b = Renderer::new(settings)
                .unwrap()
                .render(&scene, cam)
                .unwrap();
            assert_eq!(a.labels, b.labels, "camera {c} image {k}");
            assert_eq!(
                a.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                b.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                "camera {c} image {k}"
            );
            for i in 0..a.depth.len() {
                let (dh, dc) = (front.depth[i], cup.depth[i]);
                let (want, label) = if dh < dc {
                    (dh, front.labels[i])
                } else if dc < dh {
                    (dc, PixelLabel::Cup)
                } else {
                    continue;
                };
                assert_eq!(
                    a.depth[i].to_bits(),
                    want.to_bits(),
                    "camera {c} image {k} pixel {i}"
                );
                assert_eq!(a.labels[i], label, "camera {c} image {k} pixel {i}");
                if dh.is_finite() && dc.is_finite() {
                    if dh < dc {
                        in_front += 1;
                    } else {
                        behind += 1;
                    }
                }
            }
        }
    }
    // both orders were seen many times
    assert!(
        in_front > 100 && behind > 100,
        "{in_front} in front, {behind} behind"
    );
}
