//! `basins richness`: how many packings exist, by every estimator, each
//! checked on synthetic populations shaped like measured censuses.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use basins::output::check_all;
use basins::study::census::CensusReport;
use basins::study::estimators::{
    Estimates, Estimator, EstimatorCheck, check_estimators, shape_matched_size,
    stretched_population,
};

#[derive(Args)]
pub struct RichnessArgs {
    /// The census report to estimate from (`basins census --json` or `merge --json`).
    #[arg(long)]
    pub census: PathBuf,
    /// Census reports whose basin fractions shape the synthetic populations
    /// (their rank-abundance curve stretched to `--classes`); default: the
    /// census itself.
    #[arg(long, num_args = 1..)]
    pub like: Vec<PathBuf>,
    /// Sizes of the synthetic populations (default: each shape's matched size,
    /// the one whose expected count at the census's samples is the count seen).
    #[arg(long, value_delimiter = ',')]
    pub classes: Vec<usize>,
    /// Check the estimators at these sample counts (default: the census's MS
    /// samples), e.g. the coverage a planned census will reach.
    #[arg(long, value_delimiter = ',')]
    pub at_samples: Vec<usize>,
    /// Synthetic samples drawn per population.
    #[arg(long, default_value_t = 40)]
    pub replicates: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A count to draw beside the estimates, e.g. the paper's (`12000`).
    #[arg(long)]
    pub reference: Option<f64>,
    /// The accumulation curve as PNG, with the estimators and the
    /// Michaelis-Menten fit.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Everything printed, as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(serde::Serialize)]
struct Population {
    shape: String,
    classes: usize,
    shape_matched: bool,
    samples: usize,
    checks: Vec<EstimatorCheck>,
}

pub fn run_richness(args: RichnessArgs) -> Result<()> {
    check_all([
        (args.plot.as_deref(), "--plot"),
        (args.json.as_deref(), "--json"),
    ])?;
    if args.replicates == 0 {
        bail!("--replicates must be at least 1");
    }
    if args.at_samples.contains(&0) || args.classes.contains(&0) {
        bail!("--at-samples and --classes take counts of at least 1");
    }
    let census = CensusReport::load(&args.census)?;
    let estimates = census
        .estimates
        .clone()
        .or_else(|| {
            Estimates::of_counts(
                &census
                    .distinct_packings
                    .iter()
                    .map(|p| p.count)
                    .collect::<Vec<_>>(),
            )
        })
        .context("the census has no MS sample: nothing to estimate")?;
    println!(
        "{}: N = {} {}, {} MS samples, {} packings seen, {} once and {} twice",
        args.census.display(),
        census.n,
        census.sizes,
        estimates.samples,
        estimates.observed,
        estimates.singletons,
        estimates.doubletons
    );
    for (e, v) in &estimates.values {
        let note = match (e, estimates.michaelis_menten) {
            (Estimator::MichaelisMenten, Some(mm)) => format!(
                "  (the accumulation curve's asymptote; half of it at {:.0} samples)",
                mm.half
            ),
            _ => String::new(),
        };
        println!("  {:<16} {v:>10.1}{note}", e.label());
    }
    let shapes: Vec<(String, CensusReport)> = if args.like.is_empty() {
        vec![(args.census.display().to_string(), census.clone())]
    } else {
        args.like
            .iter()
            .map(|p| Ok((p.display().to_string(), CensusReport::load(p)?)))
            .collect::<Result<_>>()?
    };
    let mut populations = Vec::new();
    for (name, shape) in &shapes {
        let fractions: Vec<f64> = shape.distinct_packings.iter().map(|p| p.fraction).collect();
        let mut sizes: Vec<(usize, bool)> = args.classes.iter().map(|&k| (k, false)).collect();
        match shape_matched_size(&fractions, estimates.samples, estimates.observed) {
            Some(k) => {
                println!(
                    "shape of {name} ({} packings): {k} classes expect {} seen at {} samples",
                    fractions.len(),
                    estimates.observed,
                    estimates.samples
                );
                if args.classes.is_empty() {
                    sizes.push((k, true));
                }
            }
            None => {
                println!("shape of {name}: no population of up to 1000x the count seen matches it")
            }
        }
        let at_samples = if args.at_samples.is_empty() {
            vec![estimates.samples]
        } else {
            args.at_samples.clone()
        };
        for ((classes, matched), samples) in sizes
            .iter()
            .flat_map(|&size| at_samples.iter().map(move |&m| (size, m)))
        {
            let population = stretched_population(&fractions, classes)
                .with_context(|| format!("{name}: fewer than two packings with a fraction"))?;
            let checks = check_estimators(&population, samples, args.replicates, args.seed);
            println!(
                "  {classes} classes, {samples} samples, {} replicates: estimate / truth (sd)",
                args.replicates
            );
            for c in &checks {
                println!(
                    "    {:<16} {:.3} ({:.3}){}",
                    c.estimator.label(),
                    c.mean_over_truth,
                    c.sd_over_truth,
                    if c.defined < args.replicates {
                        format!(", defined in {} of {}", c.defined, args.replicates)
                    } else {
                        String::new()
                    }
                );
            }
            populations.push(Population {
                shape: name.clone(),
                classes,
                shape_matched: matched,
                samples,
                checks,
            });
        }
    }
    if let Some(path) = &args.plot {
        basins::plots::accumulation(&census, args.reference.map(|r| (r, "reference")), path)?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.json {
        let report = serde_json::json!({
            "census": args.census.display().to_string(),
            "estimates": estimates,
            "accumulation": census.accumulation,
            "populations": populations,
        });
        basins::output::write_bytes_atomic(
            path,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
