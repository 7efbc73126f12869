//! `basins continue`: a map (or census) series over the values of one
//! protocol field under one catalogue, its basin fractions, tipping
//! matrices and a movie.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use crate::args::*;
use crate::progress::{interrupt_flag, progress_bar};
use basins::engine::Control;
use basins::output::{check_all, check_writable, save_png_atomic, write_bytes_atomic};
use basins::render::series::{
    Colors, MovieFormat, encode_movie, fractions_figure, movie_frames, tipping_figure,
};
use basins::scene::Scene;
use basins::study::census::{CensusSpec, DEFAULT_SEED};
use basins::study::continuation::fractions::Fractions;
use basins::study::continuation::tipping::{self, Tipping};
use basins::study::continuation::{
    Series, SeriesRun, Vary, compute_census_series, compute_map_series, describe_plan,
};

#[derive(Args)]
pub struct ContinueArgs {
    /// Scene file (TOML); without one, the paper's Fig. 2 slice.
    pub scene: Option<PathBuf>,
    /// The protocol field and its values: FIELD=V1,V2,... or
    /// FIELD=log:START:END:COUNT or FIELD=lin:START:END:COUNT (any field of
    /// `basins protocol`; one field per run).
    #[arg(long, value_parser = parse_vary)]
    pub vary: Vary,
    #[command(flatten)]
    pub slice: SliceArgs,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// A census series instead of a map series: this many uniform random
    /// starts of the scene's system (the same starts at every value).
    #[arg(long)]
    pub samples: Option<u64>,
    /// Seed of a census series' starts.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Folder for every output (fractions, tipping matrices, per-value maps
    /// or reports, the catalogue) and the records that resume a run.
    #[arg(long, default_value = "continuation")]
    pub out: PathBuf,
    /// Also write the maps as a movie, a frame per value: .apng (or .png)
    /// for an animated PNG, .gif for a GIF; repeat for both.
    #[arg(long)]
    pub movie: Vec<PathBuf>,
    /// Milliseconds each movie frame shows.
    #[arg(long, default_value_t = 1200)]
    pub frame_ms: u16,
    /// Tipping matrices between these value indices as FROM:TO (0-based, in
    /// the order given), beside the neighbours'.
    #[arg(long = "pair", value_parser = parse_index_pair)]
    pub pairs: Vec<(usize, usize)>,
    /// Packing catalogue (JSON) to start from and save after (default: a
    /// fresh one, saved as OUT/catalogue.json).
    #[arg(long)]
    pub catalogue: Option<PathBuf>,
    /// Maps: full, or boundary (run tile borders, fill agreeing tiles).
    #[arg(long, value_parser = choice::<basins::study::refine::Refine>(), default_value = "full")]
    pub refine: basins::study::refine::Refine,
    /// PNG pixels per map pixel (default: fills ~512 px).
    #[arg(long)]
    pub scale: Option<u32>,
    /// Starts per engine batch (and per records append).
    #[arg(long, default_value_t = basins::study::map::DEFAULT_RECORDS_BATCH)]
    pub batch: usize,
    #[command(flatten)]
    pub profile: ProfileFlags,
}

fn parse_vary(s: &str) -> Result<Vary, String> {
    Vary::parse(s).map_err(|e| e.to_string())
}

fn parse_index_pair(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("'{s}': expected FROM:TO, e.g. 0:3"))?;
    let index = |t: &str| {
        t.trim()
            .parse::<usize>()
            .map_err(|_| format!("'{t}' is not a value index"))
    };
    Ok((index(a)?, index(b)?))
}

pub fn run_continue(args: ContinueArgs) -> Result<()> {
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    scene = edit_scene(&scene, &args.slice, &args.protocol)?;
    scene.check()?;
    let vary = &args.vary;
    for k in 0..vary.values.len() {
        vary.protocol_at(&scene.protocol, k)?;
    }
    for &(a, b) in &args.pairs {
        if a.max(b) >= vary.values.len() {
            anyhow::bail!(
                "--pair {a}:{b}: the series has values 0 to {}",
                vary.values.len() - 1
            );
        }
    }
    let formats = args
        .movie
        .iter()
        .map(|p| MovieFormat::of_path(p))
        .collect::<Result<Vec<_>, _>>()?;
    if args.samples.is_some() && !args.movie.is_empty() {
        anyhow::bail!("--movie draws maps: a census series (--samples) has none");
    }
    std::fs::create_dir_all(&args.out)?;
    check_writable(&args.out.join("fractions.png"), "--out")?;
    check_all(
        args.movie
            .iter()
            .map(|p| (Some(p.as_path()), "--movie"))
            .chain([(args.catalogue.as_deref(), "--catalogue")]),
    )?;
    let selected = args.engine.select()?;
    let engine = selected.engine.as_ref();
    let catalogue = load_catalogue(args.catalogue.as_deref(), &scene.system)?;
    let runs_per_start = scene.slice.nudges as usize + 1;
    let starts = match args.samples {
        Some(m) => m as usize,
        None => scene.slice.pixels(),
    };
    eprintln!("continue: {}", scene.summary());
    eprintln!("engine: {}", engine.describe());
    eprintln!("{}", describe_plan(vary, starts, runs_per_start));
    let cancel = interrupt_flag();
    let bar = progress_bar(
        vary.values
            .len()
            .saturating_mul(starts)
            .saturating_mul(runs_per_start),
        "runs",
    );
    let progress = |k: usize| bar.inc(k as u64);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let starting = |k: usize, done: usize| {
        bar.inc((done * runs_per_start) as u64);
        if done > 0 {
            bar.suspend(|| eprintln!("{}: resuming after {done} finished starts", vary.label(k)));
        }
    };
    let records = args.out.join("records");
    let run = SeriesRun {
        records: Some(&records),
        batch: args.batch,
        refine: args.refine,
        starting: Some(&starting),
    };
    let outcome = match args.samples {
        None => compute_map_series(&scene, vary, engine, catalogue, &control, &run).map(|s| {
            bar.finish_and_clear();
            Written::Maps(s)
        }),
        Some(samples) => {
            let spec = CensusSpec {
                n: scene.system.n(),
                sizes: scene.system.sizes(),
                protocol: scene.protocol,
                samples,
                seed: args.seed,
                nudges: scene.slice.nudges,
            };
            compute_census_series(
                &spec,
                vary,
                engine,
                catalogue,
                &args.profile.options(),
                &control,
                &run,
            )
            .map(|s| {
                bar.finish_and_clear();
                Written::Censuses(s)
            })
        }
    };
    let written = match outcome {
        Ok(w) => w,
        Err(basins::BasinsError::Interrupted) => {
            bar.abandon();
            eprintln!(
                "interrupted: the finished batches are in {}; run the same command to resume",
                records.display()
            );
            return Err(basins::BasinsError::Interrupted.into());
        }
        Err(e) => return Err(e.into()),
    };
    let series = written.series();
    let fractions = Fractions::of(&series);
    fractions.write_csv(&args.out.join("fractions.csv"))?;
    fractions.save_json(&args.out.join("fractions.json"))?;
    let subtitle = format!(
        "{} | N = {} {} | {} | protocol {} with {} varied | one catalogue: {} {}s in all",
        scene.title,
        scene.system.n(),
        scene.system.sizes(),
        match args.samples {
            Some(m) => format!("census of {m} random starts (seed {})", args.seed),
            None => format!(
                "{}x{} slice, free disk {}",
                scene.slice.width, scene.slice.height, scene.slice.free
            ),
        },
        scene.protocol.preset_name().unwrap_or("custom"),
        vary.field.name,
        match series.level {
            basins::study::continuation::Level::Microstate => series.catalogue.microstates.len(),
            basins::study::continuation::Level::Packing => series.catalogue.packings.len(),
        },
        series.level.name()
    );
    let colors = Colors {
        catalogue: &series.catalogue,
        darken_rattlers: scene.view.mark_rattlers,
    };
    save_png_atomic(
        &fractions_figure(&fractions, colors, &subtitle)?,
        &args.out.join("fractions.png"),
    )?;
    let mut matrices = Tipping::neighbours(&series);
    for &(a, b) in &args.pairs {
        if !matrices.iter().any(|t| (t.from, t.to) == (a, b)) {
            matrices.push(Tipping::of_series(&series, a, b)?);
        }
    }
    for t in &matrices {
        let stem = args.out.join(format!("tipping-{:02}-{:02}", t.from, t.to));
        t.write_csv(&stem.with_extension("csv"))?;
        save_png_atomic(&tipping_figure(t, colors)?, &stem.with_extension("png"))?;
    }
    tipping::save_json(&matrices, &args.out.join("tipping.json"))?;
    series.catalogue.save(&args.out.join("catalogue.json"))?;
    if let Some(path) = &args.catalogue {
        series.catalogue.save(path)?;
    }
    written.save_each(&args, &selected)?;
    if let Written::Maps(maps) = &written {
        if !formats.is_empty() {
            let frames = movie_frames(maps, &fractions, selected.painter(), args.scale)?;
            for (path, &format) in args.movie.iter().zip(&formats) {
                write_bytes_atomic(path, &encode_movie(&frames, args.frame_ms, format)?)?;
                println!("wrote {} ({} frames)", path.display(), frames.len());
            }
        }
    }
    print_summary(&series, &fractions, &matrices);
    println!(
        "wrote {}: fractions.png/.csv/.json, {} tipping matrices (tipping-*.png/.csv, tipping.json), {}, catalogue.json",
        args.out.display(),
        matrices.len(),
        if args.samples.is_some() {
            "census-*.json"
        } else {
            "map-*.png/.csv"
        }
    );
    Ok(())
}

enum Written {
    Maps(basins::study::continuation::MapSeries),
    Censuses(basins::study::continuation::CensusSeries),
}

impl Written {
    fn series(&self) -> Series {
        match self {
            Written::Maps(s) => s.series(),
            Written::Censuses(s) => s.series(),
        }
    }

    /// Every value's own output: the map's PNG and CSV (as `basins map
    /// --data` writes them) or the census report.
    fn save_each(&self, args: &ContinueArgs, selected: &basins::backend::Selected) -> Result<()> {
        let out = |name: String| -> PathBuf { Path::new(&args.out).join(name) };
        match self {
            Written::Maps(s) => {
                for (k, map) in s.maps.iter().enumerate() {
                    let stem = s.vary.file_stem(k);
                    let img = basins::render::figure::map_figure(
                        map,
                        selected.painter(),
                        args.scale,
                        map.precision,
                    )?;
                    save_png_atomic(&img, &out(format!("map-{stem}.png")))?;
                    map.write_csv_with_header(
                        &out(format!("map-{stem}.csv")),
                        &map.provenance(map.precision),
                    )?;
                }
            }
            Written::Censuses(s) => {
                for (k, report) in s.reports.iter().enumerate() {
                    report.save_json(&out(format!("census-{}.json", s.vary.file_stem(k))))?;
                }
            }
        }
        Ok(())
    }
}

fn print_summary(series: &Series, f: &Fractions, matrices: &[Tipping]) {
    use basins::study::continuation::fractions::Band;
    for (k, shares) in f.shares.iter().enumerate() {
        let states = shares
            .iter()
            .filter(|s| {
                matches!(
                    s.band,
                    Band::Class(basins::study::continuation::Class::State(_))
                )
            })
            .filter(|s| s.count > 0)
            .count();
        let largest = shares
            .iter()
            .filter(|s| {
                matches!(
                    s.band,
                    Band::Class(basins::study::continuation::Class::State(_))
                )
            })
            .max_by(|a, b| a.fraction.total_cmp(&b.fraction));
        let undetermined = f.fraction(k, Band::Undetermined);
        println!(
            "{}: {states} {}s{}{}{}",
            series.vary.label(k),
            f.level.name(),
            largest
                .map(|s| format!(
                    ", largest {} at {:.1}%",
                    s.band.name(f.level),
                    100.0 * s.fraction
                ))
                .unwrap_or_default(),
            if undetermined > 0.0 {
                format!(", {:.1}% undetermined", 100.0 * undetermined)
            } else {
                String::new()
            },
            {
                let plus = f.appears.iter().filter(|c| c.at == k).count();
                let minus = f.vanishes.iter().filter(|c| c.at == k).count();
                if plus + minus > 0 {
                    format!(" ({plus} appear, {minus} vanish)")
                } else {
                    String::new()
                }
            }
        );
    }
    for t in matrices {
        println!("tipping {}", t.describe());
    }
}
