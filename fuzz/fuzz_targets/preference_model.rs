//! `PreferenceModel` JSON; what loads ranks a feature vector and writes back
//! to the same model.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::model::PreferenceModel;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    let Ok(model) = PreferenceModel::from_json(text) else {
        return;
    };
    let d = model.strategies() * model.features();
    let _ = model.rank(&vec![0.5; d]);
    if let Ok(json) = model.to_json() {
        let again = PreferenceModel::from_json(&json).expect("a written model reads back");
        assert_eq!(again, model, "model round trip");
    }
});
