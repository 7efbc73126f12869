//! `basins figure` and `gallery`: the paper's figures from saved results.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use basins::model::classify::Catalogue;

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FigureKind {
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
    /// Many runs' rattlers in one packing's frame (needs --records and --catalogue).
    Rattlers,
    /// f_n(l) of one packing, Methods 1 and 2, linear-log and log-log (needs --method1; a second --census from `merge --exclude-rattlers` adds Method 2 over the backbone).
    Methods,
}

#[derive(Args)]
pub struct FigureArgs {
    #[arg(value_enum)]
    pub kind: FigureKind,
    /// Census reports (`basins census --json`); several for sn and fig5.
    #[arg(long, required = true, num_args = 1..)]
    pub census: Vec<PathBuf>,
    /// Method 1 results (`basins profile --json`); several files (runs over
    /// groups of packings of one catalogue) are joined, each packing once.
    #[arg(long, num_args = 1..)]
    pub method1: Vec<PathBuf>,
    /// Census records (`basins census --records`), for rattlers.
    #[arg(long)]
    pub records: Vec<PathBuf>,
    /// The catalogue the census was classified with, for rattlers.
    #[arg(long)]
    pub catalogue: Option<PathBuf>,
    /// Packing number, for rattlers and methods (default: the census's most
    /// probable packing with a rattler; for methods, among those Method 1 ran).
    #[arg(long)]
    pub packing: Option<usize>,
    #[arg(short, long)]
    pub output: PathBuf,
    /// fig4 only: also write the fits (every method's lambda, bootstrap
    /// intervals, r) as JSON to FILE, or to stdout without a FILE or with `-`.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "-")]
    pub json: Option<PathBuf>,
}

#[derive(Args)]
pub struct GalleryArgs {
    /// Census report (`basins census --json`).
    #[arg(long)]
    pub census: PathBuf,
    /// The catalogue the census was classified with (`--catalogue`).
    #[arg(long)]
    pub catalogue: PathBuf,
    #[arg(short, long, default_value = "gallery.png")]
    pub output: PathBuf,
}

pub fn run_figure(args: FigureArgs) -> Result<()> {
    basins::output::check_writable(&args.output, "-o")?;
    if args.json.is_some() && args.kind != FigureKind::Fig4 {
        bail!("--json is for fig4 (its fits); the other figures write only the PNG")
    }
    let reports = args
        .census
        .iter()
        .map(|p| basins::study::census::CensusReport::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let method1 = |required: bool| -> Result<Vec<basins::study::analysis::Method1>> {
        if required && args.method1.is_empty() {
            bail!("this figure needs --method1 FILE (from `basins profile --json`)")
        }
        let mut parts = Vec::new();
        for p in &args.method1 {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            let part = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a `basins profile --json` file", p.display()))?;
            parts.push((p.display().to_string(), part));
        }
        Ok(basins::study::analysis::join_method1(parts)?)
    };
    let first = &reports[0];
    match args.kind {
        FigureKind::Figfands => basins::plots::figfands(first, &method1(true)?, &args.output)?,
        FigureKind::Fig4 => fig4(&args, first, &method1(true)?)?,
        FigureKind::Fig3 => basins::plots::fig3(first, &args.output)?,
        FigureKind::Sn => {
            let laws = basins::plots::sn(&reports, &args.output)?;
            for r in &reports {
                if let Some(g) = r.average_profile.gamma {
                    let [ek, et] = g.log_errors.unwrap_or([f64::NAN; 2]);
                    println!(
                        "N = {:>3}: k = {:.2} (+-{:.1}%), 100 theta = {:.3} (+-{:.1}%), <l> = {:.3}",
                        r.n,
                        g.k,
                        100.0 * ek,
                        100.0 * g.theta,
                        100.0 * et,
                        g.mean
                    );
                }
            }
            match laws.k {
                Some(law) => println!("k ~ N^a: {law}"),
                None => println!("k ~ N^a: not fitted (fewer than 3 reports with errors)"),
            }
            if let Some(law) = laws.theta {
                println!("theta ~ N^b: {law}");
            }
        }
        FigureKind::Fig5 => basins::plots::fig5(&reports, &args.output)?,
        FigureKind::Rattlers => rattlers(&args, first)?,
        FigureKind::Methods => {
            let results = method1(true)?;
            let chosen = match args.packing {
                Some(id) => results
                    .iter()
                    .find(|m| m.packing == id)
                    .with_context(|| format!("--method1 holds no result for packing {id}"))?,
                None => first
                    .distinct_packings
                    .iter()
                    .filter(|p| p.rattlers > 0)
                    .find_map(|p| results.iter().find(|m| m.packing == p.id))
                    .context(
                        "no packing with a rattler has a Method 1 result: name one with --packing",
                    )?,
            };
            basins::plots::methods_with_rattlers(&reports, chosen, &args.output)?;
        }
    }
    // `--json` without a file keeps stdout for the JSON alone.
    if args.json.as_deref() == Some(std::path::Path::new("-")) {
        eprintln!("wrote {}", args.output.display());
    } else {
        println!("wrote {}", args.output.display());
    }
    Ok(())
}

/// The rattler figure: the records classified with the catalogue, the chosen
/// packing's runs carried into its frame.
fn rattlers(args: &FigureArgs, census: &basins::study::census::CensusReport) -> Result<()> {
    let catalogue_path = args
        .catalogue
        .as_ref()
        .context("the rattlers figure needs --catalogue FILE (the census's `--catalogue`)")?;
    if args.records.is_empty() {
        bail!("the rattlers figure needs --records FILE (the census's `--records`)");
    }
    let mut catalogue = Catalogue::load(catalogue_path)?;
    let parts = args
        .records
        .iter()
        .map(|p| basins::study::census::read_records(p))
        .collect::<Result<Vec<_>, _>>()?;
    let (spec, records) = basins::study::census::merge_records(parts)?;
    if spec.n != catalogue.n || spec.n != census.n {
        bail!(
            "N differs: records N = {}, catalogue N = {}, census N = {}",
            spec.n,
            catalogue.n,
            census.n
        );
    }
    let packing = match args.packing {
        Some(id) => id,
        None => basins::study::rattlers::most_probable_with_rattlers(census)
            .context("the census has no packing with a rattler: name one with --packing")?,
    };
    let snapshots = basins::study::rattlers::rattler_snapshots(&mut catalogue, &records, packing)?;
    let fraction = census
        .distinct_packings
        .iter()
        .find(|p| p.id == packing)
        .map_or(snapshots.runs.len() as f64 / spec.samples as f64, |p| {
            p.fraction
        });
    basins::plots::rattler_positions(&snapshots, &catalogue.system(), fraction, &args.output)?;
    println!(
        "packing {packing}: {} runs in its frame ({} in a polarization no symmetry explains), backbone within {:.1e} of the reference",
        snapshots.runs.len(),
        snapshots.unexplained,
        snapshots.max_backbone_offset
    );
    Ok(())
}

pub fn run_gallery(args: GalleryArgs) -> Result<()> {
    basins::output::check_writable(&args.output, "-o")?;
    let report = basins::study::census::CensusReport::load(&args.census)?;
    let catalogue = Catalogue::load(&args.catalogue)?;
    basins::plots::gallery(&report, &catalogue, &args.output)?;
    println!("wrote {}", args.output.display());
    Ok(())
}

/// fig4, its fits printed one method a line, and `--json`.
fn fig4(
    args: &FigureArgs,
    census: &basins::study::census::CensusReport,
    method1: &[basins::study::analysis::Method1],
) -> Result<()> {
    let json_to_stdout = args.json.as_deref() == Some(std::path::Path::new("-"));
    if let Some(path) = args.json.as_deref().filter(|_| !json_to_stdout) {
        basins::output::check_writable(path, "--json")?;
    }
    let fits = basins::plots::fig4(census, method1, &args.output)?;
    // With the JSON on stdout, the table goes to stderr so that stdout parses.
    let say = |line: String| {
        if json_to_stdout {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    };
    let interval = |i: Option<[f64; 2]>| match i {
        Some([lo, hi]) => format!("95% bootstrap {lo:.2} to {hi:.2}"),
        None => "no interval".into(),
    };
    match &fits {
        Some(f) => {
            say(format!(
                "V_c ~ P_n^lambda on log axes, {} packings with a core: r = {:.3} ({}), sd(ln P_n) = {:.3}, sd(ln V_c) = {:.3}",
                f.points,
                f.r,
                interval(f.r_interval),
                f.sd_x,
                f.sd_y
            ));
            for fit in &f.fits {
                say(format!(
                    "  {:<20} lambda = {:>7.3}  ({})",
                    fit.method.label(),
                    fit.slope,
                    interval(fit.interval)
                ));
            }
            say(format!(
                "  (the paper: lambda ~ {}; {} resamples over packings, seed {})",
                basins::plots::FIG4_PAPER_SLOPES[1],
                f.resamples,
                f.seed
            ));
        }
        None => say("fewer than two distinct P_n: no power-law fit".into()),
    }
    if let Some(path) = &args.json {
        let report = serde_json::json!({
            "n": census.n,
            "sizes": census.sizes,
            "census_samples": census.samples,
            "protocol": census.protocol_description,
            "paper_slopes": basins::plots::FIG4_PAPER_SLOPES,
            "fits": fits,
        });
        let text = serde_json::to_string_pretty(&report)? + "\n";
        if json_to_stdout {
            print!("{text}");
        } else {
            basins::output::write_bytes_atomic(path, text.as_bytes())?;
            say(format!("wrote {}", path.display()));
        }
    }
    Ok(())
}
