//! `GaussianTaskModel` JSON (serde); what loads gives a posterior and writes
//! back to the same model.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::control::gaussian::GaussianTaskModel;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    let Ok(model) = serde_json::from_str::<GaussianTaskModel>(text) else {
        return;
    };
    let x = [0.0, -1.0, 0.0, 0.0, 0.09, 0.06, 0.5, 0.4, 0.4];
    let _ = model.posterior(&x);
    let _ = model.log_likelihoods(&x);
    let json = serde_json::to_string(&model).expect("a loaded model writes");
    let again: GaussianTaskModel = serde_json::from_str(&json).expect("a written model reads back");
    assert_eq!(again, model, "Gaussian model round trip");
});
