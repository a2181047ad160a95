//! The Rust side of the Python package's equality tests and of its
//! overhead measurement: reads one JSON request on stdin, answers with
//! JSON on stdout, calling `prefgrasp` as a Rust user would.
//!
//! ```text
//! echo '{"assist": {"hand": "three_finger", "commands": [{"task": "use", "seed": 7}]}}' \
//!   | cargo run --profile wheel --manifest-path python/Cargo.toml --example reference
//! ```
//!
//! Requests (one key):
//! - `assist`: `{hand, commands: [{task, seed}], parallel?}`:
//!   one fresh assistant assists the commands in order; per command its
//!   pose (row-major 4x4), joints, the strategies, ranks, scores, chosen
//!   strategy, executed joints, contacts and confidence.
//! - `fk`: `{hand, seed, n}`: `n` joint arrays drawn uniformly within the
//!   limits (splitmix64 from `seed`) and every link's pose for each.
//! - `train`: `{trials: PATH, hand, seed}`: the model JSON of
//!   `AssistantModel::train` with `TrainSettings { seed, ..default }`.
//! - `bench`: `{hand, task, seed, calls}`: the median, 10th percentile and
//!   minimum of `calls` timed `assist` calls on one command (ns), after 10
//!   untimed ones.
//!
//! Floats print in the shortest form that reads back to the same bits, and
//! every float comes from the Rust side (Python parses them exactly; the
//! other way would need serde_json's `float_roundtrip`).

use std::error::Error;
use std::io::Read;
use std::time::Instant;

use prefgrasp::assistant::TrainSettings;
use prefgrasp::control::prelude::{CupTaskData, HAND_OVER_TASK, MOVE_TASK, SeedableRng, USE_TASK};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::kinematics::{Hand, HandConfiguration, LimitMode, Pose, builtin};
use prefgrasp::study::TrialSet;
use prefgrasp::{Assistant, AssistantModel, Command};
use serde_json::{Value, json};

// The binding's own conversion of 4x4 matrices, so both sides assist on
// the same poses to the bit.
#[path = "../src/pose.rs"]
#[allow(dead_code)]
mod pose;

type Res<T> = Result<T, Box<dyn Error>>;

fn hand(name: &str) -> Res<Hand> {
    let which = BuiltinHand::ALL
        .into_iter()
        .find(|b| b.id() == name)
        .ok_or_else(|| format!("no built-in hand `{name}`"))?;
    Ok(which.load()?)
}

/// The command and the 4x4 rows its pose was built from (what Python reads).
fn command(v: &Value) -> Res<(Command, [f64; 16])> {
    if let Some(task) = v.get("task").and_then(Value::as_str) {
        let t = match task {
            "use" => USE_TASK,
            "move" => MOVE_TASK,
            "hand_over" => HAND_OVER_TASK,
            other => return Err(format!("no task `{other}`").into()),
        };
        let seed = v.get("seed").and_then(Value::as_u64).unwrap_or(7);
        let human = builtin::human()?;
        let sample =
            CupTaskData::default().sample_command(&human, t, &mut StdRng::seed_from_u64(seed))?;
        // Through the 4x4 matrix the answer prints, as Python reads it.
        let rows = pose::pose_rows(&sample.configuration.base);
        let base = pose::pose_from_rows(&rows)?;
        return Ok((
            Command::new(HandConfiguration {
                base,
                joints: sample.configuration.joints,
            }),
            rows,
        ));
    }
    Err("a command is {task, seed}".into())
}

fn assistant(req: &Value) -> Res<Assistant> {
    let mut b = Assistant::builder(hand(req["hand"].as_str().unwrap_or("three_finger"))?);
    if let Some(p) = req.get("parallel").and_then(Value::as_bool) {
        b = b.parallel(p);
    }
    Ok(b.build()?)
}

fn assist(req: &Value) -> Res<Value> {
    let mut a = assistant(req)?;
    let mut out = Vec::new();
    for c in req["commands"].as_array().ok_or("commands: not an array")? {
        let (command, rows) = command(c)?;
        let r = a.assist(&command)?;
        let chosen = r
            .executed_grasp()
            .map_or(&r.grasp().configuration, |e| &e.configuration);
        let contacts: Vec<[f64; 3]> = r
            .executed_grasp()
            .map(|e| {
                e.settle
                    .contacts
                    .iter()
                    .map(|c| c.point.to_array())
                    .collect()
            })
            .unwrap_or_default();
        out.push(json!({
            "wrist_pose": rows.to_vec(),
            "joints": command.configuration.joints,
            "strategies": r.ranking.iter().map(|x| x.strategy.clone()).collect::<Vec<_>>(),
            "ranks": r.ranking.iter().map(|x| x.rank).collect::<Vec<_>>(),
            "scores": r.ranking.iter().map(|x| x.score).collect::<Vec<_>>(),
            "chosen": r.chosen,
            "executed_joints": chosen.joints,
            "executed_wrist_pose": pose::pose_rows(&chosen.base).to_vec(),
            "contact_points": contacts,
            "confidence": r.confidence,
        }));
    }
    Ok(Value::Array(out))
}

fn fk(req: &Value) -> Res<Value> {
    let h = hand(req["hand"].as_str().ok_or("hand: missing")?)?;
    let mut state = req["seed"].as_u64().unwrap_or(1);
    let mut uniform = || {
        // splitmix64
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    let limits = h.model.dof_limits();
    let mut out = Vec::new();
    for _ in 0..req["n"].as_u64().unwrap_or(10) {
        let joints: Vec<f64> = limits
            .iter()
            .map(|l| {
                let (lo, hi) = if l.lower.is_finite() && l.upper.is_finite() {
                    (l.lower, l.upper)
                } else {
                    (-1.0, 1.0)
                };
                lo + (hi - lo) * uniform()
            })
            .collect();
        let config = HandConfiguration {
            base: Pose::IDENTITY,
            joints,
        };
        let poses = h.link_poses(&config, LimitMode::Strict)?;
        out.push(json!({
            "q": config.joints,
            "poses": poses.poses.iter().map(|p| pose::pose_rows(p).to_vec()).collect::<Vec<_>>(),
        }));
    }
    Ok(json!(out))
}

fn train(req: &Value) -> Res<Value> {
    let trials = TrialSet::load(req["trials"].as_str().ok_or("trials: missing")?)?;
    let hand = req["hand"].as_str().ok_or("hand: missing")?.to_owned();
    let settings = TrainSettings {
        seed: req["seed"].as_u64().unwrap_or(1),
        ..TrainSettings::default()
    };
    let provenance = req["provenance"].as_str().unwrap_or("reference").to_owned();
    let (model, _) =
        AssistantModel::train(&trials, &hand, |t| t.hand == hand, &settings, provenance)?;
    Ok(json!({ "model": model.to_json()? }))
}

fn bench(req: &Value) -> Res<Value> {
    let mut a = assistant(req)?;
    let (command, _) = command(req)?;
    let calls = req["calls"].as_u64().unwrap_or(200) as usize;
    for _ in 0..10 {
        a.assist(&command)?;
    }
    let mut ns: Vec<u128> = Vec::with_capacity(calls);
    for _ in 0..calls {
        let t = Instant::now();
        let r = a.assist(&command)?;
        ns.push(t.elapsed().as_nanos());
        std::hint::black_box(r);
    }
    ns.sort_unstable();
    Ok(json!({
        "median_ns": ns[ns.len() / 2],
        "p10_ns": ns[ns.len() / 10],
        "min_ns": ns[0],
        "calls": calls,
    }))
}

fn main() -> Res<()> {
    let mut text = String::new();
    std::io::stdin().read_to_string(&mut text)?;
    let req: Value = serde_json::from_str(&text)?;
    let answer = if let Some(r) = req.get("assist") {
        assist(r)?
    } else if let Some(r) = req.get("fk") {
        fk(r)?
    } else if let Some(r) = req.get("train") {
        train(r)?
    } else if let Some(r) = req.get("bench") {
        bench(r)?
    } else {
        return Err("the request has none of assist, fk, train, bench".into());
    };
    println!("{answer}");
    Ok(())
}
