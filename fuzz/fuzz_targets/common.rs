//! What every target does with a value its loader accepted: use it the way
//! the library would, so a loader that lets something through which later
//! panics is caught too. Everything here must be cheap (the run fails on
//! more than 1 s per input).
#![allow(dead_code)]

use prefgrasp::kinematics::{Hand, HandConfiguration, HandModel, LimitMode, Pose, WorkspaceBox};

/// The input as text; `None` (nothing to test) when it is not UTF-8, as the
/// loaders take `&str` (their file readers reject other bytes first).
pub fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// Forward kinematics of an accepted model at its neutral and mid
/// configurations.
pub fn use_model(model: &HandModel) {
    for q in [model.neutral_configuration(), model.mid_configuration()] {
        for mode in [LimitMode::Clamp, LimitMode::Strict] {
            let _ = model.fk(&q, mode);
        }
    }
    let _ = model.fk_all_joints(&vec![0.0; model.joints().len()]);
}

/// An accepted hand: its attributes at rest and half closed, its bounds and
/// its closures.
pub fn use_hand(hand: &Hand) {
    use_model(&hand.model);
    let rest = HandConfiguration {
        base: Pose::IDENTITY,
        joints: hand.rest_configuration(),
    };
    let half = HandConfiguration {
        base: Pose::IDENTITY,
        joints: hand.joints_from_closures([0.5; 3]),
    };
    for config in [&rest, &half] {
        let _ = hand.attributes(config);
        let _ = hand.attributes_with(config, LimitMode::Clamp);
        let _ = hand.role_closures(&config.joints);
        let _ = hand.fingertips(config);
        let _ = hand.palm_forward(config);
    }
    let _ = hand.attribute_bounds(&WorkspaceBox::default());
}
