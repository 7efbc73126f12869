//! `basins neighbours`: the neighbour search, from each packing of a catalogue
//! across the edge of its basin, round after round until nothing new appears.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::args::*;
use crate::progress::interrupt_flag;
use basins::engine::Control;
use basins::model::Protocol;
use basins::model::classify::Catalogue;
use basins::study::neighbours::{NeighbourOptions, neighbour_search};

#[derive(Args)]
pub struct NeighboursArgs {
    /// Packing catalogue (JSON) to search from, written by `basins census
    /// --catalogue`; every packing found is added and the file saved after each round.
    #[arg(long)]
    pub catalogue: PathBuf,
    /// Packings to start from (repeat for several; default: all in the catalogue).
    #[arg(long)]
    pub packing: Vec<usize>,
    /// Shell radii l climbed from each packing, comma-separated (default: 16
    /// radii from 0.005 to 0.5, logarithmic).
    #[arg(long, value_delimiter = ',')]
    pub radii: Vec<f64>,
    /// Starts on each shell.
    #[arg(long, default_value_t = 32)]
    pub points: usize,
    /// Shells that reach another packing before a packing stops climbing.
    #[arg(long, default_value_t = 2)]
    pub beyond: usize,
    /// The most rounds.
    #[arg(long, default_value_t = 50)]
    pub rounds: usize,
    /// Seed of the shell points.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Write the report (every round, every packing's climb) as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run_neighbours(args: NeighboursArgs) -> Result<()> {
    basins::output::check_all([
        (Some(args.catalogue.as_path()), "--catalogue"),
        (args.json.as_deref(), "--json"),
    ])?;
    let mut catalogue = Catalogue::load(&args.catalogue)?;
    let protocol = args.protocol.apply(Protocol::standard())?;
    let options = NeighbourOptions {
        radii: if args.radii.is_empty() {
            NeighbourOptions::default_radii()
        } else {
            args.radii.clone()
        },
        points: args.points,
        beyond: args.beyond,
        max_rounds: args.rounds,
        seed: args.seed,
    };
    options.validate()?;
    let engine = args.engine.select()?.engine;
    eprintln!(
        "neighbour search: N = {}, {} packings in the catalogue, {} shells x {} points, climbing to {} shells that reach another packing | {}",
        catalogue.n,
        catalogue.packings.len(),
        options.radii.len(),
        options.points,
        options.beyond,
        protocol.describe()
    );
    eprintln!("engine: {}", engine.describe());
    let cancel = interrupt_flag();
    // Rounds are sized by what the last one found: count starts, no total.
    let bar = indicatif::ProgressBar::new_spinner().with_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} starts {pos} [{elapsed_precise}] ({per_sec})",
        )
        .expect("a valid template"),
    );
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let path = args.catalogue.clone();
    let mut after_round = |round: &basins::study::neighbours::NeighbourRound,
                           catalogue: &Catalogue| {
        catalogue.save(&path)?;
        bar.println(format!(
            "round {}: from {} packings, {} starts ({} unstable, {} failed), {} new -> {} packings",
            round.round,
            round.climbs.len(),
            round.starts,
            round.unstable,
            round.failed,
            round.new_packings.len(),
            round.packings
        ));
        Ok(())
    };
    let report = neighbour_search(
        &mut catalogue,
        &args.packing,
        &options,
        &protocol,
        engine.as_ref(),
        &control,
        &mut after_round,
    )?;
    bar.finish_and_clear();
    println!(
        "neighbour search: {} -> {} packings in {} rounds ({}), {} starts, {:.3e} MD steps, {:.1} s",
        report.packings_before,
        report.packings_after,
        report.rounds.len(),
        if report.converged {
            "the last found nothing new"
        } else {
            "stopped at --rounds"
        },
        report.starts,
        report.md_steps as f64,
        report.elapsed_s
    );
    let mut cores: Vec<f64> = report
        .rounds
        .iter()
        .flat_map(|r| r.climbs.iter().filter_map(|c| c.l_c))
        .collect();
    let coreless = report
        .rounds
        .iter()
        .flat_map(|r| &r.climbs)
        .filter(|c| c.l_c.is_none())
        .count();
    if !cores.is_empty() {
        cores.sort_by(f64::total_cmp);
        let sorted = &cores;
        println!(
            "core sizes l_c on the ladder: median {:.4}, from {:.4} to {:.4}; {} packings with no core at the smallest shell",
            sorted[sorted.len() / 2],
            sorted[0],
            sorted[sorted.len() - 1],
            coreless
        );
    }
    if let Some(path) = &args.json {
        basins::output::write_bytes_atomic(
            path,
            serde_json::to_string_pretty(&report)?.as_bytes(),
        )?;
        println!("wrote {}", path.display());
    }
    println!("catalogue: {}", args.catalogue.display());
    Ok(())
}
