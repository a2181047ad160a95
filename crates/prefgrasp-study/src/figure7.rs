//! Fig. 7 as the paper draws it: the grasps themselves at each step of the
//! ranking flow (the source hand's learned model, direct transfer, TrEW,
//! refined), in the order each step's model predicts, with the evaluators'
//! majority rank beside each, and the operator's command on the left.
//!
//! Each proposal is drawn as the hand executes it: the planned grasp
//! executed on the cup ([`prefgrasp_grasp::execute_grasp`]: approached and closed to contact), its contacts
//! marked. The pictures are shaded renders ([`ShadedRenderer`]) from the
//! paper's three-quarter view, with one camera for every panel so that
//! sizes compare.
//!
//! The proposals' base poses are rebuilt from their grasp attributes
//! ([`Hand::configuration_from_attributes`]); the roll about the palm
//! normal, which attributes leave free, comes from the operator's command
//! when the study is the built-in simulation (the command is regenerated
//! from its seed) and is the object's z axis otherwise. Only the built-in
//! hands (`three_finger`, `two_finger`) are drawn; for other hands the
//! figure is not written.

use std::path::{Path, PathBuf};

use prefgrasp_control::cup::CupTaskData;
use prefgrasp_control::strategy::strategy_colour;
use prefgrasp_geometry::{Cup, CupGeometry, HandShapes, PosedHand, ShapeSettings};
use prefgrasp_grasp::{GraspSettings, execute_grasp};
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector, builtin};
use prefgrasp_viz::{
    CameraPreset, FigureScene, LinkColours, Picture, Rgb, ShadedRenderer, ShadedSettings,
};

use crate::error::{Result, StudyError};
use crate::experiment::RankingFlow;
use crate::scenario::{builtin_robot_hands, task_index};
use crate::scenario::{hand_title, task_title};
use crate::simulate::SimulationConfig;

const CUP_COLOUR: Rgb = Rgb::new(236, 234, 224);
const RIGHT: Rgb = Rgb::new(30, 140, 50);
const WRONG: Rgb = Rgb::new(200, 40, 40);
const GREY: Rgb = Rgb::new(90, 90, 90);

/// The operator's command of the flow, regenerated from the simulation's
/// command seed.
fn operator_command(
    flow: &RankingFlow,
    sim: &SimulationConfig,
    human: &Hand,
) -> Result<Option<prefgrasp_control::cup::HumanCommand>> {
    let Some(task) = task_index(&flow.task) else {
        return Ok(None);
    };
    let commands =
        CupTaskData::default().commands(human, sim.commands_per_task, sim.command_seed)?;
    Ok(commands
        .into_iter()
        .filter(|c| c.task == task)
        .nth(flow.command as usize))
}

struct Drawn {
    hand: Hand,
    shapes: HandShapes,
    configuration: HandConfiguration,
    contacts: Vec<Vector>,
    strategy: String,
}

/// Writes `fig7_flow.png` into `dir`; `None` when the flow's hands are not
/// the built-in ones or it has no proposals (results of an older run).
///
/// # Errors
/// [`StudyError::Plot`] naming the file, and the lower crates' errors.
pub fn write_fig7_png(
    flow: &RankingFlow,
    simulation: Option<&SimulationConfig>,
    dir: &Path,
) -> Result<Option<PathBuf>> {
    let name = "fig7_flow.png";
    let hands = builtin_robot_hands()?;
    if flow.steps.is_empty()
        || flow
            .steps
            .iter()
            .any(|s| s.proposals.is_empty() || !hands.iter().any(|h| h.0 == s.hand))
    {
        return Ok(None);
    }
    let human = builtin::human()?;
    let command = match simulation {
        Some(sim) => operator_command(flow, sim, &human)?,
        None => None,
    };
    let hint = command.as_ref().map_or(Vector::Z, |c| c.forward);
    let cup = CupGeometry::new(&Cup::default())?;
    // every hand's proposals, executed, once per hand
    let mut drawn: Vec<(String, Vec<Drawn>)> = Vec::new();
    for step in &flow.steps {
        if drawn.iter().any(|d| d.0 == step.hand) {
            continue;
        }
        let hand = hands
            .iter()
            .find(|h| h.0 == step.hand)
            .map(|h| h.1.clone())
            .ok_or_else(|| perr(name, "hand"))?;
        let shapes = HandShapes::new(&hand, &ShapeSettings::default())?;
        let mut list = Vec::new();
        for (k, p) in step.proposals.iter().enumerate() {
            let a = GraspAttributes::from_array(p.attributes)?;
            let mut planned = hand.configuration_from_attributes(&a, hint, LimitMode::Clamp)?;
            if p.joints.len() == planned.joints.len() {
                planned.joints.clone_from(&p.joints);
            }
            let (configuration, contacts) =
                match execute_grasp(&hand, &shapes, &cup, &planned, &GraspSettings::default()) {
                    Ok(s) => (
                        s.configuration,
                        s.report.contacts.iter().map(|c| c.point).collect(),
                    ),
                    Err(_) => (planned, Vec::new()),
                };
            list.push(Drawn {
                hand: hand.clone(),
                shapes: shapes.clone(),
                configuration,
                contacts,
                strategy: flow.strategies.get(k).cloned().unwrap_or_default(),
            });
        }
        drawn.push((step.hand.clone(), list));
    }
    // scenes, and one sphere around all of them
    let mut scenes: Vec<(String, Vec<FigureScene>)> = Vec::new();
    let mut spheres = Vec::new();
    for (hand, list) in &drawn {
        let mut v = Vec::new();
        for d in list {
            let posed = PosedHand::from_configuration(
                &d.hand,
                &d.shapes,
                &d.configuration,
                LimitMode::Clamp,
            )?;
            let s = FigureScene::of_grasp(
                &posed,
                &d.hand,
                Rgb::from(strategy_colour(&d.strategy)),
                &cup,
                CUP_COLOUR,
                &d.contacts,
            )?;
            spheres.extend(s.spheres());
            v.push(s);
        }
        scenes.push((hand.clone(), v));
    }
    let operator_scene = match &command {
        Some(c) => {
            let shapes = HandShapes::new(&human, &ShapeSettings::default())?;
            let posed =
                PosedHand::from_configuration(&human, &shapes, &c.configuration, LimitMode::Clamp)?;
            let mut s = FigureScene::new();
            s.add_hand(
                &posed,
                &LinkColours::by_finger(&human, Rgb::from(strategy_colour("operator"))),
            )?;
            s.add_cup(&cup, CUP_COLOUR);
            spheres.extend(s.spheres());
            Some(s)
        }
        None => None,
    };
    let (w, h) = (360usize, 270usize);
    let renderer = ShadedRenderer::new(ShadedSettings::with_size(w, h))?;
    let camera = CameraPreset::ThreeQuarter.frame_spheres(
        &spheres,
        renderer.settings().fov_y,
        w as f64 / h as f64,
    )?;
    let title_h = 40;
    let head_h = 84;
    let label_h = 26;
    let k = flow.strategies.len().max(1);
    let cols = flow.steps.len() + usize::from(operator_scene.is_some());
    let gap = 24;
    let width = cols * w + (cols - 1) * gap + 20;
    let footer_h = 52;
    let height = title_h + head_h + k * (h + label_h) + footer_h + 10;
    let mut pic = Picture::new(width, height, Rgb::WHITE)?;
    pic.draw_text(
        10,
        10,
        &format!(
            "Fig. 7  {} command {}: the grasps in the order each step predicts (seed {})",
            task_title(&flow.task),
            flow.command,
            flow.seed
        ),
        2,
        Rgb::BLACK,
    );
    let mut x = 10i64;
    if let Some(s) = &operator_scene {
        let y = (title_h) as i64;
        pic.draw_text(x + 4, y + 4, "operator command", 2, Rgb::BLACK);
        pic.draw_text(x + 4, y + 26, "(human hand)", 2, GREY);
        let img = renderer.render(s, &camera)?;
        pic.blit(&img.picture, x, (title_h + head_h) as i64);
        x += (w + gap) as i64;
    }
    for (si, step) in flow.steps.iter().enumerate() {
        let y = title_h as i64;
        let ok = step.predicted == step.majority;
        pic.draw_text(x + 4, y + 4, &step.label, 2, Rgb::BLACK);
        pic.draw_text(
            x + 4,
            y + 26,
            &format!("on the {}", hand_title(&step.hand)),
            2,
            GREY,
        );
        pic.draw_text(
            x + 4,
            y + 48,
            if ok { "order: right" } else { "order: wrong" },
            2,
            if ok { RIGHT } else { WRONG },
        );
        let list = scenes
            .iter()
            .find(|s| s.0 == step.hand)
            .map(|s| &s.1)
            .ok_or_else(|| perr(name, "scene"))?;
        let mut order: Vec<usize> = (0..step.predicted.len()).collect();
        order.sort_by_key(|&i| step.predicted[i]);
        for (row, &i) in order.iter().enumerate() {
            let top = (title_h + head_h + row * (h + label_h)) as i64;
            let Some(scene) = list.get(i) else { continue };
            let img = renderer.render(scene, &camera)?;
            pic.blit(&img.picture, x, top);
            let strategy = flow.strategies.get(i).cloned().unwrap_or_default();
            let majority = step.majority.get(i).copied().unwrap_or(0);
            let agrees = majority == step.predicted[i];
            let ly = top + h as i64 + 4;
            pic.fill_rect(x + 4, ly, 14, 14, Rgb::from(strategy_colour(&strategy)));
            let end = pic.draw_text(
                x + 24,
                ly,
                &format!("{}. {strategy}", step.predicted[i]),
                2,
                Rgb::BLACK,
            );
            pic.draw_text(
                end + 12,
                ly,
                &format!("majority {majority}"),
                2,
                if agrees { RIGHT } else { WRONG },
            );
        }
        // an arrow to the next step
        if si + 1 < flow.steps.len() {
            let ax = x + w as i64 + 2;
            let ay = (title_h + head_h + h / 2) as f64;
            pic.draw_line(
                (ax as f64, ay),
                ((ax + gap as i64 - 6) as f64, ay),
                3.0,
                GREY,
            );
            let tip = (ax + gap as i64 - 4) as f64;
            pic.draw_line((tip - 7.0, ay - 6.0), (tip, ay), 3.0, GREY);
            pic.draw_line((tip - 7.0, ay + 6.0), (tip, ay), 3.0, GREY);
        }
        x += (w + gap) as i64;
    }
    pic.draw_text(
        10,
        (height - footer_h) as i64,
        "Each grasp as executed (approached and closed to contact on the cup); magenta: its contacts (a ring where hidden).",
        2,
        GREY,
    );
    pic.draw_text(
        10,
        (height - footer_h + 22) as i64,
        "majority: the evaluators' majority rank of the grasp (green where the step predicts it).",
        2,
        GREY,
    );
    let path = dir.join(name);
    pic.write_png(&path)?;
    Ok(Some(path))
}

fn perr(name: &str, what: &str) -> StudyError {
    StudyError::Plot {
        name: name.to_owned(),
        message: format!("internal: no {what} for a step"),
    }
}
