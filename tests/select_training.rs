//! `AssistantModel::train_selected` (issue 34): the family chosen by inner
//! folds of whole commands, said in the provenance, deterministic, and
//! scored on commands neither the selection nor the fit saw.

use prefgrasp::AssistantModel;
use prefgrasp::assistant::TrainSettings;
use prefgrasp::kinematics::builtin::BuiltinHand;
use prefgrasp::model::{ModelFamily, SelectConfig};
use prefgrasp::study::simulate::SimulationConfig;

#[test]
fn training_by_selection_says_what_it_chose() {
    let sim = SimulationConfig::default()
        .simulate()
        .expect("simulated study");
    let which = BuiltinHand::ThreeFinger;
    let hand = which.load().expect("hand");
    // Cheap candidates: the fit and the choice are what is tested here.
    let cfg = SelectConfig::default()
        .candidates(vec![ModelFamily::linear(10.0), ModelFamily::linear(0.01)])
        .folds(3)
        .seed(1);
    let settings = TrainSettings {
        select: true,
        ..TrainSettings::default()
    };
    let train = || {
        AssistantModel::train_selected(
            &sim.trials,
            hand.name(),
            |t| t.hand == which.id(),
            &settings,
            &cfg,
            "test",
        )
        .expect("training")
    };
    let (model, test, selection) = train();
    // The choice is the best inner-fold score, and the provenance says it.
    let best = selection
        .scores
        .iter()
        .map(|s| s.accuracy)
        .fold(f64::MIN, f64::max);
    assert_eq!(selection.scores[selection.chosen].accuracy, best);
    assert!(selection.scores.iter().all(|s| s.fold_accuracy.len() == 3));
    assert!(
        model.provenance.contains(&selection.family().describe()),
        "{}",
        model.provenance
    );
    assert!(model.provenance.contains("inner folds of whole commands"));
    // A linear utility: no hidden layer.
    assert!(model.model.network().architecture().hidden.is_empty());
    // Better than chance (1/6 for the exact order of three) by half again:
    // 0.39 on the grasping execution's features (issue 30; above 0.5 on the
    // settled grasps', where a linear utility fits the pooled tasks
    // better), 0.31 since the physics-checked anchors of issue 31 (C1's
    // proposals of a task are nearly one grasp, so the pooled linear
    // utility has less to tell them by; the inner folds score it 0.32-0.34)
    assert!(
        test.accuracy > 1.5 / 6.0,
        "accuracy on unseen commands {}",
        test.accuracy
    );
    // Deterministic: the same model, bit for bit.
    let (again, _, _) = train();
    assert_eq!(
        again.to_json().expect("json"),
        model.to_json().expect("json")
    );
    // Too few commands for a validation part of whole commands is an error.
    let none = AssistantModel::train_selected(
        &sim.trials,
        hand.name(),
        |t| t.hand == which.id() && t.command == 0,
        &settings,
        &cfg,
        "test",
    );
    assert!(none.is_err());
}
