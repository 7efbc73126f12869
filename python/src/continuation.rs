//! `basins.continuation`: a map series over one protocol field under one
//! catalogue ([`basins::study::continuation`]), its fractions and tipping
//! matrices as numpy arrays (the tables `basins continue` writes as CSV)
//! and its maps.

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use basins::model::classify::Catalogue;
use basins::model::protocol::fields::{self, Kind, Value};
use basins::output::{check_all, write_bytes_atomic};
use basins::paint::CpuPainter;
use basins::render::series::{MovieFormat, encode_movie, movie_frames};
use basins::study::continuation::fractions::{Band, Fractions};
use basins::study::continuation::tipping::Tipping;
use basins::study::continuation::{Class, MapSeries, SeriesRun, Vary, compute_map_series};
use basins::study::refine::Refine;

use crate::defaults;
use crate::engine::{detached, engine_request};
use crate::errors::{OrPy, choice};
use crate::map::Map;
use crate::scene::Scene_;

/// A computed map series.
#[pyclass(module = "basins._basins", frozen)]
pub struct Continuation {
    series: MapSeries,
    fractions: Fractions,
}

#[pymethods]
impl Continuation {
    /// The varied field's name.
    #[getter]
    fn field(&self) -> &'static str {
        self.series.vary.field.name
    }
    /// The values, as numbers, in the order given.
    #[getter]
    fn values(&self) -> Vec<f64> {
        self.fractions.numbers.clone()
    }
    /// One map per value, numbered by the series' one catalogue.
    fn maps(&self) -> Vec<Map> {
        self.series
            .maps
            .iter()
            .map(|m| Map {
                map: m.clone(),
                requested: m.precision,
            })
            .collect()
    }
    /// The rows of `fractions.csv`, a numpy array per column, and
    /// `matrix` (values x bands) with `bands` (their names) for a stacked plot.
    fn fractions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = &self.fractions;
        let d = PyDict::new(py);
        let (mut index, mut value, mut band, mut id, mut count, mut fraction, mut lo, mut hi) = (
            vec![],
            vec![],
            vec![],
            vec![],
            vec![],
            vec![],
            vec![],
            vec![],
        );
        for (k, shares) in f.shares.iter().enumerate() {
            for s in shares {
                index.push(k as i64);
                value.push(f.numbers[k]);
                let (name, number) = match s.band {
                    Band::Class(Class::State(i)) => (f.level.name().to_string(), i as i64),
                    other => (other.name(f.level).replace(' ', "_"), -1),
                };
                band.push(name);
                id.push(number);
                count.push(s.count as i64);
                fraction.push(s.fraction);
                let [l, h] = s.ci.unwrap_or([f64::NAN, f64::NAN]);
                lo.push(l);
                hi.push(h);
            }
        }
        d.set_item("index", index.into_pyarray(py))?;
        d.set_item(f.field.as_str(), value.into_pyarray(py))?;
        d.set_item("band", band)?;
        d.set_item("id", id.into_pyarray(py))?;
        d.set_item("count", count.into_pyarray(py))?;
        d.set_item("fraction", fraction.into_pyarray(py))?;
        d.set_item("ci_lo", lo.into_pyarray(py))?;
        d.set_item("ci_hi", hi.into_pyarray(py))?;
        let matrix = Array2::from_shape_fn((f.shares.len(), f.bands.len()), |(k, b)| {
            f.shares[k][b].fraction
        });
        d.set_item("matrix", matrix.into_pyarray(py))?;
        d.set_item(
            "bands",
            f.bands.iter().map(|b| b.name(f.level)).collect::<Vec<_>>(),
        )?;
        Ok(d)
    }
    /// The text of `fractions.csv`.
    fn fractions_csv(&self) -> String {
        let mut out = Vec::new();
        self.fractions
            .write_csv_to(&mut out)
            .expect("writing to memory");
        String::from_utf8(out).expect("ASCII")
    }
    /// The tipping matrix from value index `a` to `b` (default: every pair
    /// of neighbours): `classes` (names), `counts` (int, rows from `a`),
    /// `fraction` (each row summing to 1; NaN rows for a state not met at
    /// `a`), and the starts `counted`, `undetermined` and `not_run`.
    #[pyo3(signature = (a=None, b=None))]
    fn tipping<'py>(
        &self,
        py: Python<'py>,
        a: Option<usize>,
        b: Option<usize>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let series = self.series.series();
        let matrices = match (a, b) {
            (None, None) => Tipping::neighbours(&series),
            (Some(a), Some(b)) => vec![Tipping::of_series(&series, a, b).py()?],
            _ => {
                return Err(PyValueError::new_err(
                    "give both a and b, or neither (the neighbours)",
                ));
            }
        };
        matrices
            .iter()
            .map(|t| {
                let d = PyDict::new(py);
                let n = t.classes.len();
                d.set_item("from", t.from)?;
                d.set_item("to", t.to)?;
                d.set_item(
                    "classes",
                    t.classes
                        .iter()
                        .map(|c| c.name(t.level))
                        .collect::<Vec<_>>(),
                )?;
                let counts = Array2::from_shape_fn((n, n), |(i, j)| t.counts[i][j] as i64);
                let fraction =
                    Array2::from_shape_fn((n, n), |(i, j)| t.fraction(i, j).unwrap_or(f64::NAN));
                d.set_item("counts", counts.into_pyarray(py))?;
                d.set_item("fraction", fraction.into_pyarray(py))?;
                d.set_item("counted", t.counted)?;
                d.set_item("undetermined", t.undetermined)?;
                d.set_item("not_run", t.not_run)?;
                Ok(d)
            })
            .collect()
    }
    /// The series' catalogue, as JSON text.
    fn catalogue_json(&self) -> String {
        serde_json::to_string(&self.series.catalogue).expect("plain numbers")
    }
    /// The movie `basins continue --movie` writes (.apng/.png or .gif).
    #[pyo3(signature = (path, frame_ms=1200, scale=None))]
    fn write_movie(&self, path: PathBuf, frame_ms: u16, scale: Option<u32>) -> PyResult<()> {
        check_all([(Some(path.as_path()), "path")]).py()?;
        let format = MovieFormat::of_path(&path).py()?;
        let frames = movie_frames(&self.series, &self.fractions, &CpuPainter, scale).py()?;
        write_bytes_atomic(&path, &encode_movie(&frames, frame_ms, format).py()?).py()
    }
}

/// The values of `field` from Python numbers (or booleans for a switch).
fn values_of(field: &str, values: Vec<f64>) -> PyResult<Vary> {
    let f = fields::field(field).ok_or_else(|| {
        PyValueError::new_err(format!(
            "no protocol field named '{field}' (the fields: {})",
            fields::names()
        ))
    })?;
    let values = values
        .into_iter()
        .map(|v| match f.kind() {
            Kind::Real => Ok(Value::Real(v)),
            Kind::Count if v >= 0.0 && v.fract() == 0.0 => Ok(Value::Count(v as u64)),
            Kind::Count => Err(PyValueError::new_err(format!(
                "{field} = {v} is not a non-negative integer"
            ))),
            Kind::Switch => Ok(Value::Switch(v != 0.0)),
        })
        .collect::<PyResult<Vec<_>>>()?;
    Vary::new(f.name, values).py()
}

/// `basins continue`: the scene's slice at every value of one protocol field.
#[pyfunction]
#[pyo3(signature = (scene, field, values, *, nudges=None, refine=defaults::refine(), backend=defaults::backend(), precision=defaults::precision(), threads=None, cpu_lanes=defaults::cpu_lanes(), records=None, batch=defaults::batch(), progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn continuation(
    py: Python<'_>,
    scene: &Scene_,
    field: &str,
    values: Vec<f64>,
    nudges: Option<u32>,
    refine: &str,
    backend: &str,
    precision: &str,
    threads: Option<usize>,
    cpu_lanes: &str,
    records: Option<PathBuf>,
    batch: usize,
    progress: Option<Py<PyAny>>,
) -> PyResult<Continuation> {
    let mut scene = scene.inner.clone();
    if let Some(k) = nudges {
        scene.slice.nudges = k;
    }
    scene.check().py()?;
    let vary = values_of(field, values)?;
    for k in 0..vary.values.len() {
        vary.protocol_at(&scene.protocol, k).py()?;
    }
    let refine = choice::<Refine>(refine, "refine")?;
    let request = engine_request(backend, threads, precision, cpu_lanes)?;
    if batch == 0 {
        return Err(PyValueError::new_err("batch must be at least 1"));
    }
    let series = detached(py, progress, |control| {
        let selected = basins::backend::select(&request)?;
        let run = SeriesRun {
            records: records.as_deref(),
            batch,
            refine,
            starting: None,
        };
        compute_map_series(
            &scene,
            &vary,
            selected.engine.as_ref(),
            Catalogue::new(&scene.system),
            control,
            &run,
        )
    })?;
    let fractions = Fractions::of(&series.series());
    Ok(Continuation { series, fractions })
}
