//! URDF text -> `HandModel` (and forward kinematics of what loads).
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::kinematics::HandModel;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    if let Ok(model) = HandModel::from_urdf_str(text) {
        common::use_model(&model);
    }
});
