//! The map CSV's columns (`basins::study::columns::MAP_COLUMNS`) as numpy
//! arrays of the same names: a map's (`Map.arrays`) and the finder's
//! (`basins.run`) come from the one table the CSV writer uses.

use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use basins::study::columns::{Cell, Column, ColumnKind, MAP_COLUMNS, Scope};
use basins::study::map::PixelRecord;

/// Put every column that `keep` selects into `d` as an array of `shape`
/// over `records` (row-major). Empty fields are -1 for integers, NaN for
/// reals and False for flags; text columns are lists (the Python layer
/// makes them string arrays).
pub(crate) fn put_columns(
    d: &Bound<'_, PyDict>,
    records: &[PixelRecord],
    shape: &[usize],
    keep: impl Fn(&Column) -> bool,
) -> PyResult<()> {
    let py = d.py();
    fn array<T>(shape: &[usize], v: Vec<T>) -> ArrayD<T> {
        ArrayD::from_shape_vec(IxDyn(shape), v).expect("one record per cell")
    }
    for column in MAP_COLUMNS.iter().filter(|c| keep(c)) {
        let cells = records.iter().map(|p| (column.value)(p));
        match column.kind {
            ColumnKind::Int => {
                let v = cells.map(|c| match c {
                    Cell::Int(v) => v,
                    _ => -1,
                });
                d.set_item(column.name, array(shape, v.collect()).into_pyarray(py))?;
            }
            ColumnKind::Real | ColumnKind::Sci => {
                let v = cells.map(|c| match c {
                    Cell::Real(v) => v,
                    _ => f64::NAN,
                });
                d.set_item(column.name, array(shape, v.collect()).into_pyarray(py))?;
            }
            ColumnKind::Flag => {
                let v = cells.map(|c| matches!(c, Cell::Flag(true)));
                d.set_item(column.name, array(shape, v.collect()).into_pyarray(py))?;
            }
            ColumnKind::Text => {
                let v: Vec<&str> = cells
                    .map(|c| match c {
                        Cell::Text(s) => s,
                        _ => "",
                    })
                    .collect();
                d.set_item(column.name, PyList::new(py, v)?)?;
            }
        }
    }
    Ok(())
}

/// The table for Python: one dict per column (`name`, `kind`, `unit`,
/// `scope`, `about`), in the CSV's order.
#[pyfunction]
pub(crate) fn _map_columns(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    MAP_COLUMNS
        .iter()
        .map(|c| {
            let d = PyDict::new(py);
            d.set_item("name", c.name)?;
            d.set_item("kind", c.kind.name())?;
            d.set_item("unit", c.unit)?;
            d.set_item(
                "scope",
                match c.scope {
                    Scope::Pixel => "pixel",
                    Scope::Run => "run",
                    Scope::Class => "class",
                },
            )?;
            d.set_item("about", c.about)?;
            Ok(d)
        })
        .collect()
}

/// The columns after the table's, `(x prefix, y prefix, Python array)`:
/// `fx{i}`, `fy{i}` are `final_positions[..., i, :]`.
#[pyfunction]
pub(crate) fn _final_positions() -> (&'static str, &'static str, &'static str) {
    let p = &basins::study::columns::FINAL_POSITIONS;
    (p.x, p.y, p.python)
}
