//! What accuracy costs in time: one set of starts (a map's pixels or a
//! census's samples) run at the reference protocol and at a grid of cheaper
//! settings, each compared with the reference start by start.
//!
//! A start *differs* when its final state is not the reference's: one is an
//! MS packing and the other is not, or both are MS with different backbones
//! or a backbone disk further than the position tolerance from the
//! reference's (final configurations, never catalogue numbers). `P_n` is the
//! fraction of the starts in each distinct packing (matched by spectrum in one
//! shared catalogue); its error is the largest difference over the packings.
//! The reference is checked against itself with `dt_tilde` and `dphi`
//! halved, on a subsample: its own error must be below every error it is used
//! to measure.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use web_time::Instant;

use serde::{Deserialize, Serialize};

use crate::backend::{BackendChoice, EngineRequest};
use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::classify::{Analysis, Catalogue, Outcome, analyze};
use crate::model::nudge::{self, EndState, NudgeScope};
use crate::model::{F32Protocol, Precision, Protocol, RunResult, Sizes, Status, System};
use crate::scene::Scene;
use crate::study::determinacy::{self, Share};

/// One setting of the grid: a protocol at a precision.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    pub name: String,
    pub precision: Precision,
    pub protocol: Protocol,
}

impl Setting {
    pub fn new(name: impl Into<String>, precision: Precision, protocol: Protocol) -> Setting {
        Setting {
            name: name.into(),
            precision,
            protocol,
        }
    }
}

/// The default grid around `base` (its `b_tilde` is kept): every preset, one
/// knob at a time loosened from the reference, and the saddle-escape variants.
pub fn default_grid(base: &Protocol, with_f32: bool) -> Vec<Setting> {
    use crate::model::Preset;
    let b_tilde = base.b_tilde;
    let reference = Protocol {
        b_tilde,
        ..Protocol::reference()
    };
    let preset = |p: Preset| Protocol {
        b_tilde,
        ..p.protocol()
    };
    let mut grid = vec![];
    for p in [
        Preset::Standard,
        Preset::DescentFire,
        Preset::Descent,
        Preset::Fast,
        Preset::Escape,
        Preset::Quick,
        Preset::Survey,
        Preset::Preview,
    ] {
        grid.push(Setting::new(p.name(), Precision::F64, preset(p)));
    }
    for dphi in [1e-3, 1e-2] {
        grid.push(Setting::new(
            format!("dphi={dphi:e}"),
            Precision::F64,
            Protocol { dphi, ..reference },
        ));
    }
    for k_tol in [1e-22, 1e-20, 1e-18] {
        grid.push(Setting::new(
            format!("K_tol={k_tol:e}"),
            Precision::F64,
            Protocol { k_tol, ..reference },
        ));
    }
    grid.push(Setting::new(
        "V_tol=1e-12",
        Precision::F64,
        Protocol {
            v_tol: 1e-12,
            ..reference
        },
    ));
    grid.push(Setting::new(
        "dt_tilde=0.2",
        Precision::F64,
        Protocol {
            dt_tilde: 0.2,
            ..reference
        },
    ));
    // The escape preset without its saddle resolution: what each half buys.
    grid.push(Setting::new(
        "fast+confirm",
        Precision::F64,
        Protocol {
            confirm_k_tol: 1e-25,
            ..preset(Preset::Fast)
        },
    ));
    // dt_tilde = 0.2 loosened alone costs nothing measurable on the Fig. 2
    // slice (docs/accuracy.md), so it is also tried on top of `fast` (on top
    // of `escape` it is the preset `quick`).
    grid.push(Setting::new(
        "fast+dt_tilde=0.2",
        Precision::F64,
        Protocol {
            dt_tilde: 0.2,
            ..preset(Preset::Fast)
        },
    ));
    grid.push(Setting::new(
        "fast+kick",
        Precision::F64,
        Protocol {
            escape: 1e-9,
            ..preset(Preset::Fast)
        },
    ));
    if with_f32 {
        grid.push(Setting::new(
            "f32 fast",
            Precision::F32,
            preset(Preset::Fast),
        ));
        grid.push(Setting::new("f32 reference", Precision::F32, reference));
        grid.push(Setting::new(
            "f32 quick",
            Precision::F32,
            preset(Preset::Quick),
        ));
    }
    grid
}

/// The outcome of one start, reduced to what is compared.
#[derive(Clone, Debug)]
struct Final {
    status: Status,
    phi: f64,
    md_steps: u64,
    /// The final configuration, for comparing without labels.
    end: EndState,
    /// Unstable: jammed but not MS.
    unstable: bool,
    packing: Option<usize>,
}

fn reduce(system: &System, catalogue: &mut Catalogue, run: &RunResult) -> Final {
    let mut out = Final {
        status: run.status,
        phi: run.phi,
        md_steps: run.md_steps,
        end: EndState {
            status: run.status,
            ms: None,
        },
        unstable: false,
        packing: None,
    };
    if run.status == Status::Jammed {
        let analysis: Analysis = analyze(system, &run.positions, run.phi);
        match catalogue.classify(system, &run.positions, &analysis, run.phi) {
            Outcome::Stable { microstate, .. } => {
                out.packing = Some(microstate.packing);
                out.end.ms = Some((analysis.backbone.clone(), run.positions.clone()));
            }
            _ => out.unstable = true,
        }
    }
    out
}

/// Whether `c` ends where the reference `r` ends (see the module docs).
fn same_final(r: &Final, c: &Final, tol: f64) -> bool {
    r.end.same_as(&c.end, tol)
}

/// One row of the accuracy table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub name: String,
    pub precision: Precision,
    /// `Protocol::describe` of the setting (the f32 protocol for f32).
    pub protocol: String,
    pub dt_tilde: f64,
    pub dphi: f64,
    pub k_tol: f64,
    pub v_tol: f64,
    pub max_relax_steps: u64,
    pub escape: f64,
    pub confirm_k_tol: f64,
    #[serde(default)]
    pub saddle_retries: u32,
    /// The whole protocol of the row (`None` in tables made before it was
    /// kept, whose rows name only the knobs above).
    #[serde(default)]
    pub settings: Option<Protocol>,
    /// Starts compared (all of them, or the subsample of the halving check).
    pub starts: usize,
    /// Wall time of the whole batch on the report's engine.
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_s: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub md_steps_mean: f64,
    /// Reference wall time over this wall time (same starts, same engine).
    #[serde(deserialize_with = "nan_if_null")]
    pub speedup: f64,
    /// Fraction of the starts whose final state differs from the reference's.
    #[serde(deserialize_with = "nan_if_null")]
    pub differ: f64,
    /// The same among the starts the reference's nudged runs call
    /// determined: the error beyond round-off (NaN without nudges).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub differ_determined: f64,
    /// Fraction ending jammed but not MS (saddles): an accuracy figure of its own.
    #[serde(deserialize_with = "nan_if_null")]
    pub unstable: f64,
    /// Fraction that did not jam (relax-failed, stalled, overflow, non-finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub failed: f64,
    /// Largest and mean `|phi_J - phi_J_ref|` over the starts both bring to
    /// the same MS state (NaN when there is none).
    #[serde(deserialize_with = "nan_if_null")]
    pub phi_j_err_max: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub phi_j_err_mean: f64,
    /// Largest `|P_n - P_n_ref|` over the distinct packings.
    #[serde(deserialize_with = "nan_if_null")]
    pub p_n_err: f64,
    /// Distinct MS packings reached.
    pub packings: usize,
    /// Of the starts on which the reference ends MS, the fraction on which
    /// this setting does not end in the same state: the error where the
    /// reference has an answer (NaN in tables made before it was kept).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub differ_where_ref_ms: f64,
    /// Packings the reference reaches and this setting does not, and the
    /// other way round (catalogue numbers).
    #[serde(default)]
    pub packings_only_ref: Vec<usize>,
    #[serde(default)]
    pub packings_only_here: Vec<usize>,
    /// Packings whose probability among this setting's MS ends lies outside
    /// the 95% Wilson interval of the reference's among its MS ends
    /// (probabilities over the MS ends, so that the reference's saddles
    /// do not count against a setting that resolves them).
    #[serde(default)]
    pub outside_ref_interval: Vec<usize>,
    /// Indices (into all the starts, row-major for a slice) of the starts
    /// whose final state differs from the reference's.
    #[serde(default)]
    pub differing: Vec<usize>,
    /// The starts that did not jam, with their status.
    #[serde(default)]
    pub not_jammed: Vec<(usize, Status)>,
}

fn nan() -> f64 {
    f64::NAN
}

/// serde_json writes a NaN (an error not defined for a row, such as the
/// speed-up of an f32 row on another engine) as `null`; read it back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// What the starts were.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartsInfo {
    /// "slice WxH" or "census of M starts, seed S".
    pub kind: String,
    pub n: usize,
    pub sizes: String,
    pub count: usize,
}

/// The accuracy table of one set of starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccuracyReport {
    pub title: String,
    pub starts: StartsInfo,
    /// The engine every f64 row ran on; f32 rows name theirs in `protocol`.
    pub engine: String,
    pub f32_engine: Option<String>,
    /// The reference itself (differ 0 by definition), then the halving check
    /// (`dt_tilde` and `dphi` halved, on every `halving_stride`-th start).
    pub reference: Row,
    pub halving: Option<Row>,
    pub halving_stride: usize,
    pub rows: Vec<Row>,
    /// Command-line notes: settings skipped and why.
    pub notes: Vec<String>,
    /// Nudged copies of every start the reference ran (0: none).
    #[serde(default)]
    pub nudges: usize,
    /// The reference's undetermined starts: the floor under every `differ`.
    #[serde(default)]
    pub floor: Option<Share>,
    /// The damping every row ran at (NaN in tables from before it was
    /// recorded): a budget holds at this `b_tilde` only.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub b_tilde: f64,
}

/// A batch run on `engine`, timed.
fn run_timed(
    engine: &dyn Engine,
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(Vec<RunResult>, f64), BasinsError> {
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress,
        cancel: &cancel,
    };
    let batch = Batch {
        system,
        protocol,
        initial,
    };
    let start = Instant::now();
    let runs = engine.run(&batch, &control)?;
    let wall = start.elapsed().as_secs_f64();
    let runs = runs
        .into_iter()
        .map(|r| r.ok_or(BasinsError::Interrupted))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((runs, wall))
}

fn p_n(finals: &[&Final], packings: usize) -> Vec<f64> {
    let mut counts = vec![0usize; packings];
    for f in finals {
        if let Some(p) = f.packing {
            counts[p] += 1;
        }
    }
    counts
        .into_iter()
        .map(|c| c as f64 / finals.len().max(1) as f64)
        .collect()
}

/// Compare `cand` with `reference` start by start (same order, same length).
fn compare(
    setting: &Setting,
    index: &[usize],
    reference: &[&Final],
    cand: &[Final],
    catalogue_packings: usize,
    ref_wall: f64,
    wall: f64,
) -> Row {
    let tol = nudge::same_position_tol(setting.precision);
    let n = cand.len().max(1) as f64;
    let mut differing = vec![];
    let mut errs = vec![];
    for ((r, c), &k) in reference.iter().zip(cand).zip(index) {
        if same_final(r, c, tol) {
            if r.end.ms.is_some() {
                errs.push((r.phi - c.phi).abs());
            }
        } else {
            differing.push(k);
        }
    }
    let not_jammed = cand
        .iter()
        .zip(index)
        .filter(|(c, _)| c.status != Status::Jammed)
        .map(|(c, &k)| (k, c.status))
        .collect();
    let relabelled = relabelled_as_reference(reference, cand, tol);
    let cand_refs: Vec<&Final> = relabelled.iter().collect();
    let pr = p_n(reference, catalogue_packings);
    let pc = p_n(&cand_refs, catalogue_packings);
    let p_n_err = pr
        .iter()
        .zip(&pc)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let packings = pc.iter().filter(|&&p| p > 0.0).count();
    let (cr, cc) = (
        counts_by_packing(reference, catalogue_packings),
        counts_by_packing(&cand_refs, catalogue_packings),
    );
    let outside_ref_interval = outside_the_reference_interval(&cr, &cc);
    let differ_where_ref_ms = differ_where_the_reference_is_ms(&differing, index, reference);
    let p = &setting.protocol;
    Row {
        name: setting.name.clone(),
        precision: setting.precision,
        protocol: match setting.precision {
            Precision::F64 => p.describe(),
            Precision::F32 => F32Protocol::from_protocol(p).describe(),
        },
        dt_tilde: p.dt_tilde,
        dphi: p.dphi,
        k_tol: p.k_tol,
        v_tol: p.v_tol,
        max_relax_steps: p.max_relax_steps,
        escape: p.escape,
        confirm_k_tol: p.confirm_k_tol,
        saddle_retries: p.saddle_retries,
        settings: Some(*p),
        starts: cand.len(),
        wall_s: wall,
        md_steps_mean: cand.iter().map(|c| c.md_steps as f64).sum::<f64>() / n,
        speedup: ref_wall / wall,
        differ: differing.len() as f64 / n,
        differ_determined: f64::NAN,
        unstable: cand.iter().filter(|c| c.unstable).count() as f64 / n,
        failed: cand.iter().filter(|c| c.status != Status::Jammed).count() as f64 / n,
        phi_j_err_max: errs.iter().copied().fold(f64::NAN, f64::max),
        phi_j_err_mean: if errs.is_empty() {
            f64::NAN
        } else {
            errs.iter().sum::<f64>() / errs.len() as f64
        },
        p_n_err,
        packings,
        differ_where_ref_ms,
        packings_only_ref: (0..catalogue_packings)
            .filter(|&k| cr[k] > 0 && cc[k] == 0)
            .collect(),
        packings_only_here: (0..catalogue_packings)
            .filter(|&k| cr[k] == 0 && cc[k] > 0)
            .collect(),
        outside_ref_interval,
        differing,
        not_jammed,
    }
}

/// A start that ends where the reference does is in the reference's
/// packing (f32 spectra differ from f64 ones by ~1e-6, above the
/// catalogue's tolerance, so its own classification could split it).
fn relabelled_as_reference(reference: &[&Final], cand: &[Final], tol: f64) -> Vec<Final> {
    reference
        .iter()
        .zip(cand)
        .map(|(r, c)| {
            let mut c = c.clone();
            if same_final(r, &c, tol) {
                c.packing = r.packing;
            }
            c
        })
        .collect()
}

/// How many of `finals` end in each catalogued packing.
fn counts_by_packing(finals: &[&Final], catalogue_packings: usize) -> Vec<usize> {
    let mut counts = vec![0usize; catalogue_packings];
    for p in finals.iter().filter_map(|f| f.packing) {
        counts[p] += 1;
    }
    counts
}

/// Packings whose share here is outside the reference's 95% interval.
fn outside_the_reference_interval(cr: &[usize], cc: &[usize]) -> Vec<usize> {
    let (ms_r, ms_c) = (cr.iter().sum::<usize>(), cc.iter().sum::<usize>());
    (0..cr.len())
        .filter(|&k| {
            let [lo, hi] = crate::study::analysis::wilson_interval(cr[k], ms_r.max(1));
            let here = cc[k] as f64 / ms_c.max(1) as f64;
            (cr[k] > 0 || cc[k] > 0) && !(lo..=hi).contains(&here)
        })
        .collect()
}

/// The share of differing starts among those whose reference is MS.
fn differ_where_the_reference_is_ms(
    differing: &[usize],
    index: &[usize],
    reference: &[&Final],
) -> f64 {
    let where_ref_ms = reference.iter().filter(|r| r.end.ms.is_some()).count();
    differing
        .iter()
        .filter(|&&k| {
            index
                .iter()
                .position(|&i| i == k)
                .is_some_and(|at| reference[at].end.ms.is_some())
        })
        .count() as f64
        / where_ref_ms.max(1) as f64
}

/// Where the starts of an accuracy table come from.
#[derive(Clone, Debug)]
pub enum StartsSource {
    /// Every pixel of a scene's slice.
    Slice(Box<Scene>),
    /// Uniform random starts of a census.
    Census {
        n: usize,
        sizes: Sizes,
        samples: u64,
        seed: u64,
    },
}

/// The starts of a table: its title, system, starts (flattened, `2N`
/// each) and their description.
pub struct Starts {
    pub title: String,
    pub system: System,
    pub initial: Vec<f64>,
    pub info: StartsInfo,
}

impl StartsSource {
    /// Build the starts. `run_b_tilde` is the damping the table runs at,
    /// named in a slice's title when it differs from the scene's own.
    pub fn build(&self, run_b_tilde: f64) -> Result<Starts, BasinsError> {
        match self {
            StartsSource::Census {
                n,
                sizes,
                samples,
                seed,
            } => Ok(Starts {
                title: format!("census N = {n} {sizes}"),
                system: System::new(*n, *sizes)?,
                initial: crate::model::sampling::random_starts(*n, *seed, 0..*samples),
                info: StartsInfo {
                    kind: format!("census of {samples} starts, seed {seed}"),
                    n: *n,
                    sizes: sizes.to_string(),
                    count: *samples as usize,
                },
            }),
            StartsSource::Slice(scene) => {
                scene.check()?;
                let title = crate::scene::title_at_damping(
                    &scene.title,
                    scene.protocol.b_tilde,
                    run_b_tilde,
                );
                Ok(Starts {
                    title,
                    system: scene.system.clone(),
                    initial: scene.slice.initial_conditions(),
                    info: StartsInfo {
                        kind: format!("slice {}x{}", scene.slice.width, scene.slice.height),
                        n: scene.system.n(),
                        sizes: scene.system.sizes().to_string(),
                        count: scene.slice.pixels(),
                    },
                })
            }
        }
    }
}

/// [`default_grid`] restricted to the settings named in `only` (all when
/// empty); an unknown name is refused with the grid's names.
pub fn select_grid(
    reference: &Protocol,
    with_f32: bool,
    only: &[String],
) -> Result<Vec<Setting>, BasinsError> {
    let mut grid = default_grid(reference, with_f32);
    if only.is_empty() {
        return Ok(grid);
    }
    let names: Vec<String> = grid.iter().map(|s| s.name.clone()).collect();
    if let Some(bad) = only.iter().find(|o| !names.contains(o)) {
        return Err(BasinsError::invalid(format!(
            "no accuracy setting named '{bad}' (the grid has: {})",
            names.join(", ")
        )));
    }
    grid.retain(|s| only.contains(&s.name));
    Ok(grid)
}

/// How to run an accuracy table.
pub struct AccuracyJob<'a> {
    pub title: String,
    pub starts: StartsInfo,
    pub system: &'a System,
    /// The starts, `2N` coordinates each, flattened.
    pub initial: &'a [f64],
    /// The reference (docs/model.md's defaults at the scene's `b_tilde`).
    pub reference: Protocol,
    pub grid: Vec<Setting>,
    /// Run the halving check on every `halving_stride`-th start (0: skip it).
    pub halving_stride: usize,
    pub backend: BackendChoice,
    pub threads: Option<usize>,
    /// Called with a line per finished setting.
    pub log: &'a dyn Fn(&str),
    /// Nudged copies of every start run at the reference, to tell the
    /// starts round-off decides (0: none).
    pub nudges: usize,
}

/// Run the reference, the halving check and the grid; build the table.
pub fn run(job: &AccuracyJob) -> Result<AccuracyReport, BasinsError> {
    let system = job.system;
    let count = job.initial.len() / (2 * system.n());
    let quiet = |_: usize| {};
    let selected = crate::backend::select(&EngineRequest {
        backend: job.backend,
        threads: job.threads,
        ..Default::default()
    })?;
    if let Some(note) = &selected.note {
        (job.log)(note);
    }
    let engine = selected.engine;
    let mut notes = vec![];
    let f32_engine = f32_engine_for(job, &mut notes);

    let mut catalogue = Catalogue::new(system);
    let (ref_runs, ref_wall) =
        run_timed(engine.as_ref(), system, &job.reference, job.initial, &quiet)?;
    let ref_finals: Vec<Final> = ref_runs
        .iter()
        .map(|r| reduce(system, &mut catalogue, r))
        .collect();
    (job.log)(&format!(
        "reference: {count} starts in {ref_wall:.1} s on {}",
        engine.describe()
    ));
    log_unjammed_references(job, &ref_finals);
    let determined = reference_determined(job, engine.as_ref(), &ref_runs)?;
    let all_refs: Vec<&Final> = ref_finals.iter().collect();
    let reference_setting = Setting::new("reference", Precision::F64, job.reference);

    let mut rows = vec![];
    let mut halving = halving_check(job, engine.as_ref(), &mut catalogue, &ref_finals, ref_wall)?;
    let cand_finals = run_grid(job, engine.as_ref(), f32_engine.as_deref(), &mut catalogue)?;
    // P_n over the final catalogue, so that every row counts the same packings.
    let packings = catalogue.packings.len();
    let all: Vec<usize> = (0..count).collect();
    for (setting, finals, wall) in &cand_finals {
        let mut row = compare(setting, &all, &all_refs, finals, packings, ref_wall, *wall);
        if setting.precision == Precision::F32 {
            // Not the reference's engine: the time ratio would mix backends.
            row.speedup = f64::NAN;
        }
        rows.push(row);
    }
    let ref_self: Vec<Final> = ref_finals.clone();
    let reference = compare(
        &reference_setting,
        &all,
        &all_refs,
        &ref_self,
        packings,
        ref_wall,
        ref_wall,
    );
    let floor = determined
        .as_ref()
        .map(|d| Share::of(d.iter().filter(|x| !**x).count(), count));
    if let Some(d) = &determined {
        differ_beyond_the_floor(job, d, &mut rows, halving.as_mut());
    }
    let mut reference = reference;
    reference.differ_determined = if floor.is_some() { 0.0 } else { f64::NAN };
    Ok(AccuracyReport {
        b_tilde: job.reference.b_tilde,
        nudges: job.nudges,
        floor,
        title: job.title.clone(),
        starts: job.starts.clone(),
        engine: engine.describe(),
        f32_engine: f32_engine.map(|e| e.describe()),
        reference,
        halving,
        halving_stride: job.halving_stride,
        rows,
        notes,
    })
}

/// The f32 engine (the GPU) when the grid has f32 settings; without one
/// they are skipped, with a note.
fn f32_engine_for(job: &AccuracyJob, notes: &mut Vec<String>) -> Option<Box<dyn Engine + Send>> {
    if !job.grid.iter().any(|s| s.precision == Precision::F32) {
        return None;
    }
    match crate::backend::select(&EngineRequest {
        backend: BackendChoice::Gpu,
        precision: Precision::F32,
        ..Default::default()
    }) {
        Ok(s) => Some(s.engine),
        Err(e) => {
            notes.push(format!("f32 settings skipped: {e}"));
            None
        }
    }
}

/// A reference that does not jam cannot judge that start: say so.
fn log_unjammed_references(job: &AccuracyJob, ref_finals: &[Final]) {
    for (k, f) in ref_finals.iter().enumerate() {
        if f.status != Status::Jammed {
            (job.log)(&format!(
                "reference: start {k} ended {} at phi {} after {:.3e} MD steps",
                f.status.name(),
                f.phi,
                f.md_steps as f64
            ));
        }
    }
}

/// The reference's floor: per start, whether its nudged copies end where
/// it does (`None` without nudges).
fn reference_determined(
    job: &AccuracyJob,
    engine: &dyn Engine,
    ref_runs: &[RunResult],
) -> Result<Option<Vec<bool>>, BasinsError> {
    if job.nudges == 0 {
        return Ok(None);
    }
    let system = job.system;
    let w = 2 * system.n();
    let count = job.initial.len() / w;
    let quiet = |_: usize| {};
    let eps = nudge::floor_eps(Precision::F64);
    // Apart from the reference's own runs, so its wall time stays its own.
    let nudged = nudge::copies(job.initial, w, job.nudges, eps, NudgeScope::All);
    let (runs, wall) = run_timed(engine, system, &job.reference, &nudged, &quiet)?;
    let flags: Vec<bool> = ref_runs
        .iter()
        .zip(runs.chunks(job.nudges))
        .map(|(own, n)| determinacy::of_runs(system, own, n, Precision::F64).determined())
        .collect();
    (job.log)(&format!(
        "reference nudged {} times per start in {wall:.1} s: {} undetermined",
        job.nudges,
        Share::of(flags.iter().filter(|d| !**d).count(), count)
    ));
    Ok(Some(flags))
}

/// The halving check (`halving_stride > 0`): every stride-th start under
/// the reference with `dt` and `dphi` halved, compared with the reference.
fn halving_check(
    job: &AccuracyJob,
    engine: &dyn Engine,
    catalogue: &mut Catalogue,
    ref_finals: &[Final],
    ref_wall: f64,
) -> Result<Option<Row>, BasinsError> {
    if job.halving_stride == 0 {
        return Ok(None);
    }
    let system = job.system;
    let w = 2 * system.n();
    let count = job.initial.len() / w;
    let quiet = |_: usize| {};
    let picks: Vec<usize> = (0..count).step_by(job.halving_stride).collect();
    let initial: Vec<f64> = picks
        .iter()
        .flat_map(|&k| job.initial[k * w..(k + 1) * w].iter().copied())
        .collect();
    let half = Protocol {
        dt_tilde: job.reference.dt_tilde / 2.0,
        dphi: job.reference.dphi / 2.0,
        ..job.reference
    };
    let (runs, wall) = run_timed(engine, system, &half, &initial, &quiet)?;
    let finals: Vec<Final> = runs.iter().map(|r| reduce(system, catalogue, r)).collect();
    let sub_refs: Vec<&Final> = picks.iter().map(|&k| &ref_finals[k]).collect();
    // The subsample's share of the reference time, for a fair ratio.
    let sub_ref_wall = ref_wall * picks.len() as f64 / count as f64;
    let mut row = compare(
        &Setting::new("reference, dt and dphi halved", Precision::F64, half),
        &picks,
        &sub_refs,
        &finals,
        catalogue.packings.len(),
        sub_ref_wall,
        wall,
    );
    row.p_n_err = f64::NAN; // a subsample's P_n says little
    (job.log)(&format!(
        "halving check: {} of {} starts differ, max |dphi_J| {:e}",
        (row.differ * row.starts as f64).round(),
        row.starts,
        row.phi_j_err_max
    ));
    Ok(Some(row))
}

/// Every setting of the grid run on every start (f32 ones only with an f32
/// engine): its end states and wall time.
fn run_grid(
    job: &AccuracyJob,
    engine: &dyn Engine,
    f32_engine: Option<&(dyn Engine + Send)>,
    catalogue: &mut Catalogue,
) -> Result<Vec<(Setting, Vec<Final>, f64)>, BasinsError> {
    let system = job.system;
    let quiet = |_: usize| {};
    let mut cand_finals: Vec<(Setting, Vec<Final>, f64)> = vec![];
    for setting in &job.grid {
        let eng: &dyn Engine = match setting.precision {
            Precision::F64 => engine,
            Precision::F32 => match f32_engine {
                Some(e) => e,
                None => continue,
            },
        };
        let (runs, wall) = run_timed(eng, system, &setting.protocol, job.initial, &quiet)?;
        let finals: Vec<Final> = runs.iter().map(|r| reduce(system, catalogue, r)).collect();
        (job.log)(&format!("{}: {wall:.1} s", setting.name));
        cand_finals.push((setting.clone(), finals, wall));
    }
    Ok(cand_finals)
}

/// Each row's share of differing starts among the determined ones.
fn differ_beyond_the_floor(
    job: &AccuracyJob,
    determined: &[bool],
    rows: &mut [Row],
    halving: Option<&mut Row>,
) {
    let count = determined.len();
    let beyond = |row: &mut Row, starts: &[usize]| {
        let judged = starts.iter().filter(|&&k| determined[k]).count();
        let differ = row.differing.iter().filter(|&&k| determined[k]).count();
        row.differ_determined = if judged == 0 {
            f64::NAN
        } else {
            differ as f64 / judged as f64
        };
    };
    let all: Vec<usize> = (0..count).collect();
    for row in rows {
        beyond(row, &all);
    }
    if let Some(h) = halving {
        let picks: Vec<usize> = (0..count).step_by(job.halving_stride).collect();
        beyond(h, &picks);
    }
}

impl AccuracyReport {
    /// Every row, the reference and the halving check first.
    pub fn all_rows(&self) -> impl Iterator<Item = &Row> {
        std::iter::once(&self.reference)
            .chain(self.halving.iter())
            .chain(self.rows.iter())
    }

    pub fn row(&self, name: &str) -> Option<&Row> {
        self.all_rows().find(|r| r.name == name)
    }

    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "name,precision,dt_tilde,dphi,k_tol,v_tol,max_relax_steps,escape,confirm_k_tol,saddle_retries,starts,wall_s,md_steps_mean,speedup,differ,differ_determined,unstable,failed,phi_j_err_max,phi_j_err_mean,p_n_err,packings\n",
        );
        for r in self.all_rows() {
            s.push_str(&format!(
                "\"{}\",{},{},{:e},{:e},{:e},{},{:e},{:e},{},{},{:.3},{:.4e},{:.3},{:.4},{:.4},{:.4},{:.4},{:e},{:e},{:.4},{}\n",
                r.name,
                r.precision,
                r.dt_tilde,
                r.dphi,
                r.k_tol,
                r.v_tol,
                r.max_relax_steps,
                r.escape,
                r.confirm_k_tol,
                r.saddle_retries,
                r.starts,
                r.wall_s,
                r.md_steps_mean,
                r.speedup,
                r.differ,
                r.differ_determined,
                r.unstable,
                r.failed,
                r.phi_j_err_max,
                r.phi_j_err_mean,
                r.p_n_err,
                r.packings
            ));
        }
        s
    }

    /// A Markdown table for docs and the terminal.
    pub fn to_markdown(&self) -> String {
        let judged = self.floor.is_some();
        let mut s = String::new();
        if let Some(f) = &self.floor {
            s.push_str(&format!(
                "Floor: {f} of the starts are undetermined at the reference ({} nudges of 1e-15 each); \
                 'differ (det.)' counts only the determined ones.\n\n",
                self.nudges
            ));
        }
        s.push_str(if judged {
            "| setting | precision | MD steps/start | wall s | speed-up | differ | differ (det.) | unstable | failed | max abs phi_J err | P_n err | packings |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
        } else {
            "| setting | precision | MD steps/start | wall s | speed-up | differ | unstable | failed | max abs phi_J err | P_n err | packings |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
        });
        for r in self.all_rows() {
            let det = if judged {
                if r.differ_determined.is_finite() {
                    format!(" {:.1}% |", 100.0 * r.differ_determined)
                } else {
                    " - |".into()
                }
            } else {
                String::new()
            };
            s.push_str(&format!(
                "| {} | {} | {:.3e} | {:.1} | {} | {:.1}% |{det} {:.1}% | {:.1}% | {} | {} | {} |\n",
                r.name,
                r.precision,
                r.md_steps_mean,
                r.wall_s,
                if r.speedup.is_finite() {
                    format!("{:.2}x", r.speedup)
                } else {
                    "other engine".into()
                },
                100.0 * r.differ,
                100.0 * r.unstable,
                100.0 * r.failed,
                if r.phi_j_err_max.is_finite() {
                    format!("{:.1e}", r.phi_j_err_max)
                } else {
                    "-".into()
                },
                if r.p_n_err.is_finite() {
                    format!("{:.3}", r.p_n_err)
                } else {
                    "-".into()
                },
                r.packings
            ));
        }
        s
    }

    pub fn save_json(&self, path: &Path) -> Result<(), BasinsError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| BasinsError::Format(format!("accuracy report: {e}")))?;
        crate::output::write_bytes_atomic(path, text.as_bytes())
    }

    /// A table written by [`Self::save_json`].
    pub fn load_json(path: &Path) -> Result<AccuracyReport, BasinsError> {
        let text = std::fs::read_to_string(path).map_err(|e| BasinsError::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| {
            BasinsError::Format(format!(
                "{}: not an accuracy table written by `basins accuracy`: {e}",
                path.display()
            ))
        })
    }
}
