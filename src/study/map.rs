//! Microstate basin maps (Fig. 2): run a slice, classify every pixel, write
//! the CSV. The figure is [`crate::render::figure::map_figure`].

use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::classify::{Catalogue, Outcome, classify_runs};
use crate::model::{Precision, RunResult};
use crate::scene::Scene;

/// One pixel of a map.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelRecord {
    pub col: u32,
    pub row: u32,
    /// Start of the free disk.
    pub start: [f64; 2],
    /// `None` if the run was interrupted before this pixel finished.
    pub run: Option<RunResult>,
    pub outcome: Outcome,
    /// Rattlers of the final state (jammed runs only).
    pub n_rattlers: Option<usize>,
}

/// A computed basin map with the catalogue its numbers refer to.
#[derive(Clone, Debug)]
pub struct BasinMap {
    pub scene: Scene,
    pub engine: String,
    pub pixels: Vec<PixelRecord>,
    pub catalogue: Catalogue,
    pub elapsed: Duration,
}

/// Run every pixel of `scene`'s slice on `engine` and classify the results.
pub fn compute_map(
    scene: &Scene,
    engine: &dyn Engine,
    mut catalogue: Catalogue,
    control: &Control,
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
    let initial = scene.slice.initial_conditions();
    let batch = Batch {
        system: &scene.system,
        protocol: &scene.protocol,
        initial: &initial,
    };
    let runs = engine.run(&batch, control)?;
    let classified = classify_runs(&mut catalogue, &runs);
    let w = scene.slice.width;
    let pixels = runs
        .into_iter()
        .zip(classified)
        .enumerate()
        .map(|(k, (run, (outcome, n_rattlers)))| {
            let (col, row) = (k as u32 % w, k as u32 / w);
            PixelRecord {
                col,
                row,
                start: scene.slice.pixel_start(col, row),
                run,
                outcome,
                n_rattlers,
            }
        })
        .collect();
    Ok(BasinMap {
        scene: scene.clone(),
        engine: engine.describe(),
        pixels,
        catalogue,
        elapsed: started.elapsed(),
    })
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
            md += run.md_steps as f64;
            comp += run.compression_steps as f64;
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
        if s.finished > 0 {
            s.mean_md_steps = md / s.finished as f64;
            s.mean_compression_steps = comp / s.finished as f64;
        }
        s
    }

    /// CSV with the columns of the issue: geometry, run record, classification,
    /// then the final position of every label.
    pub fn write_csv(&self, path: &Path) -> Result<(), BasinsError> {
        let file = std::fs::File::create(path).map_err(|e| BasinsError::io(path, e))?;
        let mut out = std::io::BufWriter::new(file);
        self.write_csv_to(&mut out)
            .map_err(|e| BasinsError::io(path, e))
    }

    /// The lines that state how this map was made: protocol, precision,
    /// backend and the expected error (the `# ` header of `basins map --data`).
    pub fn provenance(&self, precision: Precision) -> Vec<String> {
        vec![
            format!("protocol: {}", self.scene.protocol.describe()),
            format!("precision: {precision}"),
            format!("backend: {}", self.engine),
            crate::study::budget::error_budget(&self.scene.protocol, precision),
        ]
    }

    /// [`Self::write_csv`] after `# ` comment lines (protocol, precision,
    /// backend, error budget: what `basins map --data` writes).
    pub fn write_csv_with_header(&self, path: &Path, header: &[String]) -> Result<(), BasinsError> {
        let file = std::fs::File::create(path).map_err(|e| BasinsError::io(path, e))?;
        let mut out = std::io::BufWriter::new(file);
        header
            .iter()
            .try_for_each(|line| writeln!(out, "# {line}"))
            .and_then(|()| self.write_csv_to(&mut out))
            .and_then(|()| out.flush())
            .map_err(|e| BasinsError::io(path, e))
    }

    pub fn write_csv_to(&self, out: &mut impl Write) -> std::io::Result<()> {
        let n = self.scene.system.n();
        write!(
            out,
            "col,row,x0,y0,status,phi_j,v_per_n,comp_steps,md_steps,packing,polarization,permutation,microstate,n_rattlers"
        )?;
        for i in 0..n {
            write!(out, ",fx{i},fy{i}")?;
        }
        writeln!(out)?;
        for p in &self.pixels {
            write!(out, "{},{},{:?},{:?}", p.col, p.row, p.start[0], p.start[1])?;
            match &p.run {
                None => write!(out, ",not-run,,,,")?,
                Some(r) => write!(
                    out,
                    ",{},{:?},{:e},{},{}",
                    r.status, r.phi, r.v_per_n, r.compression_steps, r.md_steps
                )?,
            }
            match p.outcome.microstate() {
                Some((m, id)) => write!(
                    out,
                    ",{},{},{},{}",
                    m.packing, m.polarization, m.permutation, id
                )?,
                None => write!(out, ",-1,-1,-1,-1")?,
            }
            match p.n_rattlers {
                Some(k) => write!(out, ",{k}")?,
                None => write!(out, ",")?,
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
