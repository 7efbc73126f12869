//! Microstate basin maps (Fig. 2): run a slice, classify every pixel, write
//! the CSV. The figure is [`crate::render::figure::map_figure`].

use std::io::Write;
use std::path::Path;
use std::time::Duration;
use web_time::Instant;

use crate::engine::{Control, Engine};
use crate::error::BasinsError;
use crate::model::classify::{Catalogue, Outcome, classify_runs};
use crate::model::nudge::{Determinacy, EndState, same_position_tol};
use serde::{Deserialize, Serialize};

use super::determinacy::{Nudging, Share};
use super::records::{self, RecordsWriter, SampleRecord};
use super::refine::{Refine, TileRefiner, first_tile};
use crate::model::{Precision, Protocol, RunResult, Sizes};
use crate::scene::{Scene, Slice};

pub use super::pixel::PixelRecord;

/// A computed basin map with the catalogue its numbers refer to.
#[derive(Clone, Debug)]
pub struct BasinMap {
    pub scene: Scene,
    pub engine: String,
    pub pixels: Vec<PixelRecord>,
    pub catalogue: Catalogue,
    pub elapsed: Duration,
    /// What the runs were computed in (the round-off nudge and the
    /// position tolerance of determinacy follow it).
    pub precision: Precision,
}

/// Run every pixel of `scene`'s slice on `engine` and classify the results.
pub fn compute_map(
    scene: &Scene,
    engine: &dyn Engine,
    catalogue: Catalogue,
    control: &Control,
) -> Result<BasinMap, BasinsError> {
    compute_map_resumable(scene, engine, catalogue, control, &MapRun::default())
}

/// The plan of a map: refused when the grid would not fit in memory, else
/// its memory and estimated work (printed before it starts). `scale`: PNG
/// pixels per map pixel (`None`: the figure's default).
pub fn map_plan(
    scene: &Scene,
    precision: Precision,
    scale: Option<u32>,
) -> Result<super::budget::Plan, BasinsError> {
    let n = scene.system.n() as u64;
    let side = scene.slice.width.max(scene.slice.height).max(1);
    let scale = scale.unwrap_or((512 / side).max(1)) as u64;
    // Per pixel: its start, its run in flight and in the map (positions
    // each), the record, the painter's label and value, the figure's
    // scale x scale RGBA pixels.
    let runs = scene.slice.nudges as u64 + 1;
    let per_run = 3 * 16 * n + std::mem::size_of::<Option<RunResult>>() as u64;
    let per_pixel = std::mem::size_of::<PixelRecord>() as u64 + 8 + 4 * scale * scale;
    // With nudges the plan counts runs (K + 1 per pixel), each with its
    // share of the pixel's memory.
    super::budget::Plan::new(
        if runs > 1 { "runs" } else { "pixels" },
        scene.slice.pixels() * runs as usize,
        scene.system.n(),
        per_run + per_pixel.div_ceil(runs),
        &scene.protocol,
        precision,
        crate::study::budget::Starts::Slice,
    )
}

/// Where a map keeps its records, and how it batches its pixels.
#[derive(Clone, Copy, Default)]
pub struct MapRun<'a> {
    /// Records file to append every finished batch to and to resume from
    /// (`None`: the whole slice in one batch, nothing on disk).
    pub records: Option<&'a Path>,
    /// Pixels per engine batch with records (0: [`DEFAULT_RECORDS_BATCH`]).
    pub batch: usize,
    /// Told how many pixels were already on file.
    pub resumed: Option<&'a dyn Fn(usize)>,
    /// Every pixel, or tile borders only ([`super::refine`]).
    pub refine: Refine,
}

/// Starts per batch of a map (or census) with records: a kill loses at most
/// this many.
pub const DEFAULT_RECORDS_BATCH: usize = 256;

const MAP_RECORDS_FORMAT: &str = "basins-map-records/1";

/// First line of a map records file: everything that decides the runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapRecordsHeader {
    pub format: String,
    pub n: usize,
    pub sizes: Sizes,
    pub protocol: Protocol,
    pub slice: Slice,
}

impl MapRecordsHeader {
    pub fn of(scene: &Scene) -> MapRecordsHeader {
        MapRecordsHeader {
            format: MAP_RECORDS_FORMAT.into(),
            n: scene.system.n(),
            sizes: scene.system.sizes(),
            protocol: scene.protocol,
            slice: scene.slice.clone(),
        }
    }
}

impl records::RecordsLayout for MapRecordsHeader {
    fn check(&self) -> Result<(), String> {
        if self.format != MAP_RECORDS_FORMAT {
            return Err(format!(
                "format '{}', expected '{MAP_RECORDS_FORMAT}'",
                self.format
            ));
        }
        let scene = Scene {
            title: String::new(),
            system: crate::model::System::new(self.n, self.sizes).map_err(|e| e.to_string())?,
            protocol: self.protocol,
            slice: self.slice.clone(),
            view: Default::default(),
        };
        scene.check().map_err(|e| e.to_string())
    }
    fn disks(&self) -> usize {
        self.n
    }
    fn indices(&self) -> std::ops::Range<u64> {
        0..self.slice.pixels() as u64
    }
    fn nudges(&self) -> usize {
        self.slice.nudges as usize
    }
}

/// [`compute_map`] with records: pixels already in `run.records` are not run
/// again, every finished batch is appended, and the map is classified in
/// pixel order at the end, so a map killed and resumed (SIGKILL included)
/// equals an uninterrupted one byte for byte in its CSV. An interrupt returns
/// the map with the unfinished pixels as `run: None`.
pub fn compute_map_resumable(
    scene: &Scene,
    engine: &dyn Engine,
    catalogue: Catalogue,
    control: &Control,
    run: &MapRun,
) -> Result<BasinMap, BasinsError> {
    scene.check()?;
    if catalogue.n != scene.system.n() || catalogue.sizes != scene.system.sizes() {
        return Err(BasinsError::invalid(format!(
            "the catalogue is for N = {} {}, the scene for N = {} {}",
            catalogue.n,
            catalogue.sizes,
            scene.system.n(),
            scene.system.sizes()
        )));
    }
    let started = Instant::now();
    let pixels = scene.slice.pixels();
    let mut done = MapPixels {
        runs: vec![None; pixels],
        nudged: vec![Vec::new(); pixels],
    };
    let writer = match run.records {
        Some(path) => Some(resume_records(scene, run, path, &mut done)?),
        None => None,
    };
    let mut runner = PixelRunner {
        scene,
        engine,
        control,
        nudging: Nudging::floor(scene.slice.nudges as usize, engine.precision()),
        batch_size: match (&writer, run.batch) {
            (None, _) => None,
            (Some(_), 0) => Some(DEFAULT_RECORDS_BATCH),
            (Some(_), b) => Some(b),
        },
        writer,
    };
    let filled = match run.refine {
        Refine::Full => {
            let todo: Vec<usize> = (0..pixels).filter(|&k| done.runs[k].is_none()).collect();
            runner.run(&todo, &mut done)?;
            vec![None; pixels]
        }
        Refine::Boundary => refine_boundary(&mut runner, &mut done)?,
    };
    let mut map = BasinMap::from_runs(
        scene,
        engine.describe(),
        &done.runs,
        &done.nudged,
        catalogue,
        started.elapsed(),
        engine.precision(),
    );
    map.fill(&filled);
    Ok(map)
}

/// The pixels' runs so far, and their nudged copies.
struct MapPixels {
    runs: Vec<Option<RunResult>>,
    nudged: Vec<Vec<RunResult>>,
}

/// The records file at `path` opened (or begun), its pixels taken as done.
fn resume_records(
    scene: &Scene,
    run: &MapRun,
    path: &Path,
    done: &mut MapPixels,
) -> Result<RecordsWriter, BasinsError> {
    let pixels = done.runs.len();
    let (w, existing) = records::open(
        path,
        &MapRecordsHeader::of(scene),
        "map records",
        "map (system, protocol or slice)",
    )?;
    for r in &existing {
        match done.runs.get_mut(r.index as usize) {
            Some(slot) => {
                *slot = Some(r.run());
                done.nudged[r.index as usize] = r.nudged_runs();
            }
            None => {
                return Err(BasinsError::invalid(format!(
                    "{}: pixel {} is outside the {pixels}-pixel map",
                    path.display(),
                    r.index
                )));
            }
        }
    }
    if let Some(told) = run.resumed {
        told(existing.len());
    }
    Ok(w)
}

/// Runs pixels in batches, appending each batch to the records if any.
struct PixelRunner<'a> {
    scene: &'a Scene,
    engine: &'a dyn Engine,
    control: &'a Control<'a>,
    nudging: Nudging,
    /// Pixels per batch (`None`: all of a call's in one).
    batch_size: Option<usize>,
    writer: Option<RecordsWriter>,
}

impl PixelRunner<'_> {
    fn run(&mut self, todo: &[usize], done: &mut MapPixels) -> Result<(), BasinsError> {
        let scene = self.scene;
        let w = scene.slice.width;
        let batch_size = self.batch_size.unwrap_or(todo.len().max(1));
        for chunk in todo.chunks(batch_size) {
            if self.control.cancelled() {
                break;
            }
            let starts: Vec<f64> = chunk
                .iter()
                .flat_map(|&k| {
                    let (col, row) = (k as u32 % w, k as u32 / w);
                    scene
                        .slice
                        .initial_condition(scene.slice.pixel_start(col, row))
                })
                .collect();
            let finished = self.nudging.run(
                &scene.system,
                &scene.protocol,
                &starts,
                self.engine,
                self.control,
            )?;
            if let Some(wr) = self.writer.as_mut() {
                let records: Vec<SampleRecord> = chunk
                    .iter()
                    .zip(&finished)
                    .filter_map(|(&k, r)| {
                        r.clone()
                            .map(|(own, n)| SampleRecord::with_nudged(k as u64, own, n))
                    })
                    .collect();
                wr.append(&records)?;
            }
            for (&k, r) in chunk.iter().zip(finished) {
                if let Some((own, n)) = r {
                    done.runs[k] = Some(own);
                    done.nudged[k] = n;
                }
            }
        }
        Ok(())
    }
}

/// Boundary refinement: tiles whose corners end alike are filled, the
/// rest split and run, until no tile is left; the fill of every pixel.
fn refine_boundary(
    runner: &mut PixelRunner<'_>,
    done: &mut MapPixels,
) -> Result<Vec<Option<usize>>, BasinsError> {
    let scene = runner.scene;
    let (w, h) = (scene.slice.width, scene.slice.height);
    let mut tiles = TileRefiner::new(w, h, first_tile(w, h));
    let mut ends: Vec<Option<EndState>> = vec![None; done.runs.len()];
    let tol = same_position_tol(runner.engine.precision());
    while !tiles.is_done() && !runner.control.cancelled() {
        let wanted = tiles.wanted();
        let todo: Vec<usize> = wanted
            .iter()
            .copied()
            .filter(|&k| done.runs[k].is_none())
            .collect();
        runner.run(&todo, done)?;
        for &k in &wanted {
            if let Some(r) = &done.runs[k] {
                tiles.computed(k);
                ends[k].get_or_insert_with(|| EndState::of(&scene.system, r));
            }
        }
        tiles.settle(|a, b| match (&ends[a], &ends[b]) {
            (Some(x), Some(y)) => x.same_as(y, tol),
            _ => false,
        });
    }
    Ok(tiles.filled())
}

impl BasinMap {
    /// Fill the pixels not run from the computed pixel `filled[k]` names
    /// (boundary refinement): its run and outcome, marked `filled`, with no
    /// word on determinacy.
    pub fn fill(&mut self, filled: &[Option<usize>]) {
        for (k, from) in filled.iter().enumerate() {
            if let Some(&from) = from.as_ref()
                && self.pixels[k].run.is_none()
            {
                let source = self.pixels[from].clone();
                let p = &mut self.pixels[k];
                p.run = source.run;
                p.outcome = source.outcome;
                p.n_rattlers = source.n_rattlers;
                p.determinacy = None;
                p.filled = true;
            }
        }
    }

    /// The map of `runs` (one per pixel, row-major from the top row; `None`
    /// for a pixel not run), classified into `catalogue` in pixel order, so
    /// that its numbers never depend on how the runs were batched. `nudged`:
    /// each pixel's nudged runs (empty for none, or a slice shorter than
    /// `runs` when the map has no nudges); a pixel whose list holds the
    /// slice's `nudges` runs gets its determinacy.
    pub fn from_runs(
        scene: &Scene,
        engine: String,
        runs: &[Option<RunResult>],
        nudged: &[Vec<RunResult>],
        mut catalogue: Catalogue,
        elapsed: Duration,
        precision: Precision,
    ) -> BasinMap {
        let classified = classify_runs(&mut catalogue, runs);
        let w = scene.slice.width;
        let nudges = scene.slice.nudges as usize;
        let pixels = runs
            .iter()
            .zip(classified)
            .enumerate()
            .map(|(k, (run, (outcome, n_rattlers)))| {
                let (col, row) = (k as u32 % w, k as u32 / w);
                let determinacy = match (run, nudged.get(k)) {
                    (Some(own), Some(n)) if nudges > 0 && n.len() == nudges => Some(
                        super::determinacy::of_runs(&scene.system, own, n, precision),
                    ),
                    _ => None,
                };
                PixelRecord {
                    col,
                    row,
                    start: scene.slice.pixel_start(col, row),
                    run: run.clone(),
                    outcome,
                    n_rattlers,
                    determinacy,
                    filled: false,
                }
            })
            .collect();
        BasinMap {
            scene: scene.clone(),
            engine,
            pixels,
            catalogue,
            elapsed,
            precision,
        }
    }
}

/// Counts of a map's pixels by what they became.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MapSummary {
    pub pixels: usize,
    pub finished: usize,
    pub stable: usize,
    pub unstable: usize,
    pub failed: usize,
    /// Distinct microstates on the map.
    pub microstates: usize,
    /// Distinct packings on the map.
    pub packings: usize,
    pub mean_md_steps: f64,
    pub mean_compression_steps: f64,
    /// Pixels whose nudged runs disagree, of those judged (`None`: no nudges).
    pub undetermined: Option<Share>,
    /// Pixels run (the rest of `finished` filled by boundary refinement).
    pub computed: usize,
    /// A line per effect of the protocol that runs only where a state
    /// calls for it, over the pixels run (their own runs, not the nudged).
    pub effects: Vec<crate::model::effects::EffectLine>,
}

impl BasinMap {
    pub fn summary(&self) -> MapSummary {
        let mut s = MapSummary {
            pixels: self.pixels.len(),
            ..Default::default()
        };
        let mut microstates = std::collections::BTreeSet::new();
        let mut packings = std::collections::BTreeSet::new();
        let (mut md, mut comp) = (0f64, 0f64);
        for p in &self.pixels {
            let Some(run) = &p.run else { continue };
            s.finished += 1;
            if !p.filled {
                // A filled pixel's run is its source's: its cost is not spent.
                s.computed += 1;
                md += run.md_steps as f64;
                comp += run.compression_steps as f64;
            }
            match p.outcome {
                Outcome::Stable { microstate, id } => {
                    s.stable += 1;
                    microstates.insert(id);
                    packings.insert(microstate.packing);
                }
                Outcome::Unstable => s.unstable += 1,
                Outcome::NotJammed => s.failed += 1,
            }
        }
        s.microstates = microstates.len();
        s.packings = packings.len();
        s.effects = crate::model::effects::EffectLine::report(
            self.pixels
                .iter()
                .filter(|p| !p.filled)
                .filter_map(|p| p.run.as_ref())
                .map(|r| (&r.effects, r.md_steps)),
        );
        let judged: Vec<&Determinacy> = self
            .pixels
            .iter()
            .filter_map(|p| p.determinacy.as_ref())
            .collect();
        if self.scene.slice.nudges > 0 {
            s.undetermined = Some(Share::of(
                judged.iter().filter(|d| !d.determined()).count(),
                judged.len(),
            ));
        }
        if s.computed > 0 {
            s.mean_md_steps = md / s.computed as f64;
            s.mean_compression_steps = comp / s.computed as f64;
        }
        s
    }

    /// CSV with the columns of the issue: geometry, run record, classification,
    /// then the final position of every label.
    pub fn write_csv(&self, path: &Path) -> Result<(), BasinsError> {
        crate::output::write_atomic(path, |mut out| self.write_csv_to(&mut out))
    }

    /// The lines that state how this map was made: protocol, precision,
    /// backend and the expected error (the `# ` header of `basins map --data`).
    pub fn provenance(&self, precision: Precision) -> Vec<String> {
        vec![
            format!(
                "system: N = {} {}",
                self.scene.system.n(),
                self.scene.system.sizes()
            ),
            format!("protocol: {}", self.scene.protocol.describe()),
            format!("precision: {precision}"),
            format!("backend: {}", self.engine),
            crate::study::budget::error_budget(&self.scene.protocol, precision),
        ]
    }

    /// [`Self::write_csv`] after `# ` comment lines (protocol, precision,
    /// backend, error budget: what `basins map --data` writes).
    pub fn write_csv_with_header(&self, path: &Path, header: &[String]) -> Result<(), BasinsError> {
        crate::output::write_atomic(path, |mut out| {
            self.write_csv_with_header_to(&mut out, header)
        })
    }

    /// The text [`Self::write_csv_with_header`] writes (the browser's
    /// `basins.csv()` and its download).
    pub fn csv_text_with_header(&self, header: &[String]) -> String {
        let mut out = Vec::new();
        self.write_csv_with_header_to(&mut out, header)
            .expect("writing to memory");
        String::from_utf8(out).expect("the CSV is ASCII")
    }

    fn write_csv_with_header_to(
        &self,
        out: &mut impl Write,
        header: &[String],
    ) -> std::io::Result<()> {
        header
            .iter()
            .try_for_each(|line| writeln!(out, "# {line}"))
            .and_then(|()| self.write_csv_to(out))
    }

    /// The rows of [`super::columns::MAP_COLUMNS`], then every label's final
    /// position.
    pub fn write_csv_to(&self, out: &mut impl Write) -> std::io::Result<()> {
        let n = self.scene.system.n();
        writeln!(out, "{}", super::columns::csv_header(n))?;
        for p in &self.pixels {
            for (k, column) in super::columns::MAP_COLUMNS.iter().enumerate() {
                if k > 0 {
                    out.write_all(b",")?;
                }
                column.write(out, (column.value)(p))?;
            }
            match &p.run {
                Some(r) => {
                    for c in &r.positions {
                        write!(out, ",{c:?}")?;
                    }
                }
                None => {
                    for _ in 0..2 * n {
                        write!(out, ",")?;
                    }
                }
            }
            writeln!(out)?;
        }
        Ok(())
    }
}
