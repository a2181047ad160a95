//! One operator command: the three proposals as planned and as executed on the cup, their predicted ranking, the chosen grasp, and pictures of them (PNG and a 3-D glTF file).

use std::error::Error;
use std::path::PathBuf;

use prefgrasp::control::prelude::{CupTaskData, SeedableRng, USE_TASK};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::features::PreparedHand;
use prefgrasp::geometry::{Cup, CupGeometry, PosedHand, hand_cup_contacts};
use prefgrasp::kinematics::{LimitMode, builtin};
use prefgrasp::{Assistant, Command};

#[path = "common/pictures.rs"]
mod pictures;

fn main() -> Result<(), Box<dyn Error>> {
    // The 3-finger robot hand with every default: the built-in strategies
    // (intent, mimic, hybrid), the five features and the shipped model
    // (trained on the SIMULATED study).
    let robot = builtin::three_finger()?;
    let mut assistant = Assistant::builder(robot).build()?;

    // A simulated operator command: the human hand grasping the cup to use it.
    let human = builtin::human()?;
    let sample =
        CupTaskData::default().sample_command(&human, USE_TASK, &mut StdRng::seed_from_u64(7))?;
    println!("operator command: task Use, habit `{}`", sample.habit);
    let out = assistant.assist(&Command::new(sample.configuration.clone()))?;

    let tasks = ["Use", "Move", "HandOver"];
    let t = out.intent.probabilities();
    println!(
        "inferred intent T: Use {:.2}, Move {:.2}, HandOver {:.2}",
        t[0], t[1], t[2]
    );
    println!();
    // `assist` settles every proposal on the cup: the palm stops clear of
    // it, each finger closes until it touches; the features, the ranking
    // and the task success are those of the executed grasps. Depth: the
    // deepest penetration of the planned hand and of the executed one.
    let prepared_robot = PreparedHand::new(builtin::three_finger()?)?;
    let cup = CupGeometry::new(&Cup::default())?;
    println!(
        "{:<8} {:>4} {:>7} {:>8} {:>10} {:>7} {:>16} {:>8} {:>8} {:>7} {:>7}",
        "strategy",
        "rank",
        "score",
        "task succ",
        "solve",
        "time",
        "depth mm pl->ex",
        "retreat",
        "touching",
        "closure",
        "eps"
    );
    for ((r, report), e) in out.ranking.iter().zip(out.reports()).zip(&out.executed) {
        let planned = PosedHand::from_configuration(
            &prepared_robot.hand,
            &prepared_robot.shapes,
            &e.planned.configuration,
            LimitMode::Clamp,
        )?;
        let planned_depth = hand_cup_contacts(&cup, &planned, 0.0)?.max_penetration;
        println!(
            "{:<8} {:>4} {:>7.3} {:>8.3} {:>10} {:>5.0}us {:>7.1} -> {:>5.2} {:>6.1}mm {:>6}/{} {:>7} {:>7.4}",
            r.strategy,
            r.rank,
            r.score,
            r.task_success,
            format!("{:?}", report.status),
            report.elapsed.as_secs_f64() * 1e6,
            planned_depth * 1e3,
            e.settle.max_penetration * 1e3,
            e.settle.palm_retreat * 1e3,
            e.settle.fingers_in_contact(),
            e.settle.fingers.len(),
            if e.quality.force_closure { "yes" } else { "no" },
            e.quality.epsilon
        );
    }
    let g = out
        .executed_grasp()
        .ok_or("the shipped models rank executed grasps: every proposal is settled")?;
    println!();
    println!(
        "chosen: {} (confidence {:.2}) for the {} task",
        g.strategy(),
        out.confidence,
        tasks[out.intent.most_likely()]
    );
    let a = g.attributes;
    println!(
        "  executed (approached, closed to contact on the cup):\n  palm direction {:?}\n  palm centre    {:?} m\n  closures       {:?}\n  joints         {:?}",
        a.palm_direction()
            .to_array()
            .map(|v| (v * 1000.0).round() / 1000.0),
        a.palm_centre()
            .to_array()
            .map(|v| (v * 1000.0).round() / 1000.0),
        a.closures().map(|v| (v * 1000.0).round() / 1000.0),
        g.configuration
            .joints
            .iter()
            .map(|v| (v * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>()
    );

    // Pictures: the operator's hand and the three proposals on the cup,
    // each proposal as the hand executes it (the assistant's executed
    // grasps, their contacts marked), and the same scene as a 3-D file.
    let out_dir = PathBuf::from("target/quickstart");
    std::fs::create_dir_all(&out_dir)?;
    let prepared_human = PreparedHand::new(human)?;
    let mut panels = vec![pictures::operator_panel(
        &prepared_human,
        &sample.configuration,
        format!("task Use, habit {}", sample.habit),
    )];
    panels.extend(pictures::proposal_panels(&out, &prepared_robot));
    let png = out_dir.join("grasps.png");
    pictures::grasps_picture(&panels, &cup)?.write_png(&png)?;
    let glb = out_dir.join("grasps.glb");
    pictures::write_scene_glb(&panels, &cup, &glb)?;
    println!();
    println!(
        "pictures of the operator's grasp and the three executed proposals: {} (3-D: {})",
        png.display(),
        glb.display()
    );
    Ok(())
}
