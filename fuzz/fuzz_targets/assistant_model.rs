//! `AssistantModel` JSON; what loads ranks a feature vector, gives a
//! confidence and writes back.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::AssistantModel;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    let Ok(m) = AssistantModel::from_json(text) else {
        return;
    };
    let d = m.model.strategies() * m.model.features();
    let _ = m.model.rank(&vec![0.5; d]);
    let _ = m.calibration.confidence(0.1);
    if let Ok(json) = m.to_json() {
        let again = AssistantModel::from_json(&json).expect("a written model reads back");
        assert_eq!(again, m, "assistant model round trip");
    }
});
