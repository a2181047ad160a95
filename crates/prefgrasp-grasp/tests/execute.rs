//! The grasping execution (issue 30): approach to contact, close every
//! finger to contact (with breakaway), squeeze; checked against an
//! independent contact query, the joint limits and the settle of the same
//! plans.

use prefgrasp_geometry::*;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector};

const TOL: f64 = 1e-4;

fn cup() -> CupGeometry {
    CupGeometry::new(&Cup::default()).expect("valid cup")
}

fn shapes(hand: &Hand) -> HandShapes {
    HandShapes::new(hand, &ShapeSettings::default()).expect("shapes")
}

fn plan(
    hand: &Hand,
    dir: Vector,
    centre: Vector,
    closures: [f64; 3],
    forward: Vector,
) -> HandConfiguration {
    let a = GraspAttributes::new(dir, centre, closures).expect("valid attributes");
    hand.configuration_from_attributes(&a, forward, LimitMode::Strict)
        .expect("reachable")
}

/// Side grasps around the body: the palm facing the cup's axis from
/// azimuth `az`, its forward axis (thumb to fingers) tangent to the wall
/// and tilted by `tilt` toward the cup's axis, the palm centre `off` from
/// the axis, preshape `closure`.
fn side_plans(hand: &Hand) -> Vec<HandConfiguration> {
    let mut out = Vec::new();
    for (az, tilt) in [
        (-1.2, 0.0),
        (2.0, 0.2),
        (3.1, -0.3),
        (-2.4, 0.0),
        (-0.6, 0.4),
    ] {
        for (off, closure) in [(0.06, 0.6), (0.09, 0.2), (0.12, 0.4)] {
            let dir = Vector::new(-f64::cos(az), -f64::sin(az), 0.0);
            let tangent = Vector::new(-f64::sin(az), f64::cos(az), 0.0);
            let forward = tangent * f64::cos(tilt) + Vector::Z * f64::sin(tilt);
            let centre =
                Vector::new(f64::cos(az), f64::sin(az), 0.0) * off + Vector::new(0.0, 0.0, 0.05);
            out.push(plan(hand, dir, centre, [closure; 3], forward));
        }
    }
    out
}

fn contacts_of(
    hand: &Hand,
    sh: &HandShapes,
    cup: &CupGeometry,
    c: &HandConfiguration,
) -> ContactReport {
    let posed = PosedHand::from_configuration(hand, sh, c, LimitMode::Clamp).expect("posed");
    hand_cup_contacts(cup, &posed, TOL).expect("contacts")
}

fn hands() -> [Hand; 2] {
    [
        builtin::three_finger().expect("hand"),
        builtin::two_finger().expect("hand"),
    ]
}

#[test]
fn every_finger_closes_until_it_touches_or_reaches_its_limit() {
    let cup = cup();
    let (mut fingers, mut touching, mut grasps, mut two_or_more) = (0, 0, 0, 0);
    for hand in hands() {
        let sh = shapes(&hand);
        let limits = hand.model.dof_limits();
        for planned in side_plans(&hand) {
            let g = execute_grasp(&hand, &sh, &cup, &planned, &GraspSettings::default())
                .expect("executes");
            let after = contacts_of(&hand, &sh, &cup, &g.configuration);
            // no link deeper than half the tolerance (the bound is 0.5 mm)
            assert!(
                after.max_penetration <= 0.5 * TOL + 1e-6,
                "penetration {}",
                after.max_penetration
            );
            assert!((g.report.max_penetration - after.max_penetration).abs() < 1e-9);
            grasps += 1;
            let mut here = 0;
            for (fi, (f, r)) in hand.fingers.iter().zip(&g.report.fingers).enumerate() {
                fingers += 1;
                // the preshape is where closing starts: nothing opens it
                // further than the plan except the open-out
                assert!(g.preshape[fi] <= r.planned_closure + 1e-9);
                if let Some(c) = r.contact {
                    touching += 1;
                    here += 1;
                    assert!(c.distance.abs() <= TOL, "{}: {}", f.name, c.distance);
                    assert!(
                        after
                            .contacts
                            .iter()
                            .any(|k| k.link == Some(c.link) && k.distance.abs() <= TOL),
                        "{}: the independent query finds no contact at link {}",
                        f.name,
                        c.link
                    );
                } else {
                    // a finger that does not touch closed all the way:
                    // every driven joint at its closed value
                    let c_max = f.closure_limits.1;
                    for j in &f.joints {
                        let closed = j
                            .value(c_max)
                            .clamp(limits[j.dof].lower, limits[j.dof].upper);
                        assert!(
                            (g.configuration.joints[j.dof] - closed).abs() < 1e-6,
                            "{}: untouched joint {} at {} short of its closed {}",
                            f.name,
                            j.dof,
                            g.configuration.joints[j.dof],
                            closed
                        );
                    }
                }
            }
            if here >= 2 {
                two_or_more += 1;
            }
        }
    }
    let share = touching as f64 / fingers as f64;
    assert!(share >= 0.8, "only {touching} of {fingers} fingers touch");
    assert!(
        two_or_more as f64 >= 0.9 * grasps as f64,
        "only {two_or_more} of {grasps} grasps touch with two fingers or more"
    );
}

#[test]
fn a_plan_standing_off_advances_and_a_plan_inside_backs_out() {
    let cup = cup();
    for hand in hands() {
        let sh = shapes(&hand);
        // 18 cm of air between the palm centre and the wall: the open
        // fingertips (about 16.5 cm above the palm centre) stand clear
        let far = plan(
            &hand,
            Vector::new(0.0, 1.0, 0.0),
            Vector::new(0.0, -0.22, 0.05),
            [0.2; 3],
            Vector::X,
        );
        let reach = GraspSettings {
            max_advance: 0.2,
            ..GraspSettings::default()
        };
        let g = execute_grasp(&hand, &sh, &cup, &far, &reach).expect("executes");
        assert!(
            g.report.palm_retreat < -0.005,
            "advanced only {}",
            -g.report.palm_retreat
        );
        // the palm moved along its normal only
        let d = g.configuration.base.translation - far.base.translation;
        let normal = (d * (1.0 / d.length())).dot(Vector::new(0.0, 1.0, 0.0));
        assert!(normal > 1.0 - 1e-9, "moved off its normal: {normal}");
        // limited advance: nothing moves more than max_advance
        let capped = GraspSettings {
            max_advance: 0.002,
            ..GraspSettings::default()
        };
        let g = execute_grasp(&hand, &sh, &cup, &far, &capped).expect("executes");
        assert!(
            (g.report.palm_retreat + 0.002).abs() < 1e-9,
            "{}",
            g.report.palm_retreat
        );
        // the palm planned 2 cm inside the body
        let inside = plan(
            &hand,
            Vector::new(0.0, 1.0, 0.0),
            Vector::new(0.0, -0.02, 0.05),
            [0.3; 3],
            Vector::Z,
        );
        for approach in [GraspApproach::OpenOut, GraspApproach::Preshape] {
            let s = GraspSettings {
                approach,
                ..GraspSettings::default()
            };
            let g = execute_grasp(&hand, &sh, &cup, &inside, &s).expect("executes");
            assert!(
                g.report.palm_retreat > 0.005,
                "{approach:?}: {}",
                g.report.palm_retreat
            );
            let after = contacts_of(&hand, &sh, &cup, &g.configuration);
            assert!(after.max_penetration <= 0.5 * TOL + 1e-6);
        }
    }
}

#[test]
fn breakaway_lets_the_distal_joints_close_on() {
    let cup = cup();
    let mut further = 0;
    for hand in hands() {
        let sh = shapes(&hand);
        for planned in side_plans(&hand) {
            let on = execute_grasp(&hand, &sh, &cup, &planned, &GraspSettings::default())
                .expect("executes");
            let off = GraspSettings {
                breakaway: false,
                ..GraspSettings::default()
            };
            let off = execute_grasp(&hand, &sh, &cup, &planned, &off).expect("executes");
            // the same approach
            assert!((on.report.palm_retreat - off.report.palm_retreat).abs() < 1e-12);
            for (f, (a, b)) in hand
                .fingers
                .iter()
                .zip(on.report.fingers.iter().zip(&off.report.fingers))
            {
                // with breakaway, no joint closes less than at the first contact
                for j in &f.joints {
                    let dir = (j.closed - j.open).signum();
                    let gain =
                        dir * (on.configuration.joints[j.dof] - off.configuration.joints[j.dof]);
                    assert!(gain > -1e-9, "{}: joint {} opened by {gain}", f.name, j.dof);
                    if gain > 1e-3 {
                        further += 1;
                    }
                }
                assert!(a.closure >= b.closure - 1e-9);
            }
        }
    }
    assert!(
        further > 0,
        "breakaway closed no joint further than the first contact"
    );
}

#[test]
fn the_squeeze_target_lies_past_contact_within_the_limits() {
    let cup = cup();
    for hand in hands() {
        let sh = shapes(&hand);
        let limits = hand.model.dof_limits();
        let settings = GraspSettings::default();
        for planned in side_plans(&hand) {
            let g = execute_grasp(&hand, &sh, &cup, &planned, &settings).expect("executes");
            assert_eq!(g.squeeze_target.len(), g.configuration.joints.len());
            for (f, r) in hand.fingers.iter().zip(&g.report.fingers) {
                for j in &f.joints {
                    let (q, t) = (g.configuration.joints[j.dof], g.squeeze_target[j.dof]);
                    let lim = limits[j.dof];
                    assert!(t >= lim.lower - 1e-12 && t <= lim.upper + 1e-12);
                    if r.contact.is_some() {
                        let dir = (j.closed - j.open).signum();
                        let want = (q + dir * settings.squeeze).clamp(lim.lower, lim.upper);
                        assert!((t - want).abs() < 1e-12, "{}: {t} vs {want}", f.name);
                    } else {
                        assert_eq!(t, q, "{}: an untouched finger is not squeezed", f.name);
                    }
                }
            }
        }
    }
}

#[test]
fn the_grasping_execution_touches_more_than_settling() {
    let cup = cup();
    let (mut grasped, mut settled) = (0, 0);
    for hand in hands() {
        let sh = shapes(&hand);
        for planned in side_plans(&hand) {
            let g = execute_grasp(&hand, &sh, &cup, &planned, &GraspSettings::default())
                .expect("executes");
            let s =
                settle(&hand, &sh, &cup, &planned, &SettleSettings::default()).expect("executes");
            grasped += g.report.fingers_in_contact();
            settled += s.report.fingers_in_contact();
        }
    }
    assert!(
        grasped > settled,
        "grasping {grasped} vs settling {settled} fingers"
    );
}

#[test]
fn bad_input_is_rejected() {
    let cup = cup();
    let hand = builtin::three_finger().expect("hand");
    let sh = shapes(&hand);
    let planned = side_plans(&hand).remove(0);
    for bad in [
        GraspSettings {
            tolerance: f64::NAN,
            ..GraspSettings::default()
        },
        GraspSettings {
            tolerance: 0.0,
            ..GraspSettings::default()
        },
        GraspSettings {
            max_advance: -1.0,
            ..GraspSettings::default()
        },
        GraspSettings {
            squeeze: f64::INFINITY,
            ..GraspSettings::default()
        },
        GraspSettings {
            max_steps: 0,
            ..GraspSettings::default()
        },
        GraspSettings {
            open_samples: 0,
            ..GraspSettings::default()
        },
    ] {
        assert!(matches!(
            execute_grasp(&hand, &sh, &cup, &planned, &bad),
            Err(GraspError::InvalidSetting { .. })
        ));
    }
    let mut nan = planned.clone();
    nan.joints[0] = f64::NAN;
    assert!(execute_grasp(&hand, &sh, &cup, &nan, &GraspSettings::default()).is_err());
    let mut short = planned.clone();
    short.joints.pop();
    assert!(execute_grasp(&hand, &sh, &cup, &short, &GraspSettings::default()).is_err());
    let mut far_base = planned.clone();
    far_base.base.translation = Vector::new(f64::NAN, 0.0, 0.0);
    assert!(execute_grasp(&hand, &sh, &cup, &far_base, &GraspSettings::default()).is_err());
    // shapes of another hand: an answer or an error, never a panic
    let other = shapes(&builtin::two_finger().expect("hand"));
    let _ = execute_grasp(&hand, &other, &cup, &planned, &GraspSettings::default());
}

/// The back-off from a retreat hint ends as the search from the plan does:
/// clear, touching within the tolerance, at the same boundary when the clear
/// retreats form one interval, whatever the hint (at the boundary, short of
/// it, past it, or useless).
#[test]
fn a_retreat_hint_ends_at_the_boundary_the_cold_search_finds() {
    let cup = cup();
    let settings = GraspSettings {
        approach: GraspApproach::Preshape,
        ..GraspSettings::default()
    };
    let mut backed_off = 0;
    for hand in hands() {
        let sh = shapes(&hand);
        for planned in side_plans(&hand) {
            let cold = execute_grasp(&hand, &sh, &cup, &planned, &settings).expect("cold");
            let r = cold.report.palm_retreat;
            if r <= 0.0 {
                continue;
            }
            backed_off += 1;
            for hint in [r, r - 4e-3, r + 7e-3, 0.5 * r, 3.0 * r, -1.0, 1e3] {
                let warm = GraspExecution::new(&hand, &sh, (&cup).into(), &planned, &settings)
                    .expect("valid")
                    .retreat_hint(Some(hint))
                    .run()
                    .expect("warm");
                let rw = warm.report.palm_retreat;
                assert!(
                    (rw - r).abs() <= 0.5 * TOL,
                    "hint {hint:.4}: retreat {rw:.6} vs cold {r:.6}"
                );
                let c = contacts_of(&hand, &sh, &cup, &warm.configuration);
                assert!(
                    c.max_penetration <= 0.5 * TOL,
                    "hint {hint:.4}: {:.2e} deep",
                    c.max_penetration
                );
            }
        }
    }
    assert!(backed_off >= 5, "only {backed_off} plans backed off");
}
