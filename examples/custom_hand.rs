//! Bring your own robot hand: load it from URDF + description, transfer the shipped 3-finger model to it, refine on simulated trials.
//!
//! `cargo run --release --example custom_hand [HAND.urdf HAND.toml]` — by
//! default the 4-finger hand in `examples/hands/` (written for this
//! example). A real hand's `package://` meshes are found in the
//! `--packages` directories (`:`-separated), then in those of
//! `PREFGRASP_PACKAGE_PATH`, e.g. the Robotiq 3F of `../shared/hands`:
//! `cargo run --release --example custom_hand --
//! ../shared/hands/robotiq/robotiq_3f_articulated.urdf examples/hands/robotiq_3f.toml
//! --packages ../shared/hands/robotiq/packages --predicates
//! examples/hands/cup_tasks_large_hands.toml --target 15000`. The new hand's
//! task models are grounded in its own sampled holding grasps on the cup,
//! labelled by the task predicates (`--predicates FILE`, default the cup's;
//! `--target N` holding grasps, default 1 500). It writes pictures of the operator's
//! command and the new hand's executed proposals to
//! `target/custom_hand/grasps.png` and `grasps.glb`. The trials of the new hand come from the SIMULATED evaluators of
//! `prefgrasp-study`; a lab would use its own trial file instead.

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::assistant::{Calibration, TrainSettings, shipped_model};
use prefgrasp::control::prelude::{CupModels, CupTaskData, TaskGrounding};
use prefgrasp::features::{Environment, GroundedSettings, GroundedTasks, PreparedHand};
use prefgrasp::geometry::{Cup, CupGeometry};
use prefgrasp::grasp::{CERAMIC_DENSITY, ObjectMass, TaskPredicates};
use prefgrasp::kinematics::{Hand, builtin};
use prefgrasp::study::scenario::{Scenario, TASK_NAMES};
use prefgrasp::study::simulate::SimulationConfig;
use prefgrasp::study::{TrialSet, ceiling_on};
use prefgrasp::transfer::{RefineConfig, Transfer, TransferMethod, transfer_and_refine};
use prefgrasp::{Assistant, AssistantModel, Command};

#[path = "common/args.rs"]
mod cli;
#[path = "common/pictures.rs"]
mod pictures;

const USAGE: &str = "usage: custom_hand [HAND.urdf HAND.toml] [--source SOURCE.urdf SOURCE.toml [--source-target N]] [--packages DIR[:DIR...]] [--predicates FILE] [--target N] [--patch-points N]";

struct Args {
    urdf: PathBuf,
    description: PathBuf,
    packages: Vec<PathBuf>,
    predicates: Option<PathBuf>,
    target: Option<usize>,
    /// A source hand to learn on first (URDF, description) instead of the
    /// shipped 3-finger model.
    source: Option<(PathBuf, PathBuf)>,
    /// The source hand's sampler target (as `target`).
    source_target: Option<usize>,
    /// Points per contact patch (`GraspSettings::patch_points`).
    patch_points: usize,
}

fn parse_args() -> Result<Args, String> {
    let mut cl = cli::CommandLine::new(USAGE);
    let mut paths = Vec::new();
    let (mut packages, mut predicates, mut target) = (Vec::new(), None, None);
    let (mut source, mut patch_points, mut source_target) = (None, 1, None);
    while let Some(a) = cl.next_flag() {
        match a.as_str() {
            "--source" => {
                let urdf = PathBuf::from(cl.value("--source")?);
                source = Some((urdf, PathBuf::from(cl.value("--source")?)));
            }
            "--source-target" => match cl.whole::<usize>("--source-target")? {
                0 => {
                    return Err(format!(
                        "--source-target: `0` is not a positive number\n{USAGE}"
                    ));
                }
                n => source_target = Some(n),
            },
            "--patch-points" => patch_points = cl.whole::<usize>("--patch-points")?.max(1),
            "--packages" => packages.extend(
                std::env::split_paths(&cl.value("--packages")?)
                    .filter(|p| !p.as_os_str().is_empty()),
            ),
            "--predicates" => predicates = Some(PathBuf::from(cl.value("--predicates")?)),
            "--target" => match cl.whole::<usize>("--target")? {
                0 => return Err(format!("--target: `0` is not a positive number\n{USAGE}")),
                n => target = Some(n),
            },
            "-h" | "--help" => return Err(USAGE.to_owned()),
            flag if flag.starts_with("--") => return Err(cl.unknown("argument", flag)),
            _ => paths.push(PathBuf::from(a)),
        }
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/hands");
    let (urdf, description) = match paths.as_slice() {
        [] => (dir.join("four_finger.urdf"), dir.join("four_finger.toml")),
        [u, d] => (u.clone(), d.clone()),
        _ => return Err(USAGE.to_owned()),
    };
    Ok(Args {
        urdf,
        description,
        packages,
        predicates,
        target,
        source,
        source_target,
        patch_points,
    })
}

fn main() -> Result<(), Box<dyn Error>> {
    let Args {
        urdf,
        description: desc,
        packages,
        predicates: predicates_file,
        target,
        source: source_hand,
        source_target,
        patch_points,
    } = cli::or_exit(parse_args());
    // `package://` meshes: the --packages directories, then those of
    // PREFGRASP_PACKAGE_PATH
    let hand = Hand::from_files(&urdf, &desc)?.with_package_dirs(packages.clone());
    println!(
        "loaded `{}` from {}: {} fingers, {} joints ({} independent)",
        hand.name(),
        urdf.display(),
        hand.fingers.len(),
        hand.model.joints().len(),
        hand.model.dof()
    );

    let predicates = match &predicates_file {
        Some(p) => TaskPredicates::load(p)?,
        None => TaskPredicates::cup(&Cup::default()),
    };
    let mut config = SimulationConfig::default();
    config.execution.grasp.patch_points = patch_points;
    let human = PreparedHand::new(builtin::human()?)?;
    let (models, trials) = hand_trials(&hand, "custom", &predicates, target, &mut config, &human)?;
    let data = trials.to_dataset(|_| true)?;
    println!(
        "{} SIMULATED trials on the new hand ({})",
        data.len(),
        config.describe()
    );

    // Start from the model shipped for the 3-finger hand, or learn one on
    // the --source hand's own simulated trials (the paper's 3-finger side of
    // Table II: SMUWT on a 70/15/15 split).
    let source = match &source_hand {
        None => shipped_model(builtin::three_finger()?.name())?,
        Some((u, d)) => {
            let src = Hand::from_files(u, d)?.with_package_dirs(packages.clone());
            let mut src_config = config.clone();
            let (_, src_trials) = hand_trials(
                &src,
                "source",
                &predicates,
                source_target,
                &mut src_config,
                &human,
            )?;
            let settings = TrainSettings::default();
            let (model, metrics) = AssistantModel::train(
                &src_trials,
                src.name(),
                |_| true,
                &settings,
                format!(
                    "SMUWT on SIMULATED trials of `{}` ({})",
                    src.name(),
                    src_config.describe()
                ),
            )?;
            let src_data = src_trials.to_dataset(|_| true)?;
            let split = src_data.split(settings.fractions, settings.seed);
            println!(
                "source `{}`: {} SIMULATED trials; SMUWT exact-order accuracy {:.3} on {} held-out trials (ceiling {:.3})",
                src.name(),
                src_data.len(),
                metrics.accuracy,
                split.test.len(),
                ceiling_on(&src_data, &split.test)
            );
            model
        }
    };
    let refine = RefineConfig::default();
    let split = refine.target_split(data.len())?;
    let test = data.subset(&split.refine.test)?;
    println!(
        "\n{:<14} {:>16} {:>15}",
        "start", "after transfer", "after refining"
    );
    let mut best: Option<(f64, prefgrasp::model::PreferenceModel, String)> = None;
    for method in TransferMethod::paper() {
        let report = transfer_and_refine(&method, &source.model, &data, &refine)?;
        let last = report
            .epochs
            .last()
            .map_or(report.after_transfer.accuracy, |m| m.accuracy);
        println!(
            "{:<14} {:>16.3} {:>15.3}",
            method.name(),
            report.after_transfer.accuracy,
            last
        );
        if best.as_ref().is_none_or(|b| last > b.0) {
            best = Some((last, report.outcome.model, method.name()));
        }
    }
    let Some((accuracy, refined, method)) = best else {
        return Err("no transfer method ran".into());
    };
    println!(
        "(exact-order accuracy on {} held-out trials, ceiling {:.3}; refining used {} trials, half of the data)",
        test.len(),
        ceiling_on(&data, &split.refine.test),
        split.refine.train.len() + split.refine.validation.len()
    );

    // The refined model drives an assistant for the new hand. It keeps the
    // 3-finger model's feature normaliser: refining trained the network on
    // inputs scaled that way.
    let calibration = Calibration::fit(&refined, &data.subset(&split.refine.validation)?)?;
    let model = AssistantModel {
        hand: hand.name().to_owned(),
        model: refined,
        calibration,
        provenance: format!(
            "{method} from the shipped 3-finger model, refined by SMUWT on simulated trials of `{}`",
            hand.name()
        ),
        ..source
    };
    let mut assistant = Assistant::builder(hand.clone())
        .task_models(models)
        .model(model)
        .build()?;
    let command = CupTaskData::default().sample_command(
        &human.hand,
        prefgrasp::control::prelude::HAND_OVER_TASK,
        &mut <prefgrasp::control::rand::rngs::StdRng as prefgrasp::control::prelude::SeedableRng>::seed_from_u64(3),
    )?;
    let out = assistant.assist(&Command::new(command.configuration.clone()))?;
    println!(
        "\nassistant for the new hand ({method}, test accuracy {accuracy:.3}): a HandOver command -> {} (confidence {:.2})",
        out.grasp().strategy,
        out.confidence
    );
    for r in &out.ranking {
        println!("  {:<8} rank {}  score {:.3}", r.strategy, r.rank, r.score);
    }
    for e in &out.executed {
        println!(
            "  {:<8} executed: {} of {} fingers touching, force closure {}",
            e.strategy(),
            e.settle.fingers_in_contact(),
            e.settle.fingers.len(),
            if e.quality.force_closure { "yes" } else { "no" }
        );
    }

    // A gripper whose second jaw the description released closes each jaw
    // to contact; the real one is commanded as coupled, the arm moving the
    // hand (docs/frames.md, "Parallel grippers").
    if let Some(chosen) = out.executed_grasp()
        && !hand.model.released_mimics().is_empty()
    {
        match hand.coupled_equivalent(&chosen.configuration) {
            Ok(c) => println!(
                "  the coupled command for the executed {}: joints {:.4?}, the hand moved {:.1} mm",
                chosen.strategy(),
                c.joints,
                1e3 * (c.base.translation - chosen.configuration.base.translation).length()
            ),
            Err(e) => println!("  no coupled command for this gripper: {e}"),
        }
    }

    // Pictures: the operator's command and the new hand's executed proposals.
    let out_dir = PathBuf::from("target/custom_hand");
    std::fs::create_dir_all(&out_dir)?;
    let cup = CupGeometry::new(&Cup::default())?;
    let mut panels = vec![pictures::operator_panel(
        &human,
        &command.configuration,
        format!("task Hand Over, habit {}", command.habit),
    )];
    panels.extend(pictures::proposal_panels(&out, &PreparedHand::new(hand)?));
    let png = out_dir.join("grasps.png");
    pictures::grasps_picture(&panels, &cup)?.write_png(&png)?;
    let glb = out_dir.join("grasps.glb");
    pictures::write_scene_glb(&panels, &cup, &glb)?;
    println!(
        "\npictures of the command and the executed proposals: {} (3-D: {})",
        png.display(),
        glb.display()
    );
    Ok(())
}

/// A hand's task models and its SIMULATED trials: the task models (eq.
/// 6-8) grounded in grasps the hand can take (the grasp sampler's holding
/// grasps on the cup, executed with `config`'s contact patches, judged with
/// the hand's rated grip force, labelled by the task predicates: issue 31),
/// or, when a task gets too few grasps, the hand-written models of the
/// built-in hands, said and recorded in `config.grounding`; then the
/// study's commands, strategies and features on the hand, ranked by the
/// simulated evaluators. `label` names the hand in the trials.
fn hand_trials(
    hand: &Hand,
    label: &str,
    predicates: &TaskPredicates,
    target: Option<usize>,
    config: &mut SimulationConfig,
    human: &PreparedHand,
) -> Result<(CupModels, TrialSet), Box<dyn Error>> {
    let environment = Environment::builtin()?;
    let mass = ObjectMass::of_object(&environment.object, CERAMIC_DENSITY)?;
    let mut grounded = GroundedSettings::default();
    if let Some(n) = target {
        grounded = grounded.with_target(n);
    }
    grounded.sampler.grasp.patch_points = config.execution.grasp.patch_points;
    grounded.sampler.resistance = grounded.sampler.resistance.for_hand(hand);
    let written = CupModels::builtin()?;
    let t0 = std::time::Instant::now();
    let models = match GroundedTasks::sample(
        &PreparedHand::new(hand.clone())?,
        &environment.object,
        &mass,
        predicates,
        &grounded,
    ) {
        Ok(g) => {
            println!(
                "`{}`: task models grounded on {} holding grasps of {} candidates ({:.1} s): {}",
                hand.name(),
                g.grasps.len(),
                g.candidates,
                t0.elapsed().as_secs_f64(),
                g.tasks
                    .iter()
                    .map(|t| format!("{} {} held, mode {}", t.name, t.held, t.mode))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
            let operator = CupTaskData::default()
                .human_samples(CupModels::SAMPLES_PER_TASK, CupModels::SEED + 1)?;
            g.models(&operator, &written.intent)?
        }
        Err(e) => {
            println!(
                "`{}`: no grounded task models ({e}); the hand-written models of the built-in hands are used (try --target N or --predicates FILE)",
                hand.name()
            );
            // so that the trials say which models made them
            config.grounding = TaskGrounding::Written;
            written
        }
    };
    let raw = CupTaskData::default().commands(
        &human.hand,
        config.commands_per_task,
        config.command_seed,
    )?;
    let mut scenario = Scenario::generate_on(
        &models,
        Environment::from_models(&models, &Cup::default())?,
        human,
        &raw,
        &models.strategies(),
        &config.execution,
        config.image_side,
        vec![(label.into(), hand.clone())],
        |_, _| {},
    )?;
    // the study's names of the cup's tasks (the trial files' and the
    // evaluators')
    scenario.tasks = TASK_NAMES.iter().map(|t| (*t).to_owned()).collect();
    let trials = config.rank(scenario)?.trials;
    Ok((models, trials))
}
