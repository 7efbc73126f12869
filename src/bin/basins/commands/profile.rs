//! `basins profile`: Method 1 shells around a packing.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::args::*;
use crate::progress::{interrupt_flag, progress_bar};
use basins::engine::Control;
use basins::model::Protocol;
use basins::model::classify::Catalogue;

#[derive(Args)]
pub struct ProfileArgs {
    /// Packing catalogue (JSON) written by `basins census --catalogue` or `map
    /// --catalogue`; saved back with what the shells added, so numbers stay shared.
    #[arg(long)]
    pub catalogue: PathBuf,
    /// Packing number in the catalogue (repeat for several; default: all).
    #[arg(long)]
    pub packing: Vec<usize>,
    /// Shell radii l, comma-separated (default: 12 radii from 0.005 to 0.5, logarithmic).
    #[arg(long, value_delimiter = ',')]
    pub radii: Vec<f64>,
    /// Points per shell.
    #[arg(long, default_value_t = 200)]
    pub points: usize,
    /// Seed of the shell points.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop each packing at its first shell that does not fully return: enough
    /// for l_c and Fig. 4, at a fraction of the cost (the radii run in
    /// increasing order, every packing's shell in one batch).
    #[arg(long)]
    pub core_only: bool,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Write the results (one object per packing) as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run_profile(args: ProfileArgs) -> Result<()> {
    basins::output::check_all([
        (Some(args.catalogue.as_path()), "--catalogue"),
        (args.json.as_deref(), "--json"),
    ])?;
    let mut catalogue = Catalogue::load(&args.catalogue)?;
    let protocol = args.protocol.apply(Protocol::standard())?;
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
    let engine = args.engine.select()?.engine;
    eprintln!(
        "Method 1: {} packings x {} shells x {} points{} | {}",
        packings.len(),
        radii.len(),
        args.points,
        if args.core_only {
            ", each up to its first shell that does not fully return"
        } else {
            ""
        },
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
    let results = if args.core_only {
        basins::study::analysis::method1_cores(
            &mut catalogue,
            &packings,
            &radii,
            args.points,
            args.seed,
            &protocol,
            engine.as_ref(),
            &control,
        )?
    } else {
        let mut results = Vec::new();
        for &p in &packings {
            let before = bar.position();
            let r = basins::study::analysis::method1(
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
        results
    };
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
        basins::output::write_bytes_atomic(
            path,
            serde_json::to_string_pretty(&results)?.as_bytes(),
        )?;
        println!("wrote {}", path.display());
    }
    catalogue.save(&args.catalogue)?;
    Ok(())
}
