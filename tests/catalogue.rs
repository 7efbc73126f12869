//! `Catalogue::merge` and `basins catalogue merge`: joining two catalogues
//! gives what classifying both sets of runs into one catalogue gives, the
//! first catalogue's numbers never move, and mismatched catalogues are
//! refused.

mod common;

use std::process::Command;

use basins::engine::Batch;
use basins::engine::cpu::CpuEngine;
use basins::model::classify::{Catalogue, classify_runs, spectrum_distance};
use basins::model::sampling::random_starts;
use basins::model::{Preset, RunResult, Sizes, System};
use common::run_quiet;

/// N = 6 bi runs from census streams `range` of seed 7 under `quick`.
fn runs(system: &System, range: std::ops::Range<u64>) -> Vec<Option<RunResult>> {
    let protocol = Preset::Quick.protocol();
    let initial = random_starts(system.n(), 7, range);
    let batch = Batch {
        system,
        protocol: &protocol,
        initial: &initial,
    };
    run_quiet(&CpuEngine::default(), &batch)
}

fn catalogue_of(system: &System, runs: &[Option<RunResult>]) -> Catalogue {
    let mut catalogue = Catalogue::new(system);
    classify_runs(&mut catalogue, runs);
    catalogue
}

#[test]
fn merging_two_catalogues_is_classifying_both_runs_into_one() {
    let system = System::new(6, Sizes::Bi).unwrap();
    let (first, second) = (runs(&system, 0..40), runs(&system, 40..80));
    let (a, b) = (
        catalogue_of(&system, &first),
        catalogue_of(&system, &second),
    );
    let mut together = a.clone();
    classify_runs(&mut together, &second);
    assert!(
        together.packings.len() > a.packings.len()
            && together.packings.len() < a.packings.len() + b.packings.len(),
        "the runs overlap in part: {} + {} -> {}",
        a.packings.len(),
        b.packings.len(),
        together.packings.len()
    );

    let mut joined = a.clone();
    let merged = joined.merge(&b).unwrap();
    assert_eq!(merged.len(), b.packings.len());
    assert_eq!(joined.packings.len(), together.packings.len());
    assert_eq!(joined.microstates.len(), together.microstates.len());
    // The first catalogue's numbers stay; the new packings come in the
    // order classification met them.
    for (p, q) in joined.packings.iter().zip(&together.packings) {
        assert_eq!(p.backbone_counts, q.backbone_counts);
        assert!(spectrum_distance(&p.spectrum, &q.spectrum) < 1e-9);
        assert_eq!(p.polarizations.len(), q.polarizations.len());
    }
    for (p, q) in joined.packings.iter().zip(&a.packings) {
        assert_eq!((&p.reference, &p.spectrum), (&q.reference, &q.spectrum));
    }
    // Each packing of `b` went to one with its backbone and spectrum.
    for m in &merged {
        let (from, into) = (&b.packings[m.from], &joined.packings[m.into]);
        assert_eq!(from.backbone_counts, into.backbone_counts);
        assert!(spectrum_distance(&from.spectrum, &into.spectrum) < joined.spectrum_tol);
        assert_eq!(m.new, m.into >= a.packings.len());
    }
    let new = merged.iter().filter(|m| m.new).count();
    assert_eq!(a.packings.len() + new, joined.packings.len());
    joined.check().unwrap();

    // Merging a catalogue into itself adds nothing.
    let mut again = joined.clone();
    let merged = again.merge(&joined).unwrap();
    assert!(merged.iter().all(|m| !m.new && m.into == m.from));
    assert_eq!(again.microstates, joined.microstates);
}

#[test]
fn mismatched_catalogues_are_refused() {
    let six = catalogue_of(&System::new(6, Sizes::Bi).unwrap(), &[]);
    let four = catalogue_of(&System::new(4, Sizes::Bi).unwrap(), &[]);
    let err = six.clone().merge(&four).unwrap_err().to_string();
    assert!(
        err.contains("N = 4 bi") && err.contains("N = 6 bi"),
        "{err}"
    );
    let mono = catalogue_of(&System::new(6, Sizes::Mono).unwrap(), &[]);
    assert!(six.clone().merge(&mono).is_err());
    let loose = Catalogue::new(&System::new(6, Sizes::Bi).unwrap())
        .with_spectrum_tol(1e-4)
        .unwrap();
    let err = six.clone().merge(&loose).unwrap_err().to_string();
    assert!(err.contains("spectrum tolerance"), "{err}");
}

#[test]
fn the_command_joins_files_and_refuses_overwriting_an_input() {
    let dir = std::env::temp_dir().join(format!("basins-catalogue-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let system = System::new(6, Sizes::Bi).unwrap();
    let (a, b) = (
        catalogue_of(&system, &runs(&system, 0..30)),
        catalogue_of(&system, &runs(&system, 30..60)),
    );
    let (pa, pb) = (dir.join("a.json"), dir.join("b.json"));
    a.save(&pa).unwrap();
    b.save(&pb).unwrap();
    let out = dir.join("joined.json");
    let report = dir.join("report.json");
    let run = Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(["catalogue", "merge"])
        .args([&pa, &pb])
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let joined = Catalogue::load(&out).unwrap();
    let mut expected = a.clone();
    expected.merge(&b).unwrap();
    assert_eq!(joined.packings.len(), expected.packings.len());
    assert_eq!(joined.microstates, expected.microstates);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(report["packings"], joined.packings.len());
    assert_eq!(report["inputs"][1]["packings"], b.packings.len());
    // Every packing listed with its polarizations and symmetry order, and
    // the per-packing formula summing to the catalogue's.
    let by_packing = report["by_packing"].as_array().unwrap();
    assert_eq!(by_packing.len(), joined.packings.len());
    let mut formula = 0.0;
    for (id, p) in by_packing.iter().enumerate() {
        let pol = p["polarizations"].as_u64().unwrap() as usize;
        assert_eq!(pol, joined.symmetric_polarizations(id));
        assert_eq!(p["symmetry_order"].as_u64().unwrap() as usize * pol, 8);
        let seen = joined
            .microstates
            .iter()
            .filter(|m| m.packing == id)
            .count();
        assert_eq!(p["microstates_seen"], seen);
        formula += p["microstates_by_formula"].as_f64().unwrap();
    }
    assert_eq!(formula, joined.microstates_by_formula());
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains(&format!("joined: {} packings", joined.packings.len())),
        "{stdout}"
    );

    let refused = Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(["catalogue", "merge"])
        .args([&pa, &pb])
        .arg("--out")
        .arg(&pa)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("is an input and an output"));
    assert_eq!(Catalogue::load(&pa).unwrap(), a, "the input is untouched");
    std::fs::remove_dir_all(&dir).unwrap();
}
