//! One operator command: the three proposals, their predicted ranking, the chosen grasp, and a picture of them.

use std::error::Error;
use std::path::PathBuf;

use plotters::prelude::*;
use prefgrasp::control::prelude::{CupTaskData, SeedableRng, USE_TASK};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::features::PreparedHand;
use prefgrasp::geometry::{
    Camera, Cup, CupGeometry, PixelLabel, PosedHand, RenderSettings, Renderer, Scene,
};
use prefgrasp::kinematics::{LimitMode, Vector, builtin};
use prefgrasp::{Assistant, Command};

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
    println!(
        "{:<8} {:>5} {:>8} {:>13} {:>10} {:>9}",
        "strategy", "rank", "score", "task success", "solve", "time"
    );
    for (r, report) in out.ranking.iter().zip(out.reports()) {
        println!(
            "{:<8} {:>5} {:>8.3} {:>13.3} {:>10} {:>7.0}us",
            r.strategy,
            r.rank,
            r.score,
            r.task_success,
            format!("{:?}", report.status),
            report.elapsed.as_secs_f64() * 1e6
        );
    }
    let g = out.grasp();
    println!();
    println!(
        "chosen: {} (confidence {:.2}) for the {} task",
        g.strategy,
        out.confidence,
        tasks[out.intent.most_likely()]
    );
    let a = g.attributes;
    println!(
        "  palm direction {:?}\n  palm centre    {:?} m\n  closures       {:?}\n  joints         {:?}",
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

    // A picture: the operator's hand and the three proposals on the cup.
    let out_dir = PathBuf::from("target/quickstart");
    std::fs::create_dir_all(&out_dir)?;
    let path = out_dir.join("grasps.svg");
    let prepared_robot = PreparedHand::new(builtin::three_finger()?)?;
    let prepared_human = PreparedHand::new(human)?;
    let cup = CupGeometry::new(&Cup::default())?;
    let side = 96;
    let renderer = Renderer::new(RenderSettings::with_fov(side, side, 0.75)?)?;
    let camera = Camera::look_at(
        Vector::new(0.26, -0.26, 0.2),
        Vector::new(0.0, 0.0, 0.04),
        Vector::Z,
    )?;
    let mut panels = Vec::new();
    let human_posed = PosedHand::from_configuration(
        &prepared_human.hand,
        &prepared_human.shapes,
        &sample.configuration,
        LimitMode::Clamp,
    )?;
    panels.push(("operator".to_string(), human_posed));
    for p in &out.proposals {
        let posed = PosedHand::from_configuration(
            &prepared_robot.hand,
            &prepared_robot.shapes,
            &p.configuration,
            LimitMode::Clamp,
        )?;
        panels.push((
            format!(
                "{} (rank {})",
                p.strategy,
                out.ranking
                    .iter()
                    .find(|r| r.strategy == p.strategy)
                    .map_or(0, |r| r.rank)
            ),
            posed,
        ));
    }
    let scale = 3u32;
    let root = SVGBackend::new(
        &path,
        (
            side as u32 * scale * panels.len() as u32,
            side as u32 * scale + 24,
        ),
    )
    .into_drawing_area();
    root.fill(&WHITE)?;
    for (i, (name, posed)) in panels.iter().enumerate() {
        let mut scene = Scene::new();
        scene.add_hand(posed)?;
        scene.add_cup(&cup);
        let img = renderer.render(&scene, &camera)?;
        let x0 = (i * side) as i32 * scale as i32;
        for v in 0..side {
            for u in 0..side {
                let k = v * side + u;
                let shade =
                    |d: f64| (90.0 + 165.0 * (1.0 - ((d - 0.25) / 0.2).clamp(0.0, 1.0))) as u8;
                let colour = match img.labels[k] {
                    PixelLabel::Hand => RGBColor(shade(img.depth[k]), shade(img.depth[k]) / 2, 40),
                    PixelLabel::Cup => RGBColor(40, 90, shade(img.depth[k])),
                    _ => continue, // background: the white fill
                };
                let (x, y) = (
                    x0 + (u as i32) * scale as i32,
                    24 + (v as i32) * scale as i32,
                );
                root.draw(&Rectangle::new(
                    [(x, y), (x + scale as i32, y + scale as i32)],
                    colour.filled(),
                ))?;
            }
        }
        root.draw(&Text::new(
            name.clone(),
            (x0 + 6, 4),
            ("sans-serif", 16).into_font(),
        ))?;
    }
    root.present()?;
    println!();
    println!(
        "picture of the operator's grasp and the three proposals: {}",
        path.display()
    );
    Ok(())
}
