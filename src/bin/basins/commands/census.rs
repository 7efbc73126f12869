//! `basins census`, `merge` and `sweep`: Method 2 censuses, resumable and sharded.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::args::*;
use crate::progress::{interrupt_flag, progress_bar};
use basins::engine::Control;
use basins::model::classify::Catalogue;
use basins::model::{Preset, Protocol, Sizes};
use basins::study::census::{self, CensusReport, CensusRun, CensusSpec, Shard, census_plan};

#[derive(Args)]
pub struct CensusArgs {
    /// Number of disks (2..=100).
    #[arg(long)]
    pub n: usize,
    /// Size classes: mono or bi.
    #[arg(long, default_value = "mono")]
    pub sizes: Sizes,
    /// Number of uniform random initial conditions (of the whole census, all shards).
    #[arg(long, default_value_t = 1000)]
    pub samples: u64,
    /// Seed of the per-sample random streams.
    #[arg(long, default_value_t = basins::study::census::DEFAULT_SEED)]
    pub seed: u64,
    /// Run K nudged copies of every start (every coordinate moved by 1e-15,
    /// 1e-6 in f32; docs/determinacy.md) and report the undetermined share.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub nudges: u32,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Run only part K/COUNT of the samples (0-based K, e.g. $SLURM_ARRAY_TASK_ID);
    /// needs --records, and `basins merge` joins the parts.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Append every finished sample to this JSON-lines file; an interrupted run
    /// started again with the same file resumes where it stopped.
    #[arg(long)]
    pub records: Option<PathBuf>,
    /// Samples per engine batch (and per checkpoint write).
    #[arg(long, default_value_t = basins::study::map::DEFAULT_RECORDS_BATCH)]
    pub batch: usize,
    #[command(flatten)]
    pub profile: ProfileFlags,
    #[command(flatten)]
    pub report: ReportOutputs,
}

/// Where a census report goes.
#[derive(Args)]
pub struct ReportOutputs {
    /// Write the report as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Packing catalogue (JSON) to load if present and save after.
    #[arg(long)]
    pub catalogue: Option<PathBuf>,
    /// Relative spectrum difference below which two backbones are one
    /// packing (default 1e-6, the published counts'). The report prints the
    /// largest spread of one packing and the closest distinct pairs: the gap
    /// a tolerance should fall in.
    #[arg(long, value_name = "TOL")]
    pub spectrum_tol: Option<f64>,
}

impl ReportOutputs {
    fn paths(&self) -> [(Option<&Path>, &'static str); 2] {
        [
            (self.json.as_deref(), "--json"),
            (self.catalogue.as_deref(), "--catalogue"),
        ]
    }

    fn load_catalogue(&self, spec: &CensusSpec) -> Result<Catalogue> {
        let catalogue = load_catalogue(self.catalogue.as_deref(), &spec.system()?)?;
        Ok(match self.spectrum_tol {
            Some(tol) => catalogue.with_spectrum_tol(tol)?,
            None => catalogue,
        })
    }

    /// Print the report and write the files asked for.
    fn finish(&self, report: &CensusReport, catalogue: &Catalogue) -> Result<()> {
        println!("{report}");
        if let Some(path) = &self.json {
            report.save_json(path)?;
            println!("wrote {}", path.display());
        }
        if let Some(path) = &self.catalogue {
            catalogue.save(path)?;
        }
        Ok(())
    }
}

#[derive(Args)]
pub struct MergeArgs {
    /// Records files written by `basins census --records` (one per shard).
    #[arg(required = true)]
    pub records: Vec<PathBuf>,
    #[command(flatten)]
    pub profile: ProfileFlags,
    /// Report only samples 0..K: exactly the census of K samples with the same
    /// seed (every sample has its own stream), e.g. to look at a long run early.
    #[arg(long)]
    pub first: Option<u64>,
    #[command(flatten)]
    pub report: ReportOutputs,
}

#[derive(Args)]
pub struct SweepArgs {
    /// Number of disks (2..=100).
    #[arg(long)]
    pub n: usize,
    #[arg(long, default_value = "bi")]
    pub sizes: Sizes,
    /// Damping values, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.01,0.03,0.1,0.3,1,3,10"
    )]
    pub b_tilde: Vec<f64>,
    #[arg(long, default_value_t = 500)]
    pub samples: u64,
    #[arg(long, default_value_t = basins::study::census::DEFAULT_SEED)]
    pub seed: u64,
    /// Run K nudged copies of every start (every coordinate moved by 1e-15,
    /// 1e-6 in f32; docs/determinacy.md) and report the undetermined share.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub nudges: u32,
    /// Protocol preset (b_tilde comes from --b-tilde): standard (the
    /// default) or reference; the others in docs/model.md, "Presets".
    #[arg(long, value_parser = choice::<Preset>(), default_value = "standard")]
    pub preset: Preset,
    #[command(flatten)]
    pub engine: EngineArgs,
    #[command(flatten)]
    pub profile: ProfileFlags,
    /// Folder for one records file and one report per b_tilde, and fig5.png.
    #[arg(long, default_value = "sweep")]
    pub out: PathBuf,
    /// One packing catalogue for every b_tilde (loaded if present, saved after
    /// each): packing numbers are shared across the sweep and the union of
    /// what all dampings reached is counted (default: one per b_tilde).
    #[arg(long)]
    pub catalogue: Option<PathBuf>,
}

pub fn run_census(args: CensusArgs) -> Result<()> {
    let spec = CensusSpec {
        n: args.n,
        sizes: args.sizes,
        protocol: args.protocol.apply(Protocol::standard())?,
        samples: args.samples,
        seed: args.seed,
        nudges: args.nudges,
    };
    spec.validate()?;
    basins::output::check_all([(args.records.as_deref(), "--records")])?;
    basins::output::check_all(args.report.paths())?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    if shard != Shard::WHOLE && args.records.is_none() {
        bail!("--shard needs --records FILE: `basins merge` joins the shards' records");
    }
    let plan = census_plan(&spec, shard, args.engine.precision)?;
    let engine = args.engine.select()?.engine;
    eprintln!(
        "census: N = {} {}, {} samples, seed {} | {}",
        spec.n,
        spec.sizes,
        spec.samples,
        spec.seed,
        spec.protocol.describe()
    );
    eprintln!("engine: {}", engine.describe());
    eprintln!("{plan}");
    let range = shard.range(spec.samples);
    let started = std::time::Instant::now();
    let run = CensusRun {
        spec: &spec,
        shard,
        records: args.records.as_deref(),
        batch: args.batch,
    };
    let records = run_with_progress(&run, engine.as_ref(), "samples")?;
    if shard != Shard::WHOLE {
        println!(
            "shard {}/{}: samples {}..{} done in {:.1} s; join the shards with `basins merge`",
            shard.index,
            shard.count,
            range.start,
            range.end,
            started.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    let mut catalogue = args.report.load_catalogue(&spec)?;
    let mut report = census::finish(
        &spec,
        &records,
        &mut catalogue,
        &args.profile.options(),
        engine.describe(),
        args.engine.precision,
    )?;
    report.elapsed_s = started.elapsed().as_secs_f64();
    args.report.finish(&report, &catalogue)
}

/// [`census::run_resumable`] with a progress bar and Ctrl-C; an interrupt
/// says where the finished samples are and exits 130.
fn run_with_progress(
    run: &CensusRun,
    engine: &dyn basins::engine::Engine,
    what: &str,
) -> Result<Vec<census::SampleRecord>> {
    let cancel = interrupt_flag();
    let bar = progress_bar(run.shard.range(run.spec.samples).count(), what);
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let mut resumed = |done: usize| {
        bar.inc(done as u64);
        if let (Some(path), true) = (run.records, done > 0) {
            bar.suspend(|| eprintln!("{}: resuming after {done} finished samples", path.display()));
        }
    };
    let result = census::run_resumable(run, engine, &control, &mut resumed);
    bar.finish_and_clear();
    match result {
        Err(basins::BasinsError::Interrupted) => {
            match run.records {
                Some(p) => eprintln!(
                    "interrupted: finished samples are in {}; run the same command to resume",
                    p.display()
                ),
                None => {
                    eprintln!("interrupted: nothing was saved (use --records FILE to checkpoint)")
                }
            }
            Err(basins::BasinsError::Interrupted.into())
        }
        other => Ok(other?),
    }
}

pub fn run_merge(args: MergeArgs) -> Result<()> {
    basins::output::check_all(args.report.paths())?;
    let parts = args
        .records
        .iter()
        .map(|p| census::read_records(p))
        .collect::<Result<Vec<_>, _>>()?;
    let (mut spec, mut records) = census::merge_records(parts)?;
    if let Some(k) = args.first {
        if k == 0 || k > spec.samples {
            bail!("--first {k} must be in 1..={}", spec.samples);
        }
        spec.samples = k;
        records.retain(|r| r.index < k);
    }
    let mut catalogue = args.report.load_catalogue(&spec)?;
    let mut report = census::report(&spec, &records, &mut catalogue, &args.profile.options())?;
    report.backend = format!("merged from {} records files", args.records.len());
    args.report.finish(&report, &catalogue)
}

pub fn run_sweep(args: SweepArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let engine = args.engine.select()?.engine;
    eprintln!("engine: {}", engine.describe());
    basins::output::check_writable(&args.out.join("fig5.png"), "--out")?;
    basins::output::check_all([(args.catalogue.as_deref(), "--catalogue")])?;
    let system = basins::model::System::new(args.n, args.sizes)?;
    let mut union = match &args.catalogue {
        Some(path) => Some(load_catalogue(Some(path), &system)?),
        None => None,
    };
    let mut reports = Vec::new();
    for &b in &args.b_tilde {
        let spec = CensusSpec {
            n: args.n,
            sizes: args.sizes,
            protocol: Protocol {
                b_tilde: b,
                ..args.preset.protocol()
            },
            samples: args.samples,
            seed: args.seed,
            nudges: args.nudges,
        };
        spec.validate()?;
        eprintln!(
            "b_tilde = {b}: {}",
            census_plan(&spec, Shard::WHOLE, args.engine.precision)?
        );
        let records_path = args.out.join(format!("records-b{b}.jsonl"));
        let run = CensusRun {
            spec: &spec,
            shard: Shard::WHOLE,
            records: Some(&records_path),
            batch: 256,
        };
        let started = std::time::Instant::now();
        let records = run_with_progress(&run, engine.as_ref(), &format!("b_tilde {b}"))?;
        let mut own = Catalogue::new(&system);
        let catalogue = union.as_mut().unwrap_or(&mut own);
        let mut report = census::finish(
            &spec,
            &records,
            catalogue,
            &args.profile.options(),
            engine.describe(),
            args.engine.precision,
        )?;
        report.elapsed_s = started.elapsed().as_secs_f64();
        let path = args.out.join(format!("census-b{b}.json"));
        report.save_json(&path)?;
        let g = report.average_profile.gamma;
        println!(
            "b_tilde = {b}: {} packings, {} unstable, {} failed, S(l) k = {}, theta = {}  ({})",
            report.distinct_packings.len(),
            report.unstable,
            report.failed,
            g.map(|g| format!("{:.3}", g.k))
                .unwrap_or_else(|| "-".into()),
            g.map(|g| format!("{:.4}", g.theta))
                .unwrap_or_else(|| "-".into()),
            path.display()
        );
        if let (Some(path), Some(union)) = (&args.catalogue, &union) {
            union.save(path)?;
        }
        reports.push(report);
    }
    if let Some(union) = &union {
        print_union(union, &reports, &args.b_tilde);
    }
    let fig = args.out.join("fig5.png");
    basins::plots::fig5(&reports, &fig)?;
    println!("wrote {}", fig.display());
    Ok(())
}

/// What a shared catalogue holds after a sweep: the union, and how many
/// packings only one damping reached.
fn print_union(union: &Catalogue, reports: &[CensusReport], dampings: &[f64]) {
    let mut reached_by = vec![Vec::new(); union.packings.len()];
    for (report, &b) in reports.iter().zip(dampings) {
        for p in &report.distinct_packings {
            reached_by[p.id].push(b);
        }
    }
    println!(
        "union over {} dampings: {} distinct packings in the catalogue, {} reached in this sweep",
        dampings.len(),
        union.packings.len(),
        reached_by.iter().filter(|b| !b.is_empty()).count()
    );
    for &b in dampings {
        let only = reached_by.iter().filter(|by| by.as_slice() == [b]).count();
        println!("  reached only at b_tilde = {b}: {only}");
    }
}
