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
}

#[derive(Args)]
pub struct FigureArgs {
    #[arg(value_enum)]
    pub kind: FigureKind,
    /// Census reports (`basins census --json`); several for sn and fig5.
    #[arg(long, required = true, num_args = 1..)]
    pub census: Vec<PathBuf>,
    /// Method 1 results (`basins profile --json`).
    #[arg(long)]
    pub method1: Option<PathBuf>,
    #[arg(short, long)]
    pub output: PathBuf,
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
    let reports = args
        .census
        .iter()
        .map(|p| basins::study::census::CensusReport::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let method1 = |required: bool| -> Result<Vec<basins::study::analysis::Method1>> {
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

pub fn run_gallery(args: GalleryArgs) -> Result<()> {
    basins::output::check_writable(&args.output, "-o")?;
    let report = basins::study::census::CensusReport::load(&args.census)?;
    let catalogue = Catalogue::load(&args.catalogue)?;
    basins::plots::gallery(&report, &catalogue, &args.output)?;
    println!("wrote {}", args.output.display());
    Ok(())
}
