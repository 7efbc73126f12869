//! The figures: each writes a PNG of the stated size with something drawn on
//! it, fig4's fit recovers a known exponent, and empty input is refused.
//!
//! Inputs are synthetic (Gamma-distributed distances, made-up Method 1
//! shells) except the gallery's catalogue and the report they are grafted on,
//! which come from a six-sample N = 3 census with a loose protocol. The PNGs
//! stay in `$CARGO_TARGET_TMPDIR/plots` for looking at.

use std::path::PathBuf;
use std::sync::OnceLock;

use basins::engine::cpu::CpuEngine;
use basins::error::BasinsError;
use basins::model::classify::{Catalogue, Microstate};
use basins::model::{Sizes, System};
use basins::plots;
use basins::study::analysis::{Method1, Profile, ProfileOptions, Shell, core_volume};
use basins::study::census::{CensusReport, run_census};
use basins::study::rattlers::{AlignedRun, RattlerSnapshots};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Gamma};

mod common;

use common::protocols::preview_coarse as loose;
use common::with_quiet_control;

fn out(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plots");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    path
}

/// A real (tiny) census and its catalogue: N = 3 monodisperse, six starts.
fn base() -> &'static (CensusReport, Catalogue) {
    static BASE: OnceLock<(CensusReport, Catalogue)> = OnceLock::new();
    BASE.get_or_init(|| {
        let system = System::new(3, Sizes::Mono).unwrap();
        let mut catalogue = Catalogue::new(&system);
        let report = with_quiet_control(|control| {
            run_census(
                &system,
                &loose(),
                6,
                1,
                &CpuEngine::default(),
                &mut catalogue,
                control,
            )
        })
        .unwrap();
        assert!(!report.distinct_packings.is_empty(), "{report}");
        (report, catalogue)
    })
}

/// A report of `n` disks whose packings `(P_n, k, theta)` have Gamma(k, theta)
/// distances, grafted on the real report so that every other field is sound.
fn synthetic(
    n: usize,
    b_tilde: f64,
    packings: &[(f64, f64, f64)],
    samples: usize,
    seed: u64,
) -> CensusReport {
    let mut report = base().0.clone();
    let template = report.distinct_packings[0].clone();
    let options = ProfileOptions::default();
    let mut rng = StdRng::seed_from_u64(seed);
    report.n = n;
    report.sizes = "bi".into();
    report.samples = samples;
    report.protocol.b_tilde = b_tilde;
    report.distinct_packings = packings
        .iter()
        .enumerate()
        .map(|(id, &(p, k, theta))| {
            let count = (p * samples as f64).round() as usize;
            let gamma = Gamma::new(k, theta).unwrap();
            let distances: Vec<f64> = (0..count).map(|_| gamma.sample(&mut rng)).collect();
            let mut pc = template.clone();
            pc.id = id;
            pc.count = count;
            pc.fraction = count as f64 / samples as f64;
            pc.phi_j = 0.78 + 0.01 * id as f64;
            pc.profile = Profile::method2(&distances, samples, n, 2 * n, 8.0 * 24.0, &options);
            pc
        })
        .collect();
    report.average_profile = Profile::average(
        report
            .distinct_packings
            .iter()
            .map(|p| (p.fraction, &p.profile)),
        n,
        &options,
    );
    report
}

fn n4() -> CensusReport {
    synthetic(
        4,
        1.0,
        &[
            (0.42, 9.0, 0.03),
            (0.27, 8.0, 0.035),
            (0.15, 10.0, 0.03),
            (0.1, 7.0, 0.045),
            (0.06, 12.0, 0.025),
            // A rare packing: three runs, lone bins.
            (0.00015, 9.0, 0.03),
        ],
        20_000,
        4,
    )
}

/// Method 1 around `packing`: full return up to `l_c`, then an exponential decay.
fn method1(packing: usize, l_c: f64, n: usize) -> Method1 {
    let points = 400;
    let shells = (0..16)
        .map(|k| {
            let l = 0.004 * 1.4f64.powi(k);
            let f_true = if l <= l_c {
                1.0
            } else {
                (-(l - l_c) / (2.0 * l_c)).exp()
            };
            let returned = (f_true * points as f64).round() as usize;
            let f = returned as f64 / points as f64;
            Shell {
                l,
                points,
                inside: points,
                returned,
                f,
                f_err: (f * (1.0 - f) / points as f64).sqrt(),
            }
        })
        .collect::<Vec<_>>();
    let l_c = shells
        .iter()
        .take_while(|s| s.returned == s.points)
        .last()
        .map(|s| s.l);
    Method1 {
        packing,
        microstate: Microstate {
            packing,
            polarization: 0,
            permutation: 0,
        },
        n,
        protocol: loose(),
        seed: 1,
        backend: "synthetic".into(),
        shells,
        l_c,
        v_c: l_c.map(|l| core_volume(n, l)),
    }
}

/// Pixels that are not (nearly) white, in the image and in its rows `rows`.
fn inked(path: &PathBuf, size: (u32, u32), rows: std::ops::Range<u32>) -> (usize, usize) {
    let img = image::open(path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), size, "{}", path.display());
    let mut all = 0;
    let mut part = 0;
    for (_, y, p) in img.enumerate_pixels() {
        if p.0.iter().any(|&c| c < 235) {
            all += 1;
            if rows.contains(&y) {
                part += 1;
            }
        }
    }
    (all, part)
}

fn empty_census() -> CensusReport {
    let mut report = base().0.clone();
    report.distinct_packings.clear();
    report.average_profile = Profile::average(std::iter::empty(), 3, &ProfileOptions::default());
    report
}

#[test]
fn log_points_drops_what_a_log_axis_cannot_show() {
    let kept = plots::log_points([
        (1.0, 2.0),
        (0.0, 1.0),
        (1.0, 0.0),
        (f64::NAN, 1.0),
        (2.0, f64::INFINITY),
        (-1.0, 1.0),
        (3.0, 4.0),
    ]);
    assert_eq!(kept, vec![(1.0, 2.0), (3.0, 4.0)]);
}

#[test]
fn figfands_draws_both_profiles() {
    let census = n4();
    // Method 1 for two packings and for one that the census lacks.
    let m1 = [
        method1(0, 0.05, 4),
        method1(4, 0.02, 4),
        method1(9, 0.01, 4),
    ];
    let path = out("figfands.png");
    plots::figfands(&census, &m1, &path).unwrap();
    let (h, w) = (plots::FIGFANDS_SIZE.1, plots::FIGFANDS_SIZE.0);
    let (all, top) = inked(&path, (w, h), 0..h / 2);
    assert!(top > 8_000, "top panel: {top} inked pixels");
    assert!(
        all - top > 6_000,
        "bottom panel: {} inked pixels",
        all - top
    );
}

#[test]
fn fig4_recovers_a_known_exponent() {
    let probabilities = [0.4, 0.25, 0.15, 0.1, 0.06, 0.04];
    let mut census = synthetic(4, 1.0, &probabilities.map(|p| (p, 9.0, 0.03)), 20_000, 5);
    let mut runs = Vec::new();
    for (k, p) in census.distinct_packings.iter_mut().enumerate() {
        p.fraction = probabilities[k];
        let mut m = method1(p.id, 0.05, 4);
        m.v_c = Some(2.5e-4 * p.fraction.powi(3));
        runs.push(m);
    }
    // A Method 1 run without a core and one of an unknown packing are left out.
    runs.push(Method1 {
        v_c: None,
        ..method1(0, 0.05, 4)
    });
    runs.push(method1(42, 0.05, 4));
    let path = out("fig4.png");
    let fits = plots::fig4(&census, &runs, &path)
        .unwrap()
        .expect("six points give a fit");
    // Points on an exact power law: every method finds it, r = 1.
    assert_eq!(fits.points, 6);
    assert_eq!(fits.fits.len(), 4);
    for fit in &fits.fits {
        assert!((fit.slope - 3.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.intercept - 2.5e-4f64.ln()).abs() < 1e-6, "{fit:?}");
    }
    assert!((fits.r - 1.0).abs() < 1e-12);
    let (all, _) = inked(&path, plots::FIG4_SIZE, 0..0);
    assert!(all > 5_000, "{all} inked pixels");

    // One point: a plot but no exponent; none: an error.
    let path = out("fig4-one.png");
    assert_eq!(plots::fig4(&census, &runs[..1], &path).unwrap(), None);
    assert!(path.exists());
    let path = out("fig4-none.png");
    assert!(matches!(
        plots::fig4(&census, &runs[6..7], &path),
        Err(BasinsError::Format(_))
    ));
    assert!(!path.exists());
}

/// `basins figure fig4 --json` prints every method's lambda on stdout (the
/// table goes to stderr), here on a noisy power law whose methods disagree
/// as theory says: RMA = OLS / |r|, inverse OLS = OLS / r^2.
#[test]
fn figure_fig4_json_reports_every_method() {
    let probabilities: Vec<f64> = (0..12).map(|k| 0.3 * 0.7f64.powi(k)).collect();
    let spec: Vec<(f64, f64, f64)> = probabilities.iter().map(|&p| (p, 9.0, 0.03)).collect();
    let mut census = synthetic(4, 1.0, &spec, 20_000, 7);
    let mut runs = Vec::new();
    for (k, p) in census.distinct_packings.iter_mut().enumerate() {
        p.fraction = probabilities[k];
        let mut m = method1(p.id, 0.05, 4);
        // A power law with a deterministic zigzag of two decades around it.
        let zigzag = if k % 2 == 0 { 100.0 } else { 0.01 };
        m.v_c = Some(1e-6 * p.fraction.powf(7.5) * zigzag);
        runs.push(m);
    }
    let census_path = out("fig4-cli-census.json");
    let method1_path = out("fig4-cli-method1.json");
    std::fs::write(&census_path, serde_json::to_string(&census).unwrap()).unwrap();
    std::fs::write(&method1_path, serde_json::to_string(&runs).unwrap()).unwrap();
    let png = out("fig4-cli.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(["figure", "fig4", "--census"])
        .arg(&census_path)
        .arg("--method1")
        .arg(&method1_path)
        .arg("-o")
        .arg(&png)
        .arg("--json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("reduced major axis"), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let fits = &report["fits"];
    let r = fits["r"].as_f64().unwrap();
    assert!(r > 0.0 && r < 0.99, "r = {r}");
    let slope = |method: &str| {
        let fit = fits["fits"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["method"] == method)
            .unwrap_or_else(|| panic!("no {method} in {fits}"));
        let [lo, hi] = [0, 1].map(|k| fit["interval"][k].as_f64().unwrap());
        let s = fit["slope"].as_f64().unwrap();
        assert!(lo <= s && s <= hi, "{method}: {s} outside {lo}..{hi}");
        s
    };
    let ols = slope("ols");
    assert!((slope("reduced_major_axis") - ols / r).abs() < 1e-9 * ols / r);
    assert!((slope("inverse_ols") - ols / (r * r)).abs() < 1e-9 * ols / (r * r));
    slope("orthogonal");
    assert_eq!(report["paper_slopes"][1].as_f64(), Some(7.5));
    assert!(png.exists());

    // --json belongs to fig4 alone.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(["figure", "fig3", "--census"])
        .arg(&census_path)
        .arg("-o")
        .arg(out("fig3-cli.png"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--json is for fig4"));
}

#[test]
fn fig3_draws_profiles_and_their_collapse() {
    let census = n4();
    let path = out("fig3.png");
    plots::fig3(&census, &path).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), plots::PANELS_SIZE);
    let half = plots::PANELS_SIZE.0 / 2;
    let left = img
        .enumerate_pixels()
        .filter(|(x, _, p)| *x < half && p.0.iter().any(|&c| c < 235))
        .count();
    let right = img
        .enumerate_pixels()
        .filter(|(x, _, p)| *x >= half && p.0.iter().any(|&c| c < 235))
        .count();
    assert!(left > 8_000 && right > 8_000, "left {left}, right {right}");
}

#[test]
fn sn_and_fig5_draw_average_profiles_and_fits() {
    let by_n: Vec<CensusReport> = [
        (4, 9.0, 0.03),
        (6, 14.0, 0.03),
        (8, 18.0, 0.032),
        (10, 24.0, 0.03),
    ]
    .iter()
    .enumerate()
    .map(|(s, &(n, k, theta))| {
        synthetic(
            n,
            1.0,
            &[
                (0.5, k, theta),
                (0.3, k * 1.1, theta),
                (0.2, k * 0.9, theta * 1.1),
            ],
            10_000,
            s as u64,
        )
    })
    .collect();
    let path = out("sn.png");
    plots::sn(&by_n, &path).unwrap();
    let (all, _) = inked(&path, plots::PANELS_SIZE, 0..0);
    assert!(all > 15_000, "{all} inked pixels");

    let by_b: Vec<CensusReport> = [
        (0.01, 5.0, 0.07),
        (0.1, 6.0, 0.055),
        (1.0, 9.0, 0.03),
        (10.0, 12.0, 0.02),
    ]
    .iter()
    .enumerate()
    .map(|(s, &(b, k, theta))| {
        synthetic(
            4,
            b,
            &[(0.6, k, theta), (0.4, k, theta * 1.2)],
            10_000,
            10 + s as u64,
        )
    })
    .collect();
    let path = out("fig5.png");
    plots::fig5(&by_b, &path).unwrap();
    let (all, _) = inked(&path, plots::PANELS_SIZE, 0..0);
    assert!(all > 15_000, "{all} inked pixels");
}

#[test]
fn gallery_draws_every_packing_of_a_real_catalogue() {
    let (census, catalogue) = base();
    let path = out("gallery.png");
    plots::gallery(census, catalogue, &path).unwrap();
    let tiles = census.distinct_packings.len().min(plots::GALLERY_MAX_TILES);
    let cols = tiles.min(plots::GALLERY_COLUMNS) as u32;
    let rows = tiles.div_ceil(plots::GALLERY_COLUMNS) as u32;
    let size = (
        cols * plots::GALLERY_TILE + 20,
        rows * (plots::GALLERY_TILE + plots::GALLERY_CAPTION) + plots::GALLERY_HEADER + 10,
    );
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), size);
    // N = 3 monodisperse: three backbone disks (blue), no rattler (red).
    let blue = img
        .pixels()
        .filter(|p| p.0[2] > 150 && p.0[0] < 120)
        .count();
    let red = img
        .pixels()
        .filter(|p| p.0[0] > 180 && p.0[1] < 110)
        .count();
    assert!(blue > 3_000, "{blue} blue pixels");
    assert_eq!(red, 0);

    // Packings that the catalogue lacks are refused.
    let mut wrong = census.clone();
    wrong.distinct_packings[0].id = 99;
    assert!(matches!(
        plots::gallery(&wrong, catalogue, &out("gallery-wrong.png")),
        Err(BasinsError::Format(_))
    ));
}

#[test]
fn empty_or_degenerate_input_is_an_error_or_a_valid_plot() {
    let empty = empty_census();
    let catalogue = &base().1;
    let path = out("empty.png");
    assert!(matches!(
        plots::figfands(&empty, &[], &path),
        Err(BasinsError::Format(_))
    ));
    assert!(matches!(
        plots::fig3(&empty, &path),
        Err(BasinsError::Format(_))
    ));
    assert!(matches!(
        plots::fig4(&empty, &[method1(0, 0.05, 3)], &path),
        Err(BasinsError::Format(_))
    ));
    assert!(matches!(
        plots::gallery(&empty, catalogue, &path),
        Err(BasinsError::Format(_))
    ));
    assert!(matches!(plots::sn(&[], &path), Err(BasinsError::Format(_))));
    assert!(matches!(
        plots::fig5(&[], &path),
        Err(BasinsError::Format(_))
    ));
    assert!(!path.exists());

    // Profiles with no runs, NaN and a report without a Gamma fit still plot.
    let mut odd = n4();
    for p in &mut odd.distinct_packings[1..] {
        p.profile.counts.iter_mut().for_each(|c| *c = 0.0);
        p.profile.s.iter_mut().for_each(|s| *s = 0.0);
        p.profile.f.iter_mut().for_each(|f| *f = f64::NAN);
        p.profile.gamma = None;
    }
    odd.distinct_packings[0].profile.s[3] = f64::NAN;
    let mut flat = odd.clone();
    flat.n = 6;
    flat.average_profile.gamma = None;
    flat.average_profile
        .counts
        .iter_mut()
        .for_each(|c| *c = 0.0);
    let path = out("odd-figfands.png");
    plots::figfands(&odd, &[method1(1, 0.03, 4)], &path).unwrap();
    plots::fig3(&odd, &out("odd-fig3.png")).unwrap();
    plots::sn(&[odd.clone(), flat], &out("odd-sn.png")).unwrap();
    assert!(path.exists());

    // An unwritable path is an I/O error naming it.
    let bad = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("no-such-dir")
        .join("x.png");
    match plots::fig3(&odd, &bad) {
        Err(BasinsError::Io { path, .. }) => assert_eq!(path, bad),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

/// Many packings (N = 6 has 80): legends are capped, colours ramp by rank,
/// the gallery stops at its cap and stays readable.
#[test]
fn many_packings_cap_legends_and_the_gallery() {
    let packings: Vec<(f64, f64, f64)> = (0..120)
        .map(|k| {
            (
                0.2 * 0.95f64.powi(k),
                10.0 + (k % 7) as f64,
                0.03 + 0.0002 * k as f64,
            )
        })
        .collect();
    let census = synthetic(6, 1.0, &packings, 50_000, 8);
    let path = out("fig3-many.png");
    plots::fig3(&census, &path).unwrap();
    let (all, _) = inked(&path, plots::PANELS_SIZE, 0..0);
    assert!(all > 20_000, "{all} inked pixels");

    // A catalogue of 120 copies of the real packing stands in for N = 6's.
    let (real, catalogue) = base();
    let mut catalogue = catalogue.clone();
    catalogue.packings = vec![catalogue.packings[0].clone(); 120];
    let mut census = real.clone();
    census.distinct_packings = (0..120)
        .map(|id| {
            let mut p = real.distinct_packings[0].clone();
            p.id = id;
            p.fraction = 0.2 * 0.95f64.powi(id as i32);
            p
        })
        .collect();
    let path = out("gallery-many.png");
    plots::gallery(&census, &catalogue, &path).unwrap();
    let rows = plots::GALLERY_MAX_TILES.div_ceil(plots::GALLERY_COLUMNS) as u32;
    let size = (
        plots::GALLERY_COLUMNS as u32 * plots::GALLERY_TILE + 20,
        rows * (plots::GALLERY_TILE + plots::GALLERY_CAPTION) + plots::GALLERY_HEADER + 10,
    );
    assert_eq!(image::open(&path).unwrap().to_rgb8().dimensions(), size);
}

/// The appendix's Methods 1 and 2 figure: both panels drawn, a second
/// census (l over the backbone) adds its line, a packing the census lacks
/// or a Method 1 without shells is refused.
#[test]
fn methods_figure_draws_both_panels_and_refuses_what_it_cannot_draw() {
    let census = n4();
    let mut backbone_only = census.clone();
    backbone_only.distance_without_rattlers = true;
    let m1 = method1(1, 0.05, 4);
    let path = out("methods.png");
    plots::methods_with_rattlers(&[census.clone(), backbone_only], &m1, &path).unwrap();
    let (w, h) = plots::METHODS_SIZE;
    let (all, top) = inked(&path, (w, h), 0..h / 2);
    assert!(top > 8_000, "top panel: {top} inked pixels");
    assert!(
        all - top > 8_000,
        "bottom panel: {} inked pixels",
        all - top
    );
    // Green (the backbone-only census's line) is drawn.
    let img = image::open(&path).unwrap().to_rgb8();
    let green = img
        .pixels()
        .filter(|p| p.0[1] > 130 && p.0[0] < 90 && p.0[2] < 90)
        .count();
    assert!(green > 200, "{green} green pixels");

    let absent = out("methods-absent.png");
    assert!(matches!(
        plots::methods_with_rattlers(
            std::slice::from_ref(&census),
            &method1(42, 0.05, 4),
            &absent
        ),
        Err(BasinsError::Format(_))
    ));
    let mut bare = method1(1, 0.05, 4);
    bare.shells.clear();
    assert!(matches!(
        plots::methods_with_rattlers(std::slice::from_ref(&census), &bare, &absent),
        Err(BasinsError::Format(_))
    ));
    assert!(!absent.exists());
}

/// The rattler figure shades where the rattlers were, leaves the rest of the
/// box white and draws the backbone grey; no run is an error.
#[test]
fn rattler_figure_shades_the_cavities_the_rattlers_visited() {
    let system = System::new(4, Sizes::Bi).unwrap();
    // Two small disks (0, 1) in the backbone, large 2 a rattler in two
    // cavities, large 3 in the backbone; positions only need to be drawable.
    let reference = vec![0.2, 0.2, 0.8, 0.2, 0.25, 0.75, 0.75, 0.75];
    let run = |index: u64, x: f64, y: f64| {
        let mut positions = reference.clone();
        positions[4] = x;
        positions[5] = y;
        AlignedRun {
            index,
            positions,
            phi: 0.5,
            rattlers: vec![2],
        }
    };
    let mut runs: Vec<AlignedRun> = (0..30).map(|k| run(k, 0.2, 0.75)).collect();
    runs.push(run(30, 0.5, 0.45));
    let snapshots = RattlerSnapshots {
        packing: 3,
        n: 4,
        reference,
        phi_j: 0.5,
        backbone: vec![0, 1, 3],
        runs,
        unexplained: 0,
        max_backbone_offset: 1e-14,
    };
    let path = out("rattlers.png");
    plots::rattler_positions(&snapshots, &system, 0.31, &path).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), plots::RATTLERS_SIZE);
    // The box is drawn 30 px from the left, 66 from the top, 660 px a side.
    let side = plots::RATTLERS_SIZE.0 as f64 - 60.0;
    let pixel = |u: f64, v: f64| {
        *img.get_pixel(
            (30.0 + u * side) as u32 + 6,
            (66.0 + (1.0 - v) * side) as u32 + 6,
        )
    };
    let reddish = |p: image::Rgb<u8>| p.0[0] > 190 && p.0[1] < 200 && p.0[0] > p.0[1] + 40;
    assert!(reddish(pixel(0.2, 0.75)), "{:?}", pixel(0.2, 0.75));
    // The cavity one run of 31 visited is shaded too, lighter.
    let (busy, rare) = (pixel(0.2, 0.75), pixel(0.5, 0.45));
    assert!(reddish(rare), "{rare:?}");
    assert!(rare.0[1] > busy.0[1], "{rare:?} not lighter than {busy:?}");
    // Backbone grey; far from every disk white.
    let g = pixel(0.75, 0.75);
    assert!(g.0[0] > 150 && g.0[0] < 200 && g.0[2] > g.0[0], "{g:?}");
    assert_eq!(pixel(0.5, 0.97).0, [255, 255, 255]);

    let empty = RattlerSnapshots {
        runs: Vec::new(),
        ..snapshots
    };
    let none = out("rattlers-none.png");
    assert!(matches!(
        plots::rattler_positions(&empty, &system, 0.0, &none),
        Err(BasinsError::Format(_))
    ));
    assert!(!none.exists());
}

/// The S(l)-over-N figure fits power laws to `k` and `theta` with the
/// reports' sampling errors: from censuses drawn with the paper's laws
/// (`k = 6.5 sqrt(N)`, `theta = 0.05 N^(-1/4)`) at its seven N, the 95%
/// intervals hold the true exponents and exclude `k ~ N`.
#[test]
fn sn_fits_the_papers_power_laws_with_intervals() {
    let ns = [2usize, 4, 6, 8, 10, 12, 100];
    let reports: Vec<CensusReport> = ns
        .iter()
        .map(|&n| {
            let (k, theta) = (6.5 * (n as f64).sqrt(), 0.05 * (n as f64).powf(-0.25));
            synthetic(n, 1.0, &[(1.0, k, theta)], 400, 40 + n as u64)
        })
        .collect();
    let path = out("sn-laws.png");
    let laws = plots::sn(&reports, &path).unwrap();
    let (k, theta) = (laws.k.expect("a k law"), laws.theta.expect("a theta law"));
    assert!(k.admits(0.5) && !k.admits(1.0), "k: {k}");
    assert!(theta.admits(-0.25) && !theta.admits(0.0), "theta: {theta}");
    assert_eq!(k.points, 7);
    let (all, _) = inked(&path, plots::PANELS_SIZE, 0..0);
    assert!(all > 15_000, "{all} inked pixels");
    // Reports without errors (made before they were kept) plot, unfitted.
    let mut old = reports.clone();
    for r in &mut old {
        if let Some(g) = &mut r.average_profile.gamma {
            g.log_errors = None;
        }
    }
    let laws = plots::sn(&old, &out("sn-no-errors.png")).unwrap();
    assert!(laws.k.is_none() && laws.theta.is_none());
}
