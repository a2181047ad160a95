//! The assistant's confidence means something: on the simulated study it is
//! higher for commands whose evaluators agree than for commands where they
//! split.

use std::collections::BTreeMap;

use prefgrasp::AssistantModel;
use prefgrasp::assistant::{TrainSettings, score_margin, shipped_model};
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::study::simulate::SimulationConfig;

#[test]
fn confidence_is_higher_where_simulated_evaluators_agree() {
    let sim = SimulationConfig::default()
        .simulate()
        .expect("simulated study");
    for which in BuiltinHand::ROBOTS {
        let hand = which.load().expect("hand");
        // A model trained on this very simulation (as the shipped ones are)...
        let (model, test) = AssistantModel::train(
            &sim.trials,
            hand.name(),
            |t| t.hand == which.id(),
            &TrainSettings::default(),
            "test",
        )
        .expect("training");
        assert!(
            test.accuracy > 0.5,
            "{}: held-out accuracy {}",
            which.id(),
            test.accuracy
        );
        // ...and the shipped model, which must still fit the simulator's features.
        let shipped = shipped_model(hand.name()).expect("shipped model");
        assert_eq!(shipped.features, sim.trials.features);
        assert_eq!(shipped.strategies, sim.trials.strategies);
        // per command: the share of evaluators who agree with the most common
        // first choice, and the model's confidence for that command
        let mut by_command: BTreeMap<(String, u32), (Vec<u32>, f64)> = BTreeMap::new();
        for t in sim.trials.trials.iter().filter(|t| t.hand == which.id()) {
            let entry = by_command
                .entry((t.task.clone(), t.command))
                .or_insert_with(|| {
                    let x: Vec<f64> = t
                        .proposals
                        .iter()
                        .flat_map(|p| p.features.iter().copied())
                        .collect();
                    let outputs = model.model.outputs(&x).expect("outputs");
                    (
                        Vec::new(),
                        model.calibration.confidence(score_margin(&outputs)),
                    )
                });
            let first = t.rank.iter().position(|&r| r == 1).expect("a first choice") as u32;
            entry.0.push(first);
        }
        let mut rows: Vec<(f64, f64)> = by_command
            .values()
            .map(|(firsts, conf)| {
                let mut counts = [0usize; 8];
                for &f in firsts {
                    counts[f as usize] += 1;
                }
                let agreement = *counts.iter().max().expect("counts") as f64 / firsts.len() as f64;
                (agreement, *conf)
            })
            .collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        let half = rows.len() / 2;
        let mean = |r: &[(f64, f64)]| r.iter().map(|x| x.1).sum::<f64>() / r.len() as f64;
        let (split, agree) = (mean(&rows[..half]), mean(&rows[half..]));
        println!(
            "{}: {} commands; mean confidence {split:.3} where evaluators split most (agreement {:.2}-{:.2}), {agree:.3} where they agree most ({:.2}-{:.2})",
            which.id(),
            rows.len(),
            rows[0].0,
            rows[half - 1].0,
            rows[half].0,
            rows[rows.len() - 1].0
        );
        assert!(
            agree > split,
            "{}: confidence {agree} (agreeing commands) <= {split} (split commands)",
            which.id()
        );
    }
}
