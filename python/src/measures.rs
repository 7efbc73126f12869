//! `basins.uncertainty`: the uncertainty exponent of a slice (`basins
//! measure`).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use basins::study::measures;

use crate::defaults;
use crate::engine::{detached, engine_request};
use crate::scene::Scene_;

/// `basins measure`: the uncertainty exponent of a slice, as JSON text.
#[pyfunction]
#[pyo3(signature = (scene, *, eps=None, directions=defaults::directions(), box_side=defaults::box_side(), backend=defaults::backend(), precision=defaults::precision(), threads=None, cpu_lanes=defaults::cpu_lanes(), progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn uncertainty(
    py: Python<'_>,
    scene: &Scene_,
    eps: Option<Vec<f64>>,
    directions: usize,
    box_side: u32,
    backend: &str,
    precision: &str,
    threads: Option<usize>,
    cpu_lanes: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let scene = scene.inner.clone();
    let eps = eps.unwrap_or_else(|| measures::default_eps(scene.slice.pixel_side()));
    if box_side == 0 {
        return Err(PyValueError::new_err("box_side must be at least 1"));
    }
    let request = engine_request(backend, threads, precision, cpu_lanes)?;
    let report = detached(py, progress, |control| {
        let selected = basins::backend::select(&request)?;
        measures::uncertainty(
            &scene,
            selected.engine.as_ref(),
            &eps,
            directions,
            box_side,
            control,
            &|_| {},
        )
    })?;
    Ok(serde_json::to_string(&report).expect("plain numbers"))
}
