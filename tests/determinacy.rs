//! Determinacy end to end: nudged runs in maps, censuses and accuracy
//! tables, on the CPU engine and the GPU engine (lavapipe in CI), records
//! that resume with their nudges, and `diff` of two maps.

use std::sync::{Arc, Mutex};

use basins::engine::Engine;
use basins::engine::cpu::CpuEngine;
use basins::model::Preset;
use basins::model::Protocol;
use basins::model::classify::{Catalogue, Outcome};
use basins::model::nudge::{self, NudgeScope};
use basins::scene::Scene;
use basins::study::census::{CensusRun, CensusSpec, Shard, read_records, run_resumable};
use basins::study::diff::{DiffClass, DiffSide, diff};
use basins::study::map::{BasinMap, MapRun, compute_map, compute_map_resumable};
use basins::study::records::RecordsLayout;

mod common;

use common::recording::RecordingEngine;

/// The Fig. 2 slice at `b_tilde`, `quick`, `width x height` over `window`.
fn fig2(b_tilde: f64, window: [f64; 4], width: u32, height: u32, nudges: u32) -> Scene {
    let mut scene = common::slice::paper(width);
    scene.protocol = Preset::Quick.protocol();
    scene.protocol.b_tilde = b_tilde;
    scene.slice.window = window;
    scene.slice.height = height;
    scene.slice.nudges = nudges;
    scene
}

/// One column of the 16 x 16 Fig. 2 grid at `b_tilde = 0.01` (x = 0.28125,
/// y = 0.21875 ... 0.46875) that runs along a boundary between two
/// microstates: 4 of its 5 pixels were undetermined with 4 nudges when
/// this test was written.
fn weak_damping_column(nudges: u32) -> Scene {
    fig2(0.01, [0.25, 0.3125, 0.1875, 0.5], 1, 5, nudges)
}

fn map_on(engine: &dyn Engine, scene: &Scene) -> BasinMap {
    common::with_quiet_control(|c| compute_map(scene, engine, Catalogue::new(&scene.system), c))
        .unwrap()
}

fn undetermined(map: &BasinMap) -> usize {
    map.summary().undetermined.expect("a map with nudges").count
}

#[test]
fn a_determined_slice_stays_determined() {
    let scene = fig2(1.0, [0.0, 1.0, 0.0, 1.0], 5, 5, 2);
    let map = map_on(&CpuEngine::default(), &scene);
    let s = map.summary();
    assert_eq!(s.finished, 25);
    assert_eq!(undetermined(&map), 0, "{:?}", s.undetermined);
    for p in &map.pixels {
        let d = p.determinacy.expect("every finished pixel is judged");
        assert_eq!((d.runs, d.outcomes), (3, 1));
    }
    // The nudges change nothing of the map itself: same outcomes and
    // numbers as without them.
    let plain = map_on(
        &CpuEngine::default(),
        &Scene {
            slice: basins::scene::Slice {
                nudges: 0,
                ..scene.slice.clone()
            },
            ..scene.clone()
        },
    );
    for (a, b) in map.pixels.iter().zip(&plain.pixels) {
        assert_eq!(a.outcome, b.outcome);
        assert_eq!(a.run, b.run);
        assert!(b.determinacy.is_none());
    }
    assert!(plain.summary().undetermined.is_none());
}

#[test]
fn a_weak_damping_boundary_yields_undetermined_pixels() {
    let map = map_on(&CpuEngine::default(), &weak_damping_column(4));
    let k = undetermined(&map);
    assert!(k >= 2, "only {k} of 5 boundary pixels undetermined");
    for p in &map.pixels {
        let d = p.determinacy.unwrap();
        assert_eq!(d.runs, 5);
        assert_eq!(d.determined(), d.outcomes == 1);
        assert!(d.outcomes <= 5);
    }
    // The CSV says the same per pixel.
    let mut csv = Vec::new();
    map.write_csv_to(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let zeros = text
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(14) == Some("0"))
        .count();
    assert_eq!(zeros, k);
}

#[test]
fn nudged_starts_follow_the_documented_pattern_in_the_batch() {
    let log = Arc::new(Mutex::new(Vec::new()));
    let engine = RecordingEngine {
        inner: Box::new(CpuEngine::default()),
        log: Arc::clone(&log),
    };
    let scene = fig2(1.0, [0.0, 1.0, 0.0, 1.0], 2, 1, 3);
    map_on(&engine, &scene);
    let batches = log.lock().unwrap();
    assert_eq!(batches.len(), 1, "nudged runs share the pixels' batch");
    let initial = &batches[0].initial;
    let w = 6;
    assert_eq!(initial.len(), 2 * 4 * w);
    for pixel in 0..2u32 {
        let own = scene
            .slice
            .initial_condition(scene.slice.pixel_start(pixel, 0));
        let group = &initial[pixel as usize * 4 * w..(pixel as usize + 1) * 4 * w];
        assert_eq!(&group[..w], &own[..]);
        for j in 1..=3 {
            let expected = nudge::nudge(&own, j, 3, 1e-15, NudgeScope::All);
            assert_eq!(&group[j * w..(j + 1) * w], &expected[..], "nudge {j}");
            // Every coordinate moved, by 1e-15 up to rounding.
            for (a, b) in expected.iter().zip(&own) {
                assert!(((a - b).abs() - 1e-15).abs() < 2.3e-16, "{a} {b}");
            }
        }
    }
}

#[test]
fn nudged_runs_are_identical_on_cpu_and_gpu_f64() {
    let Some(ctx) = common::f64_context() else {
        return;
    };
    let gpu = common::gpu_engine(&ctx, Default::default());
    let (cpu_log, gpu_log) = (
        Arc::new(Mutex::new(Vec::new())),
        Arc::new(Mutex::new(Vec::new())),
    );
    let cpu = RecordingEngine {
        inner: Box::new(CpuEngine::default()),
        log: Arc::clone(&cpu_log),
    };
    let gpu = RecordingEngine {
        inner: Box::new(gpu),
        log: Arc::clone(&gpu_log),
    };
    let scene = fig2(1.0, [0.0, 1.0, 0.0, 1.0], 3, 3, 2);
    let a = map_on(&cpu, &scene);
    let b = map_on(&gpu, &scene);
    // The same starts, bit for bit, on both engines.
    assert_eq!(
        cpu_log.lock().unwrap()[0].initial,
        gpu_log.lock().unwrap()[0].initial
    );
    // A determined slice: the same verdict and the same final configuration.
    let side_a = DiffSide::of_map("cpu", &a);
    let side_b = DiffSide::of_map("gpu", &b);
    let d = diff(&side_a, &side_b).unwrap();
    assert_eq!(d.unchanged.count, 9, "{d}");
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        assert_eq!(p.determinacy, q.determinacy);
        assert!(p.determinacy.unwrap().determined());
    }
}

#[test]
fn map_records_with_nudges_resume_to_the_same_csv() {
    let scene = fig2(1.0, [0.0, 1.0, 0.0, 1.0], 3, 2, 2);
    let dir = std::env::temp_dir().join(format!("basins-det-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("map.jsonl");
    let _ = std::fs::remove_file(&path);
    let whole = map_on(&CpuEngine::default(), &scene);
    let run = |records: &std::path::Path| {
        common::with_quiet_control(|c| {
            compute_map_resumable(
                &scene,
                &CpuEngine::default(),
                Catalogue::new(&scene.system),
                c,
                &MapRun {
                    records: Some(records),
                    batch: 2,
                    resumed: None,
                    ..Default::default()
                },
            )
        })
        .unwrap()
    };
    run(&path);
    // A kill after the first batch: header and two records remain.
    let text = std::fs::read_to_string(&path).unwrap();
    let kept: Vec<&str> = text.lines().take(3).collect();
    assert!(kept[1].contains("\"nudged\""), "{}", kept[1]);
    std::fs::write(&path, kept.join("\n") + "\n").unwrap();
    let resumed = run(&path);
    let csv = |m: &BasinMap| {
        let mut b = Vec::new();
        m.write_csv_to(&mut b).unwrap();
        b
    };
    assert_eq!(csv(&resumed), csv(&whole));
    // A records file of another nudge count is refused, naming it.
    let header: basins::study::map::MapRecordsHeader =
        serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(header.nudges(), 2);
    let mut other = scene.clone();
    other.slice.nudges = 1;
    let e = common::with_quiet_control(|c| {
        compute_map_resumable(
            &other,
            &CpuEngine::default(),
            Catalogue::new(&other.system),
            c,
            &MapRun {
                records: Some(&path),
                batch: 2,
                resumed: None,
                ..Default::default()
            },
        )
    })
    .unwrap_err();
    assert!(e.to_string().contains("different map"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_census_with_nudges_counts_its_undetermined_starts() {
    let spec = CensusSpec {
        n: 3,
        sizes: basins::model::Sizes::Mono,
        protocol: Protocol {
            b_tilde: 0.01,
            ..Preset::Quick.protocol()
        },
        samples: 24,
        seed: 3,
        nudges: 2,
    };
    let dir = std::env::temp_dir().join(format!("basins-det-census-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("census.jsonl");
    let _ = std::fs::remove_file(&path);
    let records = common::with_quiet_control(|c| {
        run_resumable(
            &CensusRun {
                spec: &spec,
                shard: Shard::WHOLE,
                records: Some(&path),
                batch: 8,
            },
            &CpuEngine::default(),
            c,
            &mut |_| {},
        )
    })
    .unwrap();
    let (_, on_file) = read_records(&path).unwrap();
    assert_eq!(on_file, records);
    assert!(records.iter().all(|r| r.nudged.len() == 2));
    let mut catalogue = Catalogue::new(&spec.system().unwrap());
    let report =
        basins::study::census::report(&spec, &records, &mut catalogue, &Default::default())
            .unwrap();
    let u = report.undetermined.expect("a census with nudges");
    assert_eq!(u.of, 24);
    // Recount from the records: a start is undetermined when its nudged
    // runs end elsewhere.
    let system = spec.system().unwrap();
    let by_hand = records
        .iter()
        .filter(|r| {
            !basins::study::determinacy::of_runs(
                &system,
                &r.run(),
                &r.nudged_runs(),
                basins::model::Precision::F64,
            )
            .determined()
        })
        .count();
    assert_eq!(u.count, by_hand);
    let in_packings: usize = report
        .distinct_packings
        .iter()
        .map(|p| p.undetermined.unwrap())
        .sum();
    assert!(in_packings <= u.count);
    assert!(
        report
            .to_string()
            .contains("undetermined starts (2 nudges each)")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn diff_of_a_map_with_itself_changes_nothing_and_of_two_dampings_matches_a_count() {
    let window = [0.0, 1.0, 0.0, 1.0];
    let a = map_on(&CpuEngine::default(), &fig2(1.0, window, 6, 6, 0));
    let b = map_on(&CpuEngine::default(), &fig2(0.1, window, 6, 6, 0));
    let same = diff(&DiffSide::of_map("a", &a), &DiffSide::of_map("a", &a)).unwrap();
    assert_eq!(same.unchanged.count, 36);
    assert_eq!(same.changed.count, 0);
    let d = diff(&DiffSide::of_map("b1", &a), &DiffSide::of_map("b0.1", &b)).unwrap();
    // The count by another route: both maps classified into one shared
    // catalogue, where one microstate is one final configuration.
    let mut shared = Catalogue::new(&a.scene.system);
    let runs = |m: &BasinMap| -> Vec<Option<basins::model::RunResult>> {
        m.pixels.iter().map(|p| p.run.clone()).collect()
    };
    let oa = basins::model::classify::classify_runs(&mut shared, &runs(&a));
    let ob = basins::model::classify::classify_runs(&mut shared, &runs(&b));
    let by_hand = oa
        .iter()
        .zip(&ob)
        .filter(|(x, y)| match (x.0, y.0) {
            (Outcome::Stable { id: i, .. }, Outcome::Stable { id: j, .. }) => i != j,
            (Outcome::Stable { .. }, _) | (_, Outcome::Stable { .. }) => true,
            _ => false,
        })
        .count();
    assert_eq!(d.changed.count, by_hand, "{d}");
    assert!(by_hand > 0, "two dampings of Fig. 2 differ somewhere");
    // Without nudges every change is of unknown determinacy.
    assert_eq!(d.changed_unknown.count, by_hand);
    assert!(d.classes.iter().all(|c| *c != DiffClass::NotCompared));

    // Through the CSV, as `basins diff` reads it: the same counts.
    let dir = std::env::temp_dir().join(format!("basins-det-diff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (pa, pb) = (dir.join("a.csv"), dir.join("b.csv"));
    a.write_csv_with_header(&pa, &a.provenance(basins::model::Precision::F64))
        .unwrap();
    b.write_csv_with_header(&pb, &b.provenance(basins::model::Precision::F64))
        .unwrap();
    let from_csv = diff(
        &DiffSide::read_csv(&pa).unwrap(),
        &DiffSide::read_csv(&pb).unwrap(),
    )
    .unwrap();
    assert_eq!(from_csv.classes, d.classes);
    // A CSV of another slice is refused, naming both files.
    let c = map_on(
        &CpuEngine::default(),
        &fig2(1.0, [0.0, 0.5, 0.0, 0.5], 6, 6, 0),
    );
    let pc = dir.join("c.csv");
    c.write_csv_with_header(&pc, &c.provenance(basins::model::Precision::F64))
        .unwrap();
    let e = diff(
        &DiffSide::read_csv(&pa).unwrap(),
        &DiffSide::read_csv(&pc).unwrap(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not the same slice"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn diff_splits_changes_by_determinacy() {
    // The weak-damping column against itself at another preset: a change
    // where either side is undetermined is round-off, never protocol.
    let a = map_on(&CpuEngine::default(), &weak_damping_column(2));
    let mut other = weak_damping_column(2);
    other.protocol = Protocol {
        b_tilde: 0.01,
        ..Preset::Escape.protocol()
    };
    let b = map_on(&CpuEngine::default(), &other);
    let d = diff(
        &DiffSide::of_map("quick", &a),
        &DiffSide::of_map("escape", &b),
    )
    .unwrap();
    for (k, class) in d.classes.iter().enumerate() {
        let (da, db) = (
            a.pixels[k].determinacy.unwrap().determined(),
            b.pixels[k].determinacy.unwrap().determined(),
        );
        match class {
            DiffClass::ChangedDetermined => assert!(da && db),
            DiffClass::ChangedUndetermined => assert!(!da || !db),
            DiffClass::Unchanged => {}
            other => panic!("pixel {k}: {other:?} with nudges on both sides"),
        }
    }
    let both = (0..5)
        .filter(|&k| {
            a.pixels[k].determinacy.unwrap().determined()
                && b.pixels[k].determinacy.unwrap().determined()
        })
        .count();
    assert_eq!(d.determined_in_both, Some(both));
}

#[test]
fn accuracy_floor_is_the_references_undetermined_share() {
    use basins::study::accuracy::{AccuracyJob, Setting, StartsSource, run};
    let scene = weak_damping_column(0);
    let starts = StartsSource::Slice(Box::new(scene.clone()))
        .build(0.01)
        .unwrap();
    // A cheap stand-in for the reference (the test is of the bookkeeping).
    let reference = scene.protocol;
    let fast = Protocol {
        b_tilde: 0.01,
        ..Preset::Fast.protocol()
    };
    let report = run(&AccuracyJob {
        title: starts.title,
        starts: starts.info,
        system: &starts.system,
        initial: &starts.initial,
        reference,
        grid: vec![Setting::new("fast", basins::model::Precision::F64, fast)],
        halving_stride: 0,
        backend: basins::backend::BackendChoice::Cpu,
        threads: None,
        log: &|_| {},
        nudges: 4,
    })
    .unwrap();
    // The floor is what a map of the same starts with the same nudges says.
    let map = map_on(&CpuEngine::default(), &weak_damping_column(4));
    let floor = report.floor.expect("nudged reference");
    assert_eq!(floor.count, undetermined(&map));
    let row = &report.rows[0];
    let determined: Vec<usize> = (0..5)
        .filter(|&k| map.pixels[k].determinacy.unwrap().determined())
        .collect();
    let differ_det = row
        .differing
        .iter()
        .filter(|k| determined.contains(k))
        .count();
    if determined.is_empty() {
        assert!(row.differ_determined.is_nan());
    } else {
        assert_eq!(
            row.differ_determined,
            differ_det as f64 / determined.len() as f64
        );
    }
    assert!(report.to_markdown().contains("differ (det.)"));
}

#[test]
fn the_cli_diffs_and_measures_what_map_wrote() {
    let bin = env!("CARGO_BIN_EXE_basins");
    let dir = std::env::temp_dir().join(format!("basins-det-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&str]| {
        let out = std::process::Command::new(bin)
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let grid = [
        "--preset",
        "quick",
        "--width",
        "3",
        "--height",
        "3",
        "--nudges",
        "1",
        "--backend",
        "cpu",
    ];
    for (b, name) in [("1", "a"), ("0.1", "b")] {
        let mut args = vec!["map", "--b-tilde", b, "-o"];
        let png = format!("{name}.png");
        let csv = format!("{name}.csv");
        args.extend([png.as_str(), "--data", csv.as_str()]);
        args.extend(grid);
        let (code, out, err) = run(&args);
        assert_eq!(code, Some(0), "{out}\n{err}");
        assert!(out.contains("undetermined: "), "{out}");
        assert!(out.contains("S_bb"), "{out}");
    }
    let (code, out, err) = run(&["diff", "a.csv", "b.csv", "-o", "d.png", "--json", "d.json"]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(out.contains("9 pixels compared"), "{out}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("d.json")).unwrap()).unwrap();
    let changed = json["changed"]["count"].as_u64().unwrap();
    let split = json["changed_determined"]["count"].as_u64().unwrap()
        + json["changed_undetermined"]["count"].as_u64().unwrap();
    assert_eq!(
        changed, split,
        "with nudges on both sides every change is judged"
    );
    let img = image::open(dir.join("d.png")).unwrap();
    assert!(img.width() > 200 && img.height() > 200);

    let (code, out, err) = run(&[
        "measure",
        "--preset",
        "quick",
        "--width",
        "2",
        "--height",
        "2",
        "--eps",
        "1e-12,0.25",
        "--directions",
        "2",
        "--backend",
        "cpu",
        "-o",
        "m.json",
        "--plot",
        "m.png",
    ]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("m.json")).unwrap()).unwrap();
    assert_eq!(m["points"].as_array().unwrap().len(), 2);
    assert_eq!(m["points"][0]["uncertain"]["of"], 4);
    assert!(dir.join("m.png").exists());

    // Refusals name what is wrong.
    std::fs::write(dir.join("bare.csv"), "col,row\n0,0\n").unwrap();
    let (code, _, err) = run(&["diff", "a.csv", "bare.csv"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("bare.csv") && err.contains("# system"),
        "{err}"
    );
    let (code, _, err) = run(&[
        "measure",
        "--width",
        "2",
        "--height",
        "2",
        "--eps=-1",
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(2));
    assert!(err.contains("-1 is not a positive number"), "{err}");
    let (code, _, err) = run(&["map", "--nudges", "65", "--width", "2", "--height", "2"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("65 nudged runs"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
