//! Hand description TOML -> `Hand`, with a fixed valid URDF: the first byte
//! picks one of the built-in hands' URDFs (human, 3-finger, 2-finger), the
//! rest is the description.
#![no_main]

mod common;

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use prefgrasp::kinematics::{HandDescription, HandModel, builtin};

fn models() -> &'static [HandModel; 3] {
    static MODELS: OnceLock<[HandModel; 3]> = OnceLock::new();
    MODELS.get_or_init(|| {
        [
            builtin::HUMAN_URDF,
            builtin::THREE_FINGER_URDF,
            builtin::TWO_FINGER_URDF,
        ]
        .map(|u| HandModel::from_urdf_str(u).expect("a built-in URDF loads"))
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Some(text) = common::text(rest) else {
        return;
    };
    let Ok(description) = HandDescription::from_toml_str(text) else {
        return;
    };
    let model = models()[usize::from(pick) % 3].clone();
    if let Ok(hand) = prefgrasp::kinematics::Hand::new(model, description) {
        common::use_hand(&hand);
    }
});
