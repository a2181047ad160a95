//! Study config JSON (`SimulationConfig` and `ExperimentConfig`) ->
//! `StudyConfig`, validated.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::study::StudyConfig;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    if let Ok(cfg) = StudyConfig::from_json(text) {
        let json = serde_json::to_string(&cfg).expect("a config writes");
        let again = StudyConfig::from_json(&json).expect("a written config reads back");
        assert_eq!(again, cfg, "config round trip");
    }
});
