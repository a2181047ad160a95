//! Python bindings of `prefgrasp`: the `prefgrasp._prefgrasp` extension
//! module that the `prefgrasp` Python package (python/prefgrasp) re-exports.
//!
//! Every entry point checks its arrays ([`arrays`]), turns each Rust error
//! family into its own Python exception ([`errors`]) and runs the work with
//! the GIL released ([`errors::detached`]), catching any panic so that none
//! reaches Python. docs/python.md lists what is bound.

use pyo3::prelude::*;

pub mod arrays;
pub mod assist;
pub mod data;
pub mod errors;
pub mod hand;
pub mod picture;
pub mod pose;

/// The extension module.
#[pymodule]
#[pyo3(name = "_prefgrasp")]
fn prefgrasp_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<hand::PyHand>()?;
    m.add_class::<assist::PyCommand>()?;
    m.add_class::<assist::PyAssistant>()?;
    m.add_class::<assist::PyAssistance>()?;
    m.add_class::<data::PyTrialSet>()?;
    m.add_class::<data::PyAssistantModel>()?;
    m.add_function(wrap_pyfunction!(assist::sample_command, m)?)?;
    m.add_function(wrap_pyfunction!(assist::_time_assist, m)?)?;
    m.add_function(wrap_pyfunction!(data::transfer, m)?)?;
    m.add_function(wrap_pyfunction!(data::refine, m)?)?;
    m.add_function(wrap_pyfunction!(data::reproduce_paper_json, m)?)?;
    m.add_function(wrap_pyfunction!(picture::render_grasps, m)?)?;
    Ok(())
}
