//! `basins.diff`: two maps of one slice compared (`basins diff`).

use std::path::PathBuf;

use pyo3::prelude::*;

use basins::output::{check_all, save_png_atomic};
use basins::render::figure::diff_figure;
use basins::study::diff::{DiffClass, DiffSide, MapDiff};

use crate::errors::OrPy;
use crate::map::Map;

/// Two maps of one slice compared.
#[pyclass(module = "basins._basins", frozen)]
pub struct Diff {
    diff: MapDiff,
    starts: Vec<[f64; 2]>,
}

#[pymethods]
impl Diff {
    fn json(&self) -> String {
        serde_json::to_string_pretty(&self.diff).expect("plain numbers")
    }
    fn save_json(&self, path: PathBuf) -> PyResult<()> {
        self.diff.save_json(&path).py()
    }
    fn text(&self) -> String {
        self.diff.to_string()
    }
    /// Every pixel's class name, row-major.
    fn classes(&self) -> Vec<&'static str> {
        self.diff
            .classes
            .iter()
            .map(|c| match c {
                DiffClass::Unchanged => "unchanged",
                DiffClass::ChangedDetermined => "changed-determined",
                DiffClass::ChangedUndetermined => "changed-undetermined",
                DiffClass::ChangedUnknown => "changed-unknown",
                DiffClass::NotCompared => "not-compared",
            })
            .collect()
    }
    /// The PNG `basins diff -o` writes.
    #[pyo3(signature = (path, scale=None))]
    fn write_png(&self, path: PathBuf, scale: Option<u32>) -> PyResult<()> {
        check_all([(Some(path.as_path()), "path")]).py()?;
        let img = diff_figure(&self.diff, &self.starts, scale).py()?;
        save_png_atomic(&img, &path).py()
    }
}

fn diff_side(side: &Bound<'_, PyAny>, name: &str) -> PyResult<DiffSide> {
    if let Ok(m) = side.cast::<Map>() {
        return Ok(DiffSide::of_map(name, &m.get().map));
    }
    let path: PathBuf = side.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "{name} must be a basins.BasinMap or the path of a map's CSV"
        ))
    })?;
    DiffSide::read_csv(&path).py()
}

/// `basins diff`: which pixels reach another final configuration, split by determinacy.
#[pyfunction]
pub(crate) fn diff(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<Diff> {
    let a = diff_side(a, "a")?;
    let b = diff_side(b, "b")?;
    let d = basins::study::diff::diff(&a, &b).py()?;
    Ok(Diff {
        diff: d,
        starts: a.starts,
    })
}
