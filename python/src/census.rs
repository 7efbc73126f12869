//! `basins.census` and its report (Method 2), as `basins census --json`
//! writes it.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use basins::model::Protocol;
use basins::model::classify::Catalogue;
use basins::output::check_all;
use basins::study::analysis::ProfileOptions;
use basins::study::census::{
    CensusReport, CensusRun, CensusSpec, Shard, census_plan, run_and_finish,
};

use crate::defaults;
use crate::engine::{detached, engine_request};
use crate::errors::{OrPy, sizes};
use crate::pickle::{from_cbor, to_cbor};
use crate::protocol::{Protocol_, protocol_edit};

/// A census report as `basins census --json` writes it.
#[pyclass(module = "basins._basins", frozen)]
pub struct Census {
    report: CensusReport,
}

#[pymethods]
impl Census {
    fn json(&self) -> String {
        serde_json::to_string_pretty(&self.report).expect("plain numbers")
    }
    fn save_json(&self, path: PathBuf) -> PyResult<()> {
        self.report.save_json(&path).py()
    }
    /// The summary `basins census` prints.
    fn text(&self) -> String {
        self.report.to_string()
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let from_state = py.import("basins._basins")?.getattr("_census_from_state")?;
        Ok((from_state, (to_cbor(py, &slf.get().report, "a census")?,)))
    }
}

/// A census report from its pickled state (`Census.__reduce__`).
#[pyfunction]
pub(crate) fn _census_from_state(state: &[u8]) -> PyResult<Census> {
    Ok(Census {
        report: from_cbor(state, "census")?,
    })
}

/// `basins census`: Method 2 on uniform random starts.
#[pyfunction]
#[pyo3(signature = (n, sizes, samples, *, seed=defaults::seed(), protocol=None, preset=None, nudges=0, records=None, batch=defaults::batch(), catalogue=None, bins=defaults::bins(), exclude_rattlers=defaults::exclude_rattlers(), backend=defaults::backend(), precision=defaults::precision(), threads=None, cpu_lanes=defaults::cpu_lanes(), progress=None, **fields))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn census(
    py: Python<'_>,
    n: usize,
    sizes: &str,
    samples: u64,
    seed: u64,
    protocol: Option<&Protocol_>,
    preset: Option<&str>,
    nudges: u32,
    records: Option<PathBuf>,
    batch: usize,
    catalogue: Option<PathBuf>,
    bins: usize,
    exclude_rattlers: bool,
    backend: &str,
    precision: &str,
    threads: Option<usize>,
    cpu_lanes: &str,
    progress: Option<Py<PyAny>>,
    fields: Option<&Bound<'_, PyDict>>,
) -> PyResult<Census> {
    let edit = protocol_edit(preset, fields, "census")?;
    let base = protocol.map_or_else(Protocol::standard, |p| p.inner);
    let spec = CensusSpec {
        n,
        sizes: self::sizes(sizes)?,
        protocol: edit.apply(base).py()?,
        samples,
        seed,
        nudges,
    };
    spec.validate().py()?;
    if batch == 0 {
        return Err(PyValueError::new_err("batch must be at least 1"));
    }
    if bins == 0 {
        return Err(PyValueError::new_err("bins must be at least 1"));
    }
    let request = engine_request(backend, threads, precision, cpu_lanes)?;
    check_all([
        (catalogue.as_deref(), "catalogue"),
        (records.as_deref(), "records"),
    ])
    .py()?;
    census_plan(&spec, Shard::WHOLE, request.precision).py()?;
    let mut known = Catalogue::load_for(catalogue.as_deref(), &spec.system().py()?).py()?;
    let profile = ProfileOptions {
        bins,
        exclude_rattlers,
        ..Default::default()
    };
    let (report, known) = detached(py, progress, |control| {
        let selected = basins::backend::select(&request)?;
        let run = CensusRun {
            spec: &spec,
            shard: Shard::WHOLE,
            records: records.as_deref(),
            batch,
        };
        let report = run_and_finish(
            &run,
            selected.engine.as_ref(),
            &mut known,
            &profile,
            request.precision,
            control,
            &mut |_| {},
        )?;
        Ok((report, known))
    })?;
    if let Some(path) = &catalogue {
        known.save(path).py()?;
    }
    Ok(Census { report })
}
