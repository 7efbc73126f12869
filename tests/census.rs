//! Known counts of the paper's Table I, and the census's bookkeeping.

use basins::engine::cpu::CpuEngine;
use basins::model::classify::Catalogue;
use basins::model::{Preset, Sizes, System};
use basins::study::census::{random_start, random_starts, run_census};

mod common;

use common::{run_quiet, with_quiet_control};

fn census(
    n: usize,
    sizes: Sizes,
    samples: usize,
    seed: u64,
) -> (basins::study::census::CensusReport, Catalogue) {
    let system = System::new(n, sizes).unwrap();
    let mut catalogue = Catalogue::new(&system);
    let report = with_quiet_control(|control| {
        run_census(
            &system,
            &Preset::Preview.protocol(),
            samples,
            seed,
            &CpuEngine::default(),
            &mut catalogue,
            control,
        )
    })
    .unwrap();
    (report, catalogue)
}

/// Table I: N = 3 monodisperse has one distinct MS packing with 4
/// polarizations and 3! permutations, 24 microstates.
#[test]
fn n3_monodisperse_has_one_packing_and_24_microstates() {
    let (report, catalogue) = census(3, Sizes::Mono, 300, 1);
    assert_eq!(report.distinct_packings.len(), 1, "{report}");
    assert_eq!(report.microstates_seen, 24, "{report}");
    assert_eq!(report.microstates_by_formula, 24.0);
    let p = &report.distinct_packings[0];
    assert_eq!(p.polarizations_total, 4);
    assert_eq!(p.rattlers, 0);
    // The densest packing of three equal disks in a square.
    assert!((p.phi_j - 0.6096448).abs() < 1e-6, "phi_J {}", p.phi_j);
    assert_eq!(catalogue.packings[0].permutations.len(), 6);
    // Every run is accounted for.
    let stable: usize = report.distinct_packings.iter().map(|p| p.count).sum();
    assert_eq!(stable + report.unstable + report.failed, report.samples);
    let total: f64 = report
        .distinct_packings
        .iter()
        .map(|p| p.fraction)
        .sum::<f64>()
        + (report.unstable + report.failed) as f64 / report.samples as f64;
    assert!((total - 1.0).abs() < 1e-12);
    // One packing seen ~300 times: nothing predicted unseen, and the text says so.
    let richness = report.richness.as_ref().expect("a richness estimate");
    assert_eq!((richness.observed, richness.samples), (1, stable));
    assert_eq!((richness.chao1, richness.unseen_mass), (1.0, 0.0));
    assert!(
        report.to_string().contains("Chao1: 1.0 distinct packings"),
        "{report}"
    );
}

/// Table I: N = 2 bidisperse has one packing with four microstates (4
/// polarizations, 1! 1! permutations).
#[test]
fn n2_bidisperse_has_one_packing_and_4_microstates() {
    let (report, _) = census(2, Sizes::Bi, 60, 7);
    assert_eq!(report.distinct_packings.len(), 1, "{report}");
    assert_eq!(report.microstates_seen, 4, "{report}");
    assert_eq!(report.distinct_packings[0].polarizations_total, 4);
    assert_eq!(report.failed + report.unstable, 0, "{report}");
}

/// A sample's start depends only on (seed, index): not on how many samples are drawn.
#[test]
fn random_streams_are_per_sample() {
    let a = random_start(4, 9, 17);
    let b = random_starts(4, 9, 10..20);
    assert_eq!(&b[7 * 8..8 * 8], a.as_slice());
    assert_ne!(random_start(4, 9, 18), a);
    assert!(a.iter().all(|c| (0.0..1.0).contains(c)));
}

/// The same census gives bit-identical results on one thread and on two.
#[test]
fn results_do_not_depend_on_thread_count() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = basins::model::Protocol {
        dphi: 3e-3,
        k_tol: 1e-18,
        ..Preset::Preview.protocol()
    };
    let initial = random_starts(3, 3, 0..12);
    let batch = basins::engine::Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let one = run_quiet(
        &CpuEngine {
            threads: Some(1),
            ..Default::default()
        },
        &batch,
    );
    let two = run_quiet(
        &CpuEngine {
            threads: Some(2),
            ..Default::default()
        },
        &batch,
    );
    assert_eq!(one, two);
    assert!(one.iter().all(Option::is_some));
}

/// A report says which states its unstable share is: here the one unstable
/// start of the 50,000-start N = 6 census (sample 34098, `quick`), a bent
/// chain of four disks between two walls whose backbone is empty.
#[test]
fn a_report_describes_its_unstable_states() {
    use basins::model::Status;
    use basins::study::analysis::ProfileOptions;
    use basins::study::census::{CensusSpec, report};
    use basins::study::records::SampleRecord;
    let spec = CensusSpec {
        n: 6,
        sizes: Sizes::Bi,
        protocol: Preset::Quick.protocol(),
        samples: 1,
        seed: 1,
        nudges: 0,
    };
    let chain = SampleRecord {
        effects: Default::default(),
        index: 0,
        status: Status::Jammed,
        phi: 0.6708364639282225,
        v_per_n: 1.342950872091471e-16,
        compression_steps: 1793,
        md_steps: 125926918,
        positions: vec![
            0.8449303171193622,
            0.15511834565508473,
            0.5347909506905745,
            0.155069684641866,
            0.597763887575564,
            0.84493030921019,
            0.2170975534041259,
            0.3489236540323992,
            0.7829024328344201,
            0.5220802093438727,
            0.2308020213469036,
            0.7829024429174047,
        ],
        nudged: Vec::new(),
    };
    let mut catalogue = Catalogue::new(&spec.system().unwrap());
    let r = report(&spec, &[chain], &mut catalogue, &ProfileOptions::default()).unwrap();
    assert_eq!((r.unstable, r.distinct_packings.len()), (1, 0));
    let u = &r.unstable_states[0];
    assert_eq!(u.index, 0);
    assert_eq!((u.contacts, u.backbone, u.rattlers), (7, 0, 6), "{u:?}");
    assert_eq!(u.lowest_mode, None);
    assert!(format!("{r}").contains("empty backbone"), "{r}");
}

/// The same runs classified at three spectrum tolerances: every report
/// states a spread below its tolerance and closest distinct pairs at or
/// above it; a looser tolerance never finds more packings, and never merges
/// backbones of different composition.
#[test]
fn spectrum_tolerance_sets_what_counts_as_one_packing() {
    let system = System::new(4, Sizes::Bi).unwrap();
    let at = |tol: f64| {
        let mut catalogue = Catalogue::new(&system).with_spectrum_tol(tol).unwrap();
        let report = with_quiet_control(|control| {
            run_census(
                &system,
                &Preset::Preview.protocol(),
                150,
                2,
                &CpuEngine::default(),
                &mut catalogue,
                control,
            )
        })
        .unwrap();
        (report, catalogue)
    };
    let (tight, _) = at(1e-12);
    let (default, catalogue) = at(basins::model::classify::SPECTRUM_TOL);
    let (loose, _) = at(0.5);
    for (report, tol) in [(&tight, 1e-12), (&default, 1e-6), (&loose, 0.5)] {
        let sep = report.spectra.as_ref().expect("spectra stated");
        assert_eq!(sep.tolerance, tol);
        assert!(sep.largest_spread < tol, "{report}");
        assert!(sep.closest.iter().all(|p| p.distance >= tol), "{report}");
        assert!(report.to_string().contains("closest distinct pairs"));
    }
    // Runs do land on one packing with a measurable spread.
    assert!(default.spectra.as_ref().unwrap().largest_spread > 0.0);
    let count = |r: &basins::study::census::CensusReport| r.distinct_packings.len();
    assert!(count(&tight) >= count(&default) && count(&default) >= count(&loose));
    let mut compositions: Vec<[usize; 2]> = catalogue
        .packings
        .iter()
        .map(|p| p.backbone_counts)
        .collect();
    compositions.sort();
    compositions.dedup();
    assert!(count(&loose) >= compositions.len(), "{loose}");
    // A tolerance that is not a relative difference is refused, by name.
    let err = Catalogue::new(&system).with_spectrum_tol(2.0).unwrap_err();
    assert!(err.to_string().contains("--spectrum-tol"), "{err}");
}

/// The report's accumulation curve and estimators, and `basins richness`
/// on it: a curve that ends at the count seen, estimators that agree with
/// the count when every packing was seen often, a shape-matched synthetic
/// population of the size seen, the PNG and the JSON.
#[test]
fn richness_reads_the_census_curve_and_checks_its_estimators() {
    let (report, _) = census(4, Sizes::Bi, 400, 3);
    let ms: usize = report.distinct_packings.iter().map(|p| p.count).sum();
    let seen = report.distinct_packings.len();
    let curve = &report.accumulation;
    // Twenty points or more: one every `step` MS samples, and the last.
    let step = basins::study::census::accumulation_step(ms);
    assert!(step >= 1 && ms / step >= 20, "{step}");
    assert_eq!(curve.len(), ms.div_ceil(step), "{curve:?}");
    assert_eq!(*curve.last().unwrap(), (ms, seen));
    assert!(
        curve
            .windows(2)
            .all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1)
    );
    let estimates = report.estimates.as_ref().expect("estimates");
    assert_eq!((estimates.observed, estimates.samples), (seen, ms));

    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("richness");
    std::fs::create_dir_all(&dir).unwrap();
    let census_path = dir.join("c4.json");
    report.save_json(&census_path).unwrap();
    let (png, json) = (dir.join("acc.png"), dir.join("r.json"));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .arg("richness")
        .arg("--census")
        .arg(&census_path)
        .args(["--replicates", "8", "--reference", "6", "--plot"])
        .arg(&png)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("jackknife 2"), "{stdout}");
    let out: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let population = &out["populations"][0];
    assert_eq!(population["shape_matched"], true);
    // N = 4 has six packings, the rarest at P ~ 0.005: the matched
    // population is about the size seen, and on it no estimator is far off
    // while the observed count can only fall short.
    let classes = population["classes"].as_u64().unwrap() as usize;
    assert!((seen..=seen + 3).contains(&classes), "{population}");
    for check in population["checks"].as_array().unwrap() {
        let ratio = check["mean_over_truth"].as_f64().unwrap();
        assert!((ratio - 1.0).abs() < 0.35, "{check}");
        if check["estimator"] == "observed" {
            assert!(ratio <= 1.0, "{check}");
        }
    }
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), basins::plots::ACCUMULATION_SIZE);
    assert!(img.pixels().filter(|p| p.0 != [255, 255, 255]).count() > 5_000);
}
