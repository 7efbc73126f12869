//! Every default the Python API uses, read from the library: the native
//! functions' signatures take them from here, and `_defaults()` hands the
//! same values to `basins/__init__.py`'s signatures (python/tests/
//! test_defaults.py checks both against the CLI's). A default the library
//! computes from other inputs (the uncertainty study's `eps`, from the
//! pixel) is `None` here and decided by the library.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use basins::Choice;
use basins::backend::BackendChoice;
use basins::engine::cpu::CpuLanes;
use basins::model::Precision;
use basins::study::analysis::ProfileOptions;
use basins::study::refine::Refine;
use basins::study::{census, map, measures};

use crate::scene::Scene_;

pub(crate) fn backend() -> &'static str {
    BackendChoice::default().name()
}
pub(crate) fn precision() -> &'static str {
    Precision::default().name()
}
pub(crate) fn cpu_lanes() -> &'static str {
    CpuLanes::default().name()
}
pub(crate) fn refine() -> &'static str {
    Refine::default().name()
}
/// Starts per engine batch (and per records write) of a map or census.
pub(crate) fn batch() -> usize {
    map::DEFAULT_RECORDS_BATCH
}
pub(crate) fn seed() -> u64 {
    census::DEFAULT_SEED
}
pub(crate) fn bins() -> usize {
    ProfileOptions::default().bins
}
pub(crate) fn exclude_rattlers() -> bool {
    ProfileOptions::default().exclude_rattlers
}
pub(crate) fn box_side() -> u32 {
    measures::DEFAULT_BOX
}
pub(crate) fn directions() -> usize {
    measures::DEFAULT_DIRECTIONS
}

/// The library's defaults of every public function's keywords, by function
/// (`map`, `census`, `measures`, `uncertainty`, `run`).
#[pyfunction]
pub(crate) fn _defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let engine = |d: &Bound<'_, PyDict>| -> PyResult<()> {
        d.set_item("backend", backend())?;
        d.set_item("precision", precision())?;
        d.set_item("cpu_lanes", cpu_lanes())
    };
    let all = PyDict::new(py);
    let m = PyDict::new(py);
    m.set_item("refine", refine())?;
    m.set_item("batch", batch())?;
    engine(&m)?;
    all.set_item("map", m)?;
    let c = PyDict::new(py);
    c.set_item("seed", seed())?;
    c.set_item("batch", batch())?;
    c.set_item("bins", bins())?;
    c.set_item("exclude_rattlers", exclude_rattlers())?;
    engine(&c)?;
    all.set_item("census", c)?;
    let s = PyDict::new(py);
    s.set_item("box_side", box_side())?;
    all.set_item("measures", s)?;
    let u = PyDict::new(py);
    u.set_item("eps", py.None())?;
    u.set_item("directions", directions())?;
    u.set_item("box_side", box_side())?;
    engine(&u)?;
    all.set_item("uncertainty", u)?;
    let r = PyDict::new(py);
    engine(&r)?;
    all.set_item("run", r)?;
    Ok(all)
}

/// The perturbation sizes the uncertainty study of `scene` runs when none
/// are given (they depend on its pixel): for the progress bar's total.
#[pyfunction]
pub(crate) fn _default_eps(scene: &Scene_) -> Vec<f64> {
    measures::default_eps(scene.inner.slice.pixel_side())
}
