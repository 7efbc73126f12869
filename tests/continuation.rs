//! `basins continue` and the library's continuation: one catalogue across a
//! series, tipping matrices and fractions on real runs, the frames equal to
//! `basins map` at each value byte for byte, the census series equal to
//! `basins census` on the same starts, and the numbering independent of the
//! order the values are given in.

use std::path::Path;
use std::process::Command;

use basins::engine::cpu::CpuEngine;
use basins::model::classify::Catalogue;
use basins::model::{Preset, Protocol, Sizes};
use basins::scene::Scene;
use basins::study::analysis::ProfileOptions;
use basins::study::census::{CensusRun, CensusSpec, Shard, run_and_finish};
use basins::study::continuation::fractions::Fractions;
use basins::study::continuation::tipping::Tipping;
use basins::study::continuation::{
    MapSeries, SeriesRun, Vary, compute_census_series, compute_map_series,
};

mod common;

/// The Fig. 2 slice at `side x side` under a loose protocol (tests only).
fn small_fig2(side: u32) -> Scene {
    Scene {
        protocol: common::protocols::preview_coarse(),
        ..common::slice::paper(side)
    }
}

fn map_series(scene: &Scene, vary: &str) -> MapSeries {
    let vary = Vary::parse(vary).unwrap();
    common::with_quiet_control(|control| {
        compute_map_series(
            scene,
            &vary,
            &CpuEngine::default(),
            Catalogue::new(&scene.system),
            control,
            &SeriesRun::default(),
        )
    })
    .unwrap()
}

fn csv_of(map: &basins::study::map::BasinMap) -> String {
    let mut out = Vec::new();
    map.write_csv_to(&mut out).unwrap();
    String::from_utf8(out).unwrap()
}

#[test]
fn a_series_of_equal_values_keeps_every_start_in_its_microstate() {
    let scene = small_fig2(6);
    let series = map_series(&scene, "b_tilde=0.3,0.3,0.3");
    let labels = series.series();
    let matrices = Tipping::neighbours(&labels);
    assert_eq!(matrices.len(), 2);
    for t in &matrices {
        assert_eq!(t.counted, 36);
        assert!(
            t.classes.len() >= 3,
            "the slice reaches several microstates: {t:?}"
        );
        for i in 0..t.classes.len() {
            for j in 0..t.classes.len() {
                assert_eq!(t.fraction(i, j), Some(if i == j { 1.0 } else { 0.0 }));
            }
        }
    }
    let f = Fractions::of(&labels);
    assert!(f.shares.iter().all(|s| *s == f.shares[0]), "flat fractions");
    assert!(f.appears.is_empty() && f.vanishes.is_empty());
}

#[test]
fn numbering_does_not_depend_on_the_order_of_the_values() {
    let scene = small_fig2(6);
    let up = map_series(&scene, "b_tilde=0.1,3");
    let down = map_series(&scene, "b_tilde=3,0.1");
    assert_eq!(up.catalogue, down.catalogue);
    assert_eq!(csv_of(&up.maps[0]), csv_of(&down.maps[1]));
    assert_eq!(csv_of(&up.maps[1]), csv_of(&down.maps[0]));
    // And the damping matters on this slice: some pixel changes microstate.
    let t = Tipping::of_series(&up.series(), 0, 1).unwrap();
    assert!(t.kept() < 1.0, "b_tilde 0.1 -> 3 changes no pixel: {t:?}");
    let back = Tipping::of_series(&down.series(), 1, 0).unwrap();
    assert_eq!(t.counts, back.counts);
}

#[test]
fn a_census_series_reports_what_census_reports_on_the_same_starts() {
    let spec = CensusSpec {
        n: 3,
        sizes: Sizes::Mono,
        protocol: Protocol {
            b_tilde: 1.0,
            ..Preset::Quick.protocol()
        },
        samples: 24,
        seed: 11,
        nudges: 0,
    };
    let vary = Vary::parse("b_tilde=0.1,10").unwrap();
    let engine = CpuEngine::default();
    let series = common::with_quiet_control(|control| {
        compute_census_series(
            &spec,
            &vary,
            &engine,
            Catalogue::new(&spec.system().unwrap()),
            &ProfileOptions::default(),
            control,
            &SeriesRun::default(),
        )
    })
    .unwrap();
    let fractions = Fractions::of(&series.series());
    for k in 0..2 {
        let alone = CensusSpec {
            protocol: vary.protocol_at(&spec.protocol, k).unwrap(),
            ..spec
        };
        // The series' catalogue numbers the lone census the same way.
        let mut catalogue = series.catalogue.clone();
        let report = common::with_quiet_control(|control| {
            run_and_finish(
                &CensusRun {
                    spec: &alone,
                    shard: Shard::WHOLE,
                    records: None,
                    batch: 8,
                },
                &engine,
                &mut catalogue,
                &ProfileOptions::default(),
                basins::model::Precision::F64,
                control,
                &mut |_| {},
            )
        })
        .unwrap();
        assert_eq!(catalogue.packings.len(), series.catalogue.packings.len());
        let counts = |r: &basins::study::census::CensusReport| -> Vec<(usize, usize)> {
            let mut c: Vec<_> = r
                .distinct_packings
                .iter()
                .map(|p| (p.id, p.count))
                .collect();
            c.sort();
            c
        };
        assert_eq!(counts(&report), counts(&series.reports[k]));
        assert_eq!(
            (report.unstable, report.failed),
            (series.reports[k].unstable, series.reports[k].failed)
        );
        for p in &report.distinct_packings {
            let band = basins::study::continuation::fractions::Band::Class(
                basins::study::continuation::Class::State(p.id),
            );
            assert_eq!(fractions.fraction(k, band), p.fraction);
        }
        assert!(fractions.shares[k].iter().all(|s| s.ci.is_some()));
    }
}

fn basins(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(args)
        .output()
        .expect("running basins");
    assert!(
        out.status.success(),
        "basins {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn scene_path() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes/fig2-b1.toml")
        .display()
        .to_string()
}

#[test]
fn continue_writes_fractions_matrices_and_a_movie_whose_frames_are_the_maps() {
    let dir = tempdir("continue-cli");
    let out = dir.join("series");
    let (apng, gif) = (dir.join("fig2.apng"), dir.join("fig2.gif"));
    let grid = ["--width", "8", "--height", "8", "--preset", "quick"];
    let mut args = vec![
        "continue",
        scene_path_static(),
        "--vary",
        "b_tilde=0.1,1,10",
        "--backend",
        "cpu",
    ];
    args.extend(grid);
    let (out_s, apng_s, gif_s) = (
        out.display().to_string(),
        apng.display().to_string(),
        gif.display().to_string(),
    );
    args.extend(["--out", &out_s, "--movie", &apng_s, "--movie", &gif_s]);
    let printed = basins(&args);
    assert!(printed.contains("tipping b_tilde 0.1 -> 1:"), "{printed}");
    let stems = ["00-b_tilde=0.1", "01-b_tilde=1", "02-b_tilde=10"];
    let values = ["0.1", "1", "10"];
    for (stem, value) in stems.iter().zip(values) {
        // `basins map` at the value, numbered by the series' catalogue.
        let catalogue = dir.join(format!("catalogue-{value}.json"));
        std::fs::copy(out.join("catalogue.json"), &catalogue).unwrap();
        let csv = dir.join(format!("map-{value}.csv"));
        let png = dir.join(format!("map-{value}.png"));
        let mut map_args = vec!["map", scene_path_static(), "--b-tilde", value];
        map_args.extend(grid);
        let (cat_s, csv_s, png_s) = (
            catalogue.display().to_string(),
            csv.display().to_string(),
            png.display().to_string(),
        );
        map_args.extend([
            "--backend",
            "cpu",
            "--catalogue",
            &cat_s,
            "--data",
            &csv_s,
            "-o",
            &png_s,
        ]);
        basins(&map_args);
        assert_eq!(
            std::fs::read_to_string(&csv).unwrap(),
            std::fs::read_to_string(out.join(format!("map-{stem}.csv"))).unwrap(),
            "the series' map at b_tilde = {value} is not `basins map`'s"
        );
    }
    // `basins diff --matrix` of two of the maps: the series' matrix, since
    // both classify the first map's pixels, then the second's, in order.
    let prefix = dir.join("diff-matrix");
    let printed_diff = basins(&[
        "diff",
        &dir.join("map-0.1.csv").display().to_string(),
        &dir.join("map-1.csv").display().to_string(),
        "-o",
        &dir.join("diff.png").display().to_string(),
        "--matrix",
        &prefix.display().to_string(),
    ]);
    assert!(
        printed_diff.contains("starts keep their microstate"),
        "{printed_diff}"
    );
    let from_diff: Vec<Tipping> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("diff-matrix.json")).unwrap())
            .unwrap();
    let from_series: Vec<Tipping> =
        serde_json::from_str(&std::fs::read_to_string(out.join("tipping.json")).unwrap()).unwrap();
    assert_eq!(from_diff[0].classes, from_series[0].classes);
    assert_eq!(from_diff[0].counts, from_series[0].counts);
    assert!(image::open(dir.join("diff-matrix.png")).is_ok());
    // The movie: a frame per value, each holding that value's map figure.
    let frames = basins::render::series::decode_apng(&std::fs::read(&apng).unwrap()).unwrap();
    assert_eq!(frames.len(), 3);
    let figures: Vec<image::RgbaImage> = stems
        .iter()
        .map(|s| {
            image::open(out.join(format!("map-{s}.png")))
                .unwrap()
                .to_rgba8()
        })
        .collect();
    let header = frames[0].height() - figures.iter().map(|f| f.height()).max().unwrap();
    for (frame, figure) in frames.iter().zip(&figures) {
        let region =
            image::imageops::crop_imm(frame, 0, header, figure.width(), figure.height()).to_image();
        assert!(region == *figure, "a movie frame is not its map's figure");
    }
    assert_ne!(frames[0], frames[2]);
    let gif_frames = {
        use image::AnimationDecoder;
        let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
        image::codecs::gif::GifDecoder::new(file)
            .unwrap()
            .into_frames()
            .count()
    };
    assert_eq!(gif_frames, 3);
    // The tables: fractions sum to 1 per value, matrix rows to 1.
    let csv = std::fs::read_to_string(out.join("fractions.csv")).unwrap();
    let mut sums = [0.0f64; 3];
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        sums[f[0].parse::<usize>().unwrap()] += f[5].parse::<f64>().unwrap();
    }
    for s in sums {
        assert!((s - 1.0).abs() < 1e-12, "{sums:?}");
    }
    let matrices: Vec<Tipping> =
        serde_json::from_str(&std::fs::read_to_string(out.join("tipping.json")).unwrap()).unwrap();
    assert_eq!(matrices.len(), 2);
    for t in &matrices {
        assert_eq!(t.counted + t.undetermined + t.not_run, 64);
        for i in 0..t.classes.len() {
            if t.row_total(i) > 0 {
                let sum: f64 = (0..t.classes.len())
                    .map(|j| t.fraction(i, j).unwrap())
                    .sum();
                assert!((sum - 1.0).abs() < 1e-12);
            }
        }
    }
    for name in ["fractions.png", "tipping-00-01.png", "tipping-01-02.png"] {
        let img = image::open(out.join(name)).unwrap();
        assert!(img.width() > 300 && img.height() > 300, "{name}");
    }
    // A second run resumes from the records: the same tables, no new runs.
    let again = basins(&args);
    assert_eq!(
        again
            .lines()
            .filter(|l| l.starts_with("tipping"))
            .collect::<Vec<_>>(),
        printed
            .lines()
            .filter(|l| l.starts_with("tipping"))
            .collect::<Vec<_>>()
    );
    assert_eq!(
        std::fs::read_to_string(out.join("fractions.csv")).unwrap(),
        csv
    );
}

#[test]
fn continue_runs_a_census_series_with_intervals() {
    let dir = tempdir("continue-census");
    let out = dir.join("census");
    let printed = basins(&[
        "continue",
        scene_path_static(),
        "--samples",
        "20",
        "--seed",
        "5",
        "--preset",
        "quick",
        "--vary",
        "b_tilde=0.1,10",
        "--backend",
        "cpu",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(printed.contains("starts keep their packing"), "{printed}");
    for stem in ["00-b_tilde=0.1", "01-b_tilde=10"] {
        let report =
            basins::study::census::CensusReport::load(&out.join(format!("census-{stem}.json")))
                .unwrap();
        assert_eq!(report.samples, 20);
    }
    let csv = std::fs::read_to_string(out.join("fractions.csv")).unwrap();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (p, lo, hi) = (
            f[5].parse::<f64>().unwrap(),
            f[6].parse::<f64>().unwrap(),
            f[7].parse::<f64>().unwrap(),
        );
        assert!(lo <= p && p <= hi, "{line}");
    }
}

#[test]
fn continue_refuses_bad_series_before_any_run() {
    for (args, says) in [
        (
            vec!["--vary", "damping=1,2"],
            "no protocol field named 'damping'",
        ),
        (vec!["--vary", "b_tilde=1,-1"], "must be positive"),
        (vec!["--vary", "dt_tilde=lin:0.1:9:3"], "dt_tilde"),
        (
            vec!["--vary", "b_tilde=1,2", "--movie", "m.mp4"],
            "name it .apng",
        ),
        (vec!["--vary", "b_tilde=1,2", "--pair", "0:5"], "--pair 0:5"),
        (
            vec![
                "--vary",
                "b_tilde=1,2",
                "--samples",
                "4",
                "--movie",
                "m.gif",
            ],
            "a census series",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_basins"))
            .arg("continue")
            .arg(scene_path())
            .args(&args)
            .args(["--out", &tempdir("continue-bad").display().to_string()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} ran");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

fn scene_path_static() -> &'static str {
    Box::leak(scene_path().into_boxed_str())
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("basins-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A census at large N meets thousands of packings: the heatmap draws the
/// states with most starts and stays a readable size; the matrix keeps all.
#[test]
fn a_tipping_heatmap_of_many_states_stays_bounded() {
    use basins::study::continuation::{Class, Level, StartLabel};
    let labels: Vec<StartLabel> = (0..3000)
        .map(|k| StartLabel {
            class: Some(Class::State(if k < 1000 { k % 7 } else { k })),
            determined: None,
        })
        .collect();
    let t = Tipping::between(
        "b_tilde",
        (0, "1".into()),
        (1, "2".into()),
        &labels,
        &labels,
        Level::Packing,
    )
    .unwrap();
    assert_eq!(t.classes.len(), 7 + 2000);
    let catalogue = Catalogue::new(&basins::model::System::new(6, Sizes::Bi).unwrap());
    let img = basins::render::series::tipping_figure(
        &t,
        basins::render::series::Colors {
            catalogue: &catalogue,
            darken_rattlers: false,
        },
    )
    .unwrap();
    assert!(
        img.width() < 1200 && img.height() < 1200,
        "{:?}",
        img.dimensions()
    );
}
