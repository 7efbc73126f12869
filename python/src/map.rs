//! `basins.map` and the map it returns: its arrays (one per CSV column,
//! [`crate::columns`]), CSV, PNG, summary, measures and pickling.

use std::path::PathBuf;
use std::time::Duration;

use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3, Array4};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use serde::{Deserialize, Serialize};

use basins::model::Precision;
use basins::model::classify::Catalogue;
use basins::output::{check_all, save_png_atomic};
use basins::paint::CpuPainter;
use basins::render::figure::map_figure;
use basins::scene::Scene;
use basins::study::columns::FINAL_POSITIONS;
use basins::study::map::{BasinMap, MapRun, PixelRecord, compute_map_resumable, map_plan};
use basins::study::measures;
use basins::study::refine::Refine;

use crate::columns::put_columns;
use crate::defaults;
use crate::engine::{detached, engine_request};
use crate::errors::{OrPy, choice};
use crate::pickle::{from_cbor, to_cbor};
use crate::scene::Scene_;

/// A computed map, with the precision the caller asked for (what the
/// figure's caption and the CSV's provenance state, as `basins map` does).
#[pyclass(module = "basins._basins", frozen)]
pub struct Map {
    pub(crate) map: BasinMap,
    pub(crate) requested: Precision,
}

/// What a pickled [`Map`] holds: everything, exactly.
#[derive(Serialize, Deserialize)]
struct MapState {
    scene_toml: String,
    engine: String,
    pixels: Vec<PixelRecord>,
    catalogue: Catalogue,
    elapsed: Duration,
    precision: Precision,
    requested: Precision,
}

#[pymethods]
impl Map {
    #[getter]
    fn scene(&self) -> Scene_ {
        Scene_ {
            inner: self.map.scene.clone(),
        }
    }
    /// The engine that ran, as `basins map` names it.
    #[getter]
    fn engine(&self) -> String {
        self.map.engine.clone()
    }
    #[getter]
    fn elapsed_s(&self) -> f64 {
        self.map.elapsed.as_secs_f64()
    }
    /// The precision the runs were computed in.
    #[getter]
    fn precision(&self) -> String {
        self.map.precision.to_string()
    }
    /// Every column of the CSV by its name, an array of shape (height,
    /// width) ([`crate::columns`]), and what the CSV spreads over columns
    /// or leaves out: `final_positions` (height, width, N, 2; the `fx{i}`,
    /// `fy{i}` columns), `starts` (height, width, 2), `finished` and
    /// `filled`.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = &self.map;
        let (w, h) = (m.scene.slice.width as usize, m.scene.slice.height as usize);
        let n = m.scene.system.n();
        let d = PyDict::new(py);
        put_columns(&d, &m.pixels, &[h, w], |_| true)?;
        let flag = |f: &dyn Fn(&PixelRecord) -> bool| {
            Array2::from_shape_vec((h, w), m.pixels.iter().map(f).collect())
                .expect("one record per pixel")
        };
        d.set_item("finished", flag(&|p| p.run.is_some()).into_pyarray(py))?;
        d.set_item("filled", flag(&|p| p.filled).into_pyarray(py))?;
        let mut positions = Array4::<f64>::from_elem((h, w, n, 2), f64::NAN);
        let mut starts = Array3::<f64>::zeros((h, w, 2));
        for (k, p) in m.pixels.iter().enumerate() {
            let (r, c) = (k / w, k % w);
            starts[[r, c, 0]] = p.start[0];
            starts[[r, c, 1]] = p.start[1];
            if let Some(run) = &p.run {
                for i in 0..n {
                    positions[[r, c, i, 0]] = run.positions[2 * i];
                    positions[[r, c, i, 1]] = run.positions[2 * i + 1];
                }
            }
        }
        d.set_item(FINAL_POSITIONS.python, positions.into_pyarray(py))?;
        d.set_item("starts", starts.into_pyarray(py))?;
        Ok(d)
    }
    /// The CSV text `basins map --data` writes for this map.
    fn csv(&self) -> String {
        self.map
            .csv_text_with_header(&self.map.provenance(self.requested))
    }
    fn write_csv(&self, path: PathBuf) -> PyResult<()> {
        check_all([(Some(path.as_path()), "path")]).py()?;
        self.map
            .write_csv_with_header(&path, &self.map.provenance(self.requested))
            .py()
    }
    /// The PNG `basins map -o` writes (scale: PNG pixels per map pixel).
    #[pyo3(signature = (path, scale=None))]
    fn write_png(&self, path: PathBuf, scale: Option<u32>) -> PyResult<()> {
        check_all([(Some(path.as_path()), "path")]).py()?;
        let img = map_figure(&self.map, &CpuPainter, scale, self.requested).py()?;
        save_png_atomic(&img, &path).py()
    }
    /// The counts `basins map` prints, as JSON text.
    fn summary_json(&self) -> String {
        serde_json::to_string(&self.map.summary()).expect("plain numbers")
    }
    /// The catalogue the map's numbers refer to, as JSON text.
    fn catalogue_json(&self) -> String {
        serde_json::to_string(&self.map.catalogue).expect("plain numbers")
    }
    fn save_catalogue(&self, path: PathBuf) -> PyResult<()> {
        self.map.catalogue.save(&path).py()
    }
    /// Boundary fraction and basin entropies in boxes of `box_side` pixels, as JSON text.
    #[pyo3(signature = (box_side=defaults::box_side()))]
    fn measures_json(&self, box_side: u32) -> PyResult<String> {
        if box_side == 0 {
            return Err(PyValueError::new_err("box_side must be at least 1"));
        }
        Ok(
            serde_json::to_string(&measures::map_entropy(&self.map, box_side))
                .expect("plain numbers"),
        )
    }
    fn __getstate__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let m = &self.map;
        let state = MapState {
            scene_toml: m.scene.to_toml(),
            engine: m.engine.clone(),
            pixels: m.pixels.clone(),
            catalogue: m.catalogue.clone(),
            elapsed: m.elapsed,
            precision: m.precision,
            requested: self.requested,
        };
        to_cbor(py, &state, "a map")
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let from_state = py.import("basins._basins")?.getattr("_map_from_state")?;
        Ok((from_state, (slf.get().__getstate__(py)?,)))
    }
}

/// A map from its pickled state (`Map.__reduce__`).
#[pyfunction]
pub(crate) fn _map_from_state(state: &[u8]) -> PyResult<Map> {
    let s: MapState = from_cbor(state, "map")?;
    let scene = Scene::parse(&s.scene_toml, std::path::Path::new("<pickle>")).py()?;
    if s.pixels.len() != scene.slice.pixels() {
        return Err(PyValueError::new_err(
            "not a pickled basins map: pixel count differs from its scene's",
        ));
    }
    Ok(Map {
        map: BasinMap {
            scene,
            engine: s.engine,
            pixels: s.pixels,
            catalogue: s.catalogue,
            elapsed: s.elapsed,
            precision: s.precision,
        },
        requested: s.requested,
    })
}

/// `basins map`: every pixel of the scene's slice run and classified.
#[pyfunction]
#[pyo3(signature = (scene, *, nudges=None, refine=defaults::refine(), backend=defaults::backend(), precision=defaults::precision(), threads=None, cpu_lanes=defaults::cpu_lanes(), catalogue=None, records=None, batch=defaults::batch(), progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn map(
    py: Python<'_>,
    scene: &Scene_,
    nudges: Option<u32>,
    refine: &str,
    backend: &str,
    precision: &str,
    threads: Option<usize>,
    cpu_lanes: &str,
    catalogue: Option<PathBuf>,
    records: Option<PathBuf>,
    batch: usize,
    progress: Option<Py<PyAny>>,
) -> PyResult<Map> {
    let mut scene = scene.inner.clone();
    if let Some(k) = nudges {
        scene.slice.nudges = k;
    }
    scene.check().py()?;
    let refine = choice::<Refine>(refine, "refine")?;
    let request = engine_request(backend, threads, precision, cpu_lanes)?;
    check_all([
        (catalogue.as_deref(), "catalogue"),
        (records.as_deref(), "records"),
    ])
    .py()?;
    if batch == 0 {
        return Err(PyValueError::new_err("batch must be at least 1"));
    }
    map_plan(&scene, request.precision, None).py()?;
    let known = Catalogue::load_for(catalogue.as_deref(), &scene.system).py()?;
    let map = detached(py, progress, |control| {
        let selected = basins::backend::select(&request)?;
        let run = MapRun {
            records: records.as_deref(),
            batch,
            resumed: None,
            refine,
        };
        compute_map_resumable(&scene, selected.engine.as_ref(), known, control, &run)
    })?;
    if let Some(path) = &catalogue {
        map.catalogue.save(path).py()?;
    }
    Ok(Map {
        map,
        requested: request.precision,
    })
}
