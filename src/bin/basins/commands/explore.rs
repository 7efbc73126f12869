//! `basins explore`: the interactive window.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::args::*;
use basins::paint::ColorMode;
use basins::scene::Scene;
use basins::study::refine::Refine;

#[derive(Args)]
pub struct ExploreArgs {
    /// Scene file (TOML); without one, the paper's Fig. 2 slice.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub slice: SliceArgs,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Pixels per side of the map (sets --width and --height).
    #[arg(long)]
    pub resolution: Option<u32>,
    /// Colour mode (default: the scene's).
    #[arg(long, value_parser = choice::<ColorMode>())]
    pub color: Option<ColorMode>,
    /// Save a screenshot of the window (PNG) once the map is finished, then quit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Quit after this many seconds (with --screenshot: shoot then, finished or not).
    #[arg(long)]
    pub exit_after: Option<f64>,
    /// Print frame times (median and max, ms) at exit.
    #[arg(long)]
    pub frame_stats: bool,
    /// Start with the pixels whose final state has rattlers dotted.
    #[arg(long)]
    pub dot_rattlers: bool,
    /// Start with the rattler view on: the first packing found with rattlers,
    /// with the final rattler positions of every pixel that reaches it.
    #[arg(long)]
    pub rattler_view: bool,
    /// Start by replaying the trajectory of pixel COL,ROW (row 0 at the top).
    #[arg(long, value_name = "COL,ROW", value_parser = parse_pixel)]
    pub replay: Option<[u32; 2]>,
    /// Once the map is finished, pin it and recompute at damping B: the pixels
    /// whose final configuration changed are outlined over the new map (what
    /// "pin this map" and the damping slider do by hand). With --screenshot,
    /// the shot waits for the second map.
    #[arg(long, value_name = "B")]
    pub compare_b_tilde: Option<f64>,
    /// Compute the map at every value of one protocol field (as `basins
    /// continue --vary`, e.g. b_tilde=0.01,0.1,1,10) and play it in the
    /// series window. With --screenshot, the shot waits for the series.
    #[arg(long, value_name = "FIELD=VALUES")]
    pub series: Option<String>,
    /// boundary (default): compute tile borders and fill tiles whose border
    /// agrees (the status bar says how many were filled); full: every pixel.
    #[arg(long, value_parser = choice::<Refine>(), default_value = "boundary")]
    pub refine: Refine,
}

pub fn run_explore(args: ExploreArgs) -> Result<()> {
    basins::output::check_all([(args.screenshot.as_deref(), "--screenshot")])?;
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    scene = Scene {
        title: scene.title.clone(),
        ..edit_scene(&scene, &args.slice, &args.protocol)?
    };
    if let Some(r) = args.resolution {
        scene.slice.width = r;
        scene.slice.height = r;
    }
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
    if let Some(b) = args.compare_b_tilde {
        basins::model::Protocol {
            b_tilde: b,
            ..scene.protocol
        }
        .validate()
        .context("--compare-b-tilde")?;
    }
    if let Some(vary) = &args.series {
        let vary = basins::study::continuation::Vary::parse(vary).context("--series")?;
        for k in 0..vary.values.len() {
            vary.protocol_at(&scene.protocol, k).context("--series")?;
        }
    }
    if let Some(t) = args.exit_after
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--exit-after must be a positive number of seconds, got {t}");
    }
    launch(scene, args)
}

#[cfg(feature = "explorer")]
fn launch(scene: Scene, args: ExploreArgs) -> Result<()> {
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
            compare_b_tilde: args.compare_b_tilde,
            series: args.series,
            refine: args.refine,
        },
    )?;
    Ok(())
}

#[cfg(not(feature = "explorer"))]
fn launch(_scene: Scene, _args: ExploreArgs) -> Result<()> {
    bail!(
        "this basins was built without the explorer (cargo build --no-default-features); rebuild with the default features for `basins explore`"
    )
}
