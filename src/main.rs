//! `basins`: the command-line shell over the library.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use basins::engine::{BackendChoice, Control, Engine};
use basins::map::compute_map;
use basins::model::classify::Catalogue;
use basins::model::{Preset, Protocol, Sizes, System};
use basins::paint::ColorMode;
use basins::scene::{Scene, Slice, View};

#[derive(Parser)]
#[command(
    name = "basins",
    version,
    about = "Basins of attraction of mechanically stable packings of frictionless disks",
    long_about = "Frictionless disks in the unit box are compressed from packing fraction 0 \
with damped Newtonian relaxations until they jam (MODEL.md's packing finder). Which \
mechanically stable (MS) packing they reach depends on where they start: the set of starts \
that reach a packing is its basin of attraction. `basins map` paints a 2-D slice of the \
basins (all disks fixed but one, Fig. 2 of Ashwin et al.), `basins census` samples uniform \
random starts (Method 2) and counts distinct packings and microstates."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Paint a microstate basin map: one pixel per start of the free disk.
    Map(MapArgs),
    /// Count distinct packings and microstates reached from uniform random starts (Method 2),
    /// with probabilities, basin profiles S_n(l), f_n(l) and Gamma fits.
    Census(CensusArgs),
    /// Merge the records files of census shards (or resumed parts) into one report.
    Merge(MergeArgs),
    /// Method 1: f_n(l) on hyperspherical shells around a packing of a catalogue,
    /// its core size l_c and core volume V_c.
    Profile(ProfileArgs),
    /// Draw the paper's figures from census and Method 1 results (PNG).
    Figure(FigureArgs),
    /// Draw the distinct packings of a census, most probable first (PNG).
    Gallery(GalleryArgs),
    /// Run one census per damping b_tilde (the paper's Fig. 5 series).
    Sweep(SweepArgs),
    /// Open the interactive explorer: the basin slice refining live in a window
    /// (drag partners, change damping and protocol, inspect and replay pixels).
    Explore(ExploreArgs),
    /// Measure the CPU engine's throughput (trajectories/s, MD steps/s) on a scene's slice.
    Bench(BenchArgs),
    /// What accuracy costs in time: the reference and a grid of cheaper settings on
    /// the same starts (a scene's slice or census starts), as a table and a Pareto plot.
    Accuracy(AccuracyArgs),
}

/// Protocol flags shared by every command; each overrides the preset.
#[derive(Args, Clone)]
struct ProtocolArgs {
    /// Named protocol: reference (MODEL.md's defaults), fast (dphi 1e-3, K_tol 1e-20,
    /// ~14x cheaper, stops on wall saddles for N >= 4), survey (dphi 1e-2, K_tol
    /// 1e-21, for censuses), preview (fast with a 1e7-step relaxation cap).
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    /// Damping b_tilde = b sigma_s (0.01 inertial ... 10 overdamped).
    #[arg(long)]
    b_tilde: Option<f64>,
    /// Time step in units of the small diameter.
    #[arg(long)]
    dt_tilde: Option<f64>,
    /// First compression step in packing fraction.
    #[arg(long)]
    dphi: Option<f64>,
    /// Kinetic energy per disk that ends a relaxation.
    #[arg(long)]
    k_tol: Option<f64>,
    /// Jamming window V_tol <= V/N <= 2 V_tol.
    #[arg(long)]
    v_tol: Option<f64>,
    /// MD steps after which a relaxation fails.
    #[arg(long)]
    max_relax_steps: Option<u64>,
    /// Saddle-escape kick per relaxation, in units of sigma_s (0 = off, the
    /// reference and every preset; 1e-9 breaks exact symmetries; see
    /// docs/accuracy.md).
    #[arg(long)]
    escape: Option<f64>,
    /// Jam confirmation: K_tol of one more relaxation before a state counts
    /// as jammed (0 = off, the reference; see docs/accuracy.md).
    #[arg(long)]
    confirm_k_tol: Option<f64>,
    /// Saddle resolutions: how often a jammed state with an unstable mode is
    /// displaced along it and compressed again (0 = off, the reference; the
    /// escape preset uses 4; see docs/accuracy.md).
    #[arg(long)]
    saddle_retries: Option<u32>,
}

impl ProtocolArgs {
    fn apply(&self, mut protocol: Protocol) -> Result<Protocol> {
        if let Some(p) = self.preset {
            protocol = p.protocol();
        }
        let set = |v: Option<f64>, t: &mut f64| {
            if let Some(v) = v {
                *t = v;
            }
        };
        set(self.b_tilde, &mut protocol.b_tilde);
        set(self.dt_tilde, &mut protocol.dt_tilde);
        set(self.dphi, &mut protocol.dphi);
        set(self.k_tol, &mut protocol.k_tol);
        set(self.v_tol, &mut protocol.v_tol);
        set(self.escape, &mut protocol.escape);
        set(self.confirm_k_tol, &mut protocol.confirm_k_tol);
        if let Some(m) = self.max_relax_steps {
            protocol.max_relax_steps = m;
        }
        if let Some(r) = self.saddle_retries {
            protocol.saddle_retries = r;
        }
        protocol.validate()?;
        Ok(protocol)
    }
}

#[derive(Args, Clone)]
struct EngineArgs {
    /// Engine: auto (GPU if an adapter is found, else CPU), cpu, gpu.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    backend: BackendChoice,
    /// CPU threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// GPU kernel precision: f64 (MODEL.md's protocol, the CPU engine's results)
    /// or f32 (its own looser tolerances, see the README).
    #[arg(long, value_enum, default_value_t = basins::gpu::Precision::F64)]
    precision: basins::gpu::Precision,
    /// GPU kernel layout: thread (one invocation per trajectory, small N),
    /// workgroup (one workgroup per trajectory, one invocation per disk,
    /// large N) or auto (workgroup from N = 24 on).
    #[arg(long, value_enum, default_value_t = basins::gpu::KernelLayout::Auto)]
    gpu_layout: basins::gpu::KernelLayout,
}

/// Slice flags: build a scene without a file, or override one.
#[derive(Args, Clone)]
struct SliceArgs {
    /// Number of disks (2..=100).
    #[arg(long)]
    n: Option<usize>,
    /// Size classes: mono, or bi (floor(N/2) large disks of ratio 1.4, labelled last).
    #[arg(long)]
    sizes: Option<Sizes>,
    /// Label of the free disk.
    #[arg(long)]
    free: Option<usize>,
    /// Start of a fixed disk as X,Y; repeat in label order, skipping the free label.
    #[arg(long = "partner", value_parser = parse_pair)]
    partners: Vec<[f64; 2]>,
    /// Pixels across.
    #[arg(long)]
    width: Option<u32>,
    /// Pixels down.
    #[arg(long)]
    height: Option<u32>,
    /// Part of the box the map spans: X0,X1,Y0,Y1.
    #[arg(long, value_parser = parse_window)]
    window: Option<[f64; 4]>,
}

#[derive(Args)]
struct MapArgs {
    /// Scene file (TOML); without one, the paper's Fig. 2 slice.
    scene: Option<PathBuf>,
    #[command(flatten)]
    slice: SliceArgs,
    #[command(flatten)]
    protocol: ProtocolArgs,
    #[command(flatten)]
    engine: EngineArgs,
    /// Colour mode (default: the scene's, else microstate).
    #[arg(long, value_enum)]
    color: Option<ColorMode>,
    /// Darken the colours of packings that have rattlers.
    #[arg(long)]
    mark_rattlers: bool,
    /// Output PNG.
    #[arg(short, long, default_value = "map.png")]
    output: PathBuf,
    /// Also write one CSV row per pixel.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Packing catalogue (JSON) to load if present and save after, so that maps
    /// and censuses share packing numbers.
    #[arg(long)]
    catalogue: Option<PathBuf>,
    /// PNG pixels per map pixel (default: fills ~512 px).
    #[arg(long)]
    scale: Option<u32>,
}

#[derive(Args)]
struct ExploreArgs {
    /// Scene file (TOML); without one, the paper's Fig. 2 slice.
    scene: Option<PathBuf>,
    #[command(flatten)]
    slice: SliceArgs,
    #[command(flatten)]
    protocol: ProtocolArgs,
    #[command(flatten)]
    engine: EngineArgs,
    /// Pixels per side of the map (sets --width and --height).
    #[arg(long)]
    resolution: Option<u32>,
    /// Colour mode (default: the scene's).
    #[arg(long, value_enum)]
    color: Option<ColorMode>,
    /// Save a screenshot of the window (PNG) once the map is finished, then quit.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Quit after this many seconds (with --screenshot: shoot then, finished or not).
    #[arg(long)]
    exit_after: Option<f64>,
    /// Print frame times (median and max, ms) at exit.
    #[arg(long)]
    frame_stats: bool,
    /// Start with the pixels whose final state has rattlers dotted.
    #[arg(long)]
    dot_rattlers: bool,
    /// Start with the rattler view on: the first packing found with rattlers,
    /// with the final rattler positions of every pixel that reaches it.
    #[arg(long)]
    rattler_view: bool,
    /// Start by replaying the trajectory of pixel COL,ROW (row 0 at the top).
    #[arg(long, value_name = "COL,ROW", value_parser = parse_pixel)]
    replay: Option<[u32; 2]>,
}

#[derive(Args)]
struct CensusArgs {
    /// Number of disks (2..=100).
    #[arg(long)]
    n: usize,
    /// Size classes: mono or bi.
    #[arg(long, default_value = "mono")]
    sizes: Sizes,
    /// Number of uniform random initial conditions (of the whole census, all shards).
    #[arg(long, default_value_t = 1000)]
    samples: u64,
    /// Seed of the per-sample random streams.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    protocol: ProtocolArgs,
    #[command(flatten)]
    engine: EngineArgs,
    /// Run only part K/COUNT of the samples (0-based K, e.g. $SLURM_ARRAY_TASK_ID);
    /// needs --records, and `basins merge` joins the parts.
    #[arg(long)]
    shard: Option<basins::census::Shard>,
    /// Append every finished sample to this JSON-lines file; an interrupted run
    /// started again with the same file resumes where it stopped.
    #[arg(long)]
    records: Option<PathBuf>,
    /// Samples per engine batch (and per checkpoint write).
    #[arg(long, default_value_t = 256)]
    batch: usize,
    #[command(flatten)]
    profile: ProfileFlags,
    /// Write the report as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Packing catalogue (JSON) to load if present and save after.
    #[arg(long)]
    catalogue: Option<PathBuf>,
}

#[derive(Args, Clone)]
struct ProfileFlags {
    /// Measure the distance l over the backbone only (rattlers blur small l).
    #[arg(long)]
    exclude_rattlers: bool,
    /// Logarithmic bins of l for S_n(l) and f_n(l).
    #[arg(long, default_value_t = 40)]
    bins: usize,
}

impl ProfileFlags {
    fn options(&self) -> basins::analysis::ProfileOptions {
        basins::analysis::ProfileOptions {
            bins: self.bins,
            exclude_rattlers: self.exclude_rattlers,
            ..Default::default()
        }
    }
}

#[derive(Args)]
struct MergeArgs {
    /// Records files written by `basins census --records` (one per shard).
    #[arg(required = true)]
    records: Vec<PathBuf>,
    #[command(flatten)]
    profile: ProfileFlags,
    /// Report only samples 0..K: exactly the census of K samples with the same
    /// seed (every sample has its own stream), e.g. to look at a long run early.
    #[arg(long)]
    first: Option<u64>,
    /// Write the report as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Packing catalogue (JSON) to load if present and save after.
    #[arg(long)]
    catalogue: Option<PathBuf>,
}

#[derive(Args)]
struct ProfileArgs {
    /// Packing catalogue (JSON) written by `basins census --catalogue` or `map
    /// --catalogue`; saved back with what the shells added, so numbers stay shared.
    #[arg(long)]
    catalogue: PathBuf,
    /// Packing number in the catalogue (repeat for several; default: all).
    #[arg(long)]
    packing: Vec<usize>,
    /// Shell radii l, comma-separated (default: 12 radii from 0.005 to 0.5, logarithmic).
    #[arg(long, value_delimiter = ',')]
    radii: Vec<f64>,
    /// Points per shell.
    #[arg(long, default_value_t = 200)]
    points: usize,
    /// Seed of the shell points.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    protocol: ProtocolArgs,
    #[command(flatten)]
    engine: EngineArgs,
    /// Write the results (one object per packing) as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FigureKind {
    /// f_n(l) and S_n(l) on log-log axes, Methods 1 and 2 overlaid (needs --method1).
    Figfands,
    /// Core volume V_c against P_n with a power-law fit (needs --method1).
    Fig4,
    /// S_n(l) of every packing and the collapse of the scaled profiles.
    Fig3,
    /// S(l) for several N, with k and theta against N (one --census per N).
    Sn,
    /// S(l) for several b_tilde, with k and theta against b_tilde (one --census per b_tilde).
    Fig5,
}

#[derive(Args)]
struct FigureArgs {
    #[arg(value_enum)]
    kind: FigureKind,
    /// Census reports (`basins census --json`); several for sn and fig5.
    #[arg(long, required = true, num_args = 1..)]
    census: Vec<PathBuf>,
    /// Method 1 results (`basins profile --json`).
    #[arg(long)]
    method1: Option<PathBuf>,
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Args)]
struct GalleryArgs {
    /// Census report (`basins census --json`).
    #[arg(long)]
    census: PathBuf,
    /// The catalogue the census was classified with (`--catalogue`).
    #[arg(long)]
    catalogue: PathBuf,
    #[arg(short, long, default_value = "gallery.png")]
    output: PathBuf,
}

#[derive(Args)]
struct SweepArgs {
    /// Number of disks (2..=100).
    #[arg(long)]
    n: usize,
    #[arg(long, default_value = "bi")]
    sizes: Sizes,
    /// Damping values, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.01,0.03,0.1,0.3,1,3,10"
    )]
    b_tilde: Vec<f64>,
    #[arg(long, default_value_t = 500)]
    samples: u64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Protocol preset (b_tilde comes from --b-tilde).
    #[arg(long, value_enum, default_value = "survey")]
    preset: Preset,
    #[command(flatten)]
    engine: EngineArgs,
    #[command(flatten)]
    profile: ProfileFlags,
    /// Folder for one records file and one report per b_tilde, and fig5.png.
    #[arg(long, default_value = "sweep")]
    out: PathBuf,
}

#[derive(Args)]
struct BenchArgs {
    /// Scene whose slice is timed; without one, the paper's Fig. 2 slice.
    scene: Option<PathBuf>,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Trajectories to time (pixels taken evenly across the slice).
    #[arg(long, default_value_t = 64)]
    trajectories: usize,
    /// CPU threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Also time the GPU engine (f64 and f32) on `--gpu-trajectories` pixels,
    /// with the CPU on `--trajectories`, and print the ratios.
    #[arg(long)]
    gpu: bool,
    /// Trajectories for the GPU runs (the slice is tiled to reach the count).
    #[arg(long, default_value_t = 4096)]
    gpu_trajectories: usize,
    /// GPU kernel layouts to time (comma-separated): thread, workgroup.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [basins::gpu::KernelLayout::Thread, basins::gpu::KernelLayout::Workgroup])]
    gpu_layouts: Vec<basins::gpu::KernelLayout>,
    /// GPU precisions to time (comma-separated): f64, f32.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [basins::gpu::Precision::F64, basins::gpu::Precision::F32])]
    precisions: Vec<basins::gpu::Precision>,
    /// Time N disks from uniform random starts (census streams of
    /// `--seed`) instead of the scene's slice, e.g. `--n 100 --sizes bi`
    /// with a bounded protocol (`--dphi 5e-2 --k-tol 1e-12 --v-tol 1e-8
    /// --max-relax-steps 1500`, docs/gpu.md).
    #[arg(long)]
    n: Option<usize>,
    /// Size classes of `--n`.
    #[arg(long, default_value = "bi")]
    sizes: Sizes,
    /// Seed of the `--n` starts.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Ablation of "simulate only what the scene needs": CPU and GPU f64 with and
    /// without the no-contact shortcut, the GPU without its work queue and
    /// with an unspecialised kernel, on --trajectories pixels of the slice.
    #[arg(long)]
    ablation: bool,
    /// GPU slots for --ablation (the no-queue variant runs chunks of this many).
    #[arg(long, default_value_t = 16)]
    slots: usize,
}

#[derive(Args)]
struct AccuracyArgs {
    /// Scene whose slice gives the starts; without one, the paper's Fig. 2 slice.
    scene: Option<PathBuf>,
    /// Slice width and height (override the scene's; 12 x 12 fits a few CPU minutes
    /// per setting, the reference costs ~1.9e7 MD steps per N = 3 start).
    #[arg(long)]
    width: Option<u32>,
    #[arg(long)]
    height: Option<u32>,
    /// Use census starts instead of a slice: N disks of --sizes, --samples starts.
    #[arg(long)]
    census_n: Option<usize>,
    #[arg(long, default_value = "bi")]
    sizes: Sizes,
    #[arg(long, default_value_t = 64)]
    samples: u64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Damping b_tilde (physics, not an accuracy knob; default: the scene's).
    #[arg(long)]
    b_tilde: Option<f64>,
    /// Only these settings of the grid (comma-separated names as in the table).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Run the reference with dt_tilde and dphi halved on every K-th start (0: skip).
    #[arg(long, default_value_t = 9)]
    halving_stride: usize,
    /// Add the f32 settings (GPU engine; lavapipe here).
    #[arg(long)]
    f32: bool,
    #[command(flatten)]
    engine: EngineArgs,
    /// The table as JSON.
    #[arg(short, long, default_value = "accuracy.json")]
    output: PathBuf,
    /// The table as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// The Pareto plot (error against time, log-log) as PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Run nothing: print and re-render (--csv, --plot) the table of an
    /// earlier run's JSON.
    #[arg(long, conflicts_with_all = ["scene", "census_n", "only", "f32"])]
    from: Option<PathBuf>,
}

/// Print the table and write what was asked for besides the JSON.
fn write_accuracy_outputs(
    report: &basins::accuracy::AccuracyReport,
    args: &AccuracyArgs,
) -> Result<()> {
    println!("engine: {}", report.engine);
    print!("{}", report.to_markdown());
    if let Some(path) = &args.csv {
        std::fs::write(path, report.to_csv())
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        basins::plots::pareto(report, path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn run_accuracy(args: AccuracyArgs) -> Result<()> {
    use basins::accuracy::{AccuracyJob, AccuracyReport, StartsInfo, default_grid, run};
    if let Some(from) = &args.from {
        return write_accuracy_outputs(&AccuracyReport::load_json(from)?, &args);
    }
    let scene = load_scene(args.scene.as_deref())?;
    let scene_b_tilde = scene.protocol.b_tilde;
    let b_tilde = args.b_tilde.unwrap_or(scene_b_tilde);
    let reference = Protocol {
        b_tilde,
        ..Protocol::default()
    };
    reference.validate()?;
    let (title, system, initial, starts) = match args.census_n {
        Some(n) => {
            let system = System::new(n, args.sizes)?;
            let initial = basins::census::random_starts(n, args.seed, 0..args.samples);
            let info = StartsInfo {
                kind: format!("census of {} starts, seed {}", args.samples, args.seed),
                n,
                sizes: args.sizes.to_string(),
                count: args.samples as usize,
            };
            (
                format!("census N = {n} {}", args.sizes),
                system,
                initial,
                info,
            )
        }
        None => {
            let mut scene = scene;
            if let Some(w) = args.width {
                scene.slice.width = w;
            }
            if let Some(h) = args.height {
                scene.slice.height = h;
            }
            scene.check()?;
            let info = StartsInfo {
                kind: format!("slice {}x{}", scene.slice.width, scene.slice.height),
                n: scene.system.n(),
                sizes: scene.system.sizes().to_string(),
                count: scene.slice.pixels(),
            };
            let initial = scene.slice.initial_conditions();
            (scene.title.clone(), scene.system.clone(), initial, info)
        }
    };
    // A scene's title names its own damping; say when the run overrides it.
    let title = match args.b_tilde {
        Some(b) if args.census_n.is_none() && b != scene_b_tilde => {
            format!("{title}, run at b_tilde = {b}")
        }
        _ => title,
    };
    let mut grid = default_grid(&reference, args.f32);
    if !args.only.is_empty() {
        let names: Vec<String> = grid.iter().map(|s| s.name.clone()).collect();
        if let Some(bad) = args.only.iter().find(|o| !names.contains(o)) {
            bail!(
                "--only: no setting named '{bad}' (the grid has: {})",
                names.join(", ")
            );
        }
        grid.retain(|s| args.only.contains(&s.name));
    }
    eprintln!(
        "accuracy: {title} | {} | reference {} | {} settings",
        starts.kind,
        reference.describe(),
        grid.len()
    );
    let log = |line: &str| eprintln!("{line}");
    let report = run(&AccuracyJob {
        title,
        starts,
        system: &system,
        initial: &initial,
        reference,
        grid,
        halving_stride: args.halving_stride,
        backend: args.engine.backend,
        threads: args.engine.threads,
        log: &log,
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

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let v = parse_list(s, 2)?;
    Ok([v[0], v[1]])
}

fn parse_pixel(s: &str) -> Result<[u32; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    match parts.as_slice() {
        [c, r] => Ok([
            c.trim()
                .parse()
                .map_err(|_| format!("'{c}' is not a column"))?,
            r.trim()
                .parse()
                .map_err(|_| format!("'{r}' is not a row"))?,
        ]),
        _ => Err(format!("expected COL,ROW, got '{s}'")),
    }
}

fn parse_window(s: &str) -> Result<[f64; 4], String> {
    let v = parse_list(s, 4)?;
    Ok([v[0], v[1], v[2], v[3]])
}

fn parse_list(s: &str, len: usize) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|e| format!("'{t}': {e}")))
        .collect::<Result<_, _>>()?;
    if v.len() != len {
        return Err(format!(
            "expected {len} comma-separated numbers, got {}",
            v.len()
        ));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(format!("{bad} is not a finite number"));
    }
    Ok(v)
}

/// The paper's slice: N = 3 monodisperse, disk 0 free, 1 and 2 at (0.2, 0.6), (0.45, 0.85).
fn paper_scene() -> Scene {
    Scene {
        title: "Fig. 2 slice (N = 3 mono)".into(),
        system: System::new(3, Sizes::Mono).expect("N = 3"),
        protocol: Preset::Fast.protocol(),
        slice: Slice {
            free: 0,
            partners: vec![[0.2, 0.6], [0.45, 0.85]],
            window: [0.0, 1.0, 0.0, 1.0],
            width: 32,
            height: 32,
        },
        view: View::default(),
    }
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    Ok(match path {
        Some(p) => Scene::load(p)?,
        None => paper_scene(),
    })
}

fn apply_slice(scene: &mut Scene, args: &SliceArgs) -> Result<()> {
    let n = args.n.unwrap_or(scene.system.n());
    let sizes = args.sizes.unwrap_or(scene.system.sizes());
    let resized = n != scene.system.n() || sizes != scene.system.sizes();
    scene.system = System::new(n, sizes)?;
    if let Some(f) = args.free {
        scene.slice.free = f;
    }
    if !args.partners.is_empty() {
        scene.slice.partners = args.partners.clone();
    } else if resized && scene.slice.partners.len() != n - 1 {
        bail!(
            "N = {n} needs {} --partner X,Y flags (every label but the free one, in label order)",
            n - 1
        );
    }
    if let Some(w) = args.width {
        scene.slice.width = w;
    }
    if let Some(h) = args.height {
        scene.slice.height = h;
    }
    if let Some(w) = args.window {
        scene.slice.window = w;
    }
    scene.check()?;
    Ok(())
}

/// Ctrl-C stops the engines at their next check; what is done is kept.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: finishing what is written (press Ctrl-C again to quit at once)");
    });
    flag
}

fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} ({{per_sec}}, eta {{eta}})"
        ))
        .expect("a valid template"),
    );
    bar
}

fn make_engine(args: &EngineArgs) -> Result<Box<dyn Engine>> {
    Ok(select_engine(args)?.engine)
}

fn select_engine(args: &EngineArgs) -> Result<basins::engine::Selected> {
    let selected = basins::engine::select_with_layout(
        args.backend,
        args.threads,
        args.precision,
        args.gpu_layout,
    )?;
    if let Some(note) = &selected.note {
        eprintln!("{note}");
    }
    Ok(selected)
}

fn load_catalogue(path: Option<&Path>, system: &System) -> Result<Catalogue> {
    match path {
        Some(p) if p.exists() => {
            let c = Catalogue::load(p)?;
            if c.n != system.n() || c.sizes != system.sizes() {
                bail!(
                    "{}: catalogue is for N = {} {}, not N = {} {}",
                    p.display(),
                    c.n,
                    c.sizes,
                    system.n(),
                    system.sizes()
                );
            }
            Ok(c)
        }
        _ => Ok(Catalogue::new(system)),
    }
}

fn run_map(args: MapArgs) -> Result<()> {
    let mut scene = load_scene(args.scene.as_deref())?;
    apply_slice(&mut scene, &args.slice)?;
    scene.protocol = args.protocol.apply(scene.protocol)?;
    if let Some(c) = args.color {
        scene.view.color = c;
    }
    scene.view.mark_rattlers |= args.mark_rattlers;
    scene.check()?;
    let selected = select_engine(&args.engine)?;
    let engine = selected.engine;
    let catalogue = load_catalogue(args.catalogue.as_deref(), &scene.system)?;
    eprintln!(
        "map: {} | N = {} {} | free disk {} | {}x{} | {}",
        scene.title,
        scene.system.n(),
        scene.system.sizes(),
        scene.slice.free,
        scene.slice.width,
        scene.slice.height,
        scene.protocol.describe()
    );
    eprintln!("engine: {}", engine.describe());
    let cancel = interrupt_flag();
    let bar = progress_bar(scene.slice.pixels(), "pixels");
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let map = compute_map(&scene, engine.as_ref(), catalogue, &control)?;
    bar.finish_and_clear();
    let summary = map.summary();
    // The error budget (issue 6): what the shipped accuracy table measured
    // for this protocol at this precision.
    let budget = basins::accuracy::error_budget(&scene.protocol, args.engine.precision);

    // The GPU engine paints on its device (the texture the explorer shows);
    // the CPU engine paints with the CPU twin. Both give the same bytes.
    let img = map.figure(selected.gpu.as_deref(), args.scale, args.engine.precision)?;
    img.save(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let Some(path) = &args.data {
        map.write_csv_with_header(path, &map.provenance(args.engine.precision))?;
    }
    if let Some(path) = &args.catalogue {
        map.catalogue.save(path)?;
    }
    println!(
        "{} pixels ({} finished): {} MS in {} microstates of {} distinct packings, {} unstable (saddle) states, {} failed",
        summary.pixels,
        summary.finished,
        summary.stable,
        summary.microstates,
        summary.packings,
        summary.unstable,
        summary.failed
    );
    println!(
        "mean {:.3e} MD steps and {:.0} compression steps per trajectory; {:.1} s on {}",
        summary.mean_md_steps,
        summary.mean_compression_steps,
        map.elapsed.as_secs_f64(),
        map.engine
    );
    println!("{budget}");
    println!("wrote {}", args.output.display());
    if let Some(path) = &args.data {
        println!("wrote {}", path.display());
    }
    if summary.finished < summary.pixels {
        eprintln!(
            "interrupted: {} of {} pixels are missing (shown as 'not run')",
            summary.pixels - summary.finished,
            summary.pixels
        );
        std::process::exit(130);
    }
    Ok(())
}

fn run_explore(args: ExploreArgs) -> Result<()> {
    let mut scene = load_scene(args.scene.as_deref())?;
    apply_slice(&mut scene, &args.slice)?;
    if let Some(r) = args.resolution {
        scene.slice.width = r;
        scene.slice.height = r;
    }
    scene.protocol = args.protocol.apply(scene.protocol)?;
    if let Some(c) = args.color {
        scene.view.color = c;
    }
    scene.check()?;
    if let Some([c, r]) = args.replay
        && (c >= scene.slice.width || r >= scene.slice.height)
    {
        bail!(
            "--replay {c},{r} is outside the {}x{} map",
            scene.slice.width,
            scene.slice.height
        );
    }
    if let Some(t) = args.exit_after
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--exit-after must be a positive number of seconds, got {t}");
    }
    basins::explore::run(
        scene,
        basins::explore::ExploreOptions {
            backend: args.engine.backend,
            threads: args.engine.threads,
            precision: args.engine.precision,
            screenshot: args.screenshot,
            exit_after: args.exit_after,
            frame_stats: args.frame_stats,
            dot_rattlers: args.dot_rattlers,
            rattler_view: args.rattler_view,
            replay: args.replay,
        },
    )?;
    Ok(())
}

fn run_census(args: CensusArgs) -> Result<()> {
    let system = System::new(args.n, args.sizes)?;
    let spec = basins::census::CensusSpec {
        n: args.n,
        sizes: args.sizes,
        protocol: args.protocol.apply(Protocol::default())?,
        samples: args.samples,
        seed: args.seed,
    };
    spec.validate()?;
    let shard = args.shard.unwrap_or(basins::census::Shard::WHOLE);
    if shard != basins::census::Shard::WHOLE && args.records.is_none() {
        bail!("--shard needs --records FILE: `basins merge` joins the shards' records");
    }
    let engine = make_engine(&args.engine)?;
    eprintln!(
        "census: N = {} {}, {} samples, seed {} | {}",
        spec.n,
        spec.sizes,
        spec.samples,
        spec.seed,
        spec.protocol.describe()
    );
    eprintln!("engine: {}", engine.describe());
    let (mut writer, mut records) = match &args.records {
        Some(path) => {
            let (w, existing) = basins::census::open_records(path, &spec, shard)?;
            if !existing.is_empty() {
                eprintln!(
                    "{}: resuming after {} finished samples",
                    path.display(),
                    existing.len()
                );
            }
            (Some(w), existing)
        }
        None => (None, Vec::new()),
    };
    let range = shard.range(spec.samples);
    let done: std::collections::BTreeSet<u64> = records.iter().map(|r| r.index).collect();
    let cancel = interrupt_flag();
    let bar = progress_bar(range.clone().count(), "samples");
    bar.inc(done.len() as u64);
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let started = std::time::Instant::now();
    let mut sink = |batch: &[basins::census::SampleRecord]| match writer.as_mut() {
        Some(w) => w.append(batch),
        None => Ok(()),
    };
    let result = basins::census::run_samples(
        &spec,
        range.clone(),
        &done,
        args.batch,
        engine.as_ref(),
        &control,
        &mut sink,
    );
    bar.finish_and_clear();
    match result {
        Ok(new) => records.extend(new),
        Err(basins::BasinsError::Interrupted) => {
            match &args.records {
                Some(p) => eprintln!(
                    "interrupted: finished samples are in {}; run the same command to resume",
                    p.display()
                ),
                None => {
                    eprintln!("interrupted: nothing was saved (use --records FILE to checkpoint)")
                }
            }
            std::process::exit(130);
        }
        Err(e) => return Err(e.into()),
    }
    if shard != basins::census::Shard::WHOLE {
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
    records.sort_by_key(|r| r.index);
    let mut catalogue = load_catalogue(args.catalogue.as_deref(), &system)?;
    let mut report =
        basins::census::report(&spec, &records, &mut catalogue, &args.profile.options())?;
    report.backend = engine.describe();
    state_budget(&mut report, args.engine.precision);
    report.elapsed_s = started.elapsed().as_secs_f64();
    finish_census(
        &report,
        args.json.as_deref(),
        args.catalogue.as_deref(),
        &catalogue,
    )
}

/// Every census report states its precision and the error budget of its
/// protocol from the shipped accuracy table (issue 6).
fn state_budget(report: &mut basins::census::CensusReport, precision: basins::gpu::Precision) {
    report.precision = precision.to_string();
    report.expected_error = basins::accuracy::error_budget(&report.protocol, precision);
}

fn finish_census(
    report: &basins::census::CensusReport,
    json: Option<&Path>,
    catalogue_path: Option<&Path>,
    catalogue: &Catalogue,
) -> Result<()> {
    println!("{report}");
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(report)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = catalogue_path {
        catalogue.save(path)?;
    }
    Ok(())
}

fn run_merge(args: MergeArgs) -> Result<()> {
    let parts = args
        .records
        .iter()
        .map(|p| basins::census::read_records(p))
        .collect::<Result<Vec<_>, _>>()?;
    let (mut spec, mut records) = basins::census::merge_records(parts)?;
    if let Some(k) = args.first {
        if k == 0 || k > spec.samples {
            bail!("--first {k} must be in 1..={}", spec.samples);
        }
        spec.samples = k;
        records.retain(|r| r.index < k);
    }
    let system = spec.system()?;
    let mut catalogue = load_catalogue(args.catalogue.as_deref(), &system)?;
    let mut report =
        basins::census::report(&spec, &records, &mut catalogue, &args.profile.options())?;
    report.backend = format!("merged from {} records files", args.records.len());
    finish_census(
        &report,
        args.json.as_deref(),
        args.catalogue.as_deref(),
        &catalogue,
    )
}

fn run_profile(args: ProfileArgs) -> Result<()> {
    let mut catalogue = Catalogue::load(&args.catalogue)?;
    let protocol = args.protocol.apply(Protocol::default())?;
    let radii = if args.radii.is_empty() {
        (0..12)
            .map(|k| 0.005 * 100f64.powf(k as f64 / 11.0))
            .collect()
    } else {
        args.radii.clone()
    };
    let packings = if args.packing.is_empty() {
        (0..catalogue.packings.len()).collect()
    } else {
        args.packing.clone()
    };
    let engine = make_engine(&args.engine)?;
    eprintln!(
        "Method 1: {} packings x {} shells x {} points | {}",
        packings.len(),
        radii.len(),
        args.points,
        protocol.describe()
    );
    eprintln!("engine: {}", engine.describe());
    let cancel = interrupt_flag();
    let bar = progress_bar(packings.len() * radii.len() * args.points, "points");
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let mut results = Vec::new();
    for &p in &packings {
        let before = bar.position();
        let r = basins::analysis::method1(
            &mut catalogue,
            p,
            &radii,
            args.points,
            args.seed,
            &protocol,
            engine.as_ref(),
            &control,
        )?;
        // Points outside the box are never run: count them as done.
        bar.set_position(before + (radii.len() * args.points) as u64);
        results.push(r);
    }
    bar.finish_and_clear();
    for r in &results {
        println!(
            "packing {} (microstate pol {} perm {}):",
            r.packing, r.microstate.polarization, r.microstate.permutation
        );
        println!("  l          f_n(l)    +-        inside/points");
        for s in &r.shells {
            println!(
                "  {:<9.4}  {:<8.4}  {:<8.4}  {}/{}",
                s.l, s.f, s.f_err, s.inside, s.points
            );
        }
        match (r.l_c, r.v_c) {
            (Some(l), Some(v)) => println!("  core size l_c = {l:.4}, core volume V_c = {v:.3e}"),
            _ => println!("  no core: the smallest shell did not return fully"),
        }
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&results)?)
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    catalogue.save(&args.catalogue)?;
    Ok(())
}

fn run_figure(args: FigureArgs) -> Result<()> {
    let reports = args
        .census
        .iter()
        .map(|p| basins::census::CensusReport::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let method1 = |required: bool| -> Result<Vec<basins::analysis::Method1>> {
        match &args.method1 {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?;
                serde_json::from_str(&text)
                    .with_context(|| format!("{}: not a `basins profile --json` file", p.display()))
            }
            None if required => {
                bail!("this figure needs --method1 FILE (from `basins profile --json`)")
            }
            None => Ok(Vec::new()),
        }
    };
    let first = &reports[0];
    match args.kind {
        FigureKind::Figfands => basins::plots::figfands(first, &method1(true)?, &args.output)?,
        FigureKind::Fig4 => {
            if let Some(lambda) = basins::plots::fig4(first, &method1(true)?, &args.output)? {
                println!("power-law fit V_c ~ P_n^lambda: lambda = {lambda:.3}");
            }
        }
        FigureKind::Fig3 => basins::plots::fig3(first, &args.output)?,
        FigureKind::Sn => basins::plots::sn(&reports, &args.output)?,
        FigureKind::Fig5 => basins::plots::fig5(&reports, &args.output)?,
    }
    println!("wrote {}", args.output.display());
    Ok(())
}

fn run_gallery(args: GalleryArgs) -> Result<()> {
    let report = basins::census::CensusReport::load(&args.census)?;
    let catalogue = Catalogue::load(&args.catalogue)?;
    basins::plots::gallery(&report, &catalogue, &args.output)?;
    println!("wrote {}", args.output.display());
    Ok(())
}

fn run_sweep(args: SweepArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let engine = make_engine(&args.engine)?;
    eprintln!("engine: {}", engine.describe());
    let cancel = interrupt_flag();
    let mut reports = Vec::new();
    for &b in &args.b_tilde {
        let spec = basins::census::CensusSpec {
            n: args.n,
            sizes: args.sizes,
            protocol: Protocol {
                b_tilde: b,
                ..args.preset.protocol()
            },
            samples: args.samples,
            seed: args.seed,
        };
        spec.validate()?;
        let records_path = args.out.join(format!("records-b{b}.jsonl"));
        let (mut writer, mut records) =
            basins::census::open_records(&records_path, &spec, basins::census::Shard::WHOLE)?;
        let done: std::collections::BTreeSet<u64> = records.iter().map(|r| r.index).collect();
        let bar = progress_bar(spec.samples as usize, &format!("b_tilde {b}"));
        bar.inc(done.len() as u64);
        let progress = |k: usize| bar.inc(k as u64);
        let control = Control {
            progress: &progress,
            cancel: &cancel,
        };
        let started = std::time::Instant::now();
        let result = basins::census::run_samples(
            &spec,
            0..spec.samples,
            &done,
            256,
            engine.as_ref(),
            &control,
            &mut |batch| writer.append(batch),
        );
        bar.finish_and_clear();
        match result {
            Ok(new) => records.extend(new),
            Err(basins::BasinsError::Interrupted) => {
                eprintln!(
                    "interrupted: run the same command to resume (records are in {})",
                    args.out.display()
                );
                std::process::exit(130);
            }
            Err(e) => return Err(e.into()),
        }
        records.sort_by_key(|r| r.index);
        let mut catalogue = Catalogue::new(&spec.system()?);
        let mut report =
            basins::census::report(&spec, &records, &mut catalogue, &args.profile.options())?;
        report.backend = engine.describe();
        state_budget(&mut report, args.engine.precision);
        report.elapsed_s = started.elapsed().as_secs_f64();
        let path = args.out.join(format!("census-b{b}.json"));
        std::fs::write(&path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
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
        reports.push(report);
    }
    let fig = args.out.join("fig5.png");
    basins::plots::fig5(&reports, &fig)?;
    println!("wrote {}", fig.display());
    Ok(())
}

fn run_bench(args: BenchArgs) -> Result<()> {
    let mut scene = load_scene(args.scene.as_deref())?;
    scene.protocol = args.protocol.apply(scene.protocol)?;
    if let Some(n) = args.n {
        if !args.gpu {
            bail!("--n times uniform starts on the GPU path: add --gpu");
        }
        let system = System::new(n, args.sizes)?;
        let initial =
            basins::census::random_starts(n, args.seed, 0..args.gpu_trajectories.max(1) as u64);
        let options = basins::gpu::bench::BenchOptions {
            cpu_trajectories: Some(args.trajectories),
            cpu_threads: args.threads,
            precisions: args.precisions.clone(),
            layouts: args.gpu_layouts.clone(),
            ..Default::default()
        };
        let report = basins::gpu::bench::bench(&system, &scene.protocol, &initial, &options)?;
        println!("{report}");
        return Ok(());
    }
    if args.ablation {
        let initial = basins::bench::sample_pixels(&scene, args.trajectories);
        let (rows, notes) = basins::gpu::bench::ablation(
            &scene.system,
            &scene.protocol,
            &initial,
            args.threads,
            args.slots.max(1),
        )?;
        println!("protocol: {}", scene.protocol.describe());
        println!(
            "{:<24} {:<44} {:>6} {:>9} {:>9} {:>10} {:>9} {:>8}",
            "variant", "engine", "traj", "MD steps", "seconds", "traj/s", "MD/s", "x first"
        );
        for r in &rows {
            let t = &r.timing.throughput;
            println!(
                "{:<24} {:<44} {:>6} {:>9.3e} {:>9.2} {:>10.3} {:>9.3e} {:>8}",
                r.variant,
                t.engine,
                t.trajectories,
                t.md_steps as f64,
                t.seconds,
                t.trajectories_per_s,
                t.md_steps_per_s,
                r.timing
                    .vs_cpu_trajectories
                    .map(|x| format!("{x:.2}"))
                    .unwrap_or_else(|| "1".into())
            );
        }
        for n in notes {
            println!("note: {n}");
        }
        return Ok(());
    }
    if !args.gpu {
        let report = basins::bench::cpu_bench(&scene, args.trajectories, args.threads)?;
        println!("{report}");
        return Ok(());
    }
    // The slice's pixels, repeated until the GPU batch is full.
    let one = basins::bench::sample_pixels(&scene, scene.slice.pixels());
    let initial: Vec<f64> = one
        .iter()
        .copied()
        .cycle()
        .take(args.gpu_trajectories.max(1) * 2 * scene.system.n())
        .collect();
    let options = basins::gpu::bench::BenchOptions {
        cpu_trajectories: Some(args.trajectories),
        cpu_threads: args.threads,
        precisions: args.precisions.clone(),
        layouts: args.gpu_layouts.clone(),
        ..Default::default()
    };
    let report = basins::gpu::bench::bench(&scene.system, &scene.protocol, &initial, &options)?;
    println!("protocol: {}", scene.protocol.describe());
    println!("{report}");
    Ok(())
}

/// The Vulkan loader prints an alarming (and harmless) "XDG_RUNTIME_DIR is
/// invalid" on headless machines; give it a private folder when none is set.
fn quiet_vulkan_loader() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join("basins-runtime");
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // SAFETY: called first thing in main, before any thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

fn main() {
    quiet_vulkan_loader();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Map(a) => run_map(a),
        Command::Census(a) => run_census(a),
        Command::Merge(a) => run_merge(a),
        Command::Profile(a) => run_profile(a),
        Command::Figure(a) => run_figure(a),
        Command::Gallery(a) => run_gallery(a),
        Command::Sweep(a) => run_sweep(a),
        Command::Bench(a) => run_bench(a),
        Command::Explore(a) => run_explore(a),
        Command::Accuracy(a) => run_accuracy(a),
    };
    if let Err(e) = result {
        if matches!(
            e.downcast_ref::<basins::BasinsError>(),
            Some(basins::BasinsError::Interrupted)
        ) {
            eprintln!("interrupted");
            std::process::exit(130);
        }
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
