//! Inputs the fuzz targets (`fuzz/`, target `preference_model`) found to
//! crash the model file loader; each must now be a named error.

use prefgrasp_model::{ModelError, PreferenceModel};

/// A hidden layer of `usize::MAX / 2` neurons: counting the parameters
/// overflowed (a panic) before the layers were checked.
#[test]
fn a_huge_hidden_layer_is_an_invalid_architecture() {
    let text = r#"{"format":"prefgrasp-model","version":1,"strategies":2,"features":1,
        "architecture":{"inputs":2,"hidden":[9223372036854775807],"outputs":2},
        "layers":[{"weights":[],"bias":[]},{"weights":[],"bias":[]}],"normaliser":null}"#;
    let e = PreferenceModel::from_json(text).expect_err("too large");
    assert!(matches!(e, ModelError::CorruptModel { .. }), "{e:?}");
    assert!(e.to_string().contains("too many parameters"), "{e}");
}

/// Sizes that fit `usize` but not memory: no allocation is attempted.
#[test]
fn sizes_beyond_memory_are_an_invalid_architecture() {
    let text = r#"{"format":"prefgrasp-model","version":1,"strategies":2,"features":1,
        "architecture":{"inputs":2,"hidden":[1000000000000000000],"outputs":2},
        "layers":[{"weights":[],"bias":[]},{"weights":[],"bias":[]}],"normaliser":null}"#;
    let e = PreferenceModel::from_json(text).expect_err("too large");
    assert!(e.to_string().contains("too many parameters"), "{e}");
}

/// `strategies x features` overflowing `usize`.
#[test]
fn an_overflowing_shape_is_an_error() {
    let text = r#"{"format":"prefgrasp-model","version":1,
        "strategies":4294967296,"features":4294967296,
        "architecture":{"inputs":2,"hidden":[],"outputs":2},
        "layers":[{"weights":[[0.0,0.0],[0.0,0.0]],"bias":[0.0,0.0]}],"normaliser":null}"#;
    let e = PreferenceModel::from_json(text).expect_err("overflow");
    assert!(e.to_string().contains("overflows"), "{e}");
    assert!(PreferenceModel::new(usize::MAX, 2, &[3], 1).is_err());
}
