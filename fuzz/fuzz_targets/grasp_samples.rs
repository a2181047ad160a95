//! Grasp sample files (CSV and JSON, issue 19): never a panic; what loads
//! has finite grasps with unit palm directions, writes back to the same
//! samples in both forms, and fits or fails with an error.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::control::gaussian::GaussianParams;
use prefgrasp::control::samples::GraspSamples;

fuzz_target!(|data: &[u8]| {
    let Some(text) = common::text(data) else {
        return;
    };
    for loaded in [
        GraspSamples::from_csv(text, None),
        GraspSamples::from_json(text, None),
    ] {
        let Ok(samples) = loaded else {
            continue;
        };
        for pool in [&samples.robot, &samples.operator] {
            for (_, a) in pool.iter() {
                assert!(a.iter().all(|v| v.is_finite()), "finite attributes");
                let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                assert!((n - 1.0).abs() < 1e-6, "unit palm direction");
            }
        }
        let csv = GraspSamples::from_csv(&samples.to_csv().expect("samples write as CSV"), None)
            .expect("written CSV reads back");
        assert_eq!(csv, samples, "CSV round trip");
        let json = samples.to_json().expect("samples write as JSON");
        let back = GraspSamples::from_json(&json, None).expect("written JSON reads back");
        assert_eq!(back, samples, "JSON round trip");
        let _ = samples.fit(&GaussianParams::default());
    }
});
