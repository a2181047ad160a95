//! Grounds the built-in robot hands' task models in grasps they can take
//! (issue 31) and writes the files the library ships,
//! `crates/prefgrasp-control/data/grounded_{three,two}_finger.json`.
//!
//! `cargo run --release --example ground_task_models [-- DIR]`
//!
//! For each built-in robot hand: the grasp sampler's holding grasps on the
//! built-in mug standing on a table (seed 0, up to 200 000 candidates, stop
//! at 1 500 held grasps), labelled by the cup's task predicates
//! (`TaskPredicates::cup`: Use leaves the opening and the handle free, Move
//! takes any holding grasp, Hand Over leaves the handle free on the side
//! away from the robot), each task's densest mode kept
//! (`prefgrasp::features::GroundedTasks`). The task models `M_r` are fitted
//! on these files when the library is built (`CupModels::for_builtin_hand`).
//! After regenerating them, rebuild and run `train_shipped_models`: the
//! preference models are trained on proposals of these task models.

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use prefgrasp::control::cup::GroundedGrasps;
use prefgrasp::control::roll::RollLibrary;
use prefgrasp::features::{Environment, GroundedSettings, GroundedTasks, PreparedHand};
use prefgrasp::grasp::{
    CERAMIC_DENSITY, ObjectMass, PhysicsObject, PhysicsSettings, TaskPredicates,
};
use prefgrasp::kinematics::builtin::BuiltinHand;

/// How many samples per task, nearest its mean first, are tried as its
/// anchor in the physics test.
const ANCHOR_TRIES: usize = 20;

/// Six decimals: micrometres and micro-units, far below the grasps' spread.
fn round(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn main() -> Result<(), Box<dyn Error>> {
    let out = std::env::args().nth(1).map_or_else(
        || PathBuf::from("crates/prefgrasp-control/data"),
        PathBuf::from,
    );
    std::fs::create_dir_all(&out)?;
    let environment = Environment::builtin()?;
    let mass = ObjectMass::of_object(&environment.object, CERAMIC_DENSITY)?;
    let predicates = TaskPredicates::cup(&Default::default());
    let physics = PhysicsObject::new(&environment.object, mass)?;
    let settings = GroundedSettings::default();
    for which in BuiltinHand::ROBOTS {
        let robot = PreparedHand::new(which.load()?)?;
        let t0 = Instant::now();
        let g = GroundedTasks::sample(&robot, &environment.object, &mass, &predicates, &settings)?;
        let secs = t0.elapsed().as_secs_f64();
        // each task's anchor: the sample nearest its mean that holds in the
        // physics test as C1 executes it (the 20 nearest tried)
        let t1 = Instant::now();
        let found = g.physics_anchors(
            &robot,
            &environment.object,
            &physics,
            &PhysicsSettings::default(),
            ANCHOR_TRIES,
        )?;
        let anchors: Vec<usize> = found
            .iter()
            .zip(&g.tasks)
            .map(|(a, t)| {
                a.ok_or_else(|| {
                    format!(
                        "{}: no sample of {} among its {ANCHOR_TRIES} nearest its mean holds in the physics test",
                        which.id(),
                        t.name
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        println!(
            "{}: physics anchors (rank by distance to the task's mean) {:?} in {:.1} s",
            which.id(),
            anchors
                .iter()
                .enumerate()
                .map(|(t, &j)| {
                    let rank = RollLibrary::nearest_the_mean(g.samples.samples(t))
                        .iter()
                        .position(|&k| k == j)
                        .unwrap_or(0);
                    format!("{} #{rank}", g.tasks[t].name)
                })
                .collect::<Vec<_>>(),
            t1.elapsed().as_secs_f64()
        );
        let mut samples = prefgrasp::control::prelude::TaskSamples::new(g.samples.tasks().clone());
        let mut forwards = Vec::new();
        for (t, members) in g.members.iter().enumerate() {
            let mut f_t = Vec::new();
            for (j, &i) in members.iter().enumerate() {
                // the fitted samples: the executed attributes in the bounds
                let a = g.samples.samples(t)[j].map(round);
                samples.push(t, &a)?;
                let f = robot
                    .hand
                    .palm_forward(&g.grasps[i].executed.configuration)?;
                f_t.push([round(f.x), round(f.y), round(f.z)]);
            }
            forwards.push(f_t);
        }
        let file = GroundedGrasps {
            hand: robot.hand.name().to_owned(),
            note: format!(
                "SIMULATED: the grasp sampler's holding grasps of this hand on the built-in mug \
                 (0.294 kg) standing on a table, seed {}, target {} held, budget {} candidates; \
                 labelled by TaskPredicates::cup, each task's densest mode (radius {}); \
                 executed attributes. examples/ground_task_models.rs",
                settings.sampler.seed,
                settings.sampler.target,
                settings.sampler.candidates,
                settings.mode_radius
            ),
            candidates: g.candidates,
            held: g.grasps.len(),
            task_held: g.tasks.iter().map(|t| t.held).collect(),
            samples,
            forwards,
            anchors,
        };
        let path = out.join(format!("grounded_{}.json", which.id()));
        std::fs::write(&path, serde_json::to_string(&file)? + "\n")?;
        println!(
            "{}: {} held grasps of {} candidates in {secs:.1} s; per task held / most specific / mode: {}; wrote {}",
            which.id(),
            g.grasps.len(),
            g.candidates,
            g.tasks
                .iter()
                .map(|t| format!("{} {} / {} / {}", t.name, t.held, t.specific, t.mode))
                .collect::<Vec<_>>()
                .join(", "),
            path.display()
        );
    }
    Ok(())
}
