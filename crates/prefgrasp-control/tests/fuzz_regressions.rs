//! Inputs the fuzz target `gaussian_model` (`fuzz/`) found to break the
//! Gaussian task model loader; each must now be a named error.

use prefgrasp_control::gaussian::GaussianTaskModel;

fn model_json(priors: &str) -> String {
    let identity: Vec<String> = (0..9)
        .map(|i| {
            let row: Vec<&str> = (0..9).map(|j| if i == j { "1" } else { "0" }).collect();
            format!("[{}]", row.join(","))
        })
        .collect();
    let cov = format!("[{}]", identity.join(","));
    format!(
        r#"{{"tasks":["a","b"],"means":[[0,0,0,0,0,0,0,0,0],[1,1,1,1,1,1,1,1,1]],"covariances":[{cov},{cov}],"priors":{priors}}}"#
    )
}

/// Priors of 1e308 each: their sum overflowed, they normalised to 0 and the
/// model loaded with log priors of -inf (and wrote a file it could not read).
#[test]
fn priors_whose_sum_overflows_are_rejected() {
    let e = serde_json::from_str::<GaussianTaskModel>(&model_json("[1e308,1e308]"))
        .expect_err("overflowing priors");
    assert!(e.to_string().contains("priors"), "{e}");
}

/// A prior that underflows to 0 once normalised, the same.
#[test]
fn priors_that_normalise_to_zero_are_rejected() {
    let e = serde_json::from_str::<GaussianTaskModel>(&model_json("[5e-324,1e308]"))
        .expect_err("underflowing prior");
    assert!(e.to_string().contains("priors"), "{e}");
    // Ordinary priors still load.
    let m: GaussianTaskModel = serde_json::from_str(&model_json("[1,3]")).expect("loads");
    assert!((m.priors()[1] - 0.75).abs() < 1e-15);
}
