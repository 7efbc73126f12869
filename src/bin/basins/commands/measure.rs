//! `basins measure`: a slice's basin boundaries measured (boundary fraction,
//! basin entropies, uncertainty exponent), at one damping or a sweep.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::args::*;
use crate::progress::{interrupt_flag, progress_bar};
use basins::engine::Control;
use basins::scene::Scene;
use basins::study::measures::{DEFAULT_BOX, UncertaintyReport, default_eps, uncertainty};

#[derive(Args)]
pub struct MeasureArgs {
    /// Scene file (TOML); without one, the paper's Fig. 2 slice.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub slice: SliceArgs,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Perturbation sizes of the free disk, comma-separated (default: 1e-15,
    /// 1e-12, ..., up to the pixel's side, then the side).
    #[arg(long, value_delimiter = ',')]
    pub eps: Vec<f64>,
    /// Nudges of the free disk per start and perturbation size (directions
    /// evenly spread on the circle).
    #[arg(long, default_value_t = basins::study::measures::DEFAULT_DIRECTIONS)]
    pub directions: usize,
    /// Box side of the basin entropies, in pixels (Daza et al. use 5).
    #[arg(long = "box", default_value_t = DEFAULT_BOX)]
    pub box_side: u32,
    /// A damping sweep: one study per b_tilde (comma-separated), plotted
    /// against b_tilde.
    #[arg(long = "sweep-b-tilde", value_delimiter = ',')]
    pub sweep: Vec<f64>,
    /// The report(s) as JSON.
    #[arg(short, long, default_value = "measure.json")]
    pub output: PathBuf,
    /// The uncertain fraction against eps (log-log, with the fit) as PNG;
    /// with a sweep, the measures against b_tilde.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Run nothing: print and re-plot (--plot) the report(s) of an earlier
    /// run's JSON.
    #[arg(long, conflicts_with_all = ["scene", "sweep"])]
    pub from: Option<PathBuf>,
}

/// A sweep's rows as `-o` writes them.
#[derive(serde::Deserialize)]
struct SweepRow {
    b_tilde: f64,
    report: UncertaintyReport,
}

/// A report written before `fit_above_floor` existed gets it (the same
/// numbers a fresh run computes).
fn with_floor_fit(mut r: UncertaintyReport) -> UncertaintyReport {
    if r.fit_above_floor.is_none()
        && let Some(u) = r.undetermined
    {
        r.fit_above_floor = basins::study::measures::fit_above(&r.points, u.fraction);
    }
    r
}

fn replot(from: &std::path::Path, plot: Option<&std::path::Path>) -> Result<()> {
    let text = std::fs::read_to_string(from)?;
    let bad = |e: serde_json::Error| {
        anyhow::anyhow!(
            "{}: not a report written by `basins measure`: {e}",
            from.display()
        )
    };
    if text.trim_start().starts_with('[') {
        let rows: Vec<SweepRow> = serde_json::from_str(&text).map_err(bad)?;
        let reports: Vec<(f64, UncertaintyReport)> = rows
            .into_iter()
            .map(|r| (r.b_tilde, with_floor_fit(r.report)))
            .collect();
        for (b, r) in &reports {
            println!("b_tilde = {b}: {}", summary(r));
        }
        if let (Some(path), Some((_, first))) = (plot, reports.first()) {
            let title = first.title.split(", run at b_tilde").next().unwrap_or("");
            basins::plots::determinacy_sweep(&format!("{title} (damping swept)"), &reports, path)?;
            println!("wrote {}", path.display());
        }
    } else {
        let report = with_floor_fit(serde_json::from_str(&text).map_err(bad)?);
        println!("{}", summary(&report));
        if let Some(path) = plot {
            basins::plots::uncertainty(&report, path)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

pub fn run_measure(args: MeasureArgs) -> Result<()> {
    if let Some(from) = &args.from {
        basins::output::check_all([(args.plot.as_deref(), "--plot")])?;
        return replot(from, args.plot.as_deref());
    }
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    let scene_b_tilde = scene.protocol.b_tilde;
    // The sweep names each run's damping in its title; one run keeps the scene's.
    scene = Scene {
        title: scene.title.clone(),
        ..edit_scene(&scene, &args.slice, &args.protocol)?
    };
    scene.check()?;
    basins::output::check_all([
        (Some(args.output.as_path()), "-o"),
        (args.plot.as_deref(), "--plot"),
    ])?;
    let selected = args.engine.select()?;
    let engine = selected.engine.as_ref();
    let dampings = if args.sweep.is_empty() {
        vec![scene.protocol.b_tilde]
    } else {
        args.sweep.clone()
    };
    let eps = if args.eps.is_empty() {
        default_eps(scene.slice.pixel_side())
    } else {
        args.eps.clone()
    };
    eprintln!(
        "measure: {} | N = {} {} | {}x{} | {} nudges of the start | eps {:?} x {} directions | b_tilde {:?}",
        scene.title,
        scene.system.n(),
        scene.system.sizes(),
        scene.slice.width,
        scene.slice.height,
        scene.slice.nudges,
        eps,
        args.directions,
        dampings
    );
    eprintln!("engine: {}", engine.describe());
    let cancel = interrupt_flag();
    let mut reports: Vec<(f64, UncertaintyReport)> = Vec::new();
    for &b in &dampings {
        let mut at = scene.clone();
        at.protocol.b_tilde = b;
        at.protocol.validate()?;
        at.title = basins::scene::title_at_damping(&scene.title, scene_b_tilde, b);
        let per_pixel = (at.slice.nudges as usize + 1) + eps.len() * args.directions;
        let bar = progress_bar(at.slice.pixels() * per_pixel, "runs");
        let progress = |k: usize| bar.inc(k as u64);
        let control = Control {
            progress: &progress,
            cancel: &cancel,
        };
        let report = uncertainty(
            &at,
            engine,
            &eps,
            args.directions,
            args.box_side,
            &control,
            &|_| {},
        )?;
        bar.finish_and_clear();
        println!("b_tilde = {b}: {}", summary(&report));
        reports.push((b, report));
        // Written after every damping: an interrupted sweep keeps what finished.
        save(&args, &reports)?;
    }
    if let Some(path) = &args.plot {
        if reports.len() == 1 {
            basins::plots::uncertainty(&reports[0].1, path)?;
        } else {
            let title = format!("{} (damping swept)", scene.title);
            basins::plots::determinacy_sweep(&title, &reports, path)?;
        }
        println!("wrote {}", path.display());
    }
    println!("wrote {}", args.output.display());
    Ok(())
}

fn save(args: &MeasureArgs, reports: &[(f64, UncertaintyReport)]) -> Result<()> {
    let json = if args.sweep.is_empty() {
        serde_json::to_string_pretty(&reports[0].1)?
    } else {
        let rows: Vec<serde_json::Value> = reports
            .iter()
            .map(|(b, r)| serde_json::json!({"b_tilde": b, "report": r}))
            .collect();
        serde_json::to_string_pretty(&rows)?
    };
    basins::output::write_bytes_atomic(&args.output, json.as_bytes())?;
    Ok(())
}

/// One paragraph of a study's numbers.
pub fn summary(r: &UncertaintyReport) -> String {
    let e = &r.entropy;
    let mut s = format!(
        "boundary fraction {:.3} of {} boxes ({:.3} of pixels), S_b = {:.4}, S_bb = {:.4}{}",
        e.boundary_fraction,
        e.boxes,
        e.boundary_pixels,
        e.s_b,
        e.s_bb,
        if e.fractal_by_log2() {
            " (> ln 2: Daza et al.'s sign of a fractal boundary, unless boxes hold junctions of 3+ basins)"
        } else {
            ""
        }
    );
    if let Some(u) = r.undetermined {
        s.push_str(&format!("\n  undetermined (round-off floor): {u}"));
    }
    for p in &r.points {
        s.push_str(&format!("\n  eps {:.1e}: uncertain {}", p.eps, p.uncertain));
    }
    match r.fit {
        Some(f) => s.push_str(&format!(
            "\n  uncertainty exponent alpha = {:.3} +- {:.3} (fit over {} sizes)",
            f.alpha, f.alpha_se, f.points_used
        )),
        None => s.push_str(
            "\n  uncertainty exponent: no fit (fewer than two sizes with an uncertain start)",
        ),
    }
    if let Some(f) = r.fit_above_floor {
        s.push_str(&format!(
            "\n  above the round-off floor (f - f_0): alpha = {:.3} +- {:.3} (over {} sizes)",
            f.alpha, f.alpha_se, f.points_used
        ));
    }
    s.push_str(&format!("\n  {:.1} s on {}", r.elapsed_s, r.engine));
    s
}
