//! Microstate basin maps (Fig. 2): run a slice, classify every pixel, write
//! CSV and PNG.

use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::classify::{Catalogue, Outcome, analyze};
use crate::model::{RunResult, Status};
use crate::paint::{self, ColorMode, Palette, PixelField};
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

/// Classify finished runs in batch order, growing `catalogue`.
pub fn classify_runs(
    catalogue: &mut Catalogue,
    runs: &[Option<RunResult>],
) -> Vec<(Outcome, Option<usize>)> {
    let system = catalogue.system();
    runs.iter()
        .map(|run| match run {
            Some(r) if r.status == Status::Jammed => {
                let analysis = analyze(&system, &r.positions, r.phi);
                let outcome = catalogue.classify(&system, &r.positions, &analysis, r.phi);
                (outcome, Some(analysis.n_rattlers()))
            }
            _ => (Outcome::NotJammed, None),
        })
        .collect()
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
    /// backend and the expected error from the shipped accuracy table.
    pub fn provenance(&self, precision: crate::gpu::Precision) -> Vec<String> {
        vec![
            format!("protocol: {}", self.scene.protocol.describe()),
            format!("precision: {precision}"),
            format!("backend: {}", self.engine),
            crate::accuracy::error_budget(&self.scene.protocol, precision),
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

    /// The PNG figure of `basins map`: the map painted in the scene's colour
    /// mode (on `gpu` when given, else by the CPU twin: the same bytes),
    /// scaled by `scale` (default: fills ~512 px), partners marked, a title
    /// and the legend. The explorer's export calls this too.
    pub fn figure(
        &self,
        gpu: Option<&crate::gpu::GpuContext>,
        scale: Option<u32>,
        precision: crate::gpu::Precision,
    ) -> Result<image::RgbaImage, BasinsError> {
        let scene = &self.scene;
        let summary = self.summary();
        let (field, palette, legend) = self.paint_input(scene.view.color);
        let rgba = match gpu {
            Some(ctx) => crate::gpu::paint_on_gpu(ctx, &field, &palette)?,
            None => paint::paint_pixels(&field, &palette),
        };
        let scale =
            scale.unwrap_or_else(|| (512 / scene.slice.width.max(scene.slice.height)).max(1));
        let title = vec![
            scene.title.clone(),
            format!(
                "N={} {} free={} {}x{} b_tilde={} {} | {}",
                scene.system.n(),
                scene.system.sizes(),
                scene.slice.free,
                scene.slice.width,
                scene.slice.height,
                scene.protocol.b_tilde,
                scene.protocol.preset_name().unwrap_or("custom"),
                self.engine
            ),
            format!(
                "colour: {} | {} microstates, {} packings, {} unstable, {} failed",
                scene.view.color.name(),
                summary.microstates,
                summary.packings,
                summary.unstable,
                summary.failed
            ),
            crate::accuracy::error_budget(&scene.protocol, precision),
        ];
        Ok(crate::figure::compose(
            &rgba,
            scene.slice.width,
            scene.slice.height,
            scale,
            &partner_marks(scene),
            &title,
            &legend,
        ))
    }

    /// The painter's input for `mode` and the legend that names its colours.
    pub fn paint_input(&self, mode: ColorMode) -> (PixelField, Palette, Vec<LegendEntry>) {
        paint_input(&self.scene, &self.catalogue, &self.pixels, mode)
    }
}

/// Partner starts inside the window, in map pixel coordinates (fractional).
pub fn partner_marks(scene: &Scene) -> Vec<[f64; 2]> {
    let [x0, x1, y0, y1] = scene.slice.window;
    scene
        .slice
        .partners
        .iter()
        .filter(|p| (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1]))
        .map(|p| {
            [
                (p[0] - x0) / (x1 - x0) * scene.slice.width as f64,
                (y1 - p[1]) / (y1 - y0) * scene.slice.height as f64,
            ]
        })
        .collect()
}

/// One line of a legend.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    pub color: [u8; 4],
    pub text: String,
}

/// Colour of microstate `id` of `catalogue` in Fig. 2's scheme.
pub fn microstate_color(catalogue: &Catalogue, id: usize, darken_rattlers: bool) -> [u8; 4] {
    let m = catalogue.microstates[id];
    let packing = &catalogue.packings[m.packing];
    let perms = catalogue.system().label_permutations();
    let n_perm = if perms <= 24.0 {
        perms as usize
    } else {
        packing.permutations.len()
    };
    let mut c = paint::microstate_color(
        m.packing,
        catalogue.packings.len(),
        m.polarization,
        packing.polarizations.len(),
        m.permutation,
        n_perm,
    );
    if darken_rattlers && packing.n_rattlers > 0 {
        for ch in &mut c[..3] {
            *ch = (*ch as f32 * 0.55) as u8;
        }
    }
    c
}

/// Build the painter's input of any set of pixels (maps and the explorer share it).
pub fn paint_input(
    scene: &Scene,
    catalogue: &Catalogue,
    pixels: &[PixelRecord],
    mode: ColorMode,
) -> (PixelField, Palette, Vec<LegendEntry>) {
    let count = |pred: &dyn Fn(&PixelRecord) -> bool| pixels.iter().filter(|p| pred(p)).count();
    let total = pixels.iter().filter(|p| p.run.is_some()).count().max(1) as f64;
    let share = |k: usize| format!("{:.1}%", 100.0 * k as f64 / total);
    let special_label = |p: &PixelRecord| match (&p.run, p.outcome) {
        (None, _) => Some(paint::LABEL_NOT_RUN),
        (Some(_), Outcome::Unstable) => Some(paint::LABEL_UNSTABLE),
        (Some(_), Outcome::NotJammed) => Some(paint::LABEL_FAILED),
        _ => None,
    };
    let mark = scene.view.mark_rattlers;
    let mut categories: Vec<[u8; 4]> = Vec::new();
    let mut legend: Vec<LegendEntry> = Vec::new();
    let mut labels = Vec::with_capacity(pixels.len());
    let mut values = vec![0f32; pixels.len()];
    let mut range = [0f32, 1f32];
    match mode {
        ColorMode::Microstate => {
            for id in 0..catalogue.microstates.len() {
                categories.push(microstate_color(catalogue, id, mark));
                let m = catalogue.microstates[id];
                let k = count(&|p| matches!(p.outcome, Outcome::Stable { id: i, .. } if i == id));
                if k > 0 {
                    let rattlers = catalogue.packings[m.packing].n_rattlers;
                    legend.push(LegendEntry {
                        color: *categories.last().unwrap(),
                        text: format!(
                            "P{} pol {} perm {}{}  {}",
                            m.packing,
                            m.polarization,
                            m.permutation,
                            if rattlers > 0 {
                                format!(" ({rattlers}r)")
                            } else {
                                String::new()
                            },
                            share(k)
                        ),
                    });
                }
            }
            for p in pixels {
                labels.push(special_label(p).unwrap_or_else(|| match p.outcome {
                    Outcome::Stable { id, .. } => paint::LABEL_FIRST_CATEGORY + id as u32,
                    _ => unreachable!(),
                }));
            }
        }
        ColorMode::Packing => {
            let n = catalogue.packings.len();
            for k in 0..n {
                categories.push(paint::packing_color(k));
                let c = count(
                    &|p| matches!(p.outcome, Outcome::Stable { microstate, .. } if microstate.packing == k),
                );
                if c > 0 {
                    legend.push(LegendEntry {
                        color: categories[k],
                        text: format!(
                            "packing {k}  phi_J {:.6}  {}r  {}",
                            catalogue.packings[k].phi_j,
                            catalogue.packings[k].n_rattlers,
                            share(c)
                        ),
                    });
                }
            }
            for p in pixels {
                labels.push(special_label(p).unwrap_or_else(|| match p.outcome {
                    Outcome::Stable { microstate, .. } => {
                        paint::LABEL_FIRST_CATEGORY + microstate.packing as u32
                    }
                    _ => unreachable!(),
                }));
            }
        }
        ColorMode::Rattlers => {
            let max = pixels
                .iter()
                .filter_map(|p| p.n_rattlers)
                .max()
                .unwrap_or(0);
            for k in 0..=max {
                let t = if max == 0 { 0.0 } else { k as f64 / max as f64 };
                categories.push(paint::hsv(0.6 - 0.6 * t, 0.8, 0.95));
                let c = count(&|p| {
                    matches!(p.outcome, Outcome::Stable { .. }) && p.n_rattlers == Some(k)
                });
                legend.push(LegendEntry {
                    color: categories[k],
                    text: format!("{k} rattlers  {}", share(c)),
                });
            }
            for p in pixels {
                labels.push(special_label(p).unwrap_or_else(|| {
                    paint::LABEL_FIRST_CATEGORY + p.n_rattlers.unwrap_or(0) as u32
                }));
            }
        }
        ColorMode::Phi | ColorMode::Steps => {
            let value = |r: &RunResult| -> f32 {
                if mode == ColorMode::Phi {
                    r.phi as f32
                } else {
                    (r.md_steps.max(1) as f64).log10() as f32
                }
            };
            let finite: Vec<f32> = pixels
                .iter()
                .filter(|p| {
                    mode == ColorMode::Steps
                        || matches!(p.outcome, Outcome::Stable { .. } | Outcome::Unstable)
                })
                .filter_map(|p| p.run.as_ref().map(value))
                .collect();
            if let (Some(lo), Some(hi)) = (
                finite.iter().copied().reduce(f32::min),
                finite.iter().copied().reduce(f32::max),
            ) {
                range = [lo, hi];
            }
            for (k, p) in pixels.iter().enumerate() {
                let special = if mode == ColorMode::Steps {
                    p.run.is_none().then_some(paint::LABEL_NOT_RUN)
                } else {
                    special_label(p).filter(|&l| l != paint::LABEL_UNSTABLE)
                };
                match special {
                    Some(l) => labels.push(l),
                    None => {
                        labels.push(paint::LABEL_SCALAR);
                        values[k] = value(p.run.as_ref().unwrap());
                    }
                }
            }
            let ramp = paint::ramp();
            let (name, fmt): (&str, Box<dyn Fn(f32) -> String>) = if mode == ColorMode::Phi {
                ("phi_J", Box::new(|v| format!("{v:.6}")))
            } else {
                (
                    "MD steps",
                    Box::new(|v| format!("{:.2e}", 10f64.powf(v as f64))),
                )
            };
            legend.push(LegendEntry {
                color: ramp[0],
                text: format!("{name} {}", fmt(range[0])),
            });
            legend.push(LegendEntry {
                color: ramp[paint::RAMP_LEN / 2],
                text: format!("{name} {}", fmt(0.5 * (range[0] + range[1]))),
            });
            legend.push(LegendEntry {
                color: ramp[paint::RAMP_LEN - 1],
                text: format!("{name} {}", fmt(range[1])),
            });
        }
    }
    let unstable = count(&|p| p.run.is_some() && p.outcome == Outcome::Unstable);
    let failed = count(&|p| p.run.is_some() && p.outcome == Outcome::NotJammed);
    let not_run = count(&|p| p.run.is_none());
    if mode != ColorMode::Steps {
        if unstable > 0 || mode != ColorMode::Phi {
            legend.push(LegendEntry {
                color: paint::COLOR_UNSTABLE,
                text: format!("unstable (saddle)  {unstable}"),
            });
        }
        legend.push(LegendEntry {
            color: paint::COLOR_FAILED,
            text: format!("failed  {failed}"),
        });
    }
    if not_run > 0 {
        legend.push(LegendEntry {
            color: paint::COLOR_NOT_RUN,
            text: format!("not run  {not_run}"),
        });
    }
    let field = PixelField {
        width: scene.slice.width,
        height: scene.slice.height,
        labels,
        values,
        range,
    };
    (field, paint::palette_with(&categories), legend)
}
