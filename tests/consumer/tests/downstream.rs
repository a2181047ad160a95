//! The packaged crates work as dependencies: the embedded hand and model
//! files load, and the assistant serves a command.

#[test]
fn the_packaged_facade_serves_a_command() {
    let (strategies, out) = prefgrasp_consumer::one_decision().expect("one decision");
    assert_eq!(strategies, ["intent", "mimic", "hybrid"]);
    assert_eq!(out.proposals.len(), 3);
    // every proposal executed on the cup
    assert_eq!(out.executed.len(), 3);
    assert!(
        out.executed_grasp()
            .expect("the shipped model ranks executed grasps")
            .settle
            .max_penetration
            <= 0.5e-3
    );
    assert!(out.chosen < 3);
    assert!(
        out.confidence > 0.0 && out.confidence < 1.0,
        "{}",
        out.confidence
    );
    let n = out.grasp().attributes.palm_direction().length();
    assert!((n - 1.0).abs() < 1e-9, "palm direction norm {n}");
    // The shipped model of the other built-in hand is in the package too.
    let two = prefgrasp::kinematics::builtin::two_finger().expect("2-finger hand");
    let m = prefgrasp::assistant::shipped_model(two.name()).expect("2-finger model");
    assert_eq!(m.strategies.len(), 3);
}
