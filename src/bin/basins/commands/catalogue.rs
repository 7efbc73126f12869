//! `basins catalogue merge`: join packing catalogues into one, numbers kept.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use basins::model::classify::{Catalogue, MergedPacking};
use basins::output::check_all;

#[derive(Args)]
pub struct CatalogueArgs {
    #[command(subcommand)]
    pub command: CatalogueCommand,
}

#[derive(Subcommand)]
pub enum CatalogueCommand {
    /// Join catalogues of one system (maps', censuses', neighbour searches'):
    /// the first keeps its numbers, each next one's packings take the number
    /// of the packing they match (same backbone composition, spectra within
    /// the catalogues' tolerance) or the next free one.
    Merge(MergeArgs),
}

#[derive(Args)]
pub struct MergeArgs {
    /// The catalogues, in the order their numbers are kept.
    #[arg(required = true, num_args = 2..)]
    pub catalogues: Vec<PathBuf>,
    /// The joined catalogue.
    #[arg(long)]
    pub out: PathBuf,
    /// Where each input's packings went, as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(serde::Serialize)]
struct Input {
    catalogue: PathBuf,
    packings: usize,
    microstates: usize,
    matched: usize,
    new: usize,
    packings_after: usize,
    merged: Vec<MergedPacking>,
}

/// One packing of the joined catalogue: what its microstate count is made of.
#[derive(serde::Serialize)]
struct PackingSummary {
    id: usize,
    backbone_counts: [usize; 2],
    rattlers: usize,
    phi_j: f64,
    /// Distinct images under the box's 8 symmetries (`P_pol`).
    polarizations: usize,
    /// The order of the packing's stabiliser in the box's symmetry group: 8 / `P_pol`.
    symmetry_order: usize,
    microstates_seen: usize,
    microstates_by_formula: f64,
}

#[derive(serde::Serialize)]
struct Report {
    n: usize,
    sizes: String,
    spectrum_tol: f64,
    inputs: Vec<Input>,
    packings: usize,
    microstates: usize,
    microstates_by_formula: f64,
    /// How many packings have each polarization count.
    packings_by_polarizations: std::collections::BTreeMap<usize, usize>,
    by_packing: Vec<PackingSummary>,
}

fn summaries(joined: &Catalogue) -> Vec<PackingSummary> {
    let permutations = joined.system().label_permutations();
    joined
        .packings
        .iter()
        .enumerate()
        .map(|(id, p)| {
            let polarizations = joined.symmetric_polarizations(id);
            PackingSummary {
                id,
                backbone_counts: p.backbone_counts,
                rattlers: p.n_rattlers,
                phi_j: p.phi_j,
                polarizations,
                symmetry_order: 8 / polarizations.max(1),
                microstates_seen: joined
                    .microstates
                    .iter()
                    .filter(|m| m.packing == id)
                    .count(),
                microstates_by_formula: polarizations as f64 * permutations,
            }
        })
        .collect()
}

pub fn run_catalogue(args: CatalogueArgs) -> Result<()> {
    match args.command {
        CatalogueCommand::Merge(a) => run_merge(a),
    }
}

fn run_merge(args: MergeArgs) -> Result<()> {
    check_all([
        (Some(args.out.as_path()), "--out"),
        (args.json.as_deref(), "--json"),
    ])?;
    let outputs: Vec<&PathBuf> = std::iter::once(&args.out).chain(&args.json).collect();
    if let Some(input) = args.catalogues.iter().find(|c| outputs.contains(c)) {
        bail!(
            "{} is an input and an output: write the join elsewhere",
            input.display()
        );
    }
    let catalogues = args
        .catalogues
        .iter()
        .map(|path| Catalogue::load(path).map(|c| (path, c)))
        .collect::<Result<Vec<_>, _>>()?;
    let (first_path, first) = &catalogues[0];
    let mut joined = first.clone();
    let mut inputs = vec![Input {
        catalogue: first_path.to_path_buf(),
        packings: first.packings.len(),
        microstates: first.microstates.len(),
        matched: 0,
        new: first.packings.len(),
        packings_after: first.packings.len(),
        merged: (0..first.packings.len())
            .map(|k| MergedPacking {
                from: k,
                into: k,
                new: true,
            })
            .collect(),
    }];
    for (path, catalogue) in &catalogues[1..] {
        let merged = joined
            .merge(catalogue)
            .with_context(|| format!("merging {}", path.display()))?;
        let new = merged.iter().filter(|m| m.new).count();
        inputs.push(Input {
            catalogue: path.to_path_buf(),
            packings: catalogue.packings.len(),
            microstates: catalogue.microstates.len(),
            matched: merged.len() - new,
            new,
            packings_after: joined.packings.len(),
            merged,
        });
    }
    println!(
        "N = {} {}, spectrum tolerance {:e}",
        joined.n, joined.sizes, joined.spectrum_tol
    );
    println!(
        "{:<40} {:>9} {:>12} {:>8} {:>6} {:>14}",
        "catalogue", "packings", "microstates", "matched", "new", "joined so far"
    );
    for input in &inputs {
        println!(
            "{:<40} {:>9} {:>12} {:>8} {:>6} {:>14}",
            input.catalogue.display(),
            input.packings,
            input.microstates,
            input.matched,
            input.new,
            input.packings_after
        );
    }
    let by_packing = summaries(&joined);
    let mut packings_by_polarizations = std::collections::BTreeMap::new();
    for p in &by_packing {
        *packings_by_polarizations
            .entry(p.polarizations)
            .or_insert(0) += 1;
    }
    let report = Report {
        packings_by_polarizations,
        by_packing,
        n: joined.n,
        sizes: joined.sizes.to_string(),
        spectrum_tol: joined.spectrum_tol,
        packings: joined.packings.len(),
        microstates: joined.microstates.len(),
        microstates_by_formula: joined.microstates_by_formula(),
        inputs,
    };
    println!(
        "joined: {} packings, {} microstates seen, {} by the formula sum_n P_pol_n N_s! N_l!",
        report.packings, report.microstates, report.microstates_by_formula
    );
    let counts: Vec<String> = report
        .packings_by_polarizations
        .iter()
        .map(|(pol, count)| format!("{count} with {pol}"))
        .collect();
    println!(
        "packings by polarizations (symmetry order 8 / P_pol): {}",
        counts.join(", ")
    );
    joined.save(&args.out)?;
    println!("catalogue: {}", args.out.display());
    if let Some(path) = &args.json {
        basins::output::write_bytes_atomic(
            path,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
        println!("report: {}", path.display());
    }
    Ok(())
}
