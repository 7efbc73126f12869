//! `basins accuracy`: what accuracy costs in time.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::args::*;
use basins::model::{Protocol, Sizes};
use basins::scene::Scene;

#[derive(Args)]
pub struct AccuracyArgs {
    /// Scene whose slice gives the starts; without one, the paper's Fig. 2 slice.
    pub scene: Option<PathBuf>,
    /// Slice width and height (override the scene's; 12 x 12 fits a few CPU minutes
    /// per setting, the reference costs 2.96e7 MD steps per Fig. 2 start).
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    /// Use census starts instead of a slice: N disks of --sizes, --samples starts.
    #[arg(long)]
    pub census_n: Option<usize>,
    #[arg(long, default_value = "bi")]
    pub sizes: Sizes,
    #[arg(long, default_value_t = 64)]
    pub samples: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Damping b_tilde (physics, not an accuracy knob; default: the scene's).
    #[arg(long)]
    pub b_tilde: Option<f64>,
    /// Only these settings of the grid (comma-separated names as in the table).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Run the reference with dt_tilde and dphi halved on every K-th start (0: skip).
    #[arg(long, default_value_t = 9)]
    pub halving_stride: usize,
    /// Run K nudged copies of every start at the reference (every coordinate
    /// moved by 1e-15): the undetermined share is the floor of every row,
    /// and `differ (det.)` counts the determined starts only (default: the
    /// scene's slice.nudges).
    #[arg(long, value_name = "K")]
    pub nudges: Option<usize>,
    /// Add the f32 settings (GPU engine; lavapipe here).
    #[arg(long)]
    pub f32: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// The table as JSON.
    #[arg(short, long, default_value = "accuracy.json")]
    pub output: PathBuf,
    /// The table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// The Pareto plot (error against time, log-log) as PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Run nothing: print and re-render (--csv, --plot) the table of an
    /// earlier run's JSON.
    #[arg(long, conflicts_with_all = ["scene", "census_n", "only", "f32"])]
    pub from: Option<PathBuf>,
}

/// Print the table and write what was asked for besides the JSON.
pub fn write_accuracy_outputs(
    report: &basins::study::accuracy::AccuracyReport,
    args: &AccuracyArgs,
) -> Result<()> {
    println!("engine: {}", report.engine);
    print!("{}", report.to_markdown());
    if let Some(path) = &args.csv {
        basins::output::write_bytes_atomic(path, report.to_csv().as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        basins::plots::pareto(report, path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

pub fn run_accuracy(args: AccuracyArgs) -> Result<()> {
    use basins::study::accuracy::{AccuracyJob, AccuracyReport, StartsSource, run, select_grid};
    let from_saved = args.from.is_some();
    basins::output::check_all([
        ((!from_saved).then_some(args.output.as_path()), "-o"),
        (args.csv.as_deref(), "--csv"),
        (args.plot.as_deref(), "--plot"),
    ])?;
    if let Some(from) = &args.from {
        return write_accuracy_outputs(&AccuracyReport::load_json(from)?, &args);
    }
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    let nudges = args.nudges.unwrap_or(scene.slice.nudges as usize);
    if nudges > basins::scene::MAX_NUDGES as usize {
        anyhow::bail!(
            "--nudges {nudges} is above the {} allowed",
            basins::scene::MAX_NUDGES
        );
    }
    let b_tilde = args.b_tilde.unwrap_or(scene.protocol.b_tilde);
    let reference = Protocol {
        b_tilde,
        ..Protocol::reference()
    };
    reference.validate()?;
    let source = match args.census_n {
        Some(n) => StartsSource::Census {
            n,
            sizes: args.sizes,
            samples: args.samples,
            seed: args.seed,
        },
        None => {
            if let Some(w) = args.width {
                scene.slice.width = w;
            }
            if let Some(h) = args.height {
                scene.slice.height = h;
            }
            StartsSource::Slice(Box::new(scene))
        }
    };
    let starts = source.build(b_tilde)?;
    let grid = select_grid(&reference, args.f32, &args.only).context("--only")?;
    eprintln!(
        "accuracy: {} | {} | reference {} | {} settings",
        starts.title,
        starts.info.kind,
        reference.describe(),
        grid.len()
    );
    let log = |line: &str| eprintln!("{line}");
    let report = run(&AccuracyJob {
        title: starts.title,
        starts: starts.info,
        system: &starts.system,
        initial: &starts.initial,
        reference,
        grid,
        halving_stride: args.halving_stride,
        backend: args.engine.backend,
        threads: args.engine.threads,
        log: &log,
        nudges,
    })?;
    for note in &report.notes {
        eprintln!("{note}");
    }
    // The JSON first: it is what a long run must not lose.
    report.save_json(&args.output)?;
    write_accuracy_outputs(&report, &args)?;
    println!("wrote {}", args.output.display());
    Ok(())
}
