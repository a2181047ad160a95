//! Trial CSV -> `TrialSet`; what loads converts to a dataset and writes
//! back to the same set (the format is exact).
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::study::TrialSet;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    let Ok(set) = TrialSet::from_csv(text) else {
        return;
    };
    set.to_dataset(|_| true)
        .expect("a loaded set converts to a dataset");
    let again = TrialSet::from_csv(&set.to_csv()).expect("a written set reads back");
    assert_eq!(again, set, "CSV round trip");
});
