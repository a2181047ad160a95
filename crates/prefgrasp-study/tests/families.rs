//! The scenario families generate data with their stated properties, the
//! verdict rule on constructed inputs, bad input, and the quick sweep end
//! to end (all SIMULATED).

use std::collections::BTreeMap;

use prefgrasp_study::StudyError;
use prefgrasp_study::families::ScenarioFamily;
use prefgrasp_study::scenario::TASK_NAMES;
use prefgrasp_study::sweep::{ClaimInputs, SweepConfig, Verdict, judge, run_sweep};

fn field_of(e: StudyError) -> String {
    match e {
        StudyError::InvalidConfig { field, .. } => field,
        other => panic!("not an InvalidConfig: {other}"),
    }
}

#[test]
fn rectified_two_finger_weights_are_zero_exactly_where_three_finger_ones_are_not_positive() {
    let f = ScenarioFamily::related_rectified()
        .simulate()
        .expect("simulate");
    let mut non_positive = 0;
    let mut positive = 0;
    for (e, ev) in f.simulation.evaluators.iter().enumerate() {
        for (t, w3) in ev.weights.iter().enumerate() {
            let w2 = f.trace.two_finger_weights[e][t];
            for m in 0..w3.len() {
                if w3[m] <= 0.0 {
                    non_positive += 1;
                    assert_eq!(w2[m], 0.0, "evaluator {e} task {t} feature {m}");
                } else {
                    positive += 1;
                    assert_eq!(w2[m], w3[m], "evaluator {e} task {t} feature {m}");
                    assert_ne!(w2[m], 0.0);
                }
            }
        }
    }
    // Not vacuous: both cases occur often.
    assert!(
        non_positive > 20 && positive > 20,
        "{non_positive} {positive}"
    );
}

#[test]
fn enhanced_two_finger_weights_are_pushed_away_from_their_mean() {
    let f = ScenarioFamily::related_enhanced()
        .simulate()
        .expect("simulate");
    for (e, ev) in f.simulation.evaluators.iter().enumerate() {
        for (t, w3) in ev.weights.iter().enumerate() {
            let mean = w3.iter().sum::<f64>() / w3.len() as f64;
            for (w2, w) in f.trace.two_finger_weights[e][t].iter().zip(w3) {
                approx::assert_abs_diff_eq!(*w2, w + (w - mean), epsilon = 1e-12);
            }
        }
    }
}

#[test]
fn noisy_raters_have_the_stated_share_of_random_rankings() {
    let plain = ScenarioFamily::paper_default().simulate().expect("default");
    for share in [0.1, 0.3] {
        let f = ScenarioFamily::noisy(share).simulate().expect("noisy");
        let trials = &f.simulation.trials.trials;
        assert_eq!(trials.len(), f.trace.random.len());
        let random = f.trace.random.iter().filter(|r| **r).count();
        let measured = random as f64 / trials.len() as f64;
        assert!((measured - share).abs() <= 0.03, "{share}: {measured}");
        // Every other trial is the default study's, unchanged; the random
        // ones differ from it about 5/6 of the time.
        let mut changed = 0;
        for ((t, p), r) in trials
            .iter()
            .zip(&plain.simulation.trials.trials)
            .zip(&f.trace.random)
        {
            if *r {
                changed += usize::from(t.rank != p.rank);
            } else {
                assert_eq!(t.rank, p.rank);
            }
        }
        let frac = changed as f64 / random.max(1) as f64;
        assert!(frac > 0.6 && frac < 0.95, "{frac}");
    }
}

#[test]
fn individuals_agree_less_than_the_default_population() {
    let d = ScenarioFamily::paper_default().simulate().expect("default");
    let i = ScenarioFamily::individuals()
        .simulate()
        .expect("individuals");
    for hand in ["three_finger", "two_finger"] {
        let cd = d.simulation.trials.agreement(|t| t.hand == hand).ceiling;
        let ci = i.simulation.trials.agreement(|t| t.hand == hand).ceiling;
        assert!(ci < cd - 0.05, "{hand}: individuals {ci} vs default {cd}");
    }
}

#[test]
fn small_data_has_the_stated_trials_per_hand() {
    for (n, per_hand) in [(5, 270), (10, 540)] {
        let f = ScenarioFamily::small_data(n).simulate().expect("small");
        for hand in ["three_finger", "two_finger"] {
            let c = f
                .simulation
                .trials
                .trials
                .iter()
                .filter(|t| t.hand == hand)
                .count();
            assert_eq!(c, per_hand);
        }
    }
}

#[test]
fn nonlinear_ranks_task_failing_grasps_below_the_others() {
    let family = ScenarioFamily::nonlinear();
    let threshold = family.layer.task_failure_z.expect("a threshold");
    let f = family.simulate().expect("nonlinear");
    let s = &f.simulation.scenario;
    // O1's mean and (population) std per task over the proposals of both
    // hands: the simulator's standardisation.
    let mut acc: BTreeMap<usize, (f64, f64, f64)> = BTreeMap::new();
    for hp in &s.proposals {
        let e = acc.entry(s.commands[hp.command].task).or_default();
        for p in &hp.proposals {
            e.0 += 1.0;
            e.1 += p.features[0];
            e.2 += p.features[0] * p.features[0];
        }
    }
    let (mut checked, mut o1_varies) = (0, 0);
    for t in &f.simulation.trials.trials {
        if t.proposals
            .iter()
            .any(|p| (p.features[0] - t.proposals[0].features[0]).abs() > 1e-9)
        {
            o1_varies += 1;
        }
        let task = TASK_NAMES.iter().position(|n| *n == t.task).expect("task");
        let (n, sum, sq) = acc[&task];
        let mean = sum / n;
        let sd = (sq / n - mean * mean).sqrt();
        let fails: Vec<bool> = t
            .proposals
            .iter()
            .map(|p| (p.features[0] - mean) / sd > threshold)
            .collect();
        if fails.iter().any(|x| *x) && fails.iter().any(|x| !*x) {
            checked += 1;
            let worst_ok = (0..3).filter(|&k| !fails[k]).map(|k| t.rank[k]).max();
            let best_fail = (0..3).filter(|&k| fails[k]).map(|k| t.rank[k]).min();
            assert!(best_fail > worst_ok, "{t:?}");
        }
    }
    // Since the grasping execution (issue 30) every executed grasp lies off
    // the robot task model's support (fitted to planned grasps; issue 31
    // grounds it), its posterior saturates and O1 is the same for the three
    // proposals of most commands (it differs in 160 of 2160 trials, none
    // across the threshold): the rule can only show where O1 differs.
    let trials = f.simulation.trials.trials.len();
    assert!(
        checked > 100 || o1_varies * 10 < trials,
        "only {checked} trials with a failing and a passing grasp, though O1 differs in {o1_varies}"
    );
}

#[test]
fn bad_input_names_the_field_before_any_work() {
    let e = ScenarioFamily::resolve(&["paper-defualt".to_owned()]).expect_err("unknown");
    assert_eq!(field_of(e), "family");
    let mut f = ScenarioFamily::noisy(0.1);
    f.layer.random_share = 1.5;
    assert!(field_of(f.validate().expect_err("share")).ends_with("layer.random_share"));
    f.layer.random_share = f64::NAN;
    assert!(field_of(f.simulate().expect_err("nan share")).ends_with("layer.random_share"));
    let mut f = ScenarioFamily::small_data(5);
    f.simulation.evaluators = 0;
    assert!(field_of(f.validate().expect_err("zero")).ends_with("simulation.evaluators"));
    // The sweep refuses before it starts (no progress is reported).
    let mut cfg = SweepConfig::new(true, None);
    cfg.families.push(f);
    let called = std::sync::atomic::AtomicBool::new(false);
    let e = run_sweep(&cfg, &|_| {
        called.store(true, std::sync::atomic::Ordering::SeqCst)
    })
    .expect_err("zero evaluators");
    assert!(field_of(e).ends_with("simulation.evaluators"));
    assert!(!called.load(std::sync::atomic::Ordering::SeqCst));
}

/// Inputs for two seeds where every claim clearly holds.
fn clear_inputs() -> ClaimInputs {
    let v = |a: f64, b: f64| vec![a, b];
    ClaimInputs {
        smuwt: v(0.85, 0.86),
        source_ceiling: v(0.87, 0.88),
        holdout_smuwt: v(0.80, 0.81),
        holdout_memorise: v(0.60, 0.62),
        holdout_ceiling: v(0.82, 0.83),
        holdout_selected: v(0.80, 0.81),
        degradation: [v(0.5, 0.6), v(0.1, 0.1), v(0.1, 0.12), v(0.02, 0.03)],
        variance: [
            v(0.004, 0.003),
            v(0.001, 0.001),
            v(0.001, 0.001),
            v(0.0002, 0.0003),
        ],
        after_transfer: [v(0.6, 0.62), v(0.7, 0.69), v(0.7, 0.71), v(0.72, 0.7)],
        refined: [v(0.8, 0.8), v(0.8, 0.81), v(0.8, 0.8), v(0.86, 0.87)],
        scratch_all: v(0.8, 0.81),
        scratch_half: v(0.7, 0.71),
        target_ceiling: v(0.9, 0.9),
    }
}

fn verdicts(x: &ClaimInputs) -> BTreeMap<String, Verdict> {
    judge("constructed", x)
        .into_iter()
        .map(|c| (c.claim, c.verdict))
        .collect()
}

#[test]
fn the_verdict_rule_on_constructed_inputs() {
    let x = clear_inputs();
    let v = verdicts(&x);
    assert_eq!(v.len(), 9);
    assert!(v.values().all(|v| *v == Verdict::Holds), "{v:?}");

    // Far from the ceiling: learns does not hold; within one std: not shown.
    let mut y = x.clone();
    y.smuwt = vec![0.70, 0.72];
    assert_eq!(verdicts(&y)["learns"], Verdict::DoesNotHold);
    y.smuwt = vec![0.80, 0.86];
    assert_eq!(verdicts(&y)["learns"], Verdict::NotShown);

    // Under the hold-out, the memorising baseline beating the model is a
    // "does not hold" even at the ceiling.
    let mut y = x.clone();
    y.holdout_memorise = vec![0.82, 0.83];
    assert_eq!(verdicts(&y)["learns_new_commands"], Verdict::DoesNotHold);
    assert_eq!(
        verdicts(&y)["learns_new_commands_selected"],
        Verdict::DoesNotHold
    );
    // The selected model is judged by the same rule on its own numbers:
    // SMUWT far from the ceiling, the selected model near it.
    let mut y = x.clone();
    y.holdout_smuwt = vec![0.70, 0.71];
    let cells = judge("constructed", &y);
    let get = |id: &str| cells.iter().find(|c| c.claim == id).expect("claim");
    assert_eq!(get("learns_new_commands").verdict, Verdict::DoesNotHold);
    assert_eq!(get("learns_new_commands_selected").verdict, Verdict::Holds);
    assert!(
        get("learns_new_commands")
            .why
            .contains("too far from the ceiling")
    );
    assert!(
        get("learns_new_commands_selected")
            .why
            .contains("better than memorising")
    );

    // Transfer methods equal to direct transfer: not shown; below: does not hold.
    let mut y = x.clone();
    y.after_transfer[1] = y.after_transfer[0].clone();
    y.after_transfer[2] = y.after_transfer[0].clone();
    y.after_transfer[3] = y.after_transfer[0].clone();
    assert_eq!(verdicts(&y)["transfer_beats_direct"], Verdict::NotShown);
    for m in 1..4 {
        y.after_transfer[m] = vec![0.4, 0.42];
    }
    assert_eq!(verdicts(&y)["transfer_beats_direct"], Verdict::DoesNotHold);

    // SMUWT as stable as SMUPA: the "most stable" part is not shown.
    let mut y = x.clone();
    y.degradation[1] = y.degradation[3].clone();
    assert_eq!(verdicts(&y)["stable"], Verdict::NotShown);
    y.degradation[0] = vec![0.0, 0.0];
    assert_eq!(verdicts(&y)["stable"], Verdict::DoesNotHold);

    // From scratch on the same half as good as refining: not shown.
    let mut y = x.clone();
    y.scratch_half = mean_refined(&y);
    assert_eq!(
        verdicts(&y)["transfer_makes_half_enough"],
        Verdict::NotShown
    );
    assert_eq!(verdicts(&y)["refining_recovers"], Verdict::Holds);
    y.scratch_all = vec![0.95, 0.95];
    assert_eq!(verdicts(&y)["refining_recovers"], Verdict::DoesNotHold);

    // TrEW refined below TrPW refined.
    let mut y = x;
    y.refined[1] = vec![0.9, 0.91];
    assert_eq!(verdicts(&y)["trew_best"], Verdict::DoesNotHold);
    assert_eq!(verdicts(&y)["direct_drops"], Verdict::Holds);
}

fn mean_refined(x: &ClaimInputs) -> Vec<f64> {
    (0..2)
        .map(|i| x.refined.iter().map(|r| r[i]).sum::<f64>() / 4.0)
        .collect()
}

#[test]
fn quick_sweep_end_to_end() {
    let cfg = SweepConfig::new(true, None);
    let families = cfg.families.len();
    let results = run_sweep(&cfg, &|_| {}).expect("sweep");
    let dir = std::env::temp_dir().join(format!("prefgrasp-sweep-{}", std::process::id()));
    let written = results.write_all(&dir).expect("write");
    assert_eq!(written.len(), 3);
    for p in &written {
        assert!(
            std::fs::metadata(p).expect("written").len() > 100,
            "{}",
            p.display()
        );
    }
    let text = std::fs::read_to_string(dir.join("sweep.json")).expect("json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("parses");
    assert_eq!(json["source"], "SIMULATED");
    let cells = json["cells"].as_array().expect("cells");
    let claims = json["claims"].as_array().expect("claims").len();
    assert_eq!(claims, 9);
    assert_eq!(cells.len(), families * claims);
    let mut seen = std::collections::BTreeSet::new();
    for c in cells {
        let v = c["verdict"].as_str().expect("verdict");
        assert!(["holds", "does_not_hold", "not_shown"].contains(&v), "{v}");
        assert!(!c["numbers"].as_array().expect("numbers").is_empty());
        seen.insert((
            c["family"].as_str().expect("family").to_owned(),
            c["claim"].as_str().expect("claim").to_owned(),
        ));
    }
    assert_eq!(
        seen.len(),
        families * claims,
        "one entry per family and claim"
    );
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).expect("svg");
    assert!(svg.contains("related-hands-rectified") && svg.contains("<rect"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn presets_round_trip_through_json_and_the_default_layer_changes_nothing() {
    for f in ScenarioFamily::all() {
        let text = serde_json::to_string(&f).expect("json");
        let back: ScenarioFamily = serde_json::from_str(&text).expect("parse");
        assert_eq!(back, f);
    }
    // paper-default through the layered path gives the plain simulation.
    let plain = prefgrasp_study::SimulationConfig::default()
        .simulate()
        .expect("plain");
    let layered = ScenarioFamily::paper_default().simulate().expect("layered");
    assert_eq!(plain.trials, layered.simulation.trials);
    assert!(layered.trace.random.iter().all(|r| !r));
}

/// Families that differ only in the 2-finger rule rank the 3-finger
/// hand alike, so their command hold-outs (on the 3-finger hand) are the
/// same: with a [`HoldoutMemo`] the second family's runs are the first's,
/// kept once per draw, and equal to what computing them again gives; a
/// family whose 3-finger rankings differ (noisy raters) is computed anew.
/// Without the comparison rows a run has no entry for them.
#[test]
fn a_memo_reuses_the_holdout_of_identical_source_trials() {
    use prefgrasp_study::holdout::command_holdout_draws;
    use prefgrasp_study::{ExperimentConfig, HoldoutConfig, HoldoutMemo, SimulationConfig};
    let quick = |name: &str| {
        let mut f = ScenarioFamily::resolve(&[name.to_owned()]).expect("preset")[0].clone();
        let q = SimulationConfig::quick();
        f.simulation.commands_per_task = q.commands_per_task;
        f.simulation.evaluators = q.evaluators;
        f.simulation.image_side = q.image_side;
        f
    };
    let cfg = ExperimentConfig::quick();
    let hold = HoldoutConfig {
        folds: 3,
        draws: 1,
        comparison_rows: false,
        ..HoldoutConfig::quick()
    };
    let memo = HoldoutMemo::default();
    let run = |f: &ScenarioFamily, memo: Option<&HoldoutMemo>| {
        command_holdout_draws(f, None, &cfg, &hold, &|_| Ok(None), memo, &|_| {}).expect("hold-out")
    };
    let a = run(&quick("related-hands-rectified"), Some(&memo));
    assert_eq!(memo.len(), 1);
    let b = run(&quick("related-hands-enhanced"), Some(&memo));
    assert_eq!(memo.len(), 1, "the same source trials are held out once");
    assert_eq!(a, b);
    assert_eq!(run(&quick("related-hands-enhanced"), None), b);
    let c = run(&quick("noisy-raters-30"), Some(&memo));
    assert_eq!(memo.len(), 2);
    assert_ne!(a, c);
    for r in &a {
        assert!(r.accuracy("SMUWT-SE").is_some() && r.accuracy("selected").is_some());
        assert!(r.accuracy("SMUWT-PL").is_none() && r.accuracy("linear-PL").is_none());
    }
}
