//! C1's plateau (issue 31): with a saturated posterior the answer moves
//! toward the intended task's mean, never above the search's objective by
//! more than the tolerance, and stays feasible.

use prefgrasp_control::prelude::*;
use prefgrasp_kinematics::WorkspaceBox;
use prefgrasp_kinematics::builtin::{self, BuiltinHand};

#[test]
fn the_plateau_pull_keeps_the_objective_and_nears_the_mode() {
    let models =
        CupModels::for_builtin_hand(BuiltinHand::ThreeFinger, TaskGrounding::Grounded).expect("m");
    let human = builtin::human().expect("human");
    let robot = builtin::three_finger().expect("robot");
    let bounds = robot
        .attribute_bounds(&WorkspaceBox::default())
        .expect("bounds");
    let commands = CupTaskData::default()
        .commands(&human, 4, 23)
        .expect("commands");
    let mut pulled = IntentStrategy::new(models.robot.clone());
    let mut plain = IntentStrategy::new(models.robot.clone());
    plain.plateau_tolerance = None;
    pulled.plateau_tolerance = Some(1e-4);
    let (mut nearer, mut total) = (0, 0);
    let (mut sum_a, mut sum_b) = (0.0, 0.0);
    for c in &commands {
        let intent = models.intent.infer(&c.attributes).expect("intent");
        let input =
            StrategyInput::new(&c.attributes, &intent, &robot, &bounds).forward_hint(c.forward);
        let a = plain.propose(&input).expect("plain");
        let b = pulled.propose(&input).expect("pulled");
        let t = intent.probabilities();
        let f = |x: &[f64]| {
            let p = models.robot.posterior(x).expect("posterior");
            0.5 * p.iter().zip(t).map(|(p, t)| (p - t).powi(2)).sum::<f64>()
        };
        let (fa, fb) = (f(a.attributes.as_slice()), f(b.attributes.as_slice()));
        assert!(fb <= fa + 1e-4 + 1e-12, "{fb} > {fa} + 1e-4");
        // feasible: in the bounds, in the support
        for (k, x) in b.attributes.as_slice().iter().enumerate() {
            assert!(
                *x >= bounds.lower[k] - 1e-9 && *x <= bounds.upper[k] + 1e-9,
                "attribute {k} = {x}"
            );
        }
        let e = models
            .robot
            .mahalanobis_squared(b.attributes.as_slice())
            .expect("distance");
        let limit = chi_squared_quantile(0.99, 9).expect("quantile");
        assert!(e.iter().any(|&e| e <= limit + 1e-6));
        let likely = intent.most_likely();
        let da = models
            .robot
            .mahalanobis_squared(a.attributes.as_slice())
            .expect("d")[likely];
        let db = e[likely];
        // the segment leads to the mean; the palm direction made unit
        // may cost a little near it
        sum_a += da;
        sum_b += db;
        nearer += usize::from(db < da - 1e-6);
        total += 1;
    }
    assert!(nearer >= 1, "the pull moved no answer ({total} commands)");
    assert!(
        sum_b < sum_a,
        "on the whole nearer the mode: {sum_b} vs {sum_a}"
    );
}
