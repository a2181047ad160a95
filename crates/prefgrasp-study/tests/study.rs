//! The simulated study and the experiments, through the public API.

use prefgrasp_study::simulate::NoiseModel;
use prefgrasp_study::{
    ExperimentConfig, SimulationConfig, SourceKind, StudyConfig, StudyResults, run_study,
};

#[test]
fn the_simulator_is_deterministic_per_seed() {
    let cfg = SimulationConfig::quick();
    let a = cfg.simulate().expect("simulate");
    let b = cfg.simulate().expect("simulate again");
    assert_eq!(a.trials, b.trials);
    assert_eq!(a.trials.source.kind, SourceKind::Simulated);
    // 3 tasks x 6 commands x 8 evaluators x 2 hands.
    assert_eq!(a.trials.trials.len(), 3 * 6 * 8 * 2);
    let other = SimulationConfig {
        seed: cfg.seed + 1,
        ..cfg.clone()
    }
    .simulate()
    .expect("other seed");
    let ranks = |s: &prefgrasp_study::Simulation| -> Vec<Vec<u32>> {
        s.trials.trials.iter().map(|t| t.rank.clone()).collect()
    };
    assert_ne!(
        ranks(&a),
        ranks(&other),
        "another seed draws other rankings"
    );
    // The proposals do not depend on the evaluator seed.
    assert_eq!(a.scenario, other.scenario);
}

#[test]
fn the_default_study_has_the_papers_size_and_stated_disagreement() {
    let sim = SimulationConfig::default().simulate().expect("simulate");
    assert_eq!(sim.trials.hands(), vec!["three_finger", "two_finger"]);
    for hand in sim.trials.hands() {
        let n = sim.trials.trials.iter().filter(|t| t.hand == hand).count();
        assert_eq!(n, 1080, "{hand}");
    }
    // The stated rates (docs/results.md): evaluators disagree with their
    // command's majority order in 1-35 % of the trials per task (3-35 % before
    // issue 31, 3-30 % before issue 30), Use is
    // the hardest task on the 3-finger hand, as in the paper (since issue
    // 31's physics-checked anchors; Move since the features are computed on
    // the executed grasps, issue 13; Hand Over on the planned grasps since
    // issue 12, Use before), and the ceiling is 0.65-0.99 (0.65-0.97
    // before the grounded task models of issue 31, 0.7-0.97 before the
    // grasping execution, issue 30).
    let mut hardest_ceiling = 0.0;
    let mut others: Vec<f64> = Vec::new();
    for hand in ["three_finger", "two_finger"] {
        for task in ["hand_over", "move", "use"] {
            let a = sim.trials.agreement(|t| t.hand == hand && t.task == task);
            assert_eq!(a.trials, 360);
            assert_eq!(a.commands, 18);
            assert!(
                (0.65..=0.99).contains(&a.ceiling),
                "{hand} {task}: ceiling {}",
                a.ceiling
            );
            assert!(
                (0.01..=0.35).contains(&a.disagreement),
                "{hand} {task}: {}",
                a.disagreement
            );
            assert!(a.pairwise_disagreement > a.disagreement);
            if hand == "three_finger" {
                if task == "use" {
                    hardest_ceiling = a.ceiling;
                } else {
                    others.push(a.ceiling);
                }
            }
        }
    }
    assert!(
        others.iter().all(|&c| c > hardest_ceiling),
        "Use is the hardest task: {hardest_ceiling} vs {others:?}"
    );
    // The 2-finger population differs: its majority order differs from the
    // 3-finger one for some commands.
    let m3 = sim.trials.majority_orders(|t| t.hand == "three_finger");
    let m2 = sim.trials.majority_orders(|t| t.hand == "two_finger");
    let differ = m3
        .iter()
        .filter(|((_, task, c), m)| {
            m2.get(&("two_finger".to_owned(), task.clone(), *c))
                .is_some_and(|o| o.rank != m.rank)
        })
        .count();
    assert!(
        (5..=40).contains(&differ),
        "{differ} of 54 commands change order"
    );
}

#[test]
fn plackett_luce_noise_and_a_bad_config_are_handled() {
    let mut cfg = SimulationConfig::quick();
    cfg.noise_model = NoiseModel::PlackettLuce;
    let pl = cfg.simulate().expect("Plackett-Luce");
    let th = SimulationConfig::quick().simulate().expect("Thurstone");
    assert_eq!(pl.trials.trials.len(), th.trials.trials.len());
    assert_ne!(pl.trials, th.trials);

    cfg.tasks[2].task = "drink".into();
    let e = cfg.simulate().expect_err("wrong task").to_string();
    assert!(e.contains("tasks[2].task"), "{e}");

    let dir = std::env::temp_dir().join(format!("prefgrasp-study-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("bad.json");
    std::fs::write(&path, r#"{"experiment": {"seeds": []}}"#).expect("write");
    let e = StudyConfig::load(&path).expect_err("no seeds");
    assert!(e.to_string().contains("seeds"), "{e}");
    std::fs::write(&path, "{\"simulation\": {\"seed\": 1,\n \"nope\": 2}}").expect("write");
    let e = StudyConfig::load(&path).expect_err("unknown field");
    assert!(e.to_string().contains("line 2"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_quick_pipeline_fills_every_row_and_column_below_the_ceiling() {
    let sim_cfg = SimulationConfig::default();
    let sim = sim_cfg.simulate().expect("simulate");
    let cfg = ExperimentConfig::quick();
    let results = run_study(&sim.trials, Some(sim_cfg), &cfg, &|_| {}).expect("the quick pipeline");
    assert_eq!(results.tasks, vec!["hand_over", "move", "use"]);
    let labels: Vec<&str> = results.table.iter().map(|r| r.label.as_str()).collect();
    for want in [
        "3-Finger Baseline",
        "3-Finger SMUPA",
        "3-Finger SMUPE",
        "3-Finger SMUWT (learned model)",
        "3-Finger ceiling (same test trials)",
        "2-Finger (Directly Transfer)",
        "2-Finger (TrPW)",
        "2-Finger (TrNW)",
        "2-Finger (TrEW)",
        "2-Finger (Refined after TrEW)",
        "2-Finger from scratch, all data",
        "2-Finger from scratch, refining data (50 %)",
        "2-Finger ceiling (same test trials)",
    ] {
        assert!(labels.contains(&want), "missing row {want}: {labels:?}");
    }
    for r in &results.table {
        assert_eq!(r.accuracy.len(), 3, "{}", r.label);
        assert_eq!(r.average.values.len(), cfg.seeds.len(), "{}", r.label);
        for (acc, ceil) in r.accuracy.iter().zip(&r.ceiling) {
            assert_eq!(acc.values.len(), cfg.seeds.len(), "{}", r.label);
            for (a, c) in acc.values.iter().zip(&ceil.values) {
                assert!((0.0..=1.0).contains(a), "{}: {a}", r.label);
                // Sound: the ceiling is computed on the same test trials.
                assert!(a <= &(c + 1e-12), "{}: {a} above the ceiling {c}", r.label);
            }
        }
    }
    assert_eq!(results.stability.len(), 3 * 4);
    assert!(results.flow.is_some());
    let text = results.table_markdown();
    for col in ["Hand Over", "Move", "Use", "Average"] {
        assert!(text.contains(col), "{col}");
    }
    let report = results.report_markdown(&[]);
    assert!(report.contains("SIMULATED"));
    let back: StudyResults =
        serde_json::from_str(&results.to_json().expect("json")).expect("parse");
    assert_eq!(back.table, results.table);

    let dir = std::env::temp_dir().join(format!("prefgrasp-study-out-{}", std::process::id()));
    let written = results.write_all(&dir).expect("write");
    for name in [
        "report.md",
        "results.json",
        "simulation.json",
        "fig4_training.svg",
        "fig5_refining_move.svg",
        "fig6_refining_trew.svg",
        "fig7_flow.svg",
    ] {
        assert!(
            written.iter().any(|p| p.ends_with(name)) && dir.join(name).exists(),
            "{name}"
        );
    }
    let svg = std::fs::read_to_string(dir.join("fig4_training.svg")).expect("svg");
    assert!(svg.starts_with("<svg") && svg.contains("SMUWT"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn lab_trials_need_both_hands() {
    let sim = SimulationConfig::quick().simulate().expect("simulate");
    let mut only_three = sim.trials.clone();
    only_three.trials.retain(|t| t.hand == "three_finger");
    let e = run_study(&only_three, None, &ExperimentConfig::quick(), &|_| {})
        .expect_err("no target hand");
    assert!(e.to_string().contains("two_finger"), "{e}");
}

#[test]
fn habits_change_how_much_evaluators_want_to_be_followed() {
    // On every task and hand: evaluators whose habit is the habit the
    // command came from rank the proposal that follows the operator best
    // (smallest O2, kinematic distance, among the command's proposals)
    // better on average than evaluators of another habit.
    // (Before issue 13 this was asserted on Use handle commands, 3-finger
    // hand, for the mimic strategy: on the planned grasps mimic followed
    // the operator best there. On the executed grasps settling moves the
    // palm back and nearly every evaluator ranks that proposal first on
    // those 65 trials per habit (mean ranks 1.14 vs 1.02), so the test names
    // the proposal by its feature and pools the tasks.)
    let sim = SimulationConfig::default().simulate().expect("simulate");
    let tasks = ["use", "move", "hand_over"];
    let habit_of =
        |subject: u32, task: usize| sim.evaluators[subject as usize].habits[task].clone();
    let command_habit = |task: usize, index: u32| {
        sim.scenario
            .commands
            .iter()
            .find(|c| c.task == task && c.index == index)
            .map(|c| c.habit.clone())
    };
    let (mut own, mut other) = (Vec::new(), Vec::new());
    for t in &sim.trials.trials {
        let task = tasks.iter().position(|n| *n == t.task).expect("task");
        let (Some(h), Some(c)) = (habit_of(t.subject, task), command_habit(task, t.command)) else {
            continue;
        };
        let o2 = |k: usize| t.proposals[k].features[1];
        let best = (0..t.proposals.len())
            .min_by(|&a, &b| o2(a).total_cmp(&o2(b)))
            .expect("proposals");
        let r = f64::from(t.rank[best]);
        if h == c { own.push(r) } else { other.push(r) }
    }
    assert!(!own.is_empty() && !other.is_empty());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (own, other) = (mean(&own), mean(&other));
    assert!(
        own < other,
        "rank of the closest follower {own} (own habit) vs {other} (another habit)"
    );
}

#[test]
fn the_study_settles_every_proposal_and_old_configs_load() {
    use prefgrasp_study::prelude::TrialSet;
    let cfg = SimulationConfig {
        commands_per_task: 2,
        evaluators: 2,
        ..SimulationConfig::quick()
    };
    let sim = cfg.simulate().expect("simulate");
    let mut n = 0;
    for hp in &sim.scenario.proposals {
        for p in &hp.proposals {
            let e = p.executed.as_ref().expect("every proposal executed");
            assert!(e.max_penetration <= 0.5e-3, "{}", e.max_penetration);
            // the grasping execution may advance the palm past the plan (a
            // negative retreat), at most its `max_advance`
            assert!(e.palm_retreat >= -0.05 - 1e-9 && e.epsilon >= 0.0);
            assert_eq!(e.joints.len(), p.joints.len());
            n += 1;
        }
    }
    assert_eq!(n, 2 * 3 * 2 * 3);
    // the trial JSON carries them
    let back = TrialSet::from_json(&sim.trials.to_json().expect("json")).expect("parse");
    assert!(
        back.trials[0]
            .proposals
            .iter()
            .all(|p| p.executed.is_some())
    );
    // a config file written before the execution stage loads with the default
    let mut value = serde_json::to_value(&cfg).expect("to value");
    value.as_object_mut().expect("object").remove("execution");
    let old: SimulationConfig = serde_json::from_value(value).expect("old config");
    assert_eq!(old, cfg);
    // bad execution settings name the field
    let mut bad = cfg.clone();
    bad.execution.quality.friction = -1.0;
    let e = bad.simulate().expect_err("bad friction").to_string();
    assert!(e.contains("execution"), "{e}");
}
