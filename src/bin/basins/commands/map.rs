//! `basins map`: a microstate basin map as PNG and CSV.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::args::*;
use crate::progress::{interrupt_flag, progress_bar};
use basins::engine::Control;
use basins::paint::ColorMode;
use basins::render::figure::map_figure;
use basins::scene::Scene;
use basins::study::budget::error_budget;
use basins::study::map::compute_map;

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
}

pub fn run_map(args: MapArgs) -> Result<()> {
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    apply_slice(&mut scene, &args.slice)?;
    scene.protocol = args.protocol.apply(scene.protocol)?;
    if let Some(c) = args.color {
        scene.view.color = c;
    }
    scene.view.mark_rattlers |= args.mark_rattlers;
    scene.check()?;
    let selected = args.engine.select()?;
    let engine = selected.engine.as_ref();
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
    let map = compute_map(&scene, engine, catalogue, &control)?;
    bar.finish_and_clear();
    let summary = map.summary();
    let budget = error_budget(&scene.protocol, args.engine.precision);
    // The GPU engine paints on its device, the CPU engine with the CPU twin:
    // the same bytes.
    let img = map_figure(&map, selected.painter(), args.scale, args.engine.precision)?;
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
