//! `basins diff`: two maps of one slice compared without labels.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use basins::output::{check_all, save_png_atomic};
use basins::render::figure::diff_figure;
use basins::study::diff::{DiffSide, diff};

#[derive(Args)]
pub struct DiffArgs {
    /// The first map's CSV (`basins map --data`).
    pub a: PathBuf,
    /// The second map's CSV, of the same slice.
    pub b: PathBuf,
    /// The diff as PNG: unchanged grey, changed where both are determined
    /// red, changed where either is undetermined orange.
    #[arg(short, long, default_value = "diff.png")]
    pub output: PathBuf,
    /// The counts as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Also the tipping matrix, from the first map's microstates to the
    /// second's (both classified into one catalogue; pixels undetermined in
    /// either left out): PREFIX.png (heatmap), PREFIX.csv and PREFIX.json.
    #[arg(long, value_name = "PREFIX")]
    pub matrix: Option<PathBuf>,
    /// PNG pixels per map pixel (default: fills ~512 px).
    #[arg(long)]
    pub scale: Option<u32>,
}

pub fn run_diff(args: DiffArgs) -> Result<()> {
    let matrix_file = |ext: &str| {
        args.matrix
            .as_ref()
            .map(|p| PathBuf::from(format!("{}.{ext}", p.display())))
    };
    let (png, csv, json) = (matrix_file("png"), matrix_file("csv"), matrix_file("json"));
    check_all([
        (Some(args.output.as_path()), "-o"),
        (args.json.as_deref(), "--json"),
        (png.as_deref(), "--matrix"),
        (csv.as_deref(), "--matrix"),
        (json.as_deref(), "--matrix"),
    ])?;
    let a = DiffSide::read_csv(&args.a)?;
    let b = DiffSide::read_csv(&args.b)?;
    let d = diff(&a, &b)?;
    print!("{d}");
    save_png_atomic(&diff_figure(&d, &a.starts, args.scale)?, &args.output)?;
    println!("wrote {}", args.output.display());
    if let Some(path) = &args.json {
        d.save_json(path)?;
        println!("wrote {}", path.display());
    }
    if let Some(prefix) = &args.matrix {
        let (t, catalogue) = basins::study::diff::tipping(&a, &b)?;
        println!("tipping {}", t.describe());
        let with = |ext: &str| PathBuf::from(format!("{}.{ext}", prefix.display()));
        save_png_atomic(
            &basins::render::series::tipping_figure(
                &t,
                basins::render::series::Colors {
                    catalogue: &catalogue,
                    darken_rattlers: false,
                },
            )?,
            &with("png"),
        )?;
        t.write_csv(&with("csv"))?;
        basins::study::continuation::tipping::save_json(std::slice::from_ref(&t), &with("json"))?;
        println!("wrote {}.png, .csv, .json", prefix.display());
    }
    Ok(())
}
