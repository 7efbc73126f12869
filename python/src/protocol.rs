//! `basins.Protocol`: the packing finder's protocol, every field a row of
//! the library's table (`basins::model::protocol::FIELDS`).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use basins::model::protocol::{FIELDS, Field, Kind, Value};
use basins::model::{Preset, Protocol, ProtocolEdit};

use crate::errors::{OrPy, choice};

/// The packing-finder protocol (docs/model.md): the default protocol
/// (`standard`), or a named preset, with any field of the protocol's table
/// overridden by keyword.
#[pyclass(name = "Protocol", module = "basins", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Protocol_ {
    pub(crate) inner: Protocol,
}

/// A field's value as Python sees it: `float`, `int` or `bool`.
pub(crate) fn field_value<'py>(py: Python<'py>, value: Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Real(v) => v.into_pyobject(py)?.into_any(),
        Value::Count(v) => v.into_pyobject(py)?.into_any(),
        Value::Switch(v) => pyo3::types::PyBool::new(py, v).to_owned().into_any(),
    })
}

/// A Python value for `field`: a number for a real field (an `int` too), an
/// `int` for an integer field, a `bool` for a switch (a `bool` is refused
/// where a number is meant, and the other way round).
pub(crate) fn field_from_py(field: &Field, value: &Bound<'_, PyAny>) -> PyResult<Value> {
    let is_bool = value.is_instance_of::<pyo3::types::PyBool>();
    let wrong = || {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "protocol field {} takes {}, not {}",
            field.name,
            match field.kind() {
                Kind::Real => "a number",
                Kind::Count => "an integer",
                Kind::Switch => "True or False",
            },
            value
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "this".into())
        ))
    };
    Ok(match field.kind() {
        Kind::Real if !is_bool => Value::Real(value.extract().map_err(|_| wrong())?),
        Kind::Count if !is_bool => {
            if value.extract::<i64>().is_ok_and(|v| v < 0) {
                return Err(PyValueError::new_err(format!(
                    "protocol field {} = {value} must be {}",
                    field.name, field.range
                )));
            }
            Value::Count(value.extract().map_err(|_| wrong())?)
        }
        Kind::Switch if is_bool => Value::Switch(value.extract().map_err(|_| wrong())?),
        _ => return Err(wrong()),
    })
}

/// The edit that a preset name and protocol keywords make: every key must
/// be a row of the protocol's table (`None` values are left to the preset).
pub(crate) fn protocol_edit(
    preset: Option<&str>,
    fields: Option<&Bound<'_, PyDict>>,
    caller: &str,
) -> PyResult<ProtocolEdit> {
    let mut edit = ProtocolEdit::default();
    edit.preset = preset.map(|p| choice::<Preset>(p, "preset")).transpose()?;
    for (key, value) in fields.into_iter().flat_map(|d| d.iter()) {
        let key: String = key.extract()?;
        let field = FIELDS.iter().find(|f| f.name == key).ok_or_else(|| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "{caller}() got an unexpected keyword argument '{key}' (the protocol fields: {})",
                basins::model::protocol::fields::names()
            ))
        })?;
        if value.is_none() {
            continue;
        }
        edit.set(field.name, field_from_py(field, &value)?).py()?;
    }
    Ok(edit)
}

#[pymethods]
impl Protocol_ {
    /// `Protocol(preset=None, **fields)`: the preset (default: `standard`)
    /// with every given field of `Protocol.fields()` overridden.
    #[new]
    #[pyo3(signature = (preset=None, **fields))]
    fn new(preset: Option<&str>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let edit = protocol_edit(preset, fields, "Protocol")?;
        Ok(Protocol_ {
            inner: edit.apply(Protocol::standard()).py()?,
        })
    }
    /// Every field's value by name (`protocol.b_tilde`, ...), from the
    /// protocol's table.
    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match FIELDS.iter().find(|f| f.name == name) {
            Some(field) => field_value(py, (field.get)(&self.inner)),
            None => Err(pyo3::exceptions::PyAttributeError::new_err(format!(
                "'Protocol' has no attribute '{name}' (its fields: {})",
                basins::model::protocol::fields::names()
            ))),
        }
    }
    fn __dir__(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let mut names: Vec<String> = slf
            .py()
            .get_type::<pyo3::types::PyAny>()
            .call_method1("__dir__", (slf,))?
            .extract()?;
        names.extend(FIELDS.iter().map(|f| f.name.to_string()));
        names.sort();
        names.dedup();
        Ok(names)
    }
    /// The protocol's table: one dict per field (`name`, `kind`, `range`,
    /// `standard`, `reference`, `effect`, `help`).
    #[staticmethod]
    fn fields<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        protocol_fields(py)
    }
    /// The preset whose accuracy knobs these are (`None`: custom).
    #[getter]
    fn preset(&self) -> Option<&'static str> {
        self.inner.preset_name()
    }
    /// One line: the preset (or "custom") and every field whose effect is on.
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn __repr__(&self) -> String {
        format!("basins.Protocol({})", self.inner.describe())
    }
    /// Pickled as its fields, every row of the table: `Protocol(**fields)`
    /// rebuilds it exactly.
    fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<(Py<PyAny>, Bound<'py, PyDict>)> {
        let kw = PyDict::new(py);
        for field in FIELDS {
            kw.set_item(field.name, field_value(py, (field.get)(&self.inner))?)?;
        }
        Ok((pyo3::types::PyTuple::empty(py).into_any().unbind(), kw))
    }
}

/// The protocol's table as Python dicts (`Protocol.fields()`).
pub(crate) fn protocol_fields(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    FIELDS
        .iter()
        .map(|field| {
            let d = PyDict::new(py);
            d.set_item("name", field.name)?;
            d.set_item("kind", field.kind().name())?;
            d.set_item("range", field.range.to_string())?;
            d.set_item("standard", field_value(py, field.standard())?)?;
            d.set_item("reference", field_value(py, field.reference())?)?;
            d.set_item("effect", field.effect.name())?;
            d.set_item("help", field.help)?;
            Ok(d)
        })
        .collect()
}
