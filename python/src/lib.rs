//! `basins._basins`: the library behind `import basins`.
//!
//! A thin shell, as the CLI is: every function here converts Python values,
//! calls one function of the `basins` library and converts the answer. The
//! Python package (`python/basins/__init__.py`) adds progress bars, numpy
//! conversions of array-likes and the result classes.
//!
//! Every engine run goes through [`detached`]: the engine runs on a thread of
//! its own without the GIL, while the calling thread wakes every 50 ms to
//! report progress and to look for Ctrl-C, which cancels the run (records
//! written so far stay) and raises `KeyboardInterrupt`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{IntoPyArray, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyPermissionError, PyRuntimeError,
    PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use serde::{Deserialize, Serialize};

use basins::backend::{BackendChoice, EngineRequest};
use basins::engine::cpu::CpuLanes;
use basins::engine::{Batch, Control};
use basins::model::classify::{Catalogue, classify_runs};
use basins::model::protocol::{FIELDS, Field, Kind, Value};
use basins::model::{Precision, Preset, Protocol, ProtocolEdit, Sizes, System};
use basins::output::{check_all, save_png_atomic};
use basins::paint::{ColorMode, CpuPainter};
use basins::render::figure::{diff_figure, map_figure};
use basins::scene::{Scene, SceneEdit};
use basins::study::analysis::ProfileOptions;
use basins::study::census::{
    CensusReport, CensusRun, CensusSpec, Shard, census_plan, run_and_finish,
};
use basins::study::diff::{DiffClass, DiffSide, MapDiff};
use basins::study::map::{BasinMap, MapRun, PixelRecord, compute_map_resumable, map_plan};
use basins::study::measures;
use basins::study::refine::Refine;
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
fn to_py(e: BasinsError) -> PyErr {
    match e {
        BasinsError::Invalid(_) | BasinsError::Scene { .. } | BasinsError::Format(_) => {
            PyValueError::new_err(e.to_string())
        }
        BasinsError::Gpu(_) => GpuError::new_err(e.to_string()),
        BasinsError::Io { ref source, .. } => match source.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(e.to_string()),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(e.to_string()),
            _ => PyOSError::new_err(e.to_string()),
        },
        BasinsError::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
    }
}

trait OrPy<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for Result<T, BasinsError> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// A library choice (`"cpu"`, `"boundary"`, ...) by name, or a
/// `ValueError` that lists the names.
fn choice<T: Choice>(name: &str, what: &str) -> PyResult<T> {
    T::from_name(name).ok_or_else(|| {
        let names: Vec<String> = T::ALL.iter().map(|c| format!("'{}'", c.name())).collect();
        PyValueError::new_err(format!(
            "unknown {what} '{name}': expected one of {}",
            names.join(", ")
        ))
    })
}

fn sizes(name: &str) -> PyResult<Sizes> {
    name.parse::<Sizes>().py()
}

/// Run `job` without the GIL on a thread of its own. The calling thread
/// reports progress (`progress(k)` with the trajectories finished since
/// the last call) and checks for signals every 50 ms: a `KeyboardInterrupt`
/// (or an exception from `progress`) cancels the engines, waits for them to
/// stop at their next check, and is raised. A panic becomes a
/// `RuntimeError`; it never crosses into the interpreter.
fn detached<T: Send>(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    job: impl FnOnce(&Control) -> Result<T, BasinsError> + Send,
) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let tick = |k: usize| {
        done.fetch_add(k, Ordering::Relaxed);
    };
    let (joined, raised) = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let control = Control {
                    progress: &tick,
                    cancel: &cancel,
                };
                job(&control)
            });
            let mut reported = 0usize;
            let mut raised: Option<PyErr> = None;
            loop {
                let finished = worker.is_finished();
                if raised.is_none() {
                    let checked = Python::attach(|py| -> PyResult<()> {
                        py.check_signals()?;
                        let now = done.load(Ordering::Relaxed);
                        if now > reported {
                            if let Some(callback) = &progress {
                                callback.call1(py, (now - reported,))?;
                            }
                            reported = now;
                        }
                        Ok(())
                    });
                    if let Err(e) = checked {
                        cancel.store(true, Ordering::Relaxed);
                        raised = Some(e);
                    }
                }
                if finished {
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            (worker.join(), raised)
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    match joined {
        Ok(result) => result.py(),
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!(
                "internal error in basins (please report it): {message}"
            )))
        }
    }
}

/// The engine request of the keyword arguments every run takes.
fn engine_request(
    backend: &str,
    threads: Option<usize>,
    precision: &str,
    lanes: &str,
) -> PyResult<EngineRequest> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    Ok(EngineRequest {
        backend: choice::<BackendChoice>(backend, "backend")?,
        threads,
        lanes: choice::<CpuLanes>(lanes, "cpu_lanes")?,
        precision: choice::<Precision>(precision, "precision")?,
        ..Default::default()
    })
}

/// The packing-finder protocol (docs/model.md): the default protocol
/// (`standard`), or a named preset, with any field of the protocol's table
/// overridden by keyword.
#[pyclass(name = "Protocol", module = "basins", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Protocol_ {
    inner: Protocol,
}

/// A field's value as Python sees it: `float`, `int` or `bool`.
fn field_value<'py>(py: Python<'py>, value: Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Real(v) => v.into_pyobject(py)?.into_any(),
        Value::Count(v) => v.into_pyobject(py)?.into_any(),
        Value::Switch(v) => pyo3::types::PyBool::new(py, v).to_owned().into_any(),
    })
}

/// A Python value for `field`: a number for a real field (an `int` too), an
/// `int` for an integer field, a `bool` for a switch (a `bool` is refused
/// where a number is meant, and the other way round).
fn field_from_py(field: &Field, value: &Bound<'_, PyAny>) -> PyResult<Value> {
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
fn protocol_edit(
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
fn protocol_fields(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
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

/// A basin slice (docs/model.md): the system, the protocol, the fixed
/// partners and the free disk's grid, and how the map is shown.
#[pyclass(name = "Scene", module = "basins", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Scene_ {
    inner: Scene,
}

#[pymethods]
impl Scene_ {
    /// `base` (default: the paper's Fig. 2 slice) with the given changes;
    /// every protocol field of `Protocol.fields()` is a keyword too.
    #[new]
    #[pyo3(signature = (base=None, *, n=None, sizes=None, free=None, partners=None, window=None, width=None, height=None, nudges=None, protocol=None, preset=None, color=None, mark_rattlers=None, show_filled=None, **fields))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        base: Option<&Scene_>,
        n: Option<usize>,
        sizes: Option<&str>,
        free: Option<usize>,
        partners: Option<Vec<(f64, f64)>>,
        window: Option<(f64, f64, f64, f64)>,
        width: Option<u32>,
        height: Option<u32>,
        nudges: Option<u32>,
        protocol: Option<&Protocol_>,
        preset: Option<&str>,
        color: Option<&str>,
        mark_rattlers: Option<bool>,
        show_filled: Option<bool>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut base = base.map(|s| s.inner.clone()).unwrap_or_else(Scene::paper);
        if let Some(p) = protocol {
            base.protocol = p.inner;
        }
        let edit = SceneEdit {
            n,
            sizes: sizes.map(self::sizes).transpose()?,
            free,
            partners: partners
                .unwrap_or_default()
                .into_iter()
                .map(|(x, y)| [x, y])
                .collect(),
            width,
            height,
            window: window.map(|(a, b, c, d)| [a, b, c, d]),
            nudges,
            protocol: protocol_edit(preset, fields, "Scene")?,
            color: color
                .map(|c| choice::<ColorMode>(c, "color mode"))
                .transpose()?,
            mark_rattlers,
            show_filled,
        };
        Ok(Scene_ {
            inner: edit.apply(&base).py()?,
        })
    }
    /// Read and check a scene file (TOML), as `basins map SCENE` does.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Scene_ {
            inner: Scene::load(&path).py()?,
        })
    }
    /// Parse scene text (what a `.toml` scene file holds).
    #[staticmethod]
    #[pyo3(signature = (text, name="<text>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        Ok(Scene_ {
            inner: Scene::parse(text, std::path::Path::new(name)).py()?,
        })
    }
    /// The scene as TOML, exactly what `Scene.from_toml` reads back.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.save(&path).py()
    }
    #[getter]
    fn title(&self) -> String {
        self.inner.title.clone()
    }
    #[getter]
    fn n(&self) -> usize {
        self.inner.system.n()
    }
    #[getter]
    fn sizes(&self) -> String {
        self.inner.system.sizes().to_string()
    }
    /// Every disk's diameter relative to a small disk's (1, or 1.4 for a
    /// large one), by label.
    #[getter]
    fn diameters(&self) -> Vec<f64> {
        self.inner.system.relative_diameters().to_vec()
    }
    #[getter]
    fn free(&self) -> usize {
        self.inner.slice.free
    }
    #[getter]
    fn partners(&self) -> Vec<(f64, f64)> {
        self.inner
            .slice
            .partners
            .iter()
            .map(|p| (p[0], p[1]))
            .collect()
    }
    #[getter]
    fn window(&self) -> (f64, f64, f64, f64) {
        let w = self.inner.slice.window;
        (w[0], w[1], w[2], w[3])
    }
    #[getter]
    fn width(&self) -> u32 {
        self.inner.slice.width
    }
    #[getter]
    fn height(&self) -> u32 {
        self.inner.slice.height
    }
    #[getter]
    fn nudges(&self) -> u32 {
        self.inner.slice.nudges
    }
    #[getter]
    fn protocol(&self) -> Protocol_ {
        Protocol_ {
            inner: self.inner.protocol,
        }
    }
    #[getter]
    fn color(&self) -> &'static str {
        self.inner.view.color.name()
    }
    #[getter]
    fn mark_rattlers(&self) -> bool {
        self.inner.view.mark_rattlers
    }
    #[getter]
    fn show_filled(&self) -> bool {
        self.inner.view.show_filled
    }
    /// The free disk's start at every pixel, shape (height, width, 2), row 0 at the top.
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let s = &self.inner.slice;
        let (w, h) = (s.width as usize, s.height as usize);
        let mut a = Array3::<f64>::zeros((h, w, 2));
        for r in 0..h {
            for c in 0..w {
                let p = s.pixel_start(c as u32, r as u32);
                a[[r, c, 0]] = p[0];
                a[[r, c, 1]] = p[1];
            }
        }
        a.into_pyarray(py).into_any()
    }
    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "basins.Scene('{}': N = {} {}, free disk {}, {}x{}, {})",
            s.title,
            s.system.n(),
            s.system.sizes(),
            s.slice.free,
            s.slice.width,
            s.slice.height,
            s.protocol.describe()
        )
    }
    /// Pickled as its TOML, which reads back to the same scene.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_toml = slf.get_type().getattr("from_toml")?;
        Ok((from_toml, (slf.get().inner.to_toml(),)))
    }
}

/// A computed map, with the precision the caller asked for (what the
/// figure's caption and the CSV's provenance state, as `basins map` does).
#[pyclass(module = "basins._basins", frozen)]
pub struct Map {
    map: BasinMap,
    requested: Precision,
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

fn status_name(p: &PixelRecord) -> String {
    match &p.run {
        None => "not-run".into(),
        Some(r) => r.status.to_string(),
    }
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
    /// Every per-pixel column of the CSV as an array of shape (height, width)
    /// (positions (height, width, N, 2)); missing values are -1 for
    /// integers and NaN for reals.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = &self.map;
        let (w, h) = (m.scene.slice.width as usize, m.scene.slice.height as usize);
        let n = m.scene.system.n();
        let int = |f: &dyn Fn(&PixelRecord) -> Option<i64>| {
            Array2::from_shape_vec(
                (h, w),
                m.pixels.iter().map(|p| f(p).unwrap_or(-1)).collect(),
            )
            .expect("one record per pixel")
        };
        let real = |f: &dyn Fn(&PixelRecord) -> Option<f64>| {
            Array2::from_shape_vec(
                (h, w),
                m.pixels.iter().map(|p| f(p).unwrap_or(f64::NAN)).collect(),
            )
            .expect("one record per pixel")
        };
        let flag = |f: &dyn Fn(&PixelRecord) -> bool| {
            Array2::from_shape_vec((h, w), m.pixels.iter().map(f).collect())
                .expect("one record per pixel")
        };
        let micro = |p: &PixelRecord| p.outcome.microstate();
        let d = PyDict::new(py);
        d.set_item(
            "microstate",
            int(&|p| micro(p).map(|(_, id)| id as i64)).into_pyarray(py),
        )?;
        d.set_item(
            "packing",
            int(&|p| micro(p).map(|(s, _)| s.packing as i64)).into_pyarray(py),
        )?;
        d.set_item(
            "polarization",
            int(&|p| micro(p).map(|(s, _)| s.polarization as i64)).into_pyarray(py),
        )?;
        d.set_item(
            "permutation",
            int(&|p| micro(p).map(|(s, _)| s.permutation as i64)).into_pyarray(py),
        )?;
        d.set_item(
            "phi_j",
            real(&|p| p.run.as_ref().map(|r| r.phi)).into_pyarray(py),
        )?;
        d.set_item(
            "v_per_n",
            real(&|p| p.run.as_ref().map(|r| r.v_per_n)).into_pyarray(py),
        )?;
        d.set_item(
            "md_steps",
            int(&|p| p.run.as_ref().map(|r| r.md_steps as i64)).into_pyarray(py),
        )?;
        d.set_item(
            "compression_steps",
            int(&|p| p.run.as_ref().map(|r| r.compression_steps as i64)).into_pyarray(py),
        )?;
        d.set_item(
            "n_rattlers",
            int(&|p| p.n_rattlers.map(|k| k as i64)).into_pyarray(py),
        )?;
        d.set_item("finished", flag(&|p| p.run.is_some()).into_pyarray(py))?;
        d.set_item(
            "computed",
            flag(&|p| p.run.is_some() && !p.filled).into_pyarray(py),
        )?;
        d.set_item("filled", flag(&|p| p.filled).into_pyarray(py))?;
        if m.scene.slice.nudges > 0 {
            d.set_item(
                "determined",
                flag(&|p| p.determinacy.is_some_and(|x| x.determined())).into_pyarray(py),
            )?;
            d.set_item(
                "outcomes",
                int(&|p| p.determinacy.map(|x| x.outcomes as i64)).into_pyarray(py),
            )?;
        }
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
        d.set_item("final_positions", positions.into_pyarray(py))?;
        d.set_item("starts", starts.into_pyarray(py))?;
        let status: Vec<String> = m.pixels.iter().map(status_name).collect();
        d.set_item("status", PyList::new(py, status)?)?;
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
    #[pyo3(signature = (box_side=measures::DEFAULT_BOX))]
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

fn to_cbor<'py>(
    py: Python<'py>,
    value: &impl Serialize,
    what: &str,
) -> PyResult<Bound<'py, PyBytes>> {
    let mut bytes = Vec::new();
    ciborium::into_writer(value, &mut bytes)
        .map_err(|e| PyRuntimeError::new_err(format!("pickling {what}: {e}")))?;
    Ok(PyBytes::new(py, &bytes))
}

fn from_cbor<T: serde::de::DeserializeOwned>(bytes: &[u8], what: &str) -> PyResult<T> {
    ciborium::from_reader(bytes)
        .map_err(|e| PyValueError::new_err(format!("not a pickled basins {what}: {e}")))
}

/// A map from its pickled state (`Map.__reduce__`).
#[pyfunction]
fn _map_from_state(state: &[u8]) -> PyResult<Map> {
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
#[pyo3(signature = (scene, *, nudges=None, refine="full", backend="auto", precision="f64", threads=None, cpu_lanes="auto", catalogue=None, records=None, batch=basins::study::map::DEFAULT_RECORDS_BATCH, progress=None))]
#[allow(clippy::too_many_arguments)]
fn map(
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
fn _census_from_state(state: &[u8]) -> PyResult<Census> {
    Ok(Census {
        report: from_cbor(state, "census")?,
    })
}

/// `basins census`: Method 2 on uniform random starts.
#[pyfunction]
#[pyo3(signature = (n, sizes, samples, *, seed=1, protocol=None, preset=None, nudges=0, records=None, batch=256, catalogue=None, bins=40, exclude_rattlers=false, backend="auto", precision="f64", threads=None, cpu_lanes="auto", progress=None, **fields))]
#[allow(clippy::too_many_arguments)]
fn census(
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
fn diff(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<Diff> {
    let a = diff_side(a, "a")?;
    let b = diff_side(b, "b")?;
    let d = basins::study::diff::diff(&a, &b).py()?;
    Ok(Diff {
        diff: d,
        starts: a.starts,
    })
}

/// `basins measure`: the uncertainty exponent of a slice, as JSON text.
#[pyfunction]
#[pyo3(signature = (scene, *, eps=None, directions=4, box_side=measures::DEFAULT_BOX, backend="auto", precision="f64", threads=None, cpu_lanes="auto", progress=None))]
#[allow(clippy::too_many_arguments)]
fn uncertainty(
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

/// The packing finder on arbitrary starts: `starts` of shape (M, N, 2).
#[pyfunction]
#[pyo3(signature = (starts, sizes, protocol, *, classify=false, backend="auto", precision="f64", threads=None, cpu_lanes="auto", progress=None))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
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
    d.set_item("final_positions", positions.into_pyarray(py))?;
    let col = |f: &dyn Fn(&basins::model::RunResult) -> f64| {
        Array1::from_iter(runs.iter().map(f)).into_pyarray(py)
    };
    d.set_item("phi_j", col(&|r| r.phi))?;
    d.set_item("v_per_n", col(&|r| r.v_per_n))?;
    let steps = |f: &dyn Fn(&basins::model::RunResult) -> u64| {
        Array1::from_iter(runs.iter().map(|r| f(r) as i64)).into_pyarray(py)
    };
    d.set_item("md_steps", steps(&|r| r.md_steps))?;
    d.set_item("compression_steps", steps(&|r| r.compression_steps))?;
    let status: Vec<String> = runs.iter().map(|r| r.status.to_string()).collect();
    d.set_item("status", PyList::new(py, status)?)?;
    d.set_item("engine", engine)?;
    if classify {
        let mut catalogue = Catalogue::new(&system);
        let wrapped: Vec<_> = runs.iter().cloned().map(Some).collect();
        let outcomes = classify_runs(&mut catalogue, &wrapped);
        let ids = |f: &dyn Fn(&basins::model::classify::Outcome) -> Option<usize>| {
            Array1::from_iter(outcomes.iter().map(|(o, _)| f(o).map_or(-1, |v| v as i64)))
                .into_pyarray(py)
        };
        d.set_item("microstate", ids(&|o| o.microstate().map(|(_, id)| id)))?;
        d.set_item("packing", ids(&|o| o.microstate().map(|(s, _)| s.packing)))?;
        d.set_item(
            "polarization",
            ids(&|o| o.microstate().map(|(s, _)| s.polarization)),
        )?;
        d.set_item(
            "permutation",
            ids(&|o| o.microstate().map(|(s, _)| s.permutation)),
        )?;
        d.set_item(
            "n_rattlers",
            Array1::from_iter(outcomes.iter().map(|(_, k)| k.map_or(-1, |v| v as i64)))
                .into_pyarray(py),
        )?;
        d.set_item(
            "unstable",
            Array1::from_iter(
                outcomes
                    .iter()
                    .map(|(o, _)| matches!(o, basins::model::classify::Outcome::Unstable)),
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

/// The protocol's table (what `Protocol.fields()` returns), for the
/// Python layer's keyword checks and the stubs' test.
#[pyfunction]
fn _protocol_fields(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    protocol_fields(py)
}

/// The names a choice takes, for the Python layer's docstrings and checks.
#[pyfunction]
fn _choices(kind: &str) -> PyResult<Vec<&'static str>> {
    fn names<T: Choice>() -> Vec<&'static str> {
        T::ALL.iter().map(|c| c.name()).collect()
    }
    Ok(match kind {
        "preset" => names::<Preset>(),
        "backend" => names::<BackendChoice>(),
        "precision" => names::<Precision>(),
        "refine" => names::<Refine>(),
        "color" => names::<ColorMode>(),
        "cpu_lanes" => names::<CpuLanes>(),
        other => return Err(PyValueError::new_err(format!("no choice '{other}'"))),
    })
}

#[pymodule]
fn _basins(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Protocol_>()?;
    m.add_class::<Scene_>()?;
    m.add_class::<Map>()?;
    m.add_class::<Census>()?;
    m.add_class::<Diff>()?;
    m.add_function(wrap_pyfunction!(map, m)?)?;
    m.add_function(wrap_pyfunction!(census, m)?)?;
    m.add_function(wrap_pyfunction!(diff, m)?)?;
    m.add_function(wrap_pyfunction!(uncertainty, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(_map_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_census_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_choices, m)?)?;
    m.add_function(wrap_pyfunction!(_protocol_fields, m)?)?;
    m.add("GpuError", m.py().get_type::<GpuError>())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
