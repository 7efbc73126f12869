//! `basins.Scene`: a basin slice, built from the library's scenes by
//! keyword (`SceneEdit`), read from and written to TOML.

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::Array3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use basins::paint::ColorMode;
use basins::scene::{Scene, SceneEdit};

use crate::errors::{OrPy, choice, sizes};
use crate::protocol::{Protocol_, protocol_edit};

/// A basin slice (docs/model.md): the system, the protocol, the fixed
/// partners and the free disk's grid, and how the map is shown.
#[pyclass(name = "Scene", module = "basins", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Scene_ {
    pub(crate) inner: Scene,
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
        format!("basins.Scene({})", self.inner.summary())
    }
    /// Pickled as its TOML, which reads back to the same scene.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_toml = slf.get_type().getattr("from_toml")?;
        Ok((from_toml, (slf.get().inner.to_toml(),)))
    }
}
