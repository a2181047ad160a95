//! Audit of the grasps the strategies plan and the robot executes: penetration, force closure, ε, per hand and strategy.
//!
//! ```text
//! cargo run --release --example grasp_audit -- [--commands N] [--seed S] [--json FILE]
//!     [--method grasp|settle] [--approach open_out|preshape|open] [--physics] [--object FILE]
//!     [--tasks grounded|written|sample] [--hand URDF --description TOML]
//! ```
//!
//! `--hand URDF --description TOML` audits that hand instead of the two
//! built-in robot hands (a real hand's `package://` meshes are found in the
//! `--packages DIR[:DIR...]` directories, then through
//! `PREFGRASP_PACKAGE_PATH`); a hand that is not built in has no
//! shipped grounded models, so its task models are sampled (`--tasks
//! sample`, the default for it). `--target N` sets how many holding grasps
//! the sampler stops at for sampled task models (default 1 500, budget 200
//! candidates per held grasp sought): a hand large beside the cup takes
//! few grasps that leave its opening and handle free (*Use*).
//!
//! Task models (issue 31): `grounded` (the default) plans with each built-in
//! hand's shipped grounded task models (fitted on its own sampled holding
//! grasps, `CupModels::for_builtin_hand`); `written` with the hand-written
//! distributions of the study before issue 31; `sample` samples the grasps
//! afresh on the object (the cup's task predicates) and fits on them.
//!
//! Holding (issue 30): `holds_share` is the analytic verdict (the executed
//! contacts resist the object's weight along each of ±x, ±y, ±z, forces in
//! the exact Coulomb cones, μ = 0.5, at most 10 N per contact); with
//! `--physics` each executed grasp is also squeezed and pulled in the
//! rapier3d-f64 six-direction hold test (`physics_holds_share`, and
//! `physics_lift_share` for −z alone; about 0.05-1 s of CPU per grasp), and
//! `agreement` is the share of grasps where the two verdicts agree;
//! `--joint-limits` bounds the analytic verdict's joint loads by the
//! simulated motors' stall torque and force
//! (`ResistanceSettings::with_motors`: each joint between a contact and the
//! palm carries that contact's reaction; the sampler of `--tasks sample`
//! too);
//! `--stall-torque N_M` sets the simulated motors' stall torque (default
//! 0.5 N m, `PhysicsSettings::stall_torque`). `--by-task` adds a row per
//! strategy and operator task (`intent:Use`, ...). `--patch-points N`
//! spreads each contact over up to N points of its line or face contact
//! (`GraspSettings::patch_points`, default 1: one point per touching
//! shape), for the executions, the analytic verdict and the sampler of
//! `--tasks sample`. With
//! `--object FILE` (OBJ or STL, metres, standing on the xy plane) the
//! grasps are executed on that mesh instead of the cup (the cup's commands
//! and task models plan them).
//!
//! For `N` simulated operator commands per task (default 20, seed `S`,
//! default 1) on both robot hands, every strategy's proposal is settled on
//! the cup; the table shows, for the executed grasps and beside them for the
//! planned ones: the share penetrating the cup by more than 0.5 mm, the
//! median and largest depth, the share in force closure, the median ε, the
//! mean closure given up to contact, the mean palm retreat and the time
//! one execution (settle + quality) took, median and largest (wall clock,
//! this process alone; a criterion bench is in `prefgrasp-geometry`).
//! `--json` writes one object per hand and strategy.
//!
//! Two more rows per hand are what the assistant executes: for each command
//! the assistant of that hand (the same task models and object, the shipped
//! preference model, from a reset) ranks the proposals, and the rows
//! `chosen:most_preferred_holding` (its default policy: the most preferred
//! proposal in force closure) and `chosen:most_preferred` (the paper's) take
//! each command's chosen strategy's executed grasp from the rows above, with
//! `chosen_shares`, how often each strategy was chosen.

#[path = "common/args.rs"]
mod cli;

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use prefgrasp::control::prelude::{
    CupModels, CupTaskData, GaussianParams, GraspSamples, HumanCommand, IntentModel, SeedableRng,
    StrategyInput, TaskGrounding,
};
use prefgrasp::control::rand::RngExt as _;
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::control::roll::RollLibrary;
use prefgrasp::features::{
    Environment, ExecutedProposal, ExecutionMethod, ExecutionSettings, PreparedHand,
};
use prefgrasp::features::{GroundedSettings, GroundedTasks};
use prefgrasp::geometry::{GraspObject, MeshObject, MeshSettings};
use prefgrasp::geometry::{PosedHand, hand_cup_contacts};
use prefgrasp::grasp::{
    CERAMIC_DENSITY, GraspApproach, ObjectMass, PhysicsObject, PhysicsSettings, ResistanceSettings,
    TaskPredicates, object_grasp_quality, physics_hold, posed_wrench_resistance,
};
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::kinematics::{GraspAttributes, Hand, LimitMode, Vector, WorkspaceBox, builtin};
use prefgrasp::{Assistant, Command, MostPreferred, Policy, PolicyInput};
use serde::Serialize;

const USAGE: &str = "usage: grasp_audit [--commands N] [--seed S] [--json FILE] [--method grasp|settle] [--approach open_out|preshape|open] [--physics] [--joint-limits] [--object FILE] [--samples FILE] [--predicates FILE] [--density KG_M3] [--tasks grounded|written|sample] [--hand URDF --description TOML] [--packages DIR[:DIR...]] [--target N] [--stall-torque N_M] [--by-task] [--patch-points N]";

struct Args {
    commands: usize,
    seed: u64,
    json: Option<PathBuf>,
    method: ExecutionMethod,
    approach: GraspApproach,
    physics: bool,
    joint_limits: bool,
    object: Option<PathBuf>,
    samples: Option<PathBuf>,
    predicates: Option<PathBuf>,
    density: f64,
    tasks: Tasks,
    hand: Option<(PathBuf, PathBuf)>,
    target: Option<usize>,
    packages: Vec<PathBuf>,
    stall_torque: Option<f64>,
    /// Points per contact patch (`GraspSettings::patch_points`).
    patch_points: usize,
    by_task: bool,
}

/// Which robot task models the strategies use.
#[derive(Clone, Copy, PartialEq)]
enum Tasks {
    /// The shipped grounded models (the default).
    Grounded,
    /// The hand-written distributions.
    Written,
    /// Grounded models sampled afresh (the object's own, e.g. `--object`).
    Sample,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        commands: 20,
        seed: 1,
        json: None,
        method: ExecutionMethod::Grasp,
        approach: GraspApproach::OpenOut,
        physics: false,
        joint_limits: false,
        object: None,
        samples: None,
        predicates: None,
        density: CERAMIC_DENSITY,
        tasks: Tasks::Grounded,
        hand: None,
        target: None,
        packages: Vec::new(),
        stall_torque: None,
        patch_points: 1,
        by_task: false,
    };
    let mut urdf = None;
    let mut description = None;
    let mut tasks_given = false;
    let mut cl = cli::CommandLine::new(USAGE);
    while let Some(a) = cl.next_flag() {
        match a.as_str() {
            "--commands" => {
                let v = cl.value("--commands")?;
                args.commands = v.parse().ok().filter(|&n| n > 0).ok_or_else(|| {
                    format!("--commands: `{v}` is not a positive number\n{USAGE}")
                })?;
            }
            "--seed" => args.seed = cl.whole("--seed")?,
            "--json" => args.json = Some(PathBuf::from(cl.value("--json")?)),
            "--physics" => args.physics = true,
            "--joint-limits" => args.joint_limits = true,
            "--patch-points" => args.patch_points = cl.whole::<usize>("--patch-points")?.max(1),
            "--by-task" => args.by_task = true,
            "--stall-torque" => {
                let v = cl.value("--stall-torque")?;
                args.stall_torque = Some(
                    v.parse()
                        .ok()
                        .filter(|t: &f64| *t > 0.0 && t.is_finite())
                        .ok_or_else(|| {
                            format!(
                                "--stall-torque: `{v}` is not a positive number of N m\n{USAGE}"
                            )
                        })?,
                );
            }
            "--target" => {
                let v = cl.value("--target")?;
                args.target =
                    Some(v.parse().ok().filter(|n| *n > 0).ok_or_else(|| {
                        format!("--target: `{v}` is not a positive number\n{USAGE}")
                    })?);
            }
            "--packages" => args.packages.extend(
                std::env::split_paths(&cl.value("--packages")?)
                    .filter(|p| !p.as_os_str().is_empty()),
            ),
            "--hand" => urdf = Some(PathBuf::from(cl.value("--hand")?)),
            "--description" => description = Some(PathBuf::from(cl.value("--description")?)),
            "--tasks" => {
                tasks_given = true;
                args.tasks = match cl.value("--tasks")?.as_str() {
                    "grounded" => Tasks::Grounded,
                    "written" => Tasks::Written,
                    "sample" => Tasks::Sample,
                    v => {
                        return Err(format!(
                            "--tasks: `{v}` is not grounded, written or sample\n{USAGE}"
                        ));
                    }
                }
            }
            "--object" => args.object = Some(PathBuf::from(cl.value("--object")?)),
            "--samples" => args.samples = Some(PathBuf::from(cl.value("--samples")?)),
            "--predicates" => args.predicates = Some(PathBuf::from(cl.value("--predicates")?)),
            "--density" => args.density = cl.positive("--density")?,
            "--method" => {
                args.method = match cl.value("--method")?.as_str() {
                    "grasp" => ExecutionMethod::Grasp,
                    "settle" => ExecutionMethod::Settle,
                    v => return Err(format!("--method: `{v}` is not grasp or settle\n{USAGE}")),
                }
            }
            "--approach" => {
                args.approach = match cl.value("--approach")?.as_str() {
                    "open_out" => GraspApproach::OpenOut,
                    "preshape" => GraspApproach::Preshape,
                    "open" => GraspApproach::Open,
                    v => {
                        return Err(format!(
                            "--approach: `{v}` is not open_out or preshape\n{USAGE}"
                        ));
                    }
                }
            }
            "-h" | "--help" => return Err(USAGE.to_owned()),
            other => return Err(cl.unknown("argument", other)),
        }
    }
    if args.samples.is_some() && args.object.is_none() {
        return Err(format!(
            "--samples: recorded grasps need their --object\n{USAGE}"
        ));
    }
    args.hand = match (urdf, description) {
        (Some(u), Some(d)) => Some((u, d)),
        (None, None) => None,
        _ => {
            return Err(format!(
                "--hand and --description go together (a URDF and its description)\n{USAGE}"
            ));
        }
    };
    if args.hand.is_some() && !tasks_given {
        // no shipped grounded models for a hand that is not built in
        args.tasks = Tasks::Sample;
    }
    if args.samples.is_some() && args.tasks == Tasks::Grounded {
        // no shipped grounded models for another object: sample them
        args.tasks = Tasks::Sample;
    }
    Ok(args)
}

/// Fresh operator commands from recorded ones: per task, `per_task` of the
/// recorded operator grasps drawn at random, each moved by a small
/// Gaussian jitter (palm centre 5 mm per axis, palm direction 0.1 per
/// component before normalising, closures 0.05), realised on `hand`.
fn recorded_commands(
    samples: &GraspSamples,
    hand: &Hand,
    per_task: usize,
    seed: u64,
) -> Result<Vec<HumanCommand>, Box<dyn Error>> {
    let mut rng = StdRng::seed_from_u64(seed);
    // Box-Muller: one standard normal
    let mut normal = |sd: f64| {
        let u: f64 = 1.0 - rng.random::<f64>();
        let v: f64 = rng.random::<f64>();
        sd * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let mut out = Vec::new();
    for task in 0..samples.operator.tasks().len() {
        let pool = samples.operator.samples(task);
        if pool.is_empty() {
            continue;
        }
        for i in 0..per_task {
            // every recorded grasp in turn, then again, each jittered anew
            let a = pool[i % pool.len()];
            let dir = Vector::new(a[0] + normal(0.1), a[1] + normal(0.1), a[2] + normal(0.1));
            let centre = Vector::new(
                a[3] + normal(0.005),
                a[4] + normal(0.005),
                a[5] + normal(0.005),
            );
            let closures = [6, 7, 8].map(|k| (a[k] + normal(0.05)).clamp(0.0, 1.0));
            let attrs = GraspAttributes::new(dir.normalize(), centre, closures)?;
            let across = attrs.palm_direction().cross(Vector::Z);
            let forward = if across.length() > 0.1 {
                across.normalize()
            } else {
                Vector::X
            };
            out.push(HumanCommand::realise(
                hand, task, "recorded", &attrs, forward,
            )?);
        }
    }
    Ok(out)
}

/// One grasp's numbers.
#[derive(Debug, Clone, Copy)]
struct Sample {
    depth: f64,
    closure: bool,
    epsilon: f64,
}

/// The summary of one set of grasps.
#[derive(Debug, Clone, Serialize)]
struct Summary {
    grasps: usize,
    penetrating_share: f64,
    median_depth_mm: f64,
    max_depth_mm: f64,
    force_closure_share: f64,
    median_epsilon: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn summarise(s: &[Sample]) -> Summary {
    let n = s.len().max(1) as f64;
    Summary {
        grasps: s.len(),
        penetrating_share: s.iter().filter(|x| x.depth > 5e-4).count() as f64 / n,
        median_depth_mm: 1e3 * median(s.iter().map(|x| x.depth).collect()),
        max_depth_mm: 1e3 * s.iter().map(|x| x.depth).fold(0.0, f64::max),
        force_closure_share: s.iter().filter(|x| x.closure).count() as f64 / n,
        median_epsilon: median(s.iter().map(|x| x.epsilon).collect()),
    }
}

/// One executed proposal's figures.
#[derive(Debug, Clone)]
struct Graded {
    planned: Sample,
    executed: Sample,
    given_up: f64,
    retreat: f64,
    touching: usize,
    fingers: usize,
    finger_touch: Vec<bool>,
    holds: bool,
    lifts: bool,
    /// (holds, lifts, ms) of the physics test.
    physics: Option<(bool, bool, f64)>,
    took_us: f64,
    success_planned: f64,
    success_executed: f64,
}

/// The row of a set of executed proposals (one strategy's, or the ones a
/// policy chose).
fn aggregate(hand: &str, strategy: &str, g: &[&Graded], physics: bool) -> Row {
    let n = g.len().max(1) as f64;
    let share = |f: &dyn Fn(&Graded) -> bool| g.iter().filter(|x| f(x)).count() as f64 / n;
    let mean = |f: &dyn Fn(&Graded) -> f64| g.iter().map(|x| f(x)).sum::<f64>() / n;
    let fingers = g.first().map_or(0, |x| x.finger_touch.len());
    Row {
        hand: hand.to_owned(),
        strategy: strategy.to_owned(),
        executed: summarise(&g.iter().map(|x| x.executed).collect::<Vec<_>>()),
        mean_closure_given_up: mean(&|x| x.given_up),
        mean_palm_retreat_mm: 1e3 * mean(&|x| x.retreat),
        fingers_in_contact_mean: mean(&|x| x.touching as f64),
        fingers_touching_mean: mean(&|x| x.touching as f64),
        all_fingers_touching_share: share(&|x| x.touching == x.fingers),
        two_fingers_touching_share: share(&|x| x.touching >= 2),
        finger_touching_share: (0..fingers)
            .map(|f| share(&|x| x.finger_touch.get(f).copied().unwrap_or(false)))
            .collect(),
        holds_share: share(&|x| x.holds),
        lift_share: share(&|x| x.lifts),
        task_success_planned: mean(&|x| x.success_planned),
        task_success_executed: mean(&|x| x.success_executed),
        physics_holds_share: physics.then(|| share(&|x| x.physics.is_some_and(|p| p.0))),
        physics_lift_share: physics.then(|| share(&|x| x.physics.is_some_and(|p| p.1))),
        agreement: physics.then(|| share(&|x| x.physics.is_some_and(|p| p.0 == x.holds))),
        physics_median_ms: physics
            .then(|| median(g.iter().filter_map(|x| x.physics.map(|p| p.2)).collect())),
        execute_median_us: median(g.iter().map(|x| x.took_us).collect()),
        execute_max_us: g.iter().map(|x| x.took_us).fold(0.0, f64::max),
        planned: summarise(&g.iter().map(|x| x.planned).collect::<Vec<_>>()),
        chosen_shares: None,
    }
}

/// One object of the JSON: a hand and a strategy; the executed grasps'
/// figures at the top level, the planned grasps' under `planned`.
#[derive(Debug, Clone, Serialize)]
struct Row {
    hand: String,
    strategy: String,
    #[serde(flatten)]
    executed: Summary,
    mean_closure_given_up: f64,
    mean_palm_retreat_mm: f64,
    fingers_in_contact_mean: f64,
    /// Mean number of fingers touching the object (the same as
    /// `fingers_in_contact_mean`, the issue's name).
    fingers_touching_mean: f64,
    /// Share of grasps where every finger touches.
    all_fingers_touching_share: f64,
    /// Share of grasps where at least two fingers touch.
    two_fingers_touching_share: f64,
    /// Per finger (the hand's order), the share of grasps it touches in.
    finger_touching_share: Vec<f64>,
    /// Share of grasps whose contacts resist the weight in all six
    /// directions (analytic).
    holds_share: f64,
    /// Share of grasps whose contacts resist the weight along −z (lift).
    lift_share: f64,
    /// Share of grasps held in all six directions in the physics test
    /// (`--physics`; absent without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    physics_holds_share: Option<f64>,
    /// Mean task success P(T | grasp) of the planned grasps (the robot task
    /// model's posterior of the intent's most likely task, eq. 6).
    task_success_planned: f64,
    /// The same on the executed grasps.
    task_success_executed: f64,
    /// Share held against −z alone in the physics test.
    #[serde(skip_serializing_if = "Option::is_none")]
    physics_lift_share: Option<f64>,
    /// Share of grasps where the analytic and the physics verdict (all six)
    /// agree.
    #[serde(skip_serializing_if = "Option::is_none")]
    agreement: Option<f64>,
    /// Median CPU time of one physics hold test, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    physics_median_ms: Option<f64>,
    /// Median time of one execution (settle + quality), µs.
    execute_median_us: f64,
    /// Largest time of one execution, µs.
    execute_max_us: f64,
    planned: Summary,
    /// For the rows of a policy's choices: the share of commands on which
    /// it chose each strategy (the strategies' order).
    #[serde(skip_serializing_if = "Option::is_none")]
    chosen_shares: Option<Vec<f64>>,
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = cli::or_exit(parse_args());
    let recorded = match &args.samples {
        Some(path) => Some(GraspSamples::load(path, None)?),
        None => None,
    };
    // the recorded grasps' task models (eq. 6-8 on the robot grasps, the
    // intent model on the operator grasps), or the cup's hand-written ones
    let written = match &recorded {
        Some(s) => s.fit(&GaussianParams::default())?,
        None => CupModels::builtin()?,
    };
    let predicates = match &args.predicates {
        Some(path) => TaskPredicates::load(path)?,
        None => TaskPredicates::cup(&Default::default()),
    };
    if predicates.task_names() != written.intent.tasks().names() {
        return Err(format!(
            "the predicates' tasks {:?} are not the task models' {:?} (give --predicates for --samples)",
            predicates.task_names(),
            written.intent.tasks().names()
        )
        .into());
    }
    let mut environment = Environment::builtin()?;
    if let Some(path) = &args.object {
        let mesh = MeshObject::load(path, &MeshSettings::default())?;
        environment.object = GraspObject::mesh(mesh)?;
    }
    let mass = ObjectMass::of_object(&environment.object, args.density)?;
    let physics_object = if args.physics {
        Some(PhysicsObject::new(&environment.object, mass)?)
    } else {
        None
    };
    let resistance = ResistanceSettings::default();
    let mut physics_settings = PhysicsSettings::default();
    if let Some(t) = args.stall_torque {
        physics_settings.stall_torque = t;
    }
    let mut settings = ExecutionSettings {
        method: args.method,
        ..ExecutionSettings::default()
    };
    settings.grasp.approach = args.approach;
    settings.grasp.patch_points = args.patch_points;
    let human = builtin::human()?;
    let commands = match &recorded {
        Some(s) => recorded_commands(s, &human, args.commands, args.seed)?,
        None => CupTaskData::default().commands(&human, args.commands, args.seed)?,
    };
    let mut rows = Vec::new();
    let hands = match &args.hand {
        Some((urdf, description)) => {
            vec![Hand::from_files(urdf, description)?.with_package_dirs(args.packages.clone())]
        }
        None => vec![builtin::three_finger()?, builtin::two_finger()?],
    };
    for hand in hands {
        // a hand's rated grip force (its description's contact_force) is
        // the analytic budget per contact and its prismatic motors' stall
        let (mut resistance, physics_settings) =
            (resistance.for_hand(&hand), physics_settings.for_hand(&hand));
        if args.joint_limits {
            // the analytic verdict asks no joint for more than the
            // simulation's motor gives (its stall torque / force)
            resistance = resistance.with_motors(&physics_settings);
        }
        let robot = PreparedHand::new(hand)?;
        let bounds = robot.hand.attribute_bounds(&WorkspaceBox::default())?;
        let models = if args.tasks == Tasks::Sample {
            let t0 = Instant::now();
            let mut grounded = GroundedSettings::default();
            grounded.sampler.grasp.patch_points = args.patch_points;
            grounded.sampler.resistance = resistance;
            if let Some(n) = args.target {
                grounded = grounded.with_target(n);
            }
            let g =
                GroundedTasks::sample(&robot, &environment.object, &mass, &predicates, &grounded)?;
            eprintln!(
                "{}: grounded task models from {} held grasps of {} candidates in {:.1} s: {:?}",
                robot.hand.name(),
                g.grasps.len(),
                g.candidates,
                t0.elapsed().as_secs_f64(),
                g.tasks
            );
            let operator = match &recorded {
                Some(s) => s.operator.clone(),
                None => CupTaskData::default()
                    .human_samples(CupModels::SAMPLES_PER_TASK, CupModels::SEED + 1)?,
            };
            // with --physics, each task's anchor (C1's pull) is chosen as the
            // shipped groundings' are (examples/ground_task_models.rs): the
            // sample nearest the task's mean that holds by both verdicts as
            // C1 executes it, of the 20 nearest; the nearest when none does
            let anchors = match &physics_object {
                Some(object) => {
                    let found = g.physics_anchors(
                        &robot,
                        &environment.object,
                        object,
                        &physics_settings,
                        20,
                    )?;
                    eprintln!(
                        "{}: physics anchors (index into each task's samples; None: none of the 20 nearest held, the nearest is kept) {:?}",
                        robot.hand.name(),
                        found
                    );
                    Some(
                        found
                            .iter()
                            .enumerate()
                            .map(|(t, a)| {
                                a.unwrap_or_else(|| {
                                    RollLibrary::nearest_the_mean(g.samples.samples(t))
                                        .first()
                                        .copied()
                                        .unwrap_or(0)
                                })
                            })
                            .collect::<Vec<usize>>(),
                    )
                }
                None => None,
            };
            g.models_with_anchors(&operator, &written.intent, anchors.as_deref())?
        } else if args.tasks == Tasks::Grounded && args.object.is_none() {
            match BuiltinHand::of_name(robot.hand.name()) {
                Some(which) => CupModels::for_builtin_hand(which, TaskGrounding::Grounded)?,
                None => written.clone(),
            }
        } else {
            written.clone()
        };
        environment.task_model = models.robot.clone();
        environment.weights = models.weights;
        let strategies = models.strategies();
        // The assistant with the same models and object, and the shipped
        // preference model: which proposal each policy executes.
        // (the shipped models rank the built-in hands' proposals with their
        // grounded task models on the cup: other models or objects have no
        // shipped preference model, and no chosen rows)
        let builtin_setting = args.tasks == Tasks::Grounded
            && args.object.is_none()
            && BuiltinHand::of_name(robot.hand.name()).is_some();
        let mut assistant = if builtin_setting {
            Some(
                Assistant::builder(robot.hand.clone())
                    .execution(settings)
                    .parallel(false)
                    .build()?,
            )
        } else {
            eprintln!(
                "{}: no chosen rows (no shipped preference model for these task models or this object)",
                robot.hand.name()
            );
            None
        };
        let mut graded: Vec<Vec<Graded>> = vec![Vec::new(); strategies.len()];
        // per policy, per command: the strategy it executes
        let mut chosen: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        let mut unlike = 0usize;
        for c in &commands {
            let intent = models.intent.infer(&c.attributes)?;
            let input = StrategyInput::new(&c.attributes, &intent, &robot.hand, &bounds)
                .forward_hint(c.forward);
            let mut executed_here = Vec::with_capacity(strategies.len());
            for (k, s) in strategies.iter().enumerate() {
                let p = s.propose(&input)?;
                // the planned grasp, measured as it is
                let posed = PosedHand::from_configuration(
                    &robot.hand,
                    &robot.shapes,
                    &p.configuration,
                    LimitMode::Clamp,
                )?;
                let report = hand_cup_contacts(&environment.object, &posed, 1e-4)?;
                let contacts: Vec<_> = report
                    .contacts
                    .iter()
                    .map(|c| prefgrasp::grasp::ContactPoint {
                        point: c.cup_point,
                        normal: c.normal,
                        patch: None,
                        link: c.link,
                    })
                    .collect();
                let q = object_grasp_quality(&environment.object, &contacts, &settings.quality)?;
                // task success (eq. 6): the robot task model's posterior of
                // the intent's most likely task, at the plan
                let likely = intent.most_likely();
                let success_planned = models.robot.posterior(p.attributes.as_slice())?[likely];
                // the executed grasp
                let t0 = Instant::now();
                let e = ExecutedProposal::execute(p, &robot, &environment, &settings)?;
                let took_us = 1e6 * t0.elapsed().as_secs_f64();
                let touching = e.settle.fingers_in_contact();
                let analytic = posed_wrench_resistance(
                    &environment.object,
                    &robot.hand.model,
                    &e.configuration,
                    &e.settle.contacts,
                    &mass,
                    &resistance,
                )?;
                let physics = match &physics_object {
                    Some(object) => {
                        let t1 = Instant::now();
                        let h = physics_hold(
                            &robot.hand.model,
                            &robot.shapes,
                            object,
                            &e.configuration,
                            &e.squeeze_target,
                            &physics_settings,
                        )?;
                        Some((h.holds(), h.lift(), 1e3 * t1.elapsed().as_secs_f64()))
                    }
                    None => None,
                };
                graded[k].push(Graded {
                    planned: Sample {
                        depth: report.max_penetration,
                        closure: q.force_closure,
                        epsilon: q.epsilon,
                    },
                    executed: Sample {
                        depth: e.settle.max_penetration,
                        closure: e.quality.force_closure,
                        epsilon: e.quality.epsilon,
                    },
                    given_up: e.settle.mean_closure_given_up(),
                    retreat: e.settle.palm_retreat,
                    touching,
                    fingers: e.settle.fingers.len(),
                    finger_touch: e
                        .settle
                        .fingers
                        .iter()
                        .map(|f| f.contact.is_some())
                        .collect(),
                    holds: analytic.holds(),
                    lifts: analytic.lift(),
                    physics,
                    took_us,
                    success_planned,
                    success_executed: models.robot.posterior(e.attributes.as_slice())?[likely],
                });
                executed_here.push(e);
            }
            // what the assistant executes for this command, from a reset
            // (no warm start, no memory: the same proposals and executions
            // as above, checked)
            let Some(assistant) = assistant.as_mut() else {
                continue;
            };
            assistant.reset();
            let out = assistant.assist(&Command::new(c.configuration.clone()))?;
            unlike += out
                .executed
                .iter()
                .zip(&executed_here)
                .filter(|(a, b)| a.configuration != b.configuration)
                .count();
            let preferred = MostPreferred.choose(&PolicyInput {
                ranking: &out.ranking,
                proposals: &out.proposals,
                intent: &out.intent,
                executed: &out.executed,
            });
            chosen[0].push(out.chosen);
            chosen[1].push(preferred);
        }
        if unlike > 0 {
            eprintln!(
                "{}: {unlike} of the assistant's executed grasps differ from the audit's (the chosen rows are the audit's grasps of the chosen strategies)",
                robot.hand.name()
            );
        }
        for (k, s) in strategies.iter().enumerate() {
            let g: Vec<&Graded> = graded[k].iter().collect();
            rows.push(aggregate(robot.hand.name(), s.name(), &g, args.physics));
        }
        if args.by_task {
            let names = models.intent.tasks().names().to_vec();
            for (k, s) in strategies.iter().enumerate() {
                for (t, task) in names.iter().enumerate() {
                    // graded[k] is in the commands' order
                    let g: Vec<&Graded> = graded[k]
                        .iter()
                        .zip(&commands)
                        .filter(|(_, c)| c.task == t)
                        .map(|(g, _)| g)
                        .collect();
                    if !g.is_empty() {
                        let name = format!("{}:{task}", s.name());
                        rows.push(aggregate(robot.hand.name(), &name, &g, args.physics));
                    }
                }
            }
        }
        for (name, picks) in [
            ("chosen:most_preferred_holding", &chosen[0]),
            ("chosen:most_preferred", &chosen[1]),
        ] {
            if picks.is_empty() {
                continue;
            }
            let g: Vec<&Graded> = picks
                .iter()
                .enumerate()
                .map(|(i, &k)| &graded[k][i])
                .collect();
            let mut row = aggregate(robot.hand.name(), name, &g, args.physics);
            row.chosen_shares = Some(
                (0..strategies.len())
                    .map(|k| {
                        picks.iter().filter(|&&p| p == k).count() as f64 / picks.len().max(1) as f64
                    })
                    .collect(),
            );
            rows.push(row);
        }
    }

    println!(
        "{} simulated commands ({} per task, seed {}) per hand; executed grasps, planned in brackets",
        commands.len(),
        args.commands,
        args.seed
    );
    println!(
        "{:<24} {:<29} {:>15} {:>17} {:>17} {:>15} {:>17} {:>9} {:>9} {:>7} {:>15}",
        "hand",
        "strategy",
        "pen>0.5mm",
        "median depth mm",
        "max depth mm",
        "force closure",
        "median eps",
        "given up",
        "retreat",
        "touch",
        "execute µs med/max"
    );
    for r in &rows {
        println!(
            "{:<24} {:<29} {:>6.2} ({:>5.2}) {:>8.2} ({:>5.1}) {:>8.2} ({:>5.1}) {:>6.2} ({:>5.2}) {:>7.4} ({:>6.4}) {:>9.3} {:>6.1}mm {:>7.2} {:>7.0}/{:>7.0}",
            r.hand,
            r.strategy,
            r.executed.penetrating_share,
            r.planned.penetrating_share,
            r.executed.median_depth_mm,
            r.planned.median_depth_mm,
            r.executed.max_depth_mm,
            r.planned.max_depth_mm,
            r.executed.force_closure_share,
            r.planned.force_closure_share,
            r.executed.median_epsilon,
            r.planned.median_epsilon,
            r.mean_closure_given_up,
            r.mean_palm_retreat_mm,
            r.fingers_in_contact_mean,
            r.execute_median_us,
            r.execute_max_us,
        );
    }
    println!();
    println!(
        "holding ({}): touching fingers, every finger / at least two touching, force closure, weight resisted in all six directions (analytic: SOCP, 10 N per contact or the hand's contact_force{})",
        if args.physics {
            "analytic and rapier3d-f64"
        } else {
            "analytic; --physics adds the simulation"
        },
        if args.physics {
            "; physics: the hold test"
        } else {
            ""
        }
    );
    println!(
        "{:<24} {:<29} {:>6} {:>6} {:>6} {:>6} {:>7} {:>6} {:>8} {:>8} {:>6} {:>8} {:>15}",
        "hand",
        "strategy",
        "touch",
        "all",
        ">=2",
        "FC",
        "holds",
        "lift",
        "sim hold",
        "sim lift",
        "agree",
        "sim ms",
        "P(T) plan/exec"
    );
    let opt = |v: Option<f64>| v.map_or("-".to_owned(), |x| format!("{x:.2}"));
    for r in &rows {
        println!(
            "{:<24} {:<29} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>7.2} {:>6.2} {:>8} {:>8} {:>6} {:>8} {:>7.2}/{:<7.2}",
            r.hand,
            r.strategy,
            r.fingers_touching_mean,
            r.all_fingers_touching_share,
            r.two_fingers_touching_share,
            r.executed.force_closure_share,
            r.holds_share,
            r.lift_share,
            opt(r.physics_holds_share),
            opt(r.physics_lift_share),
            opt(r.agreement),
            r.physics_median_ms
                .map_or("-".to_owned(), |x| format!("{x:.0}")),
            r.task_success_planned,
            r.task_success_executed,
        );
    }
    if let Some(path) = &args.json {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
