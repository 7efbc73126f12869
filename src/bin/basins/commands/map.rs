//! `basins map`: a microstate basin map as PNG and CSV.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::args::*;
use crate::progress::{interrupt_flag, progress_bar};
use basins::engine::Control;
use basins::output::{check_all, save_png_atomic};
use basins::paint::ColorMode;
use basins::render::figure::map_figure;
use basins::scene::Scene;
use basins::study::budget::error_budget;
use basins::study::map::{MapRun, compute_map_resumable, map_plan};

#[derive(Args)]
pub struct MapArgs {
    /// Scene file (TOML); without one, the paper's Fig. 2 slice.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub slice: SliceArgs,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Colour mode (default: the scene's, else microstate).
    #[arg(long, value_parser = choice::<ColorMode>())]
    pub color: Option<ColorMode>,
    /// Darken the colours of packings that have rattlers.
    #[arg(long)]
    pub mark_rattlers: bool,
    /// full: run every pixel; boundary: run tile borders and fill a tile whose
    /// border agrees (the CSV's `computed` says which; an island inside a tile
    /// is missed).
    #[arg(long, value_parser = choice::<basins::study::refine::Refine>(), default_value = "full")]
    pub refine: basins::study::refine::Refine,
    /// Lighten the pixels that boundary refinement filled rather than ran.
    #[arg(long)]
    pub show_filled: bool,
    /// Output PNG.
    #[arg(short, long, default_value = "map.png")]
    pub output: PathBuf,
    /// Also write one CSV row per pixel.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Packing catalogue (JSON) to load if present and save after, so that maps
    /// and censuses share packing numbers.
    #[arg(long)]
    pub catalogue: Option<PathBuf>,
    /// PNG pixels per map pixel (default: fills ~512 px).
    #[arg(long)]
    pub scale: Option<u32>,
    /// Append every finished batch of pixels to this JSON-lines file; the same
    /// command after a kill (SIGKILL too) or a preemption resumes from it and
    /// writes the CSV an uninterrupted run would.
    #[arg(long)]
    pub records: Option<PathBuf>,
    /// Pixels per engine batch (and per records append) with --records.
    #[arg(long, default_value_t = basins::study::map::DEFAULT_RECORDS_BATCH)]
    pub batch: usize,
}

pub fn run_map(args: MapArgs) -> Result<()> {
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    scene = edit_scene(&scene, &args.slice, &args.protocol)?;
    if let Some(c) = args.color {
        scene.view.color = c;
    }
    scene.view.mark_rattlers |= args.mark_rattlers;
    scene.view.show_filled |= args.show_filled;
    scene.check()?;
    // Every output is checked before the first trajectory: a typo must not
    // cost a finished map.
    check_all([
        (Some(args.output.as_path()), "-o"),
        (args.data.as_deref(), "--data"),
        (args.catalogue.as_deref(), "--catalogue"),
        (args.records.as_deref(), "--records"),
    ])?;
    let plan = map_plan(&scene, args.engine.precision, args.scale)?;
    let selected = args.engine.select()?;
    let engine = selected.engine.as_ref();
    let catalogue = load_catalogue(args.catalogue.as_deref(), &scene.system)?;
    eprintln!("map: {}", scene.summary());
    eprintln!("engine: {}", engine.describe());
    eprintln!("{plan}");
    let cancel = interrupt_flag();
    // With nudges every pixel is K + 1 runs; the bar counts runs.
    let runs_per_pixel = scene.slice.nudges as u64 + 1;
    let bar = progress_bar(
        scene.slice.pixels() * runs_per_pixel as usize,
        if runs_per_pixel > 1 { "runs" } else { "pixels" },
    );
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let resumed = |done: usize| {
        bar.inc(done as u64 * runs_per_pixel);
        if done > 0 {
            bar.suspend(|| eprintln!("resuming after {done} finished pixels"));
        }
    };
    let run = MapRun {
        records: args.records.as_deref(),
        batch: args.batch,
        resumed: Some(&resumed),
        refine: args.refine,
    };
    let map = compute_map_resumable(&scene, engine, catalogue, &control, &run)?;
    bar.finish_and_clear();
    let summary = map.summary();
    let budget = error_budget(&scene.protocol, args.engine.precision);
    // The GPU engine paints on its device, the CPU engine with the CPU twin:
    // the same bytes.
    let img = map_figure(&map, selected.painter(), args.scale, args.engine.precision)?;
    save_png_atomic(&img, &args.output)?;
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
    if summary.computed < summary.finished {
        println!(
            "boundary refinement: {} of {} pixels run ({:.1}%), {} filled from their tile's border",
            summary.computed,
            summary.finished,
            100.0 * summary.computed as f64 / summary.finished.max(1) as f64,
            summary.finished - summary.computed
        );
    }
    println!(
        "mean {:.3e} MD steps and {:.0} compression steps per trajectory; {:.1} s on {}",
        summary.mean_md_steps,
        summary.mean_compression_steps,
        map.elapsed.as_secs_f64(),
        map.engine
    );
    if summary.effects.iter().any(|l| l.runs > 0) {
        println!("effects (each runs only on the states that call for it):");
        for line in &summary.effects {
            println!("  {}", line.describe().replace(" starts", " pixels"));
        }
    }
    let entropy = basins::study::measures::map_entropy(&map, basins::study::measures::DEFAULT_BOX);
    println!(
        "boundaries: {:.3} of {} boxes of {} px on a boundary, S_b = {:.4}, S_bb = {:.4}",
        entropy.boundary_fraction, entropy.boxes, entropy.box_side, entropy.s_b, entropy.s_bb
    );
    if let Some(u) = summary.undetermined {
        println!(
            "undetermined: {u} of the pixels ({} nudges of {:e} each; docs/determinacy.md)",
            scene.slice.nudges,
            basins::model::nudge::floor_eps(map.precision)
        );
    }
    println!("{budget}");
    println!("wrote {}", args.output.display());
    if let Some(path) = &args.data {
        println!("wrote {}", path.display());
    }
    if summary.finished < summary.pixels {
        eprintln!(
            "interrupted: {} of {} pixels are missing (shown as 'not run'){}",
            summary.pixels - summary.finished,
            summary.pixels,
            match &args.records {
                Some(p) => format!(
                    "; finished pixels are in {}: run the same command to resume",
                    p.display()
                ),
                None => String::new(),
            }
        );
        return Err(basins::BasinsError::Interrupted.into());
    }
    Ok(())
}
