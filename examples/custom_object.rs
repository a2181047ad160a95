//! The assistant for an object of your own: a mesh, task models fitted on
//! recorded grasps, a preference model trained on SIMULATED rankings of it,
//! and one assisted command, with a picture.
//!
//! `cargo run --release --example custom_object -- [--mesh FILE] [--samples
//! FILE] [--tasks FILE | --recorded-robot-grasps] [--density KG_M3]
//! [--cycles N] [--joint-limits]` (about 10-30 s once built, most of it the
//! grasp sampler; about 25 s more with `--joint-limits`).
//! It ships a bottle (`examples/objects/bottle.obj`, 7 cm wide, 22 cm
//! tall, written by `MeshObject::lathe` from `mesh::bottle_profile`), a
//! grasp-sample file for two tasks, `pour` and `hand_over`
//! (`examples/objects/bottle_grasps.csv`, SIMULATED grasps drawn by
//! `make_bottle_grasps.py` around grasps chosen by hand) and the two tasks'
//! predicates (`examples/objects/bottle_tasks.toml`, docs/data-format.md).
//!
//! The robot task models `M_r` (eq. 6-8) are fitted on the 3-finger hand's
//! own holding grasps: the grasp sampler executes candidate grasps on the
//! mesh standing on a table, keeps those whose contacts resist the
//! object's weight (`--density`, default 1000 kg/m³: a full bottle of
//! water) in all six directions, and labels them by the predicates of
//! `--tasks` (issue 31); with `--joint-limits` a grasp is kept only when its
//! contact forces also stay within the hand motors' stall torque (each
//! joint between a contact and the palm carries its reaction:
//! `ResistanceSettings::with_motors`, the physics test's motors), the
//! verdict that agrees with the physics test on the bottle (docs/results.md,
//! stop 48). `--recorded-robot-grasps` fits `M_r` on the
//! sample file's robot grasps instead. The operators' grasps of the sample
//! file give the intent model and the commands either way.
//!
//! What a lab changes to use its own object and trials:
//! - the mesh: its own OBJ or STL file (`--mesh`; `MeshObject::load`, in
//!   metres or with `MeshSettings::scale`; it must be closed);
//! - the tasks: what each task needs of a grasp (`--tasks`, a predicate
//!   file: docs/data-format.md, "Task predicate files");
//! - the sample file: its operators' recorded grasps per task, and its
//!   robots' for `--recorded-robot-grasps` (`--samples`;
//!   docs/data-format.md, "Grasp sample files");
//! - the rankings: its evaluators' trials (`TrialSet::load`, the format of
//!   docs/data-format.md) instead of the simulated ones below, and
//!   `AssistantModel::train` on them.

#[path = "common/args.rs"]
mod cli;

use std::error::Error;
use std::path::{Path, PathBuf};

use prefgrasp::assistant::TrainSettings;
use prefgrasp::control::cup::HumanCommand;
use prefgrasp::control::prelude::{GaussianParams, SqpSettings};
use prefgrasp::control::samples::GraspSamples;
use prefgrasp::control::strategy::strategy_colour;
use prefgrasp::features::{
    Environment, ExecutionSettings, GroundedSettings, GroundedTasks, PreparedHand,
};
use prefgrasp::geometry::{GraspObject, MeshObject, MeshSettings, PosedHand};
use prefgrasp::grasp::{ObjectMass, PhysicsSettings, TaskPredicates};
use prefgrasp::kinematics::{Hand, LimitMode, Vector, builtin};
use prefgrasp::study::scenario::Scenario;
use prefgrasp::study::simulate::SimulationConfig;
use prefgrasp::study::stream::TeleopStream;
use prefgrasp::viz::{
    CameraPreset, FigureScene, LabelledScene, Picture, Rgb, ShadedRenderer, ShadedSettings,
};
use prefgrasp::{
    Assistant, AssistantModel, Command, Hysteresis, HysteresisConfig, MostPreferredHolding,
};

const USAGE: &str = "usage: custom_object [--mesh FILE] [--samples FILE] [--tasks FILE | --recorded-robot-grasps] [--density KG_M3] [--cycles N] [--joint-limits]";

struct Args {
    mesh: PathBuf,
    samples: PathBuf,
    /// The task predicates the sampler grounds the robot task models on;
    /// `None`: the sample file's robot grasps.
    tasks: Option<PathBuf>,
    density: f64,
    cycles: usize,
    /// Whether the sampler's hold verdict bounds the joints' loads by the
    /// simulated motors' stall torque.
    joint_limits: bool,
}

fn parse_args() -> Result<Args, String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/objects");
    let mut args = Args {
        mesh: dir.join("bottle.obj"),
        samples: dir.join("bottle_grasps.csv"),
        tasks: Some(dir.join("bottle_tasks.toml")),
        // a full bottle of water
        density: 1000.0,
        cycles: 1000,
        joint_limits: false,
    };
    let mut cl = cli::CommandLine::new(USAGE);
    while let Some(a) = cl.next_flag() {
        match a.as_str() {
            "--mesh" => args.mesh = PathBuf::from(cl.value("--mesh")?),
            "--samples" => args.samples = PathBuf::from(cl.value("--samples")?),
            "--tasks" => args.tasks = Some(PathBuf::from(cl.value("--tasks")?)),
            "--recorded-robot-grasps" => args.tasks = None,
            "--density" => args.density = cl.positive("--density")?,
            "--cycles" => args.cycles = cl.whole("--cycles")?,
            "--joint-limits" => args.joint_limits = true,
            "-h" | "--help" => return Err(USAGE.to_owned()),
            other => return Err(cl.unknown("argument", other)),
        }
    }
    Ok(args)
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = cli::or_exit(parse_args());

    // 1. The object: a closed triangle mesh in metres.
    let mesh = MeshObject::load(&args.mesh, &MeshSettings::default())?;
    println!(
        "object: {}, {} triangles, closed {}, volume {:.0} ml",
        args.mesh.display(),
        mesh.triangles().len(),
        mesh.is_closed(),
        mesh.volume().unwrap_or(0.0) * 1e6
    );
    let object = GraspObject::mesh(mesh)?;

    // 2. The task models from recorded grasps: M_r (eq. 6-8), the intent
    // model M (eq. 5) and the mimic weights (eq. 12-13).
    // By default M_r is fitted on the robot hand's own holding grasps,
    // sampled on the object and labelled by the task predicates of
    // `--tasks` (issue 31); `--recorded-robot-grasps` fits it on the sample
    // file's robot grasps instead. The operators' grasps (the intent model
    // and the commands) come from the sample file either way.
    let samples = GraspSamples::load(&args.samples, None)?;
    let recorded = samples.fit(&GaussianParams::default())?;
    let tasks: Vec<String> = samples.tasks().names().to_vec();
    let robot = builtin::three_finger()?;
    let models = match &args.tasks {
        Some(path) => {
            let predicates = TaskPredicates::load(path)?;
            if predicates.task_names() != tasks {
                return Err(format!(
                    "{}: tasks {:?}, the sample file's are {:?}",
                    path.display(),
                    predicates.task_names(),
                    tasks
                )
                .into());
            }
            let mass = ObjectMass::of_object(&object, args.density)?;
            let mut grounded = GroundedSettings::default();
            if args.joint_limits {
                grounded.sampler.resistance = grounded
                    .sampler
                    .resistance
                    .with_motors(&PhysicsSettings::default());
            }
            let t0 = std::time::Instant::now();
            let g = GroundedTasks::sample(
                &PreparedHand::new(robot.clone())?,
                &object,
                &mass,
                &predicates,
                &grounded,
            )?;
            println!(
                "task models: {:?}; M_r fitted on the 3-finger hand's own holding grasps ({} of {} sampled candidates held a {:.2} kg object{}, {:.1} s; per task {:?}), the intent model on {} operator grasps (SIMULATED samples)",
                tasks,
                g.grasps.len(),
                g.candidates,
                mass.mass,
                if args.joint_limits {
                    " within the motors' stall torque"
                } else {
                    ""
                },
                t0.elapsed().as_secs_f64(),
                g.tasks.iter().map(|t| t.mode).collect::<Vec<_>>(),
                samples.operator.len()
            );
            g.models(&samples.operator, &recorded.intent)?
        }
        None => {
            println!(
                "task models: {:?}, fitted on {} robot and {} operator grasps (SIMULATED samples)",
                tasks,
                samples.robot.len(),
                samples.operator.len()
            );
            recorded
        }
    };

    // 3. Operator commands: each recorded operator grasp realised on the
    // human hand. Every other one trains; the rest are held out.
    let human = PreparedHand::new(builtin::human()?)?;
    let commands = samples.operator_commands(&human.hand)?;
    let (train, held_out): (Vec<_>, Vec<_>) = commands
        .into_iter()
        .enumerate()
        .partition(|(i, _)| i % 2 == 0);
    let train: Vec<HumanCommand> = train.into_iter().map(|(_, c)| c).collect();
    let held_out: Vec<HumanCommand> = held_out.into_iter().map(|(_, c)| c).collect();

    // 4. The three built-in strategies on the 3-finger hand, every proposal
    // executed on the bottle, O1-O5 on the executed grasps.
    let strategies = models.strategies();
    let scenario = Scenario::generate_on(
        &models,
        Environment::new(&models, object.clone()),
        &human,
        &train,
        &strategies,
        &ExecutionSettings::default(),
        32,
        vec![("three_finger".to_owned(), robot.clone())],
        |_, _| {},
    )?;

    // 5. SIMULATED evaluators rank them: the built-in study's populations
    // of Use (for pour) and HandOver (for hand_over), without the cup's
    // grasp habits.
    let cup_study = SimulationConfig::default();
    let mut config = SimulationConfig {
        tasks: vec![cup_study.tasks[0].clone(), cup_study.tasks[2].clone()],
        ..cup_study
    };
    for (p, name) in config.tasks.iter_mut().zip(&tasks) {
        p.task = name.clone();
        p.habits.clear();
    }
    let trials = config.rank(scenario)?.trials;
    println!(
        "{} SIMULATED rankings ({} commands x {} evaluators)",
        trials.trials.len(),
        train.len(),
        config.evaluators
    );

    // 6. Train the preference model (SMUWT) on them.
    let (model, test) = AssistantModel::train(
        &trials,
        robot.name(),
        |_| true,
        &TrainSettings::default(),
        "SMUWT on SIMULATED rankings of the bottle (examples/custom_object.rs)",
    )?;
    println!(
        "trained: held-out exact-order accuracy {:.3}, least preferred {:.3}",
        test.accuracy, test.least_preferred_accuracy
    );

    // 7. The assistant for the bottle, and one held-out command.
    let mut assistant = Assistant::builder(robot.clone())
        .object(object.clone())
        .task_models(models.clone())
        .model(model.clone())
        .build()?;
    let command = &held_out[0];
    let out = assistant.assist(&Command::new(command.configuration.clone()))?;
    let t = out.intent.probabilities();
    println!();
    println!(
        "held-out command of task `{}`: inferred intent {}",
        tasks[command.task],
        tasks
            .iter()
            .zip(t)
            .map(|(n, p)| format!("{n} {p:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "{:<8} {:>4} {:>7} {:>9} {:>12} {:>8} {:>7} {:>7}",
        "strategy", "rank", "score", "task succ", "depth mm", "retreat", "touch", "eps"
    );
    // each ranked strategy with its executed proposal
    let ranked = out
        .ranking
        .iter()
        .map(|r| {
            let e = out.executed.iter().find(|e| e.strategy() == r.strategy);
            e.map(|e| (r, e)).ok_or("every proposal is executed")
        })
        .collect::<Result<Vec<_>, _>>()?;
    for (r, e) in &ranked {
        println!(
            "{:<8} {:>4} {:>7.3} {:>9.3} {:>12.3} {:>6.1}mm {:>5}/{} {:>7.4}",
            r.strategy,
            r.rank,
            r.score,
            r.task_success,
            e.settle.max_penetration * 1e3,
            e.settle.palm_retreat * 1e3,
            e.settle.fingers_in_contact(),
            e.settle.fingers.len(),
            e.quality.epsilon
        );
    }
    let g = out.executed_grasp().ok_or("executed grasps are ranked")?;
    println!(
        "chosen: {} (confidence {:.2}), executed on the bottle with {} contacts",
        g.strategy(),
        out.confidence,
        g.settle.contacts.len()
    );

    // 8. The cost of one decision on the bottle in a control loop: a
    // SIMULATED operator's stream of grasps ending in the first four
    // held-out commands (approach, pre-shape, grasp; 200 Hz, a tremor,
    // a reset between grasps), through the control-loop assistant of the
    // cup's streaming bench (a budget of 2 SQP runs, hysteresis), with the
    // strategies' stages side by side and in turn, called alternately on
    // the same cycles. `--cycles N` (1000 by default: the 5 s stream).
    let cycles = args.cycles;
    let stream = TeleopStream::through(&human.hand, &held_out[..4], 1, 5.0, 200.0)?;
    let mut loops = [true, false]
        .into_iter()
        .map(|parallel| {
            Assistant::builder(robot.clone())
                .object(object.clone())
                .task_models(models.clone())
                .model(model.clone())
                .search_settings(SqpSettings::default().max_runs(Some(2)))
                .policy(Box::new(Hysteresis::new(
                    MostPreferredHolding,
                    HysteresisConfig::default(),
                )?))
                .parallel(parallel)
                .build()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut times = [Vec::with_capacity(cycles), Vec::with_capacity(cycles)];
    for k in 0..cycles {
        let cycle = stream.cycle(k % stream.len());
        let c = Command::new(cycle.configuration);
        for j in 0..2 {
            let m = (k + j) % 2;
            let a = &mut loops[m];
            if cycle.first {
                a.reset();
            }
            let start = std::time::Instant::now();
            let out = a.assist(&c)?;
            times[m].push(start.elapsed().as_secs_f64() * 1e6);
            std::hint::black_box(out);
        }
    }
    for (name, times) in ["side by side", "in turn"].into_iter().zip(&mut times) {
        times.sort_by(f64::total_cmp);
        if let (Some(p50), Some(p99), Some(max)) = (
            times.get(times.len() / 2),
            times.get(times.len() * 99 / 100),
            times.last(),
        ) {
            println!(
                "assist on the bottle in a SIMULATED stream (stages {name}), {cycles} cycles: p50 {p50:.0} us, p99 {p99:.0} us, max {max:.0} us"
            );
        }
    }

    // 9. A picture: the operator's grasp and the three executed proposals.
    let out_dir = PathBuf::from("target/custom_object");
    std::fs::create_dir_all(&out_dir)?;
    let prepared_robot = PreparedHand::new(robot)?;
    let mut panels = vec![(
        "operator".to_owned(),
        format!("task {}", tasks[command.task]),
        PosedHand::from_configuration(
            &human.hand,
            &human.shapes,
            &command.configuration,
            LimitMode::Clamp,
        )?,
        human.hand.clone(),
        Vec::new(),
    )];
    for (r, e) in &ranked {
        panels.push((
            e.strategy().to_owned(),
            format!("rank {}, eps {:.3}", r.rank, e.quality.epsilon),
            PosedHand::from_configuration(
                &prepared_robot.hand,
                &prepared_robot.shapes,
                &e.configuration,
                LimitMode::Clamp,
            )?,
            prepared_robot.hand.clone(),
            e.settle.contacts.iter().map(|c| c.point).collect(),
        ));
    }
    let png = out_dir.join("grasps.png");
    picture(&panels, &object)?.write_png(&png)?;
    println!(
        "picture of the command and the executed proposals: {}",
        png.display()
    );
    Ok(())
}

type Panel = (String, String, PosedHand, Hand, Vec<Vector>);

const OBJECT_COLOUR: Rgb = Rgb::new(200, 222, 236);

/// The panels side by side, from the three-quarter view and from the side,
/// one camera per view for all.
fn picture(panels: &[Panel], object: &GraspObject) -> Result<Picture, Box<dyn Error>> {
    let renderer = ShadedRenderer::new(ShadedSettings::with_size(420, 420))?;
    let mut scenes = Vec::new();
    for (strategy, _, posed, hand, contacts) in panels {
        scenes.push(FigureScene::of_grasp(
            posed,
            hand,
            Rgb::from(strategy_colour(strategy)),
            object,
            OBJECT_COLOUR,
            contacts,
        )?);
    }
    let labelled: Vec<LabelledScene<'_>> = panels
        .iter()
        .zip(&scenes)
        .map(|((strategy, line, ..), scene)| LabelledScene {
            scene,
            colour: Rgb::from(strategy_colour(strategy)),
            title: strategy,
            subtitle: line,
        })
        .collect();
    Ok(renderer.panel_grid(
        &labelled,
        &[CameraPreset::ThreeQuarter, CameraPreset::Top],
        "SIMULATED study. Top: three-quarter view; bottom: from above. Proposals as executed \
         (executed on the bottle mesh); magenta: contacts.",
    )?)
}
