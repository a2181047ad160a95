//! A random-command soak of `Assistant::assist` (ignored by default; `.ci/run`
//! runs it with `cargo test --test soak -- --ignored`).
//!
//! 10,000 seeded random configurations of the human hand — joints inside
//! their limits, at their limits and beyond them; wrist poses inside the
//! workspace, beyond it, far away and with the palm inside the cup — go
//! through `assist` on both built-in robot hands, once streaming (one
//! assistant, warm starts carried over) and once cold (warm starts forgotten
//! before every call). Every call must return either an `Assistance` whose
//! every proposal is inside the bounds with a unit palm direction, finite
//! joints within the robot's limits, finite features and a confidence in
//! (0, 1), or an error (the `AssistError` enum names it). The whole soak runs
//! twice from the same seed and must give bit-identical outputs.

use std::f64::consts::PI;
use std::fmt::Write as _;

use prefgrasp::control::prelude::SeedableRng;
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::control::rand::{Rng, RngExt};
use prefgrasp::kinematics::{
    GraspAttributes, Hand, HandConfiguration, LimitMode, Pose, Rotation, Vector, builtin,
};
use prefgrasp::prelude::*;
use prefgrasp::{AssistError, Assistance};

/// Random configurations of the soak (each goes through 2 hands x 2 modes).
const CONFIGURATIONS: usize = 10_000;
const SEED: u64 = 16;

/// Which part of the command space a configuration comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Region {
    /// Joints in their limits, the palm inside the workspace box.
    Inside,
    /// Joints at their limits (each at its lower or upper one).
    AtLimits,
    /// Joints beyond their limits (clamped by the library).
    BeyondLimits,
    /// The palm beyond the workspace box (up to 1 m out).
    BeyondWorkspace,
    /// The wrist far away (up to 1 km) with any orientation.
    FarAway,
    /// The palm centre inside the cup.
    InsideCup,
}

const REGIONS: [Region; 6] = [
    Region::Inside,
    Region::AtLimits,
    Region::BeyondLimits,
    Region::BeyondWorkspace,
    Region::FarAway,
    Region::InsideCup,
];

fn unit<R: Rng + ?Sized>(rng: &mut R) -> Vector {
    loop {
        let v = Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.length();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

fn rotation<R: Rng + ?Sized>(rng: &mut R) -> Rotation {
    loop {
        let q = [(); 4].map(|_| rng.random_range(-1.0..1.0));
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-3 && n <= 1.0 {
            return Rotation::from_xyzw(q[0] / n, q[1] / n, q[2] / n, q[3] / n);
        }
    }
}

/// Joint values for `region`: uniform inside the limits, at a limit, or up to
/// one range beyond one.
fn joints<R: Rng + ?Sized>(human: &Hand, region: Region, rng: &mut R) -> Vec<f64> {
    human
        .model
        .dof_limits()
        .iter()
        .map(|l| {
            let (lo, hi) = (l.lower.max(-PI), l.upper.min(PI));
            let span = hi - lo;
            match region {
                Region::AtLimits => {
                    if rng.random_bool(0.5) {
                        lo
                    } else {
                        hi
                    }
                }
                Region::BeyondLimits => {
                    let out = rng.random_range(1e-9..1.0) * span.max(0.1);
                    if rng.random_bool(0.5) {
                        lo - out
                    } else {
                        hi + out
                    }
                }
                _ => rng.random_range(lo..=hi),
            }
        })
        .collect()
}

/// One random operator configuration of the human hand.
fn configuration<R: Rng + ?Sized>(human: &Hand, region: Region, rng: &mut R) -> HandConfiguration {
    let q = joints(human, region, rng);
    if region == Region::FarAway {
        let t = unit(rng) * 10f64.powf(rng.random_range(0.0..3.0));
        return HandConfiguration {
            base: Pose::from_parts(t, rotation(rng)),
            joints: q,
        };
    }
    // Place the palm: a palm centre and direction, and the wrist that puts
    // the palm there with these joints.
    let centre = match region {
        Region::InsideCup => {
            // The default cup: radius 4 cm, height 10 cm, at the origin.
            let (r, phi) = (
                0.035 * rng.random::<f64>().sqrt(),
                rng.random_range(-PI..PI),
            );
            Vector::new(r * phi.cos(), r * phi.sin(), rng.random_range(0.005..0.1))
        }
        Region::BeyondWorkspace => loop {
            let inside = Vector::new(
                rng.random_range(-0.25..0.25),
                rng.random_range(-0.25..0.25),
                rng.random_range(0.02..0.35),
            );
            let out = inside + unit(rng) * rng.random_range(0.25..1.0);
            if out.x.abs() > 0.25 + 1e-6
                || out.y.abs() > 0.25 + 1e-6
                || !(0.02..=0.35).contains(&out.z)
            {
                break out;
            }
        },
        _ => Vector::new(
            rng.random_range(-0.25..0.25),
            rng.random_range(-0.25..0.25),
            rng.random_range(0.02..0.35),
        ),
    };
    let direction = unit(rng);
    let mut forward = unit(rng);
    if forward.cross(direction).length() < 1e-3 {
        forward = direction.any_orthonormal_vector();
    }
    let closures = human
        .role_closures(&human.model.neutral_configuration())
        .unwrap_or([0.0; 3]);
    let attributes =
        GraspAttributes::new(direction, centre, closures).expect("finite random attributes");
    let placed = human
        .configuration_from_attributes(&attributes, forward, LimitMode::Clamp)
        .expect("the human hand can be placed anywhere");
    // The wrist that puts the palm at `centre` for these joints.
    let root_from_palm = human
        .root_from_palm(&q, LimitMode::Clamp)
        .expect("root from palm");
    let palm = placed.base
        * human
            .root_from_palm(&placed.joints, LimitMode::Clamp)
            .expect("root from palm");
    HandConfiguration {
        base: palm * root_from_palm.inverse(),
        joints: q,
    }
}

/// The configuration is where its region says (a check of the generator).
fn check_region(human: &Hand, region: Region, c: &HandConfiguration) {
    let limits = human.model.dof_limits();
    let inside_limits = c
        .joints
        .iter()
        .zip(&limits)
        .all(|(v, l)| *v >= l.lower && *v <= l.upper);
    let at_limits = c
        .joints
        .iter()
        .zip(&limits)
        .all(|(v, l)| *v == l.lower.max(-PI) || *v == l.upper.min(PI));
    let palm = human
        .attributes_with(c, LimitMode::Clamp)
        .expect("human attributes")
        .palm_centre();
    let in_box = palm.x.abs() <= 0.25 + 1e-9
        && palm.y.abs() <= 0.25 + 1e-9
        && (0.02 - 1e-9..=0.35 + 1e-9).contains(&palm.z);
    let ok = match region {
        Region::Inside => inside_limits && in_box,
        Region::AtLimits => at_limits && in_box,
        Region::BeyondLimits => !inside_limits,
        Region::BeyondWorkspace => inside_limits && !in_box,
        Region::FarAway => c.base.translation.length() >= 1.0 - 1e-9,
        Region::InsideCup => {
            inside_limits && palm.x.hypot(palm.y) < 0.036 && (0.0..0.1).contains(&palm.z)
        }
    };
    assert!(
        ok,
        "{region:?}: joints {:?}, palm centre {palm:?}",
        c.joints
    );
}

/// What one soak run saw.
#[derive(Debug, Default, PartialEq)]
struct Tally {
    ok: usize,
    errors: Vec<String>,
    /// Every output, as bits (a bit-identical rerun gives the same text).
    digest: u64,
    /// The failed checks.
    failures: Vec<String>,
}

impl Tally {
    fn mix(&mut self, bits: u64) {
        // FNV-1a over the 8 bytes.
        for b in bits.to_le_bytes() {
            self.digest = (self.digest ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn mix_all(&mut self, values: &[f64]) {
        for v in values {
            self.mix(v.to_bits());
        }
    }
}

fn check(assistant: &Assistant, out: &Assistance, robot: &Hand, tally: &mut Tally, at: &str) {
    let bounds = robot
        .attribute_bounds(&prefgrasp::kinematics::WorkspaceBox::default())
        .expect("bounds");
    let limits = robot.model.dof_limits();
    let mut fail = |what: String| tally.failures.push(format!("{at}: {what}"));
    for p in &out.proposals {
        if !bounds.contains(&p.attributes, 1e-7) {
            fail(format!("{} out of bounds: {:?}", p.strategy, p.attributes));
        }
        let n = p.attributes.palm_direction().length();
        if (n - 1.0).abs() > 1e-9 {
            fail(format!("{} palm direction has norm {n}", p.strategy));
        }
        let q = &p.configuration.joints;
        if q.len() != limits.len() {
            fail(format!("{} has {} joints", p.strategy, q.len()));
        }
        for (i, (v, l)) in q.iter().zip(&limits).enumerate() {
            if !(v.is_finite() && *v >= l.lower - 1e-9 && *v <= l.upper + 1e-9) {
                fail(format!("{} joint {i} = {v} outside its limits", p.strategy));
            }
        }
    }
    if out.executed.len() != out.proposals.len() {
        fail(format!(
            "{} executed grasps for {} proposals",
            out.executed.len(),
            out.proposals.len()
        ));
    }
    for e in &out.executed {
        let depth = e.settle.max_penetration;
        if depth.is_nan() || depth > 0.5e-3 {
            fail(format!(
                "{} executed grasp penetrates {} m",
                e.strategy(),
                depth
            ));
        }
        if !e.quality.epsilon.is_finite() || e.quality.epsilon < 0.0 {
            fail(format!("{} epsilon {}", e.strategy(), e.quality.epsilon));
        }
    }
    if let Some(v) = out.features.values.iter().find(|v| !v.is_finite()) {
        fail(format!("feature {v} not finite"));
    }
    if out.features.values.len() != out.proposals.len() * out.features.feature_count() {
        fail("feature matrix shape".into());
    }
    if !(out.confidence > 0.0 && out.confidence < 1.0) {
        fail(format!("confidence {} not in (0, 1)", out.confidence));
    }
    let mut ranks: Vec<u32> = out.ranking.iter().map(|r| r.rank).collect();
    ranks.sort_unstable();
    if ranks != (1..=out.proposals.len() as u32).collect::<Vec<_>>() {
        fail(format!("ranks {ranks:?} are not a permutation"));
    }
    if out.chosen >= out.proposals.len() || out.proposals.len() != assistant.strategy_names().len()
    {
        fail(format!("chosen {} of {}", out.chosen, out.proposals.len()));
    }
    if let Some(s) = out.ranking.iter().find(|r| !r.score.is_finite()) {
        fail(format!("score {} not finite", s.score));
    }
}

/// The whole soak from `seed`.
fn soak(seed: u64, configurations: usize) -> Tally {
    let human = builtin::human().expect("human");
    let mut rng = StdRng::seed_from_u64(seed);
    let commands: Vec<(Region, Command)> = (0..configurations)
        .map(|i| {
            let region = REGIONS[i % REGIONS.len()];
            let c = configuration(&human, region, &mut rng);
            check_region(&human, region, &c);
            (region, Command::new(c))
        })
        .collect();
    let mut tally = Tally {
        digest: 0xcbf2_9ce4_8422_2325,
        ..Tally::default()
    };
    for robot in [builtin::three_finger(), builtin::two_finger()] {
        let robot = robot.expect("built-in robot hand");
        let mut streaming = Assistant::builder(robot.clone())
            .build()
            .expect("assistant");
        let mut cold = Assistant::builder(robot.clone())
            .build()
            .expect("assistant");
        for (i, (region, command)) in commands.iter().enumerate() {
            cold.reset();
            for (mode, assistant) in [("streaming", &mut streaming), ("cold", &mut cold)] {
                let at = format!("{} {mode} #{i} ({region:?})", robot.name());
                match assistant.assist(command) {
                    Ok(out) => {
                        tally.ok += 1;
                        check(assistant, &out, &robot, &mut tally, &at);
                        tally.mix(out.chosen as u64);
                        tally.mix(out.confidence.to_bits());
                        tally.mix_all(&out.features.values);
                        tally.mix_all(out.intent.probabilities());
                        for p in &out.proposals {
                            tally.mix_all(p.attributes.as_slice());
                            tally.mix_all(&p.configuration.joints);
                        }
                        for r in &out.ranking {
                            tally.mix(r.score.to_bits());
                            tally.mix(u64::from(r.rank));
                        }
                    }
                    Err(e) => {
                        let text = e.to_string();
                        if text.is_empty() {
                            tally
                                .failures
                                .push(format!("{at}: an error without a message"));
                        }
                        tally.mix_all(&[f64::NAN]);
                        for b in text.bytes() {
                            tally.mix(u64::from(b));
                        }
                        tally.errors.push(format!("{at}: {}", error_name(&e)));
                    }
                }
            }
        }
    }
    tally
}

/// The variant of an error (its `Debug` up to the first brace or bracket).
fn error_name(e: &AssistError) -> String {
    let debug = format!("{e:?}");
    let end = debug.find([' ', '{', '(']).unwrap_or(debug.len());
    let mut name = debug[..end].to_owned();
    let _ = write!(name, ": {e}");
    name
}

#[test]
#[ignore = "a soak: 40,000 assist calls, twice (cargo test --test soak -- --ignored)"]
fn ten_thousand_random_commands_never_panic_and_repeat_bit_for_bit() {
    let (first, second) = std::thread::scope(|s| {
        let a = s.spawn(|| soak(SEED, CONFIGURATIONS));
        let b = s.spawn(|| soak(SEED, CONFIGURATIONS));
        (
            a.join().expect("first run did not panic"),
            b.join().expect("second run did not panic"),
        )
    });
    assert!(
        first.failures.is_empty(),
        "{} failed checks, first: {:?}",
        first.failures.len(),
        &first.failures[..first.failures.len().min(10)]
    );
    assert_eq!(first.ok + first.errors.len(), 4 * CONFIGURATIONS);
    // Commands inside the limits and the workspace must all be served.
    let inside: Vec<&String> = first
        .errors
        .iter()
        .filter(|e| e.contains("(Inside)"))
        .collect();
    assert!(inside.is_empty(), "errors inside the workspace: {inside:?}");
    println!(
        "soak: {} calls Ok, {} errors; digest {:016x}",
        first.ok,
        first.errors.len(),
        first.digest
    );
    for e in first.errors.iter().take(10) {
        println!("  {e}");
    }
    assert_eq!(first, second, "the same seed gives the same outputs");
}

#[test]
fn a_short_soak_runs_under_plain_cargo_test() {
    let t = soak(SEED + 1, 12);
    assert!(t.failures.is_empty(), "{:?}", t.failures);
    assert_eq!(t.ok + t.errors.len(), 4 * 12);
    assert_eq!(t, soak(SEED + 1, 12));
}
