//! The roll library (issue 31): a plan at a grasp of the library takes that
//! grasp's own roll; elsewhere the roll of the nearest grasps closest to the
//! operator's; anchors at the medoid or at chosen indices; the shipped
//! grounded files carry their physics-checked anchors.

use prefgrasp_control::cup::GroundedGrasps;
use prefgrasp_control::roll::{RollLibrary, scaled_distance};
use prefgrasp_kinematics::Vector;
use prefgrasp_kinematics::builtin::BuiltinHand;

fn grasp(x: f64) -> [f64; 9] {
    [1.0, 0.0, 0.0, x, 0.0, 0.05, 0.1, 0.1, 0.1]
}

#[test]
fn a_plan_at_a_grasp_takes_its_own_roll() {
    // two grasps 4 mm apart with different rolls
    let library = RollLibrary::new(
        vec![grasp(-0.07), grasp(-0.066)],
        vec![Vector::Y, Vector::Z],
    )
    .expect("library");
    let hint = Vector::Z;
    // at the first grasp: its own roll, whatever the hint
    assert_eq!(library.forward(&grasp(-0.07), hint), Vector::Y);
    // within SAME of it (0.5 mm = 0.025 scaled) still its own
    assert!(scaled_distance(&grasp(-0.0695), &grasp(-0.07)) < RollLibrary::SAME);
    assert_eq!(library.forward(&grasp(-0.0695), hint), Vector::Y);
    // half-way (2 mm from each, 0.1 scaled): the hint chooses among the
    // nearest
    let between = grasp(-0.068);
    assert!(scaled_distance(&between, &grasp(-0.07)) > RollLibrary::SAME);
    assert!(scaled_distance(&between, &grasp(-0.066)) > RollLibrary::SAME);
    assert_eq!(library.forward(&between, Vector::Z), Vector::Z);
    assert_eq!(library.forward(&between, Vector::Y), Vector::Y);
}

#[test]
fn anchors_are_the_medoid_or_the_chosen_sample() {
    let task = [grasp(-0.07), grasp(-0.06), grasp(-0.02)];
    // mean x = -0.05: nearest -0.06, then -0.07, then -0.02
    assert_eq!(RollLibrary::nearest_the_mean(&task), vec![1, 0, 2]);
    assert!(RollLibrary::nearest_the_mean(&[]).is_empty());
    let forwards = vec![Vector::Y; 3];
    let library = RollLibrary::new(task.to_vec(), forwards.clone())
        .expect("library")
        .with_anchors(&[&task]);
    assert_eq!(library.anchor(0), Some(&task[1]));
    assert_eq!(library.anchor(1), None);
    let chosen = RollLibrary::new(task.to_vec(), forwards)
        .expect("library")
        .with_anchors_at(&[&task, &task], &[2, 7]);
    assert_eq!(chosen.anchor(0), Some(&task[2]));
    // an index out of range ends the anchors there
    assert_eq!(chosen.anchor(1), None);
}

#[test]
fn the_shipped_grounded_grasps_name_their_anchors() {
    for hand in BuiltinHand::ROBOTS {
        let g = GroundedGrasps::shipped(hand)
            .expect("valid")
            .expect("robot");
        let tasks = g.samples.tasks().len();
        assert_eq!(g.anchors.len(), tasks, "{hand:?}");
        let rolls = g.rolls().expect("rolls");
        for t in 0..tasks {
            let samples = g.samples.samples(t);
            assert!(g.anchors[t] < samples.len());
            assert_eq!(rolls.anchor(t), Some(&samples[g.anchors[t]]));
        }
    }
    // anchors out of range are refused by name
    let mut g = GroundedGrasps::shipped(BuiltinHand::TwoFinger)
        .expect("valid")
        .expect("robot");
    g.anchors[0] = g.samples.samples(0).len();
    let text = serde_json::to_string(&g).expect("json");
    let err = GroundedGrasps::from_json(&text).expect_err("refused");
    assert!(err.to_string().contains("anchors"), "{err}");
    g.anchors.pop();
    let text = serde_json::to_string(&g).expect("json");
    assert!(GroundedGrasps::from_json(&text).is_err());
    // a file without anchors (before issue 31's physics check) still loads
    g.anchors.clear();
    let text = serde_json::to_string(&g).expect("json");
    let back = GroundedGrasps::from_json(&text).expect("loads");
    assert!(back.anchors.is_empty());
}
