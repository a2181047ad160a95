//! Settling seeded random grasps against the outcomes recorded with the
//! previous clearance oracle (parry3d's GJK less a 10 µm margin, commit
//! aaf619c): the faster oracle of issue 13 must give the same contacts
//! within the contact tolerance.
//!
//! `PREFGRASP_RECORD_SETTLE=1 cargo test -p prefgrasp-geometry --test
//! settle_reference` rewrites `tests/data/settle_reference.json`.

use prefgrasp_geometry::*;
use prefgrasp_grasp::*;
use prefgrasp_kinematics::builtin;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Rotation, Vector};
use serde::{Deserialize, Serialize};

const TOL: f64 = 1e-4;
const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/settle_reference.json"
);

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Side grasps all around the body (the handle included), top grasps over
/// the opening and the rim, grasps from below the bottom.
fn grasps(hand: &Hand, n: usize, seed: u64) -> Vec<HandConfiguration> {
    let mut rng = Rng(seed);
    let mut out = Vec::new();
    while out.len() < n {
        let kind = rng.next();
        let az = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
        let out_dir = Vector::new(az.cos(), az.sin(), 0.0);
        let standoff = rng.range(-0.005, 0.06);
        let closures = [
            rng.range(0.1, 0.95),
            rng.range(0.1, 0.95),
            rng.range(0.1, 0.95),
        ];
        let (dir, centre, forward) = if kind < 0.6 {
            let z = rng.range(0.02, 0.09);
            (
                -out_dir,
                out_dir * (0.04 + standoff) + Vector::Z * z,
                Vector::Z,
            )
        } else if kind < 0.9 {
            let r = rng.range(0.0, 0.045);
            (
                -Vector::Z,
                out_dir * r + Vector::Z * (0.1 + standoff),
                Vector::new(-az.sin(), az.cos(), 0.0),
            )
        } else {
            (
                Vector::Z,
                Vector::Z * (-standoff.abs()),
                Vector::new(-az.sin(), az.cos(), 0.0),
            )
        };
        let Ok(a) = GraspAttributes::new(dir, centre, closures) else {
            continue;
        };
        if let Ok(c) = hand.configuration_from_attributes(&a, forward, LimitMode::Strict) {
            out.push(c);
        }
    }
    out
}

/// One grasp's outcome.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Outcome {
    hand: String,
    /// `None` when settling failed (the error's text then).
    report: Option<SettleReport>,
    error: Option<String>,
    /// The executed fingertip points (object frame).
    tips: Vec<Vector>,
}

fn outcomes() -> Vec<Outcome> {
    let cup = CupGeometry::new(&Cup::default()).expect("default cup");
    let settings = SettleSettings {
        measure_plan: false,
        ..SettleSettings::default()
    };
    let mut out = Vec::new();
    for (hand, seed) in [
        (builtin::three_finger().expect("hand"), 13),
        (builtin::two_finger().expect("hand"), 31),
    ] {
        let sh = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        for planned in grasps(&hand, 40, seed) {
            match settle(&hand, &sh, &cup, &planned, &settings) {
                Ok(s) => {
                    let posed = PosedHand::from_configuration(
                        &hand,
                        &sh,
                        &s.configuration,
                        LimitMode::Clamp,
                    )
                    .expect("posed");
                    out.push(Outcome {
                        hand: hand.name().to_owned(),
                        report: Some(s.report),
                        error: None,
                        tips: posed.fingertips.clone(),
                    });
                }
                Err(e) => out.push(Outcome {
                    hand: hand.name().to_owned(),
                    report: None,
                    error: Some(e.to_string()),
                    tips: Vec::new(),
                }),
            }
        }
    }
    out
}

#[test]
fn random_grasps_settle_as_with_the_previous_oracle() {
    let now = outcomes();
    if std::env::var_os("PREFGRASP_RECORD_SETTLE").is_some() {
        std::fs::write(FIXTURE, serde_json::to_string_pretty(&now).expect("json")).expect("write");
        return;
    }
    let then: Vec<Outcome> =
        serde_json::from_str(&std::fs::read_to_string(FIXTURE).expect("fixture")).expect("parse");
    assert_eq!(now.len(), then.len());
    let mut worst_tip = 0.0_f64;
    let mut worst_retreat = 0.0_f64;
    for (i, (a, b)) in now.iter().zip(&then).enumerate() {
        assert_eq!(a.hand, b.hand);
        assert_eq!(
            a.error.is_some(),
            b.error.is_some(),
            "grasp {i}: {:?} vs {:?}",
            a.error,
            b.error
        );
        let (Some(ra), Some(rb)) = (&a.report, &b.report) else {
            continue;
        };
        let dr = (ra.palm_retreat - rb.palm_retreat).abs();
        worst_retreat = worst_retreat.max(dr);
        // the retreat searches are bisections to a quarter of the
        // tolerance over a yes/no clearance, and the new wall prisms hold
        // the inner wall (the old ones stood up to 43 µm inside it): the
        // palm may stop up to two tolerances apart (seen: 0.16 mm)
        assert!(
            dr <= 2.0 * TOL,
            "grasp {i}: retreat {} vs {}",
            ra.palm_retreat,
            rb.palm_retreat
        );
        assert!(
            ra.max_penetration <= 1e-4,
            "grasp {i}: penetration {}",
            ra.max_penetration
        );
        for (f, (fa, fb)) in ra.fingers.iter().zip(&rb.fingers).enumerate() {
            assert_eq!(
                fa.contact.is_some(),
                fb.contact.is_some(),
                "grasp {i} finger {f}: {fa:?} vs {fb:?}"
            );
            if let (Some(ca), Some(cb)) = (fa.contact, fb.contact) {
                assert!(ca.distance.abs() <= TOL, "grasp {i} finger {f}: {ca:?}");
                assert!(cb.distance.abs() <= TOL, "grasp {i} finger {f}: {cb:?}");
            }
        }
        for (k, (ta, tb)) in a.tips.iter().zip(&b.tips).enumerate() {
            let d = (*ta - *tb).length();
            worst_tip = worst_tip.max(d);
            // the palm's retreat, and each finger stopping within the
            // tolerance of the cup (seen: 0.25 mm)
            assert!(
                d <= 4.0 * TOL,
                "grasp {i} tip {k}: {ta:?} vs {tb:?} ({d} m apart)"
            );
        }
    }
    eprintln!(
        "worst fingertip shift {worst_tip:.2e} m, worst retreat change {worst_retreat:.2e} m"
    );
}

/// A warm settle (hinted by the previous control cycle's settle of a
/// nearby plan) against a cold settle of the same plan: the same outcome,
/// retreats within the quarter tolerance both searches resolve, the same
/// fingers in contact, contacts within the tolerance, fingertips close.
#[test]
fn warm_settles_agree_with_cold_ones() {
    let cup = CupGeometry::new(&Cup::default()).expect("default cup");
    let settings = SettleSettings {
        measure_plan: false,
        ..SettleSettings::default()
    };
    let mut hinted_with_retreat = 0;
    for (hand, seed) in [
        (builtin::three_finger().expect("hand"), 5),
        (builtin::two_finger().expect("hand"), 6),
    ] {
        let sh = HandShapes::new(&hand, &ShapeSettings::default()).expect("shapes");
        let mut rng = Rng(seed + 100);
        for (i, before) in grasps(&hand, 30, seed).into_iter().enumerate() {
            let Ok(previous) = settle(&hand, &sh, &cup, &before, &settings) else {
                continue;
            };
            // the next cycle's plan: the palm moved by up to 1 mm, every
            // joint by up to 0.01 rad
            let mut next = before.clone();
            next.base.translation += Vector::new(
                rng.range(-1e-3, 1e-3),
                rng.range(-1e-3, 1e-3),
                rng.range(-1e-3, 1e-3),
            );
            let limits = hand.model.dof_limits();
            for (q, l) in next.joints.iter_mut().zip(&limits) {
                *q = l.clamp(*q + rng.range(-0.01, 0.01));
            }
            let cold = settle(&hand, &sh, &cup, &next, &settings);
            let warm = settle_warm(&hand, &sh, &cup, &next, &settings, Some(&previous.report));
            let (cold, warm) = match (cold, warm) {
                (Ok(c), Ok(w)) => (c, w),
                (Err(a), Err(b)) => {
                    assert_eq!(a.to_string(), b.to_string(), "grasp {i}");
                    continue;
                }
                (a, b) => panic!("grasp {i}: cold {:?} vs warm {:?}", a.err(), b.err()),
            };
            if previous.report.palm_retreat > 0.0 {
                hinted_with_retreat += 1;
            }
            let (rc, rw) = (cold.report.palm_retreat, warm.report.palm_retreat);
            assert!(
                (rc - rw).abs() <= 0.25 * TOL + 1e-12,
                "grasp {i}: retreat cold {rc} warm {rw}"
            );
            assert!(warm.report.max_penetration <= 1e-4, "grasp {i}");
            for (f, (fc, fw)) in cold
                .report
                .fingers
                .iter()
                .zip(&warm.report.fingers)
                .enumerate()
            {
                assert_eq!(
                    fc.contact.is_some(),
                    fw.contact.is_some(),
                    "grasp {i} finger {f}: cold {fc:?} warm {fw:?}"
                );
                if let Some(c) = fw.contact {
                    assert!(c.distance.abs() <= TOL, "grasp {i} finger {f}: {c:?}");
                }
            }
            let tips = |c: &HandConfiguration| {
                PosedHand::from_configuration(&hand, &sh, c, LimitMode::Clamp)
                    .expect("posed")
                    .fingertips
            };
            for (k, (a, b)) in tips(&cold.configuration)
                .iter()
                .zip(&tips(&warm.configuration))
                .enumerate()
            {
                assert!(
                    (*a - *b).length() <= 2.0 * TOL,
                    "grasp {i} tip {k}: {a:?} vs {b:?}"
                );
            }
        }
    }
    // the hint only matters where the palm had to back off
    assert!(
        hinted_with_retreat >= 10,
        "{hinted_with_retreat} hinted grasps"
    );
}

/// The next control cycle's plan: the palm moved by up to `mm` millimetres
/// and turned by up to `mm / 100` rad about a random axis, every joint
/// moved by up to `mm / 100` rad.
fn nudged(hand: &Hand, plan: &HandConfiguration, rng: &mut Rng, mm: f64) -> HandConfiguration {
    let mut next = plan.clone();
    let d = 1e-3 * mm;
    next.base.translation += Vector::new(rng.range(-d, d), rng.range(-d, d), rng.range(-d, d));
    let axis = Vector::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    );
    let turn = Rotation::from_axis_angle(axis.normalize_or(Vector::Z), rng.range(-0.01, 0.01) * mm);
    next.base.rotation = (turn * next.base.rotation).normalize();
    let limits = hand.model.dof_limits();
    for (q, l) in next.joints.iter_mut().zip(&limits) {
        *q = l.clamp(*q + rng.range(-0.01, 0.01) * mm);
    }
    next
}

/// A stream of nearby plans settled from the memory of the previous settle
/// ([`settle_remembering`]) against the same stream settled from the
/// previous report ([`settle_warm`]): the same settles to the bit (the
/// certificates reused give the answers fresh queries give), with fewer
/// scan queries. A memory of a far plan (another grasp) or of the other
/// hand changes nothing either.
#[test]
fn remembered_settles_equal_warm_ones_with_fewer_queries() {
    let cup = CupGeometry::new(&Cup::default()).expect("default cup");
    let settings = SettleSettings {
        measure_plan: false,
        ..SettleSettings::default()
    };
    let three = builtin::three_finger().expect("hand");
    let two = builtin::two_finger().expect("hand");
    let sh3 = HandShapes::new(&three, &ShapeSettings::default()).expect("shapes");
    let sh2 = HandShapes::new(&two, &ShapeSettings::default()).expect("shapes");
    let mut other_hand_memory = None;
    for (hand, sh, seed) in [(&three, &sh3, 41), (&two, &sh2, 42)] {
        let mut rng = Rng(seed + 7);
        let (mut with_memory, mut hint_only, mut compared) = (0usize, 0usize, 0usize);
        let starts = grasps(hand, 12, seed);
        let mut far: Option<SettleMemory> = None;
        for (i, start) in starts.iter().enumerate() {
            let mut plan = start.clone();
            let mut report: Option<SettleReport> = None;
            let mut memory: Option<SettleMemory> = None;
            for cycle in 0..8 {
                let warm = settle_warm(hand, sh, &cup, &plan, &settings, report.as_ref());
                let hinted = report.as_ref().map(SettleMemory::from);
                let bare = settle_remembering(hand, sh, &cup, &plan, &settings, hinted.as_ref());
                let remembered =
                    settle_remembering(hand, sh, &cup, &plan, &settings, memory.as_ref());
                match (warm, bare, remembered) {
                    (Ok(w), Ok((b, bm)), Ok((r, rm))) => {
                        assert_eq!(w, r, "grasp {i} cycle {cycle}: warm vs remembered");
                        assert_eq!(w, b, "grasp {i} cycle {cycle}: warm vs hinted");
                        hint_only += bm.scan_queries();
                        with_memory += rm.scan_queries();
                        compared += 1;
                        // a memory of a far plan (valid, mostly useless) and
                        // one of the other hand (ignored but for its retreat
                        // hint) settle as the hint alone does
                        for (what, m) in [("far plan", &far), ("other hand", &other_hand_memory)] {
                            let Some(m) = m else { continue };
                            let (x, _) =
                                settle_remembering(hand, sh, &cup, &plan, &settings, Some(m))
                                    .expect("settles as above");
                            let hint = m.palm_retreat().map(|r| SettleReport {
                                palm_retreat: r,
                                ..w.report.clone()
                            });
                            let y = settle_warm(hand, sh, &cup, &plan, &settings, hint.as_ref())
                                .expect("settles as above");
                            assert_eq!(x, y, "grasp {i} cycle {cycle}: memory of the {what}");
                        }
                        report = Some(r.report);
                        memory = Some(rm);
                    }
                    (Err(a), Err(b), Err(c)) => {
                        assert_eq!(a.to_string(), b.to_string());
                        assert_eq!(a.to_string(), c.to_string());
                        break;
                    }
                    (a, b, c) => panic!(
                        "grasp {i} cycle {cycle}: {:?} / {:?} / {:?}",
                        a.err(),
                        b.err(),
                        c.err()
                    ),
                }
                plan = nudged(hand, &plan, &mut rng, 1.0);
            }
            far = memory;
        }
        eprintln!(
            "{}: {compared} settles, scan queries {hint_only} from reports, {with_memory} from memories",
            hand.name()
        );
        assert!(compared >= 40, "{compared} settles compared");
        assert!(
            (with_memory as f64) < 0.8 * hint_only as f64,
            "memories saved too little: {with_memory} vs {hint_only}"
        );
        other_hand_memory = far;
    }
}
