//! Scenes: TOML files that describe a system, a protocol, a basin slice and a view.
//!
//! ```toml
//! title = "Fig. 2(a): N = 3 monodisperse, b_tilde = 1"   # optional: the file's path
//! [system]
//! n = 3                     # 2 <= n <= 100
//! sizes = "mono"            # mono | bi (or monodisperse | bidisperse)
//! [protocol]                # optional: the default protocol, standard
//! preset = "reference"      # optional: standard (default) | reference | the others of
//!                           # docs/model.md, "Presets"
//! b_tilde = 1.0             # any field of the protocol's table (model::protocol::fields,
//!                           # `basins protocol` lists them) overrides the preset's value
//! [slice]
//! free = 0                  # label of the disk whose start runs over the grid
//! partners = [[0.2, 0.6], [0.45, 0.85]]   # other labels' starts, label order
//! window = [0.0, 1.0, 0.0, 1.0]           # optional: x0, x1, y0, y1 of the box (all of it)
//! width = 32                # 1..=8192
//! height = 32
//! [view]                    # optional
//! color = "microstate"      # microstate | packing | phi | steps | rattlers; default microstate
//! mark_rattlers = false     # default false
//! ```
//!
//! One structure, `SceneFile`, is both what [`Scene::parse`] reads and what
//! [`Scene::to_toml`] (and so [`Scene::save`], which the explorer calls)
//! writes; keys it does not know are refused. A saved file names the preset
//! nearest to its protocol, `b_tilde`, and every field that differs from that
//! preset; numbers are written in the shortest decimal that reads back to the
//! same `f64`, so reading a saved scene gives the same [`Scene`], bit for bit.
//!
//! Every error names the file, the line and the field: for text that is not
//! TOML, a value of the wrong type or an unknown key, the line of the TOML
//! parser's span and the field of serde's path; for a value that parses but
//! makes no sense (N out of range, a disk outside the box, ...), the line that
//! the value kept from parsing (`toml::Spanned`) and the field it was read as.

use std::fmt::{Display, Write as _};
use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::Choice;
use serde::{Deserialize, Serialize};
use serde_path_to_error::Segment;
use toml::Spanned;

use crate::error::BasinsError;
use crate::model::protocol::{FIELDS, Kind, Value};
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
    /// Nudged copies run beside every pixel's start (docs/determinacy.md);
    /// 0: none, and no pixel says whether it is determined.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub nudges: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

/// Most nudged copies per start: past a few dozen a pixel's determinacy
/// says nothing new and the map costs that many times more.
pub const MAX_NUDGES: u32 = 64;

impl Slice {
    /// Start of the free disk at pixel `(col, row)`, row 0 at the top (docs/model.md).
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

    /// The shorter side of a pixel, in box units (the largest perturbation
    /// of an uncertainty study).
    pub fn pixel_side(&self) -> f64 {
        let [x0, x1, y0, y1] = self.window;
        ((x1 - x0) / self.width as f64).min((y1 - y0) / self.height as f64)
    }
}

/// A scene's title for a run at `run_b_tilde`: the title names the scene's
/// own damping (`scene_b_tilde`), so an override is said.
pub fn title_at_damping(title: &str, scene_b_tilde: f64, run_b_tilde: f64) -> String {
    if run_b_tilde == scene_b_tilde {
        title.to_string()
    } else {
        format!("{title}, run at b_tilde = {run_b_tilde}")
    }
}

/// Changes to a scene: the CLI's slice and protocol flags, the Python
/// keywords. `None` leaves a field as the scene has it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneEdit {
    pub n: Option<usize>,
    pub sizes: Option<Sizes>,
    pub free: Option<usize>,
    /// Every label but the free one, in label order (empty: keep).
    pub partners: Vec<[f64; 2]>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub window: Option<[f64; 4]>,
    pub nudges: Option<u32>,
    pub protocol: crate::model::ProtocolEdit,
    pub color: Option<ColorMode>,
    pub mark_rattlers: Option<bool>,
    pub show_filled: Option<bool>,
}

impl SceneEdit {
    /// `scene` with these changes, checked. A new N or size classes needs
    /// new partners; a new damping is said in the title.
    pub fn apply(&self, scene: &Scene) -> Result<Scene, BasinsError> {
        let mut scene = scene.clone();
        let n = self.n.unwrap_or(scene.system.n());
        let sizes = self.sizes.unwrap_or(scene.system.sizes());
        let resized = n != scene.system.n() || sizes != scene.system.sizes();
        scene.system = System::new(n, sizes)?;
        if let Some(f) = self.free {
            scene.slice.free = f;
        }
        if !self.partners.is_empty() {
            scene.slice.partners = self.partners.clone();
        } else if resized && scene.slice.partners.len() != n - 1 {
            return Err(BasinsError::invalid(format!(
                "N = {n} needs {} partner positions (every label but the free one, in label order)",
                n - 1
            )));
        }
        if let Some(w) = self.width {
            scene.slice.width = w;
        }
        if let Some(h) = self.height {
            scene.slice.height = h;
        }
        if let Some(w) = self.window {
            scene.slice.window = w;
        }
        if let Some(k) = self.nudges {
            scene.slice.nudges = k;
        }
        let scene_b_tilde = scene.protocol.b_tilde;
        scene.protocol = self.protocol.apply(scene.protocol)?;
        scene.title = title_at_damping(&scene.title, scene_b_tilde, scene.protocol.b_tilde);
        if let Some(c) = self.color {
            scene.view.color = c;
        }
        if let Some(m) = self.mark_rattlers {
            scene.view.mark_rattlers = m;
        }
        if let Some(f) = self.show_filled {
            scene.view.show_filled = f;
        }
        scene.check()?;
        Ok(scene)
    }
}

/// How a map is shown.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct View {
    pub color: ColorMode,
    /// Mark pixels whose final packing has rattlers.
    pub mark_rattlers: bool,
    /// Lighten the pixels boundary refinement filled rather than ran.
    #[serde(default)]
    pub show_filled: bool,
}

impl Default for View {
    fn default() -> Self {
        View {
            color: ColorMode::Microstate,
            mark_rattlers: false,
            show_filled: false,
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

/// The first lines of a saved scene: what its `[protocol]` table means.
const SAVED_HEADER: &str = "# A basins scene (src/scene.rs). [protocol]: a preset, then b_tilde and\n# every field whose value differs from the preset's.\n";

/// A scene file as written: the one structure [`Scene::parse`] reads and
/// [`Scene::to_toml`] writes. Parsed values keep their span so that checks
/// after parsing name their line; values made for saving have an empty span.
/// Integers are `i64` (TOML's integers), so that an out-of-range one is
/// refused with the model's reason rather than serde's. `None` is a key the
/// file leaves out (TOML has no null: the serializer skips it).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    /// Without one, the file's path.
    title: Option<String>,
    system: SystemFile,
    /// Without one, the default protocol (`standard`).
    #[serde(default)]
    protocol: ProtocolFile,
    slice: SliceFile,
    #[serde(default)]
    view: ViewFile,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SystemFile {
    n: Spanned<i64>,
    sizes: Spanned<String>,
}

/// A preset and the fields that override it, one key per row of
/// [`FIELDS`] (read and written through the table, so a new field needs no
/// edit here). Parsed keys keep their value's span for errors; keys made
/// for saving have none.
#[derive(Default)]
struct ProtocolFile {
    preset: Option<Spanned<String>>,
    /// The field keys in [`FIELDS`]' order of the file's keys (as read:
    /// unchecked; [`ProtocolFile::protocol`] checks them).
    fields: Vec<(String, Spanned<toml::Value>)>,
}

impl<'de> Deserialize<'de> for ProtocolFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let table = std::collections::BTreeMap::<String, Spanned<toml::Value>>::deserialize(d)?;
        let mut file = ProtocolFile::default();
        for (key, value) in table {
            if key == "preset" {
                let span = value.span();
                match value.into_inner() {
                    toml::Value::String(name) => file.preset = Some(Spanned::new(span, name)),
                    other => {
                        return Err(serde::de::Error::custom(format!(
                            "field `protocol.preset`: expected a preset name, found {}",
                            other.type_str()
                        )));
                    }
                }
            } else {
                file.fields.push((key, value));
            }
        }
        Ok(file)
    }
}

impl Serialize for ProtocolFile {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.fields.len() + 1))?;
        if let Some(preset) = &self.preset {
            map.serialize_entry("preset", preset.get_ref())?;
        }
        for (key, value) in &self.fields {
            map.serialize_entry(key, value.get_ref())?;
        }
        map.end()
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SliceFile {
    free: Spanned<i64>,
    /// `Vec`s, not `[f64; 2]` and `[f64; 4]`: toml reads an array of three
    /// into `[f64; 2]` without a word, and a wrong length is refused below.
    partners: Spanned<Vec<Spanned<Vec<f64>>>>,
    /// Without one, the whole box.
    window: Option<Spanned<Vec<f64>>>,
    width: Spanned<i64>,
    height: Spanned<i64>,
    /// Without one, no nudged runs.
    nudges: Option<Spanned<i64>>,
}

#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ViewFile {
    color: Option<Spanned<String>>,
    mark_rattlers: Option<bool>,
    show_filled: Option<bool>,
}

/// A value made for saving: it has no place in a source.
fn unspanned<T>(value: T) -> Spanned<T> {
    Spanned::new(0..0, value)
}

/// `a, b or c`, for "expected ..." messages.
fn one_of(names: impl IntoIterator<Item = &'static str>) -> String {
    let names: Vec<&str> = names.into_iter().collect();
    match names.split_last() {
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// Locates byte spans of the source as `line N`.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Source<'_> {
    fn line(&self, span: &Range<usize>) -> usize {
        // Bytes, not `str` slicing: a span is no promise of a char boundary.
        let before = &self.text.as_bytes()[..span.start.min(self.text.len())];
        before.iter().filter(|&&b| b == b'\n').count() + 1
    }

    fn scene_error(&self, message: String) -> BasinsError {
        BasinsError::Scene {
            path: self.path.to_path_buf(),
            message,
        }
    }

    /// A value that parsed but makes no sense, at the span it kept.
    fn error(&self, span: &Range<usize>, field: &str, message: impl Display) -> BasinsError {
        self.scene_error(format!(
            "line {}: field `{field}`: {message}",
            self.line(span)
        ))
    }

    /// An error of the TOML parser or of serde, at the parser's span and
    /// serde's field path.
    fn toml_error(&self, error: &toml::de::Error, field: Option<String>) -> BasinsError {
        let message = error.message();
        self.scene_error(match (error.span(), field) {
            (Some(span), Some(field)) => {
                format!("line {}: field `{field}`: {message}", self.line(&span))
            }
            (Some(span), None) => format!("line {}: {message}", self.line(&span)),
            (None, Some(field)) => format!("field `{field}`: {message}"),
            (None, None) => message.to_string(),
        })
    }
}

/// serde's path as the file spells it (`slice.partners[1]`), without the
/// private keys through which `toml::Spanned` reads its value.
fn field_path(path: &serde_path_to_error::Path) -> Option<String> {
    let mut out = String::new();
    for segment in path {
        match segment {
            Segment::Map { key } if key.starts_with("$__serde_spanned_private") => {}
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            Segment::Seq { index } => {
                let _ = write!(out, "[{index}]");
            }
            Segment::Unknown => {}
        }
    }
    (!out.is_empty()).then_some(out)
}

impl SceneFile {
    fn read(src: &Source) -> Result<SceneFile, BasinsError> {
        let document = toml::Deserializer::parse(src.text).map_err(|e| src.toml_error(&e, None))?;
        serde_path_to_error::deserialize(document)
            .map_err(|e| src.toml_error(e.inner(), field_path(e.path())))
    }

    fn into_scene(self, src: &Source) -> Result<Scene, BasinsError> {
        let system = self.system.system(src)?;
        let scene = Scene {
            title: self.title.unwrap_or_else(|| src.path.display().to_string()),
            protocol: self.protocol.protocol(src)?,
            slice: self.slice.slice(src, &system)?,
            view: self.view.view(src)?,
            system,
        };
        scene.check().map_err(|e| src.scene_error(e.to_string()))?;
        Ok(scene)
    }

    fn of(scene: &Scene) -> SceneFile {
        // Checked scenes fit; an unchecked one that does not is saved as a
        // file that is refused on reading, not changed into a valid one.
        let int = |v: usize| unspanned(i64::try_from(v).unwrap_or(i64::MAX));
        let s = &scene.slice;
        SceneFile {
            title: Some(scene.title.clone()),
            system: SystemFile {
                n: int(scene.system.n()),
                sizes: unspanned(scene.system.sizes().to_string()),
            },
            protocol: ProtocolFile::nearest(&scene.protocol),
            slice: SliceFile {
                free: int(s.free),
                partners: unspanned(s.partners.iter().map(|p| unspanned(p.to_vec())).collect()),
                window: Some(unspanned(s.window.to_vec())),
                width: unspanned(s.width.into()),
                height: unspanned(s.height.into()),
                nudges: (s.nudges > 0).then(|| unspanned(s.nudges.into())),
            },
            view: ViewFile {
                color: Some(unspanned(scene.view.color.name().to_string())),
                mark_rattlers: Some(scene.view.mark_rattlers),
                show_filled: scene.view.show_filled.then_some(true),
            },
        }
    }
}

impl SystemFile {
    fn system(&self, src: &Source) -> Result<System, BasinsError> {
        let n_value = *self.n.get_ref();
        let sizes: Sizes = self
            .sizes
            .get_ref()
            .parse()
            .map_err(|e| src.error(&self.sizes.span(), "system.sizes", e))?;
        usize::try_from(n_value)
            .map_err(|_| {
                BasinsError::invalid(format!(
                    "N = {n_value} is out of range: the model allows {} <= N <= {}",
                    crate::model::system::N_MIN,
                    crate::model::system::N_MAX
                ))
            })
            .and_then(|n| System::new(n, sizes))
            .map_err(|e| src.error(&self.n.span(), "system.n", e))
    }
}

impl ProtocolFile {
    /// The protocol the file names: its preset (default: `standard`, the
    /// default protocol), then every field it sets. An unknown key, a
    /// value of the wrong kind or out of range, and a combination the
    /// protocol refuses are each named with their line.
    fn protocol(&self, src: &Source) -> Result<Protocol, BasinsError> {
        let preset = match &self.preset {
            None => Preset::Standard,
            Some(name) => Preset::from_name(name.get_ref()).ok_or(()).map_err(|_| {
                src.error(
                    &name.span(),
                    "protocol.preset",
                    format!(
                        "unknown preset '{}': expected {}",
                        name.get_ref(),
                        one_of(Preset::ALL.iter().map(|p| p.name()))
                    ),
                )
            })?,
        };
        let mut protocol = preset.protocol();
        for (key, value) in &self.fields {
            let at =
                |message: String| src.error(&value.span(), &format!("protocol.{key}"), message);
            let field = FIELDS.iter().find(|f| f.name == key).ok_or_else(|| {
                at(format!(
                    "unknown protocol field: expected preset or one of {}",
                    one_of(FIELDS.iter().map(|f| f.name))
                ))
            })?;
            let wrong = |found: &toml::Value| {
                at(format!(
                    "expected {}, found {}",
                    match field.kind() {
                        Kind::Real => "a number",
                        Kind::Count => "an integer",
                        Kind::Switch => "true or false",
                    },
                    found.type_str()
                ))
            };
            let parsed = match (field.kind(), value.get_ref()) {
                (Kind::Real, toml::Value::Float(v)) => Value::Real(*v),
                (Kind::Real, toml::Value::Integer(v)) => Value::Real(*v as f64),
                (Kind::Count, toml::Value::Integer(v)) => Value::Count(
                    u64::try_from(*v).map_err(|_| at(format!("{v} must be {}", field.range)))?,
                ),
                (Kind::Switch, toml::Value::Boolean(v)) => Value::Switch(*v),
                (_, other) => return Err(wrong(other)),
            };
            field
                .check(parsed)
                .map_err(|why| at(format!("{parsed} {}", why.0)))?;
            (field.set)(&mut protocol, parsed);
        }
        protocol.validate().map_err(|e| {
            // `Protocol::validate` names the field in its message as
            // `protocol field NAME ...`; the whole word, so that an error in
            // confirm_k_tol does not point at k_tol. A field left to the
            // preset has no line: then the preset's line, else line 1.
            let mut message = e.to_string();
            // A rule between fields (`X needs Y`) broken by what the preset
            // sets, not by a field given here: say which preset.
            let needed = message
                .split_once(" needs ")
                .and_then(|(_, rest)| rest.split(' ').next())
                .map(str::to_string);
            if let (Some(named), Some(needed)) = (&self.preset, needed)
                && !self.fields.iter().any(|(name, _)| *name == needed)
            {
                message.push_str(&format!(", which preset {} leaves off", named.get_ref()));
            }
            let given = self
                .fields
                .iter()
                .find(|(name, _)| message.contains(&format!("field {name} ")));
            match given {
                Some((name, value)) => {
                    src.error(&value.span(), &format!("protocol.{name}"), message)
                }
                None => src.error(
                    &self.preset.as_ref().map_or(0..0, Spanned::span),
                    "protocol",
                    message,
                ),
            }
        })?;
        Ok(protocol)
    }

    /// `protocol` as `preset`, `b_tilde` and the fields whose value differs
    /// from the preset's (bit for bit: `-0.0` is not `0.0`).
    ///
    /// Why not every field: a saved scene then reads like a written one
    /// (`preset = "quick"`, `b_tilde = 0.1`), and editing its preset line
    /// changes its protocol, which it would not with every field spelled out
    /// beside it. The price is that a saved scene follows its preset if the
    /// preset is ever retuned, as the shipped scenes do on purpose; a map's
    /// CSV header records the whole protocol it ran. `b_tilde` is always
    /// written: it is the physics studied, not an accuracy knob
    /// ([`Protocol::preset_name`] ignores it too).
    fn relative_to(protocol: &Protocol, preset: Preset) -> ProtocolFile {
        let base = preset.protocol();
        let fields = FIELDS
            .iter()
            .filter(|f| f.name == "b_tilde" || !(f.get)(protocol).same_as((f.get)(&base)))
            .map(|f| {
                let value = match (f.get)(protocol) {
                    Value::Real(v) => toml::Value::Float(v),
                    // `Scene::check` refuses a cap above i64::MAX;
                    // saturating keeps an unchecked one saveable.
                    Value::Count(v) => toml::Value::Integer(i64::try_from(v).unwrap_or(i64::MAX)),
                    Value::Switch(v) => toml::Value::Boolean(v),
                };
                (f.name.to_string(), unspanned(value))
            })
            .collect();
        ProtocolFile {
            preset: Some(unspanned(preset.name().to_string())),
            fields,
        }
    }

    /// `protocol` relative to the preset it differs least from (the first
    /// such in `Preset`'s order): the shortest file.
    fn nearest(protocol: &Protocol) -> ProtocolFile {
        Preset::ALL
            .iter()
            .map(|&preset| Self::relative_to(protocol, preset))
            .min_by_key(|file| file.fields.len())
            .expect("there are presets")
    }
}

impl SliceFile {
    fn slice(&self, src: &Source, system: &System) -> Result<Slice, BasinsError> {
        let n = system.n();
        let free = usize::try_from(*self.free.get_ref())
            .ok()
            .filter(|&f| f < n)
            .ok_or_else(|| {
                src.error(
                    &self.free.span(),
                    "slice.free",
                    format!(
                        "label {} does not exist: labels run from 0 to {} (N = {n})",
                        self.free.get_ref(),
                        n - 1,
                    ),
                )
            })?;
        let mut partners: Vec<[f64; 2]> = Vec::new();
        for (k, entry) in self.partners.get_ref().iter().enumerate() {
            let field = format!("slice.partners[{k}]");
            let v = entry.get_ref();
            let err = |message: String| src.error(&entry.span(), &field, message);
            let &[x, y] = v.as_slice() else {
                return Err(err(format!("expected [x, y], got {} numbers", v.len())));
            };
            if let Some(c) = [x, y].into_iter().find(|c| !c.is_finite()) {
                return Err(err(format!("{c} is not a finite number")));
            }
            if !(0.0..=1.0).contains(&x) || !(0.0..=1.0).contains(&y) {
                return Err(err(format!(
                    "position ({x}, {y}) is outside the box [0, 1] x [0, 1]"
                )));
            }
            if let Some(other) = partners
                .iter()
                .position(|q| ((q[0] - x).powi(2) + (q[1] - y).powi(2)).sqrt() < SAME_POSITION)
            {
                return Err(err(format!(
                    "two disks are given one position: partners[{other}] and partners[{k}] are both at ({x}, {y})"
                )));
            }
            partners.push([x, y]);
        }
        if partners.len() != n - 1 {
            return Err(src.error(
                &self.partners.span(),
                "slice.partners",
                format!(
                    "N = {n} needs {} partner positions (every label but the free one, in label order), got {}",
                    n - 1,
                    partners.len()
                ),
            ));
        }
        let window = match &self.window {
            None => [0.0, 1.0, 0.0, 1.0],
            Some(w) => {
                let &[x0, x1, y0, y1] = w.get_ref().as_slice() else {
                    return Err(src.error(
                        &w.span(),
                        "slice.window",
                        format!(
                            "expected [x0, x1, y0, y1], got {} numbers",
                            w.get_ref().len()
                        ),
                    ));
                };
                let window = [x0, x1, y0, y1];
                check_window(window).map_err(|e| src.error(&w.span(), "slice.window", e))?;
                window
            }
        };
        let side = |value: &Spanned<i64>, field: &str| {
            u32::try_from(*value.get_ref())
                .ok()
                .filter(|v| (1..=MAX_SIDE).contains(v))
                .ok_or_else(|| {
                    src.error(
                        &value.span(),
                        field,
                        format!("{} is not a side length in 1..={MAX_SIDE}", value.get_ref()),
                    )
                })
        };
        Ok(Slice {
            free,
            partners,
            window,
            width: side(&self.width, "slice.width")?,
            height: side(&self.height, "slice.height")?,
            nudges: match &self.nudges {
                None => 0,
                Some(k) => u32::try_from(*k.get_ref())
                    .ok()
                    .filter(|k| *k <= MAX_NUDGES)
                    .ok_or_else(|| {
                        src.error(
                            &k.span(),
                            "slice.nudges",
                            format!(
                                "{} is not a number of nudged runs in 0..={MAX_NUDGES}",
                                k.get_ref()
                            ),
                        )
                    })?,
            },
        })
    }
}

impl ViewFile {
    fn view(&self, src: &Source) -> Result<View, BasinsError> {
        let color = match &self.color {
            None => ColorMode::default(),
            Some(c) => ColorMode::from_name(c.get_ref()).ok_or(()).map_err(|_| {
                src.error(
                    &c.span(),
                    "view.color",
                    format!(
                        "unknown colour mode '{}': expected {}",
                        c.get_ref(),
                        one_of(ColorMode::ALL.iter().map(|m| m.name()))
                    ),
                )
            })?,
        };
        Ok(View {
            color,
            mark_rattlers: self.mark_rattlers.unwrap_or(false),
            show_filled: self.show_filled.unwrap_or(false),
        })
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
        let src = Source { path, text };
        SceneFile::read(&src)?.into_scene(&src)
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
        if s.nudges > MAX_NUDGES {
            return Err(BasinsError::invalid(format!(
                "{} nudged runs per pixel is above the {MAX_NUDGES} allowed",
                s.nudges
            )));
        }
        if i64::try_from(self.protocol.max_relax_steps).is_err() {
            return Err(BasinsError::invalid(format!(
                "protocol field max_relax_steps = {} is above {} (the largest integer a scene file holds)",
                self.protocol.max_relax_steps,
                i64::MAX
            )));
        }
        Ok(())
    }

    /// The scene as TOML, in the format [`Scene::parse`] reads: the same
    /// `SceneFile` structure, so that reading it gives this scene again.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(&SceneFile::of(self))
            .expect("a scene file holds only tables, strings, booleans, i64 and f64");
        format!("{SAVED_HEADER}{body}")
    }

    /// Write [`Scene::to_toml`] to `path` (the explorer's "save scene").
    pub fn save(&self, path: &Path) -> Result<(), BasinsError> {
        crate::output::write_bytes_atomic(path, self.to_toml().as_bytes())
    }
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

/// A lesson: a shipped scene, and optionally a damping to pin it against
/// (the finished map recomputed at `compare_b_tilde`, the changed pixels
/// outlined). The web page lists these as links; `basins map` runs the
/// same file.
#[derive(Clone, Copy, Debug)]
pub struct Lesson {
    pub title: &'static str,
    /// The scene's file under `assets/`: a shipped scene (`scenes/`) or a
    /// scene made for teaching (`lessons/`, which the shipped-scene tests
    /// leave out: the weak-damping one is chaotic on purpose).
    pub file: &'static str,
    pub scene_toml: &'static str,
    pub compare_b_tilde: Option<f64>,
    /// A protocol series to compute and play (`FIELD=V1,V2,...`, as
    /// `basins continue --vary`).
    pub series: Option<&'static str>,
}

impl Lesson {
    pub fn scene(&self) -> Scene {
        Scene::parse(self.scene_toml, &Path::new("assets").join(self.file))
            .expect("a shipped lesson parses (tested)")
    }
}

/// The lessons, in the order a class meets them.
pub const LESSONS: &[Lesson] = &[
    Lesson {
        title: "Fig. 2 at b̃ = 1",
        file: "scenes/fig2-b1.toml",
        scene_toml: PAPER_SCENE_TOML,
        compare_b_tilde: None,
        series: None,
    },
    Lesson {
        title: "the same slice at b̃ = 0.01, hatched where round-off decides",
        file: "lessons/fig2-b0.01-nudged.toml",
        scene_toml: include_str!("../assets/lessons/fig2-b0.01-nudged.toml"),
        compare_b_tilde: None,
        series: None,
    },
    Lesson {
        title: "b̃ = 1 pinned against 0.1: protocol dependence outlined",
        file: "scenes/fig2-b1.toml",
        scene_toml: PAPER_SCENE_TOML,
        compare_b_tilde: Some(0.1),
        series: None,
    },
    Lesson {
        title: "Fig. 2 across four dampings: play the series",
        file: "scenes/fig2-b1.toml",
        scene_toml: PAPER_SCENE_TOML,
        compare_b_tilde: None,
        series: Some("b_tilde=0.01,0.1,1,10"),
    },
];

impl Scene {
    /// One line for logs and reprs: `TITLE | N = 3 mono | free disk 0 | 32x32 | PROTOCOL`.
    pub fn summary(&self) -> String {
        format!(
            "{} | N = {} {} | free disk {} | {}x{} | {}",
            self.title,
            self.system.n(),
            self.system.sizes(),
            self.slice.free,
            self.slice.width,
            self.slice.height,
            self.protocol.describe()
        )
    }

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
    fn every_lesson_is_its_shipped_file() {
        for lesson in LESSONS {
            let on_disk = std::fs::read_to_string(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("assets")
                    .join(lesson.file),
            )
            .unwrap();
            assert_eq!(on_disk, lesson.scene_toml, "{}", lesson.file);
            let scene = lesson.scene();
            assert_eq!(
                scene.protocol.preset_name(),
                Some("standard"),
                "{}",
                lesson.file
            );
        }
        assert_eq!(
            LESSONS[0].scene_toml, PAPER_SCENE_TOML,
            "the first lesson is the default scene"
        );
    }

    #[test]
    fn pixel_geometry_is_row_zero_at_top() {
        let s = Slice {
            free: 0,
            partners: vec![[0.2, 0.6]],
            window: [0.0, 1.0, 0.0, 1.0],
            width: 4,
            height: 2,
            nudges: 0,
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
        // The title defaulted to the first path and was saved as such.
        assert_eq!(again.title, "x.toml");
        assert_eq!(scene, again);
        assert_eq!(
            again.slice.initial_condition([0.1, 0.1]),
            vec![0.2, 0.6, 0.1, 0.1, 0.45, 0.85]
        );
    }
}
