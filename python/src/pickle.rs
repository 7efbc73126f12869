//! Pickling: a result's state as CBOR bytes (exact, and readable by a
//! later version of the same types).

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde::Serialize;

pub(crate) fn to_cbor<'py>(
    py: Python<'py>,
    value: &impl Serialize,
    what: &str,
) -> PyResult<Bound<'py, PyBytes>> {
    let mut bytes = Vec::new();
    ciborium::into_writer(value, &mut bytes)
        .map_err(|e| PyRuntimeError::new_err(format!("pickling {what}: {e}")))?;
    Ok(PyBytes::new(py, &bytes))
}

pub(crate) fn from_cbor<T: serde::de::DeserializeOwned>(bytes: &[u8], what: &str) -> PyResult<T> {
    ciborium::from_reader(bytes)
        .map_err(|e| PyValueError::new_err(format!("not a pickled basins {what}: {e}")))
}
