//! `basins._basins`: the library behind `import basins`.
//!
//! A thin shell, as the CLI is: every function here converts Python values,
//! calls one function of the `basins` library and converts the answer; its
//! defaults are the library's ([`defaults`]) and a map's arrays are the
//! CSV's columns ([`columns`]). The Python package
//! (`python/basins/__init__.py`) adds progress bars, numpy conversions of
//! array-likes and the result classes.
//!
//! Every engine run goes through [`engine::detached`]: the engine runs on a
//! thread of its own without the GIL, while the calling thread wakes every
//! 50 ms to report progress and to look for Ctrl-C, which cancels the run
//! (records written so far stay) and raises `KeyboardInterrupt`.
//!
//! - [`errors`]: library errors as Python exceptions, choices by name.
//! - [`engine`]: the engine request and the detached run.
//! - [`protocol`], [`scene`]: `basins.Protocol` and `basins.Scene`.
//! - [`map`], [`columns`]: `basins.map`, its result and arrays.
//! - [`census`], [`diff`], [`measures`], [`finder`]: `basins.census`,
//!   `basins.diff`, `basins.uncertainty`, `basins.run`.
//! - [`continuation`]: `basins.continuation`, a map series over one
//!   protocol field with its fractions and tipping matrices.
//! - [`pickle`]: results' pickled state.

mod census;
mod columns;
mod continuation;
mod defaults;
mod diff;
mod engine;
mod errors;
mod finder;
mod map;
mod measures;
mod pickle;
mod protocol;
mod scene;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use basins::Choice;
use basins::backend::BackendChoice;
use basins::engine::cpu::CpuLanes;
use basins::model::{Precision, Preset};
use basins::paint::ColorMode;
use basins::study::refine::Refine;

use errors::GpuError;

/// The protocol's table (what `Protocol.fields()` returns), for the
/// Python layer's keyword checks and the stubs' test.
#[pyfunction]
fn _protocol_fields(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    protocol::protocol_fields(py)
}

/// The names a choice takes, for the Python layer's docstrings and checks.
#[pyfunction]
fn _choices(kind: &str) -> PyResult<Vec<&'static str>> {
    fn names<T: Choice>() -> Vec<&'static str> {
        T::ALL.iter().map(|c| c.name()).collect()
    }
    Ok(match kind {
        "preset" => names::<Preset>(),
        "backend" => names::<BackendChoice>(),
        "precision" => names::<Precision>(),
        "refine" => names::<Refine>(),
        "color" => names::<ColorMode>(),
        "cpu_lanes" => names::<CpuLanes>(),
        other => return Err(PyValueError::new_err(format!("no choice '{other}'"))),
    })
}

#[pymodule]
fn _basins(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<protocol::Protocol_>()?;
    m.add_class::<scene::Scene_>()?;
    m.add_class::<map::Map>()?;
    m.add_class::<census::Census>()?;
    m.add_class::<diff::Diff>()?;
    m.add_class::<continuation::Continuation>()?;
    m.add_function(wrap_pyfunction!(map::map, m)?)?;
    m.add_function(wrap_pyfunction!(census::census, m)?)?;
    m.add_function(wrap_pyfunction!(diff::diff, m)?)?;
    m.add_function(wrap_pyfunction!(continuation::continuation, m)?)?;
    m.add_function(wrap_pyfunction!(measures::uncertainty, m)?)?;
    m.add_function(wrap_pyfunction!(finder::run, m)?)?;
    m.add_function(wrap_pyfunction!(map::_map_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(census::_census_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_choices, m)?)?;
    m.add_function(wrap_pyfunction!(_protocol_fields, m)?)?;
    m.add_function(wrap_pyfunction!(columns::_map_columns, m)?)?;
    m.add_function(wrap_pyfunction!(columns::_final_positions, m)?)?;
    m.add_function(wrap_pyfunction!(defaults::_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(defaults::_default_eps, m)?)?;
    m.add("GpuError", m.py().get_type::<GpuError>())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
