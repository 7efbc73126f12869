//! Two maps of one slice compared without labels: which pixels reach
//! another final configuration (compared as positions, as determinacy is,
//! never as catalogue numbers, which two maps number independently).
//!
//! A changed pixel is split by determinacy: *changed where both are
//! determined* is protocol dependence (or a real difference of engines);
//! *changed where either is undetermined* is round-off; a map made without
//! nudges leaves its changes *of unknown determinacy*.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::continuation::tipping::Tipping;
use super::continuation::{Class, Level, StartLabel};
use super::determinacy::Share;
use super::map::{BasinMap, PixelRecord};
use crate::error::BasinsError;
use crate::model::classify::{Catalogue, Outcome, analyze};
use crate::model::nudge::{self, EndState};
use crate::model::{Precision, Sizes, Status, System};

/// What one pixel of a diff is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DiffClass {
    Unchanged,
    /// Both determined, and the outcome differs.
    ChangedDetermined,
    /// The outcome differs and at least one map's nudged runs disagree.
    ChangedUndetermined,
    /// The outcome differs; a map without nudges cannot say more.
    ChangedUnknown,
    /// Not computed in one of the maps.
    NotCompared,
}

/// One pixel as a diff sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffPixel {
    /// `None`: not computed.
    pub end: Option<EndState>,
    /// `None`: no nudges, so no word on determinacy.
    pub determined: Option<bool>,
    /// The final packing fraction (0 when not computed): what classifying
    /// the end state into a catalogue needs.
    pub phi: f64,
}

/// A map reduced to what a diff compares.
#[derive(Clone, Debug)]
pub struct DiffSide {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Free-disk start of every pixel, row-major from the top row.
    pub starts: Vec<[f64; 2]>,
    pub pixels: Vec<DiffPixel>,
    pub precision: Precision,
    pub system: System,
}

/// The comparison of two maps.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MapDiff {
    pub a: String,
    pub b: String,
    pub width: u32,
    pub height: u32,
    /// Pixels computed in both.
    pub compared: usize,
    pub unchanged: Share,
    pub changed: Share,
    pub changed_determined: Share,
    pub changed_undetermined: Share,
    pub changed_unknown: Share,
    /// Pixels determined in both maps (`None` when either has no nudges).
    pub determined_in_both: Option<usize>,
    /// The pixels where the first map ends mechanically stable and both are
    /// determined, and how many of them changed: the agreement a protocol
    /// owes the reference where the reference has an answer (`None` without
    /// nudges in both).
    #[serde(default)]
    pub where_a_ms_determined: Option<Share>,
    /// Row-major, one per pixel.
    #[serde(skip)]
    pub classes: Vec<DiffClass>,
}

impl DiffSide {
    /// The side of a computed map.
    pub fn of_map(name: &str, map: &BasinMap) -> DiffSide {
        Self::of_pixels(name, &map.scene, &map.pixels, map.precision)
    }

    /// The side of pixels of `scene` (the explorer's pinned map).
    pub fn of_pixels(
        name: &str,
        scene: &crate::scene::Scene,
        pixels: &[PixelRecord],
        precision: Precision,
    ) -> DiffSide {
        DiffSide {
            name: name.into(),
            width: scene.slice.width,
            height: scene.slice.height,
            starts: pixels.iter().map(|p| p.start).collect(),
            pixels: pixels
                .iter()
                .map(|p| DiffPixel {
                    end: p.run.as_ref().map(|r| EndState::of(&scene.system, r)),
                    determined: p.determinacy.map(|d| d.determined()),
                    phi: p.run.as_ref().map_or(0.0, |r| r.phi),
                })
                .collect(),
            precision,
            system: scene.system.clone(),
        }
    }

    /// Read a map's CSV as `basins map --data` writes it (the `# system:`
    /// and `# precision:` lines included).
    pub fn read_csv(path: &Path) -> Result<DiffSide, BasinsError> {
        let text = std::fs::read_to_string(path).map_err(|e| BasinsError::io(path, e))?;
        let bad = |line: usize, msg: String| csv_error(path, line, msg);
        let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
        let (system, precision, (header_line, header)) = read_preamble(path, &mut lines)?;
        let columns: Vec<&str> = header.split(',').collect();
        let col = |name: &str| {
            columns.iter().position(|c| *c == name).ok_or_else(|| {
                bad(
                    header_line,
                    format!("no column '{name}': not a map CSV of basins"),
                )
            })
        };
        let (c_col, c_row, c_x0, c_y0, c_status, c_phi, c_det) = (
            col("col")?,
            col("row")?,
            col("x0")?,
            col("y0")?,
            col("status")?,
            col("phi_j")?,
            col("determined")?,
        );
        let c_pos = col("fx0")?;
        let n = system.n();
        let (mut width, mut height) = (0u32, 0u32);
        let mut rows = Vec::new();
        for (k, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != columns.len() {
                return Err(bad(
                    k,
                    format!("{} fields, the header has {}", f.len(), columns.len()),
                ));
            }
            let num = |i: usize, what: &str| -> Result<f64, BasinsError> {
                f[i].parse::<f64>()
                    .map_err(|_| bad(k, format!("{what} '{}' is not a number", f[i])))
            };
            let int = |i: usize, what: &str| -> Result<u32, BasinsError> {
                f[i].parse::<u32>()
                    .map_err(|_| bad(k, format!("{what} '{}' is not a pixel index", f[i])))
            };
            let (c, r) = (int(c_col, "col")?, int(c_row, "row")?);
            width = width.max(c + 1);
            height = height.max(r + 1);
            let start = [num(c_x0, "x0")?, num(c_y0, "y0")?];
            let mut phi = 0.0;
            let end = match f[c_status] {
                "not-run" => None,
                name => {
                    let status = Status::from_name(name)
                        .ok_or_else(|| bad(k, format!("unknown status '{name}'")))?;
                    let positions = (0..2 * n)
                        .map(|i| num(c_pos + i, "position"))
                        .collect::<Result<Vec<f64>, _>>()?;
                    phi = num(c_phi, "phi_j")?;
                    Some(end_state_of(path, k, &system, status, &positions, phi)?)
                }
            };
            let determined = match f[c_det] {
                "" => None,
                "1" => Some(true),
                "0" => Some(false),
                other => return Err(bad(k, format!("determined '{other}' is not 0 or 1"))),
            };
            rows.push((
                (r, c),
                start,
                DiffPixel {
                    end,
                    determined,
                    phi,
                },
            ));
        }
        every_pixel_once(&mut rows, width, height).map_err(|e| bad(header_line, e))?;
        Ok(DiffSide {
            name: path.display().to_string(),
            width,
            height,
            starts: rows.iter().map(|r| r.1).collect(),
            pixels: rows.into_iter().map(|r| r.2).collect(),
            precision,
            system,
        })
    }
}

/// The comment lines before a map CSV's header (its system and
/// precision) and the header line with its number.
fn read_preamble<'t>(
    path: &Path,
    lines: &mut impl Iterator<Item = (usize, &'t str)>,
) -> Result<(System, Precision, (usize, &'t str)), BasinsError> {
    let bad = |line: usize, msg: String| csv_error(path, line, msg);
    let (mut system, mut precision) = (None, Precision::F64);
    let mut header = None;
    for (k, line) in lines.by_ref() {
        if let Some(comment) = line.strip_prefix("# ") {
            if let Some(s) = comment.strip_prefix("system: N = ") {
                system = Some(system_of_comment(path, k, s)?);
            } else if let Some(p) = comment.strip_prefix("precision: ") {
                precision = match p.trim() {
                    "f32" => Precision::F32,
                    _ => Precision::F64,
                };
            }
            continue;
        }
        header = Some((k, line));
        break;
    }
    let Some(header) = header else {
        return Err(bad(1, "no CSV header: not a map CSV".into()));
    };
    let system = system.ok_or_else(|| {
        bad(
            1,
            "no '# system: N = ...' line: write the map with `basins map --data` \
             (maps written before determinacy lack it)"
                .into(),
        )
    })?;
    Ok((system, precision, header))
}

/// An error at `line` of the map CSV at `path`.
fn csv_error(path: &Path, line: usize, msg: String) -> BasinsError {
    BasinsError::Scene {
        path: path.to_path_buf(),
        message: format!("line {line}: {msg}"),
    }
}

/// The system of a `# system: N = <n> <sizes>` line (`s` after `N = `).
fn system_of_comment(path: &Path, k: usize, s: &str) -> Result<System, BasinsError> {
    let bad = |msg: String| csv_error(path, k, msg);
    let (n, sizes) = s
        .split_once(' ')
        .ok_or_else(|| bad(format!("cannot read the system '{s}'")))?;
    let n: usize = n
        .parse()
        .map_err(|_| bad(format!("cannot read N from '{n}'")))?;
    let sizes: Sizes = sizes.parse().map_err(|e| bad(format!("{e}")))?;
    System::new(n, sizes).map_err(|e| bad(e.to_string()))
}

/// A pixel's end state; a jammed one must lie in the box at `phi` in (0, 1).
fn end_state_of(
    path: &Path,
    k: usize,
    system: &System,
    status: Status,
    positions: &[f64],
    phi: f64,
) -> Result<EndState, BasinsError> {
    if status == Status::Jammed
        && (!(phi > 0.0 && phi < 1.0) || positions.iter().any(|x| !(0.0..=1.0).contains(x)))
    {
        return Err(csv_error(
            path,
            k,
            "a jammed state outside the box or at phi outside (0, 1)".into(),
        ));
    }
    Ok(EndState::of_parts(system, status, positions, phi))
}

/// The rows sorted by pixel, each of the `width x height` grid once.
fn every_pixel_once<T>(
    rows: &mut [((u32, u32), T, DiffPixel)],
    width: u32,
    height: u32,
) -> Result<(), String> {
    if rows.len() != (width * height) as usize {
        return Err(format!(
            "{} pixels for a {width} x {height} grid: a map CSV has every pixel once",
            rows.len()
        ));
    }
    rows.sort_by_key(|r| r.0);
    if rows
        .iter()
        .enumerate()
        .any(|(k, r)| r.0 != (k as u32 / width, k as u32 % width))
    {
        return Err("a pixel appears twice".into());
    }
    Ok(())
}

/// The tipping matrix of two maps of one slice: both maps' final states
/// classified into one fresh catalogue (`a`'s pixels first, in pixel
/// order), so that a microstate is the same row and column whichever map
/// met it; pixels undetermined in either map are left out. Returns the
/// catalogue too (the figure's thumbnails and colours).
pub fn tipping(a: &DiffSide, b: &DiffSide) -> Result<(Tipping, Catalogue), BasinsError> {
    diff(a, b)?;
    let mut catalogue = Catalogue::new(&a.system);
    let mut labels = |side: &DiffSide| -> Vec<StartLabel> {
        side.pixels
            .iter()
            .map(|p| StartLabel {
                class: p.end.as_ref().map(|e| match &e.ms {
                    Some((_, positions)) => {
                        let analysis = analyze(&side.system, positions, p.phi);
                        match catalogue.classify(&side.system, positions, &analysis, p.phi) {
                            Outcome::Stable { id, .. } => Class::State(id),
                            Outcome::Unstable => Class::Unstable,
                            Outcome::NotJammed => Class::Failed,
                        }
                    }
                    None if e.status == Status::Jammed => Class::Unstable,
                    None => Class::Failed,
                }),
                determined: p.determined,
            })
            .collect()
    };
    let (la, lb) = (labels(a), labels(b));
    let t = Tipping::between(
        "map",
        (0, a.name.clone()),
        (1, b.name.clone()),
        &la,
        &lb,
        Level::Microstate,
    )?;
    Ok((t, catalogue))
}

/// Compare two maps of the same slice (same grid, same starts, same system).
pub fn diff(a: &DiffSide, b: &DiffSide) -> Result<MapDiff, BasinsError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(BasinsError::invalid(format!(
            "{} is {} x {}, {} is {} x {}: a diff needs one grid",
            a.name, a.width, a.height, b.name, b.width, b.height
        )));
    }
    if a.system != b.system {
        return Err(BasinsError::invalid(format!(
            "{} is N = {} {}, {} is N = {} {}",
            a.name,
            a.system.n(),
            a.system.sizes(),
            b.name,
            b.system.n(),
            b.system.sizes()
        )));
    }
    if let Some(k) = (0..a.starts.len()).find(|&k| {
        let (p, q) = (a.starts[k], b.starts[k]);
        (p[0] - q[0]).abs() > 1e-12 || (p[1] - q[1]).abs() > 1e-12
    }) {
        return Err(BasinsError::invalid(format!(
            "pixel {k} starts at ({}, {}) in {} and at ({}, {}) in {}: not the same slice",
            a.starts[k][0], a.starts[k][1], a.name, b.starts[k][0], b.starts[k][1], b.name
        )));
    }
    Ok(diff_unchecked(a, b))
}

/// [`diff`] of two sides known to share their grid.
pub fn diff_unchecked(a: &DiffSide, b: &DiffSide) -> MapDiff {
    let tol = nudge::same_position_tol(a.precision).max(nudge::same_position_tol(b.precision));
    let classes: Vec<DiffClass> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| match (&p.end, &q.end) {
            (Some(e), Some(f)) if e.same_as(f, tol) => DiffClass::Unchanged,
            (Some(_), Some(_)) => match (p.determined, q.determined) {
                (Some(true), Some(true)) => DiffClass::ChangedDetermined,
                (Some(false), _) | (_, Some(false)) => DiffClass::ChangedUndetermined,
                _ => DiffClass::ChangedUnknown,
            },
            _ => DiffClass::NotCompared,
        })
        .collect();
    let compared = classes
        .iter()
        .filter(|c| **c != DiffClass::NotCompared)
        .count();
    let count = |c: DiffClass| Share::of(classes.iter().filter(|x| **x == c).count(), compared);
    let changed = compared - count(DiffClass::Unchanged).count;
    let both_judged = a
        .pixels
        .iter()
        .all(|p| p.end.is_none() || p.determined.is_some())
        && b.pixels
            .iter()
            .all(|p| p.end.is_none() || p.determined.is_some());
    MapDiff {
        a: a.name.clone(),
        b: b.name.clone(),
        width: a.width,
        height: a.height,
        compared,
        unchanged: count(DiffClass::Unchanged),
        changed: Share::of(changed, compared),
        changed_determined: count(DiffClass::ChangedDetermined),
        changed_undetermined: count(DiffClass::ChangedUndetermined),
        changed_unknown: count(DiffClass::ChangedUnknown),
        where_a_ms_determined: both_judged.then(|| {
            let judged: Vec<&DiffClass> = a
                .pixels
                .iter()
                .zip(&b.pixels)
                .zip(&classes)
                .filter(|((p, q), _)| {
                    p.end.as_ref().is_some_and(|e| e.ms.is_some())
                        && q.end.is_some()
                        && p.determined == Some(true)
                        && q.determined == Some(true)
                })
                .map(|(_, c)| c)
                .collect();
            Share::of(
                judged
                    .iter()
                    .filter(|c| ***c == DiffClass::ChangedDetermined)
                    .count(),
                judged.len(),
            )
        }),
        determined_in_both: both_judged.then(|| {
            a.pixels
                .iter()
                .zip(&b.pixels)
                .filter(|(p, q)| p.determined == Some(true) && q.determined == Some(true))
                .count()
        }),
        classes,
    }
}

impl MapDiff {
    /// Colour of each class in the diff PNG and the explorer's overlay.
    pub fn color(class: DiffClass) -> [u8; 4] {
        match class {
            DiffClass::Unchanged => [215, 215, 215, 255],
            DiffClass::ChangedDetermined => [200, 30, 45, 255],
            DiffClass::ChangedUndetermined => [245, 170, 40, 255],
            DiffClass::ChangedUnknown => [120, 60, 170, 255],
            DiffClass::NotCompared => [0, 0, 0, 0],
        }
    }

    pub fn describe(class: DiffClass) -> &'static str {
        match class {
            DiffClass::Unchanged => "same final configuration",
            DiffClass::ChangedDetermined => "changed, determined in both (protocol)",
            DiffClass::ChangedUndetermined => "changed, undetermined in one (round-off)",
            DiffClass::ChangedUnknown => "changed, determinacy unknown (no nudges)",
            DiffClass::NotCompared => "not computed in one map",
        }
    }

    /// The pixels as RGBA, row-major from the top row.
    pub fn rgba(&self) -> Vec<u8> {
        self.classes.iter().flat_map(|&c| Self::color(c)).collect()
    }

    pub fn save_json(&self, path: &Path) -> Result<(), BasinsError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| BasinsError::Format(format!("{}: {e}", path.display())))?;
        crate::output::write_bytes_atomic(path, text.as_bytes())
    }
}

impl std::fmt::Display for MapDiff {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} pixels compared: {} unchanged, {} changed",
            self.compared, self.unchanged, self.changed
        )?;
        writeln!(
            f,
            "  changed where both are determined (protocol dependence): {}",
            self.changed_determined
        )?;
        writeln!(
            f,
            "  changed where either is undetermined (round-off): {}",
            self.changed_undetermined
        )?;
        if let Some(share) = &self.where_a_ms_determined {
            writeln!(
                f,
                "  changed where {} is mechanically stable and both are determined: {} of {}",
                self.a, share.count, share.of
            )?;
        }
        if self.changed_unknown.count > 0 || self.determined_in_both.is_none() {
            writeln!(
                f,
                "  changed, determinacy unknown (a map without --nudges): {}",
                self.changed_unknown
            )?;
        }
        Ok(())
    }
}
