//! The Bayes rate of a simulated study (`bayes_orders`): checked where it is
//! known exactly (no noise: the evaluators' own orders) and against the
//! trials it predicts.

use prefgrasp_study::simulate::SimulationLayer;
use prefgrasp_study::{BayesOrder, Simulation, SimulationConfig, bayes_orders, bayes_rate};

fn noiseless(cfg: &SimulationConfig) -> SimulationConfig {
    let mut c = cfg.clone();
    for t in &mut c.tasks {
        t.noise = 0.0;
        t.two_finger_shift.extra_noise = 0.0;
    }
    c
}

/// Per hand and task: the Bayes rate of `orders` and the majority-order
/// ceiling of `sim`'s trials.
fn rates_and_ceilings(
    sim: &Simulation,
    orders: &[BayesOrder],
) -> Vec<(&'static str, &'static str, f64, f64)> {
    let mut out = Vec::new();
    for hand in ["three_finger", "two_finger"] {
        for task in ["hand_over", "move", "use"] {
            let rate = bayes_rate(orders, hand, task).expect("rate");
            let ceiling = sim
                .trials
                .agreement(|t| t.hand == hand && t.task == task)
                .ceiling;
            out.push((hand, task, rate, ceiling));
        }
    }
    out
}

#[test]
fn without_noise_the_bayes_order_is_the_evaluators_majority() {
    let sim = noiseless(&SimulationConfig::quick())
        .simulate()
        .expect("simulate");
    let layer = SimulationLayer::default();
    let orders = bayes_orders(&sim, &layer, 3, 1).expect("bayes");
    // One order per hand and command.
    assert_eq!(orders.len(), 2 * 3 * 6);
    let majority = sim.trials.majority_orders(|_| true);
    for o in &orders {
        let m = &majority[&(o.hand.clone(), o.task.clone(), o.command)];
        assert_eq!(o.rank, m.rank, "{} {} {}", o.hand, o.task, o.command);
        let share = m.count as f64 / m.total as f64;
        assert!((o.probability - share).abs() < 1e-12, "{o:?} vs {share}");
    }
    for (hand, task, rate, ceiling) in rates_and_ceilings(&sim, &orders) {
        assert!((rate - ceiling).abs() < 1e-12, "{hand} {task}");
    }
    assert_eq!(bayes_rate(&orders, "three_finger", "pour"), None);
    // Inattentive evaluators mix in the uniform order: p = (1 - r) p0 + r / 6.
    let random = SimulationLayer {
        random_share: 0.3,
        ..SimulationLayer::default()
    };
    let mixed = bayes_orders(&sim, &random, 3, 1).expect("bayes");
    for (a, b) in orders.iter().zip(&mixed) {
        assert_eq!(a.rank, b.rank);
        assert!((b.probability - (0.7 * a.probability + 0.3 / 6.0)).abs() < 1e-12);
    }
    assert!(bayes_orders(&sim, &layer, 0, 1).is_err());
    let bad = SimulationLayer {
        random_share: 1.5,
        ..SimulationLayer::default()
    };
    assert!(bayes_orders(&sim, &bad, 10, 1).is_err());
}

#[test]
fn with_noise_the_bayes_orders_predict_the_trials_as_often_as_they_say() {
    let cfg = SimulationConfig {
        evaluators: 40,
        ..SimulationConfig::quick()
    };
    let sim = cfg.simulate().expect("simulate");
    let layer = SimulationLayer::default();
    let orders = bayes_orders(&sim, &layer, 2000, 3).expect("bayes");
    let again = bayes_orders(&sim, &layer, 2000, 4).expect("bayes, other draws");
    let mut hits = 0usize;
    let mut expected = 0.0;
    for o in &orders {
        assert!((1.0 / 6.0..=1.0).contains(&o.probability), "{o:?}");
        let trials: Vec<_> = sim
            .trials
            .trials
            .iter()
            .filter(|t| t.hand == o.hand && t.task == o.task && t.command == o.command)
            .collect();
        assert_eq!(trials.len(), 40);
        hits += trials.iter().filter(|t| t.rank == o.rank).count();
        expected += o.probability * trials.len() as f64;
    }
    for (a, b) in orders.iter().zip(&again) {
        // Other Monte Carlo draws: the same probabilities within their error
        // (40 x 2000 draws per command: sd below 0.002).
        let pb = if a.rank == b.rank { b.probability } else { 0.0 };
        assert!(
            (a.probability - pb).abs() < 0.01 || (a.probability - b.probability).abs() < 0.01,
            "{a:?} vs {b:?}"
        );
    }
    // The realised hits of 1 440 trials against their expectation: within
    // 4 standard deviations of a sum of Bernoulli draws (sd <= sqrt(n)/2).
    let n = sim.trials.trials.len() as f64;
    let sd = n.sqrt() / 2.0;
    assert!(
        (hits as f64 - expected).abs() < 4.0 * sd,
        "{hits} hits, {expected:.1} expected"
    );
    // No order beats the Bayes order in expectation, so the majority-order
    // ceiling on the trials themselves is above the Bayes rate but for a few
    // trials' noise.
    for (hand, task, rate, ceiling) in rates_and_ceilings(&sim, &orders) {
        assert!(rate <= ceiling + 0.05, "{hand} {task}: {rate} vs {ceiling}");
    }
}
