//! `basins.run`: the packing finder on arbitrary starts, its results as
//! the map CSV's run (and classification) columns ([`crate::columns`]).

use numpy::ndarray::{Array1, Array3};
use numpy::{IntoPyArray, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use basins::BasinsError;
use basins::engine::Batch;
use basins::model::System;
use basins::model::classify::{Catalogue, Outcome, classify_runs};
use basins::study::columns::{FINAL_POSITIONS, Scope};
use basins::study::map::PixelRecord;

use crate::columns::put_columns;
use crate::defaults;
use crate::engine::{detached, engine_request};
use crate::errors::{OrPy, sizes, to_py};
use crate::protocol::Protocol_;

/// The packing finder on arbitrary starts: `starts` of shape (M, N, 2).
#[pyfunction]
#[pyo3(signature = (starts, sizes, protocol, *, classify=false, backend=defaults::backend(), precision=defaults::precision(), threads=None, cpu_lanes=defaults::cpu_lanes(), progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<'py>(
    py: Python<'py>,
    starts: PyReadonlyArray3<'py, f64>,
    sizes: &str,
    protocol: &Protocol_,
    classify: bool,
    backend: &str,
    precision: &str,
    threads: Option<usize>,
    cpu_lanes: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let shape = starts.shape().to_vec();
    let (m, n) = (shape[0], shape[1]);
    if shape[2] != 2 {
        return Err(PyValueError::new_err(format!(
            "starts must have shape (M, N, 2), got {shape:?}"
        )));
    }
    let system = System::new(n, self::sizes(sizes)?).py()?;
    let view = starts.as_array();
    for (k, start) in view.outer_iter().enumerate() {
        if let Some(bad) = start.iter().find(|c| !c.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "starts[{k}] has a non-finite coordinate ({bad})"
            )));
        }
        if let Some(bad) = start.iter().find(|c| !(0.0..=1.0).contains(*c)) {
            return Err(PyValueError::new_err(format!(
                "starts[{k}] has a coordinate {bad} outside the box [0, 1]"
            )));
        }
    }
    let initial: Vec<f64> = view.iter().copied().collect();
    let protocol = protocol.inner;
    let request = engine_request(backend, threads, precision, cpu_lanes)?;
    let (runs, engine) = detached(py, progress, |control| {
        let selected = basins::backend::select(&request)?;
        let batch = Batch {
            system: &system,
            protocol: &protocol,
            initial: &initial,
        };
        let runs = selected.engine.run(&batch, control)?;
        Ok((runs, selected.engine.describe()))
    })?;
    if runs.iter().any(Option::is_none) {
        return Err(to_py(BasinsError::Interrupted));
    }
    let runs: Vec<_> = runs.into_iter().flatten().collect();
    let d = PyDict::new(py);
    let mut positions = Array3::<f64>::zeros((m, n, 2));
    for (k, r) in runs.iter().enumerate() {
        for i in 0..n {
            positions[[k, i, 0]] = r.positions[2 * i];
            positions[[k, i, 1]] = r.positions[2 * i + 1];
        }
    }
    d.set_item(FINAL_POSITIONS.python, positions.into_pyarray(py))?;
    d.set_item("engine", engine)?;
    // The finder's results as map records, so that the CSV's run (and
    // with `classify` its classification) columns name and fill them.
    let mut catalogue = Catalogue::new(&system);
    let outcomes = if classify {
        let wrapped: Vec<_> = runs.iter().cloned().map(Some).collect();
        classify_runs(&mut catalogue, &wrapped)
    } else {
        vec![(Outcome::NotJammed, None); m]
    };
    let records: Vec<PixelRecord> = runs
        .into_iter()
        .zip(outcomes)
        .enumerate()
        .map(|(k, (run, (outcome, n_rattlers)))| PixelRecord {
            col: k as u32,
            row: 0,
            start: [f64::NAN; 2],
            run: Some(run),
            outcome,
            n_rattlers,
            determinacy: None,
            filled: false,
        })
        .collect();
    put_columns(&d, &records, &[m], |c| {
        c.scope == Scope::Run || (classify && c.scope == Scope::Class)
    })?;
    if classify {
        d.set_item(
            "unstable",
            Array1::from_iter(
                records
                    .iter()
                    .map(|p| matches!(p.outcome, Outcome::Unstable)),
            )
            .into_pyarray(py),
        )?;
        d.set_item(
            "catalogue",
            serde_json::to_string(&catalogue).expect("plain numbers"),
        )?;
    }
    Ok(d)
}
