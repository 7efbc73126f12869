//! Library errors as the Python exceptions a user expects, and the names of
//! the library's choices (`"cpu"`, `"boundary"`, ...) read from Python.

use pyo3::create_exception;
use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyPermissionError, PyRuntimeError,
    PyValueError,
};
use pyo3::prelude::*;

use basins::model::Sizes;
use basins::{BasinsError, Choice};

create_exception!(
    _basins,
    GpuError,
    PyRuntimeError,
    "The GPU engine cannot run: no adapter, a missing feature or a lost device."
);

/// A library error as the Python exception a user expects: bad values are
/// `ValueError`, files `OSError`, the GPU `GpuError`, an interrupt
/// `KeyboardInterrupt`.
pub(crate) fn to_py(e: BasinsError) -> PyErr {
    match e {
        BasinsError::Invalid(_) | BasinsError::Scene { .. } | BasinsError::Format(_) => {
            PyValueError::new_err(e.to_string())
        }
        BasinsError::Gpu(_) => GpuError::new_err(e.to_string()),
        BasinsError::Io { ref error, .. } => match error.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(e.to_string()),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(e.to_string()),
            _ => PyOSError::new_err(e.to_string()),
        },
        BasinsError::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
    }
}

pub(crate) trait OrPy<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for Result<T, BasinsError> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// A library choice (`"cpu"`, `"boundary"`, ...) by name, or a
/// `ValueError` that lists the names.
pub(crate) fn choice<T: Choice>(name: &str, what: &str) -> PyResult<T> {
    T::from_name(name).ok_or_else(|| {
        let names: Vec<String> = T::ALL.iter().map(|c| format!("'{}'", c.name())).collect();
        PyValueError::new_err(format!(
            "unknown {what} '{name}': expected one of {}",
            names.join(", ")
        ))
    })
}

pub(crate) fn sizes(name: &str) -> PyResult<Sizes> {
    name.parse::<Sizes>().py()
}
