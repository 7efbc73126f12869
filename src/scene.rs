//! Scenes: TOML files that describe a system, a protocol, a basin slice and a view.
//!
//! ```toml
//! title = "Fig. 2(a): N = 3 monodisperse, b_tilde = 1"
//! [system]
//! n = 3
//! sizes = "mono"            # mono | bi
//! [protocol]
//! preset = "fast"           # reference | fast | survey | preview; fields below override it
//! b_tilde = 1.0
//! [slice]
//! free = 0                  # label of the disk whose start runs over the grid
//! partners = [[0.2, 0.6], [0.45, 0.85]]   # other labels' starts, label order
//! window = [0.0, 1.0, 0.0, 1.0]           # x0, x1, y0, y1 of the box
//! width = 32
//! height = 32
//! [view]
//! color = "microstate"      # microstate | packing | phi | steps | rattlers
//! mark_rattlers = false
//! ```
//! Every error names the file, the line and the field.

use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::error::BasinsError;
use crate::model::{Preset, Protocol, Sizes, System};
use crate::paint::ColorMode;

/// Largest accepted map side, in pixels.
pub const MAX_SIDE: u32 = 8192;
/// Two starting positions closer than this are "one position".
pub const SAME_POSITION: f64 = 1e-12;

/// A basin slice: all disks but `free` fixed, `free` on a `width x height` grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Slice {
    pub free: usize,
    /// Starting positions of the other labels, in label order, skipping `free`.
    pub partners: Vec<[f64; 2]>,
    /// `[x0, x1, y0, y1]`: the part of the box the grid spans.
    pub window: [f64; 4],
    pub width: u32,
    pub height: u32,
}

impl Slice {
    /// Start of the free disk at pixel `(col, row)`, row 0 at the top (MODEL.md).
    pub fn pixel_start(&self, col: u32, row: u32) -> [f64; 2] {
        let [x0, x1, y0, y1] = self.window;
        let u = (col as f64 + 0.5) / self.width as f64;
        let v = (row as f64 + 0.5) / self.height as f64;
        [x0 + u * (x1 - x0), y1 - v * (y1 - y0)]
    }

    /// The full initial condition `(x_0, y_0, ...)` with the free disk at `start`.
    pub fn initial_condition(&self, start: [f64; 2]) -> Vec<f64> {
        let n = self.partners.len() + 1;
        let mut partners = self.partners.iter();
        let mut out = Vec::with_capacity(2 * n);
        for label in 0..n {
            let p = if label == self.free {
                start
            } else {
                *partners.next().expect("n - 1 partners")
            };
            out.extend_from_slice(&p);
        }
        out
    }

    /// Initial conditions of every pixel, row-major from the top row.
    pub fn initial_conditions(&self) -> Vec<f64> {
        let mut out = Vec::new();
        for row in 0..self.height {
            for col in 0..self.width {
                out.extend(self.initial_condition(self.pixel_start(col, row)));
            }
        }
        out
    }

    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// How a map is shown.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct View {
    pub color: ColorMode,
    /// Mark pixels whose final packing has rattlers.
    pub mark_rattlers: bool,
}

impl Default for View {
    fn default() -> Self {
        View {
            color: ColorMode::Microstate,
            mark_rattlers: false,
        }
    }
}

/// A checked scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub title: String,
    pub system: System,
    pub protocol: Protocol,
    pub slice: Slice,
    pub view: View,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    title: Option<String>,
    system: RawSystem,
    #[serde(default)]
    protocol: RawProtocol,
    slice: RawSlice,
    #[serde(default)]
    view: RawView,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSystem {
    n: Spanned<i64>,
    sizes: Spanned<String>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawProtocol {
    preset: Option<Spanned<String>>,
    b_tilde: Option<Spanned<f64>>,
    dt_tilde: Option<Spanned<f64>>,
    dphi: Option<Spanned<f64>>,
    k_tol: Option<Spanned<f64>>,
    v_tol: Option<Spanned<f64>>,
    escape: Option<Spanned<f64>>,
    confirm_k_tol: Option<Spanned<f64>>,
    max_relax_steps: Option<Spanned<i64>>,
    saddle_retries: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlice {
    free: Spanned<i64>,
    partners: Spanned<Vec<Spanned<Vec<f64>>>>,
    window: Option<Spanned<Vec<f64>>>,
    width: Spanned<i64>,
    height: Spanned<i64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawView {
    color: Option<Spanned<String>>,
    mark_rattlers: Option<bool>,
}

/// Locates byte spans of the source as `line N`.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Source<'_> {
    fn line(&self, span: &Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }
    fn error(
        &self,
        span: &Range<usize>,
        field: &str,
        message: impl std::fmt::Display,
    ) -> BasinsError {
        BasinsError::Scene {
            path: self.path.to_path_buf(),
            message: format!("line {}: field `{field}`: {message}", self.line(span)),
        }
    }
}

fn finite(src: &Source, value: &Spanned<f64>, field: &str) -> Result<f64, BasinsError> {
    let v = *value.get_ref();
    if v.is_finite() {
        Ok(v)
    } else {
        Err(src.error(&value.span(), field, format!("{v} is not a finite number")))
    }
}

impl Scene {
    /// Read and check a scene file.
    pub fn load(path: &Path) -> Result<Scene, BasinsError> {
        let text = std::fs::read_to_string(path).map_err(|e| BasinsError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse and check scene text; `path` only names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Scene, BasinsError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| BasinsError::Scene {
            path: path.to_path_buf(),
            message: match e.span() {
                Some(span) => {
                    let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                    match field_at_line(text, line) {
                        Some(field) => format!("line {line}: field `{field}`: {}", e.message()),
                        None => format!("line {line}: {}", e.message()),
                    }
                }
                None => e.message().to_string(),
            },
        })?;
        let src = Source { path, text };

        let n_value = *raw.system.n.get_ref();
        let sizes: Sizes = raw
            .system
            .sizes
            .get_ref()
            .parse()
            .map_err(|e| src.error(&raw.system.sizes.span(), "system.sizes", e))?;
        let system = usize::try_from(n_value)
            .map_err(|_| {
                BasinsError::invalid(format!(
                    "N = {n_value} is out of range: the model allows {} <= N <= {}",
                    crate::model::system::N_MIN,
                    crate::model::system::N_MAX
                ))
            })
            .and_then(|n| System::new(n, sizes))
            .map_err(|e| src.error(&raw.system.n.span(), "system.n", e))?;

        let mut protocol = match &raw.protocol.preset {
            None => Protocol::default(),
            Some(name) => {
                let preset =
                    <Preset as crate::Choice>::from_name(name.get_ref()).ok_or(()).map_err(|_| {
                        src.error(
                            &name.span(),
                            "protocol.preset",
                            format!(
                                "unknown preset '{}': expected reference, fast, escape, quick, survey or preview",
                                name.get_ref()
                            ),
                        )
                    })?;
                preset.protocol()
            }
        };
        let p = &raw.protocol;
        for (field, value, target) in [
            ("protocol.b_tilde", &p.b_tilde, &mut protocol.b_tilde),
            ("protocol.dt_tilde", &p.dt_tilde, &mut protocol.dt_tilde),
            ("protocol.dphi", &p.dphi, &mut protocol.dphi),
            ("protocol.k_tol", &p.k_tol, &mut protocol.k_tol),
            ("protocol.v_tol", &p.v_tol, &mut protocol.v_tol),
            ("protocol.escape", &p.escape, &mut protocol.escape),
            (
                "protocol.confirm_k_tol",
                &p.confirm_k_tol,
                &mut protocol.confirm_k_tol,
            ),
        ] {
            if let Some(value) = value {
                *target = finite(&src, value, field)?;
            }
        }
        if let Some(steps) = &p.max_relax_steps {
            protocol.max_relax_steps = u64::try_from(*steps.get_ref())
                .ok()
                .filter(|&s| s > 0)
                .ok_or_else(|| {
                    src.error(
                        &steps.span(),
                        "protocol.max_relax_steps",
                        "must be a positive integer",
                    )
                })?;
        }
        if let Some(retries) = &p.saddle_retries {
            protocol.saddle_retries = u32::try_from(*retries.get_ref()).map_err(|_| {
                src.error(
                    &retries.span(),
                    "protocol.saddle_retries",
                    "must be a non-negative integer",
                )
            })?;
        }
        if let Err(e) = protocol.validate() {
            // Point at the field the message names, else at the section.
            let real_span = |v: &Option<Spanned<f64>>| v.as_ref().map(|v| v.span());
            let span = [
                ("b_tilde", real_span(&p.b_tilde)),
                ("dt_tilde", real_span(&p.dt_tilde)),
                ("dphi", real_span(&p.dphi)),
                ("k_tol", real_span(&p.k_tol)),
                ("v_tol", real_span(&p.v_tol)),
                ("escape", real_span(&p.escape)),
                ("confirm_k_tol", real_span(&p.confirm_k_tol)),
                (
                    "saddle_retries",
                    p.saddle_retries.as_ref().map(|v| v.span()),
                ),
            ]
            .into_iter()
            // `protocol field NAME = ...`: the whole name, so that an error in
            // confirm_k_tol does not point at k_tol.
            .find(|(name, v)| v.is_some() && e.to_string().contains(&format!("field {name} ")))
            .and_then(|(_, v)| v)
            .unwrap_or(0..0);
            return Err(src.error(&span, "protocol", e));
        }

        let s = &raw.slice;
        let free = usize::try_from(*s.free.get_ref())
            .ok()
            .filter(|&f| f < system.n())
            .ok_or_else(|| {
                src.error(
                    &s.free.span(),
                    "slice.free",
                    format!(
                        "label {} does not exist: labels run from 0 to {} (N = {})",
                        s.free.get_ref(),
                        system.n() - 1,
                        system.n()
                    ),
                )
            })?;
        let mut partners = Vec::new();
        for (k, entry) in s.partners.get_ref().iter().enumerate() {
            let field = format!("slice.partners[{k}]");
            let v = entry.get_ref();
            if v.len() != 2 {
                return Err(src.error(
                    &entry.span(),
                    &field,
                    format!("expected [x, y], got {} numbers", v.len()),
                ));
            }
            for &c in v {
                if !c.is_finite() {
                    return Err(src.error(
                        &entry.span(),
                        &field,
                        format!("{c} is not a finite number"),
                    ));
                }
            }
            if !(0.0..=1.0).contains(&v[0]) || !(0.0..=1.0).contains(&v[1]) {
                return Err(src.error(
                    &entry.span(),
                    &field,
                    format!(
                        "position ({}, {}) is outside the box [0, 1] x [0, 1]",
                        v[0], v[1]
                    ),
                ));
            }
            for (other, q) in partners.iter().enumerate() {
                let q: &[f64; 2] = q;
                if ((q[0] - v[0]).powi(2) + (q[1] - v[1]).powi(2)).sqrt() < SAME_POSITION {
                    return Err(src.error(
                        &entry.span(),
                        &field,
                        format!("two disks are given one position: partners[{other}] and partners[{k}] are both at ({}, {})", v[0], v[1]),
                    ));
                }
            }
            partners.push([v[0], v[1]]);
        }
        if partners.len() != system.n() - 1 {
            return Err(src.error(
                &s.partners.span(),
                "slice.partners",
                format!(
                    "N = {} needs {} partner positions (every label but the free one, in label order), got {}",
                    system.n(),
                    system.n() - 1,
                    partners.len()
                ),
            ));
        }
        let window = match &s.window {
            None => [0.0, 1.0, 0.0, 1.0],
            Some(w) => {
                let v = w.get_ref();
                if v.len() != 4 {
                    return Err(src.error(
                        &w.span(),
                        "slice.window",
                        format!("expected [x0, x1, y0, y1], got {} numbers", v.len()),
                    ));
                }
                let window = [v[0], v[1], v[2], v[3]];
                check_window(window).map_err(|e| src.error(&w.span(), "slice.window", e))?;
                window
            }
        };
        let side = |value: &Spanned<i64>, field: &str| {
            u32::try_from(*value.get_ref())
                .ok()
                .filter(|&v| (1..=MAX_SIDE).contains(&v))
                .ok_or_else(|| {
                    src.error(
                        &value.span(),
                        field,
                        format!("{} is not a side length in 1..={MAX_SIDE}", value.get_ref()),
                    )
                })
        };
        let width = side(&s.width, "slice.width")?;
        let height = side(&s.height, "slice.height")?;

        let color = match &raw.view.color {
            None => ColorMode::Microstate,
            Some(c) => <ColorMode as crate::Choice>::from_name(c.get_ref()).ok_or(()).map_err(|_| {
                src.error(
                    &c.span(),
                    "view.color",
                    format!("unknown colour mode '{}': expected microstate, packing, phi, steps or rattlers", c.get_ref()),
                )
            })?,
        };
        let scene = Scene {
            title: raw.title.unwrap_or_else(|| path.display().to_string()),
            system,
            protocol,
            slice: Slice {
                free,
                partners,
                window,
                width,
                height,
            },
            view: View {
                color,
                mark_rattlers: raw.view.mark_rattlers.unwrap_or(false),
            },
        };
        scene.check().map_err(|e| BasinsError::Scene {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(scene)
    }

    /// Check a scene however it was made (file, flags, the explorer).
    pub fn check(&self) -> Result<(), BasinsError> {
        self.protocol.validate()?;
        let n = self.system.n();
        let s = &self.slice;
        if s.free >= n {
            return Err(BasinsError::invalid(format!(
                "free label {} does not exist: labels run from 0 to {}",
                s.free,
                n - 1
            )));
        }
        if s.partners.len() != n - 1 {
            return Err(BasinsError::invalid(format!(
                "N = {n} needs {} partner positions, got {}",
                n - 1,
                s.partners.len()
            )));
        }
        for (k, p) in s.partners.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(BasinsError::invalid(format!(
                    "partner {k} has a non-finite coordinate"
                )));
            }
            if !p.iter().all(|c| (0.0..=1.0).contains(c)) {
                return Err(BasinsError::invalid(format!(
                    "partner {k} at ({}, {}) is outside the box [0, 1] x [0, 1]",
                    p[0], p[1]
                )));
            }
            for (j, q) in s.partners[..k].iter().enumerate() {
                if ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt() < SAME_POSITION {
                    return Err(BasinsError::invalid(format!(
                        "two disks are given one position: partners {j} and {k} are both at ({}, {})",
                        p[0], p[1]
                    )));
                }
            }
        }
        check_window(s.window)?;
        for (name, v) in [("width", s.width), ("height", s.height)] {
            if !(1..=MAX_SIDE).contains(&v) {
                return Err(BasinsError::invalid(format!(
                    "{name} {v} is not in 1..={MAX_SIDE}"
                )));
            }
        }
        Ok(())
    }

    /// The scene as TOML, in the format [`Scene::parse`] reads.
    pub fn to_toml(&self) -> String {
        let p = &self.protocol;
        let partners: Vec<String> = self
            .slice
            .partners
            .iter()
            .map(|q| format!("[{:?}, {:?}]", q[0], q[1]))
            .collect();
        let w = self.slice.window;
        format!(
            "title = {title:?}\n\n[system]\nn = {n}\nsizes = \"{sizes}\"\n\n[protocol]\nb_tilde = {b:?}\ndt_tilde = {dt:?}\ndphi = {dphi:e}\nk_tol = {k:e}\nv_tol = {v:e}\nmax_relax_steps = {max}\n\n[slice]\nfree = {free}\npartners = [{partners}]\nwindow = [{:?}, {:?}, {:?}, {:?}]\nwidth = {width}\nheight = {height}\n\n[view]\ncolor = \"{color}\"\nmark_rattlers = {mark}\n",
            w[0],
            w[1],
            w[2],
            w[3],
            title = self.title,
            n = self.system.n(),
            sizes = self.system.sizes(),
            b = p.b_tilde,
            dt = p.dt_tilde,
            dphi = p.dphi,
            k = p.k_tol,
            v = p.v_tol,
            max = p.max_relax_steps,
            free = self.slice.free,
            partners = partners.join(", "),
            width = self.slice.width,
            height = self.slice.height,
            color = self.view.color.name(),
            mark = self.view.mark_rattlers,
        )
    }

    pub fn save(&self, path: &Path) -> Result<(), BasinsError> {
        std::fs::write(path, self.to_toml()).map_err(|e| BasinsError::io(path, e))
    }
}

/// The dotted name (`table.key`) of the key assigned on 1-based `line`, if any.
fn field_at_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line.checked_sub(1)?)?;
    let key = here.split_once('=')?.0.trim();
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('[') && !l.starts_with("[["))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

fn check_window(w: [f64; 4]) -> Result<(), BasinsError> {
    if !w.iter().all(|c| c.is_finite()) {
        return Err(BasinsError::invalid("window has a non-finite coordinate"));
    }
    if !w.iter().all(|c| (0.0..=1.0).contains(c)) || w[0] >= w[1] || w[2] >= w[3] {
        return Err(BasinsError::invalid(format!(
            "window [{}, {}, {}, {}] must satisfy 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1",
            w[0], w[1], w[2], w[3]
        )));
    }
    Ok(())
}

/// The scenes shipped in `assets/scenes`, by file name.
pub fn shipped_scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join("scenes")
}

/// `assets/scenes/fig2-b1.toml`: the paper's Fig. 2(a) slice, the scene of
/// every command run without one.
pub const PAPER_SCENE_TOML: &str = include_str!("../assets/scenes/fig2-b1.toml");

impl Scene {
    /// The paper's Fig. 2(a) slice ([`PAPER_SCENE_TOML`]).
    pub fn paper() -> Scene {
        Scene::parse(PAPER_SCENE_TOML, Path::new("assets/scenes/fig2-b1.toml"))
            .expect("the shipped paper scene parses (tested)")
    }

    /// The scene at `path`, or the paper's when `None`.
    pub fn load_or_paper(path: Option<&Path>) -> Result<Scene, BasinsError> {
        match path {
            Some(p) => Scene::load(p),
            None => Ok(Scene::paper()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_geometry_is_row_zero_at_top() {
        let s = Slice {
            free: 0,
            partners: vec![[0.2, 0.6]],
            window: [0.0, 1.0, 0.0, 1.0],
            width: 4,
            height: 2,
        };
        assert_eq!(s.pixel_start(0, 0), [0.125, 0.75]);
        assert_eq!(s.pixel_start(3, 1), [0.875, 0.25]);
        assert_eq!(s.initial_condition([0.5, 0.5]), vec![0.5, 0.5, 0.2, 0.6]);
    }

    #[test]
    fn round_trip_through_toml() {
        let text = "[system]\nn = 3\nsizes = \"mono\"\n[slice]\nfree = 1\npartners = [[0.2, 0.6], [0.45, 0.85]]\nwidth = 8\nheight = 4\n";
        let scene = Scene::parse(text, Path::new("x.toml")).unwrap();
        let again = Scene::parse(&scene.to_toml(), Path::new("y.toml")).unwrap();
        assert_eq!(scene.slice, again.slice);
        assert_eq!(scene.protocol, again.protocol);
        assert_eq!(
            again.slice.initial_condition([0.1, 0.1]),
            vec![0.2, 0.6, 0.1, 0.1, 0.45, 0.85]
        );
    }
}
