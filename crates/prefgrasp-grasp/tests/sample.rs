//! The grasp sampler (issue 31): candidates as documented, every kept grasp
//! executed without penetration and holding, the same result on any number
//! of threads, and the early-exit holding verdict equal to the full one.

use prefgrasp_geometry::*;
use prefgrasp_grasp::sample::candidate;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{Hand, LimitMode};

fn cup() -> GraspObject {
    GraspObject::Cup(CupGeometry::new(&Cup::default()).expect("valid cup"))
}

fn shapes(hand: &Hand) -> HandShapes {
    HandShapes::new(hand, &ShapeSettings::default()).expect("shapes")
}

fn small(seed: u64) -> SamplerSettings {
    SamplerSettings {
        seed,
        candidates: 600,
        target: 0,
        batch: 128,
        ..SamplerSettings::default()
    }
}

#[test]
fn candidates_face_the_surface_as_documented() {
    let object = cup();
    let s = SamplerSettings::default();
    let mut drawn = 0;
    for i in 0..300 {
        let Some(c) = candidate(&object, &s, 3, i).expect("valid settings") else {
            continue;
        };
        drawn += 1;
        assert_eq!(c.index, i);
        // the same candidate again: its own stream
        assert_eq!(
            candidate(&object, &s, 3, i).expect("valid test input"),
            Some(c)
        );
        let sp = object.as_ref().surface_point(c.surface_point);
        assert!(sp.distance.abs() < 1e-6, "on the surface: {}", sp.distance);
        let dir = c.attributes.palm_direction();
        let angle = dir.dot(-sp.normal).clamp(-1.0, 1.0).acos();
        assert!(angle <= s.tilt + 1e-9, "tilt {angle} > {}", s.tilt);
        assert!(c.forward.dot(dir).abs() < 1e-9 && (c.forward.length() - 1.0).abs() < 1e-9);
        let behind = (c.surface_point - c.attributes.palm_centre()).dot(dir);
        assert!(
            (s.standoff[0] - 1e-9..=s.standoff[1] + 1e-9).contains(&behind),
            "standoff {behind}"
        );
        for &k in &c.attributes.closures()[..3] {
            assert!((s.preshape[0]..=s.preshape[1]).contains(&k));
        }
    }
    assert!(drawn >= 290, "the cup is hit: {drawn}/300");
    // a different seed, different candidates
    let other = SamplerSettings { seed: 9, ..s };
    assert_ne!(
        candidate(&object, &s, 3, 0).expect("valid test input"),
        candidate(&object, &other, 3, 0).expect("valid test input")
    );
}

#[test]
fn kept_grasps_hold_do_not_penetrate_and_do_not_depend_on_threads() {
    let hand = builtin::three_finger().expect("hand");
    let shapes = shapes(&hand);
    let object = cup();
    let mass = ObjectMass::of_object(&object, CERAMIC_DENSITY).expect("mass");
    let one = sample_grasps(
        &hand,
        &shapes,
        &object,
        &mass,
        &SamplerSettings {
            threads: 1,
            ..small(3)
        },
    )
    .expect("sampled");
    let two = sample_grasps(
        &hand,
        &shapes,
        &object,
        &mass,
        &SamplerSettings {
            threads: 2,
            batch: 97,
            ..small(3)
        },
    )
    .expect("sampled");
    assert_eq!(one.grasps, two.grasps, "same grasps on 1 and 2 threads");
    assert_eq!(one.candidates, 600);
    assert_eq!(
        one.missed + one.failed + one.under_floor + one.loose + one.dropped + one.held,
        one.candidates,
        "every candidate counted once"
    );
    assert!(one.held >= 10, "some grasps hold: {}", one.held);
    assert_eq!(one.grasps.len(), one.held);
    for g in &one.grasps {
        assert!(g.resistance.holds && g.resistance.min_scale >= 1.0);
        assert!(g.executed.report.max_penetration <= 5e-4);
        assert!(g.executed.report.contacts.len() >= 2);
        // the kept verdict is the full test's
        let full = object_wrench_resistance(
            &object,
            &g.executed.report.contacts,
            &mass,
            &ResistanceSettings::default(),
        )
        .expect("valid test input");
        assert_eq!(full, g.resistance);
        let a = hand
            .attributes_with(&g.executed.configuration, LimitMode::Clamp)
            .expect("valid test input");
        assert_eq!(a, g.attributes);
    }
    // a target keeps the first held grasps in candidate order
    let first = sample_grasps(
        &hand,
        &shapes,
        &object,
        &mass,
        &SamplerSettings {
            target: 5,
            ..small(3)
        },
    )
    .expect("sampled");
    assert_eq!(first.grasps[..], one.grasps[..5]);
    assert!(first.candidates < one.candidates || one.held <= 5);
}

#[test]
fn the_early_verdict_equals_the_full_test() {
    let hand = builtin::two_finger().expect("hand");
    let shapes = shapes(&hand);
    let object = cup();
    let mass = ObjectMass::of_object(&object, CERAMIC_DENSITY).expect("mass");
    let s = small(5);
    let (mut held, mut dropped) = (0, 0);
    for i in 0..150 {
        let Some(c) = candidate(&object, &s, 2, i).expect("valid test input") else {
            continue;
        };
        let plan = hand
            .configuration_from_attributes(&c.attributes, c.forward, LimitMode::Clamp)
            .expect("valid test input");
        let Ok(g) = execute_grasp(&hand, &shapes, &object, &plan, &s.grasp) else {
            continue;
        };
        let contacts = &g.report.contacts;
        let full = object_wrench_resistance(&object, contacts, &mass, &s.resistance)
            .expect("valid test input");
        let early = object_wrench_resistance_if_held(&object, contacts, &mass, &s.resistance)
            .expect("valid test input");
        match early {
            Some(r) => {
                assert_eq!(r, full);
                held += 1;
            }
            None => {
                assert!(!full.holds);
                dropped += 1;
            }
        }
    }
    assert!(held >= 1 && dropped >= 10, "held {held}, dropped {dropped}");
}

#[test]
fn bad_settings_are_named() {
    let hand = builtin::two_finger().expect("hand");
    let shapes = shapes(&hand);
    let object = cup();
    let mass = ObjectMass::of_object(&object, CERAMIC_DENSITY).expect("mass");
    let base = SamplerSettings::default();
    for (bad, field) in [
        (
            SamplerSettings {
                candidates: 0,
                ..base
            },
            "sampler.candidates",
        ),
        (SamplerSettings { batch: 0, ..base }, "sampler.batch"),
        (
            SamplerSettings {
                lateral: f64::NAN,
                ..base
            },
            "sampler.lateral",
        ),
        (
            SamplerSettings {
                standoff: [0.02, 0.01],
                ..base
            },
            "sampler.standoff",
        ),
        (SamplerSettings { tilt: 2.0, ..base }, "sampler.tilt"),
        (
            SamplerSettings {
                preshape: [0.5, 1.5],
                ..base
            },
            "sampler.preshape",
        ),
    ] {
        match sample_grasps(&hand, &shapes, &object, &mass, &bad) {
            Err(GraspError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let other = HandShapes::new(
        &builtin::human().expect("valid test input"),
        &ShapeSettings::default(),
    )
    .expect("valid test input");
    assert!(matches!(
        sample_grasps(&hand, &other, &object, &mass, &small(1)),
        Err(GraspError::NoShapes { .. })
    ));
}

#[test]
fn with_a_table_no_kept_grasp_reaches_under_it() {
    let hand = builtin::two_finger().expect("hand");
    let shapes = shapes(&hand);
    let object = cup();
    let mass = ObjectMass::of_object(&object, CERAMIC_DENSITY).expect("mass");
    // the cup stands on its bottom, the object frame's z = 0
    let floor = 0.0;
    let free = sample_grasps(&hand, &shapes, &object, &mass, &small(5)).expect("sampled");
    let table = sample_grasps(
        &hand,
        &shapes,
        &object,
        &mass,
        &SamplerSettings {
            floor: Some(floor),
            ..small(5)
        },
    )
    .expect("sampled");
    assert_eq!(free.under_floor, 0);
    // about half the outward directions point below the cup's equator
    assert!(
        table.under_floor >= table.candidates / 4,
        "{} of {} under the table",
        table.under_floor,
        table.candidates
    );
    assert!(table.held >= 5 && table.held < free.held);
    let lowest = |c: &prefgrasp_kinematics::HandConfiguration| {
        let posed =
            PosedHand::from_configuration(&hand, &shapes, c, LimitMode::Clamp).expect("posed");
        posed
            .shapes
            .iter()
            .map(|s| s.centre.z - s.radius)
            .fold(f64::INFINITY, f64::min)
    };
    for g in &table.grasps {
        // the bounding spheres are conservative: checked exactly below
        for c in [&g.planned, &g.executed.configuration] {
            let posed =
                PosedHand::from_configuration(&hand, &shapes, c, LimitMode::Clamp).expect("posed");
            for s in &posed.shapes {
                let slab = PlacedShape::new(
                    prefgrasp_kinematics::Pose::from_translation(
                        prefgrasp_kinematics::Vector::new(s.centre.x, s.centre.y, floor - 1.0),
                    ),
                    Primitive::Box {
                        half_extents: prefgrasp_kinematics::Vector::new(1.0, 1.0, 1.0),
                    },
                    None,
                );
                assert!(
                    s.distance_to(&slab) > 0.0,
                    "a kept grasp reaches under the table (lowest bound {:.4})",
                    lowest(c)
                );
            }
        }
    }
    // every grasp kept with the table is one kept without it (the same
    // candidate stream), in the same order
    let mut k = 0;
    for g in &table.grasps {
        while k < free.grasps.len() && free.grasps[k].candidate != g.candidate {
            k += 1;
        }
        assert!(k < free.grasps.len(), "a table grasp the free run lacks");
    }
}
