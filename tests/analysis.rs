//! The paper's analysis: profiles, fits, volumes, and the census bookkeeping
//! that lets a census be split, interrupted and merged without changing it.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use basins::engine::Control;
use basins::engine::cpu::CpuEngine;
use basins::model::classify::Catalogue;
use basins::model::classify::{Outcome, POSITION_TOL, analyze};
use basins::model::symmetry::Symmetry;
use basins::model::{Preset, Protocol, Sizes};
use basins::study::analysis::{
    GammaFit, ProfileOptions, core_volume, method1, method1_cores, sphere_area, wilson_interval,
};
use basins::study::census::{
    CensusReport, CensusSpec, Shard, merge_records, open_records, read_records, report, run_samples,
};
use basins::study::rattlers::{inverse, most_probable_with_rattlers, rattler_snapshots};
use basins::study::records::SampleRecord;
use rand::SeedableRng;
use rand_distr::Distribution;

/// Cheap but saddle-safe settings for tests (K_tol = 1e-18 would stop N = 4
/// on saddles).
fn cheap() -> Protocol {
    Preset::Survey.protocol()
}

fn spec(n: usize, sizes: Sizes, samples: u64, seed: u64) -> CensusSpec {
    CensusSpec {
        n,
        sizes,
        protocol: cheap(),
        samples,
        seed,
        nudges: 0,
    }
}

fn quiet() -> (AtomicBool, impl Fn(usize) + Sync) {
    (AtomicBool::new(false), |_| {})
}

fn tempdir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let dir = std::env::temp_dir().join(format!("basins-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A whole census in memory, with the catalogue its numbers refer to.
fn full_census(spec: &CensusSpec) -> (CensusReport, Catalogue) {
    let (r, catalogue, _) = census_with_records(spec);
    (r, catalogue)
}

/// [`full_census`] and the records it was made from.
fn census_with_records(spec: &CensusSpec) -> (CensusReport, Catalogue, Vec<SampleRecord>) {
    let (cancel, progress) = quiet();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let records = run_samples(
        spec,
        0..spec.samples,
        &BTreeSet::new(),
        64,
        &CpuEngine::default(),
        &control,
        &mut |_| Ok(()),
    )
    .unwrap();
    let mut catalogue = Catalogue::new(&spec.system().unwrap());
    let r = report(spec, &records, &mut catalogue, &ProfileOptions::default()).unwrap();
    (r, catalogue, records)
}

fn full_report(spec: &CensusSpec) -> CensusReport {
    full_census(spec).0
}

#[test]
fn gamma_fit_recovers_k_and_theta_from_synthetic_samples() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for (k, theta) in [(3.0, 0.05), (12.0, 0.04), (40.0, 0.01)] {
        let gamma = rand_distr::Gamma::new(k, theta).unwrap();
        let l: Vec<f64> = (0..200_000).map(|_| gamma.sample(&mut rng)).collect();
        let fit = GammaFit::from_samples(&l).unwrap();
        assert!((fit.k - k).abs() < 0.03 * k, "k {} vs {k}", fit.k);
        assert!(
            (fit.theta - theta).abs() < 0.03 * theta,
            "theta {} vs {theta}",
            fit.theta
        );
        // The density integrates to one.
        let (lo, hi, steps) = (0.0, k * theta * 10.0, 20_000);
        let h = (hi - lo) / steps as f64;
        let total: f64 = (0..steps)
            .map(|i| fit.density(lo + (i as f64 + 0.5) * h) * h)
            .sum();
        assert!((total - 1.0).abs() < 1e-3, "{total}");
    }
    assert!(GammaFit::from_samples(&[]).is_none());
    assert!(GammaFit::from_samples(&[0.3, 0.3]).is_none());
}

#[test]
fn sphere_areas_and_ball_volumes_are_the_known_ones() {
    assert!((sphere_area(2) - 2.0 * std::f64::consts::PI).abs() < 1e-12);
    assert!((sphere_area(3) - 4.0 * std::f64::consts::PI).abs() < 1e-12);
    // N = 1: a disk of radius l in R^2.
    assert!((core_volume(1, 0.3) - std::f64::consts::PI * 0.09).abs() < 1e-12);
    // N = 2: pi^2 l^4 / 2 in R^4.
    assert!((core_volume(2, 0.5) - std::f64::consts::PI.powi(2) * 0.0625 / 2.0).abs() < 1e-12);
    let [lo, hi] = wilson_interval(30, 100);
    assert!(lo < 0.3 && 0.3 < hi && (hi - lo) < 0.2);
    assert_eq!(wilson_interval(0, 50)[0], 0.0);
}

#[test]
fn probabilities_sum_to_one_with_failures_counted() {
    let r = full_report(&spec(4, Sizes::Bi, 30, 5));
    let stable: usize = r.distinct_packings.iter().map(|p| p.count).sum();
    assert_eq!(stable + r.unstable + r.failed, 30);
    let total: f64 = r.distinct_packings.iter().map(|p| p.fraction).sum::<f64>()
        + (r.unstable + r.failed) as f64 / 30.0;
    assert!((total - 1.0).abs() < 1e-12, "{total}");
    // int S_n dl = P_n over the bins.
    for p in &r.distinct_packings {
        let integral: f64 = (0..p.profile.s.len())
            .map(|k| p.profile.s[k] * (p.profile.edges[k + 1] - p.profile.edges[k]))
            .sum();
        assert!(
            (integral - p.fraction).abs() < 1e-12,
            "packing {}: {integral} vs {}",
            p.id,
            p.fraction
        );
        assert!(p.fraction_ci[0] <= p.fraction && p.fraction <= p.fraction_ci[1]);
    }
}

/// Shards run apart and merged give exactly the report of one run.
#[test]
fn merged_shards_equal_the_single_run() {
    let spec = spec(2, Sizes::Bi, 17, 3);
    let single = full_report(&spec);
    let dir = tempdir("shards");
    let mut parts = Vec::new();
    for k in 0..3 {
        let shard = Shard { index: k, count: 3 };
        let path = dir.join(format!("part{k}.jsonl"));
        let (mut writer, existing) = open_records(&path, &spec, shard).unwrap();
        assert!(existing.is_empty());
        let (cancel, progress) = quiet();
        let control = Control {
            progress: &progress,
            cancel: &cancel,
        };
        run_samples(
            &spec,
            shard.range(spec.samples),
            &BTreeSet::new(),
            4,
            &CpuEngine::default(),
            &control,
            &mut |b| writer.append(b),
        )
        .unwrap();
        parts.push(read_records(&path).unwrap());
    }
    let covered: u64 = (0..3)
        .map(|k| Shard { index: k, count: 3 }.range(17).count() as u64)
        .sum();
    assert_eq!(covered, 17);
    let (merged_spec, records) = merge_records(parts.clone()).unwrap();
    assert_eq!(merged_spec, spec);
    let mut catalogue = Catalogue::new(&spec.system().unwrap());
    let merged = report(&spec, &records, &mut catalogue, &ProfileOptions::default()).unwrap();
    assert_eq!(merged, single);
    // A part given twice is refused; a missing part is reported, not ignored.
    let mut twice = parts.clone();
    twice.push(parts[0].clone());
    assert!(merge_records(twice).is_err());
    let (_, partial) = merge_records(parts[..2].to_vec()).unwrap();
    let e = report(&spec, &partial, &mut catalogue, &ProfileOptions::default()).unwrap_err();
    assert!(e.to_string().contains("samples"), "{e}");
}

/// A census killed mid-way (with a torn last line) and resumed equals one that
/// ran through: no sample lost, none counted twice.
#[test]
fn a_killed_and_resumed_census_equals_an_uninterrupted_one() {
    let spec = spec(2, Sizes::Bi, 15, 8);
    let single = full_report(&spec);
    let dir = tempdir("resume");
    let path = dir.join("records.jsonl");
    {
        let (mut writer, _) = open_records(&path, &spec, Shard::WHOLE).unwrap();
        let cancel = AtomicBool::new(false);
        let done = AtomicUsize::new(0);
        let progress = |k: usize| {
            if done.fetch_add(k, Ordering::SeqCst) + k >= 6 {
                cancel.store(true, Ordering::SeqCst);
            }
        };
        let control = Control {
            progress: &progress,
            cancel: &cancel,
        };
        let engine = CpuEngine {
            threads: Some(1),
            ..Default::default()
        };
        let r = run_samples(
            &spec,
            0..15,
            &BTreeSet::new(),
            4,
            &engine,
            &control,
            &mut |b| writer.append(b),
        );
        assert!(matches!(r, Err(basins::BasinsError::Interrupted)));
    }
    // The kill also tore the last line.
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"index\": 14, \"status\": \"jam");
    std::fs::write(&path, text).unwrap();
    let (mut writer, existing) = open_records(&path, &spec, Shard::WHOLE).unwrap();
    assert!((6..15).contains(&existing.len()), "{}", existing.len());
    let done: BTreeSet<u64> = existing.iter().map(|r| r.index).collect();
    let (cancel, progress) = quiet();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let new = run_samples(
        &spec,
        0..15,
        &done,
        4,
        &CpuEngine::default(),
        &control,
        &mut |b| writer.append(b),
    )
    .unwrap();
    assert_eq!(new.len() + existing.len(), 15);
    let (header, records) = read_records(&path).unwrap();
    let (_, records) = merge_records(vec![(header, records)]).unwrap();
    let mut catalogue = Catalogue::new(&spec.system().unwrap());
    let resumed = report(&spec, &records, &mut catalogue, &ProfileOptions::default()).unwrap();
    assert_eq!(resumed, single);
    // Another census cannot append to this file.
    let other = CensusSpec { seed: 9, ..spec };
    assert!(open_records(&path, &other, Shard::WHOLE).is_err());
}

/// The core ball lies inside the microstate's basin, so its volume cannot
/// exceed the basin volume P_n / (P_pol N_s! N_l!) that Method 2 estimates.
#[test]
fn core_volume_never_exceeds_the_basin_volume() {
    let spec = spec(2, Sizes::Bi, 200, 4);
    let (cancel, progress) = quiet();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let engine = CpuEngine::default();
    let (r, mut catalogue) = full_census(&spec);
    assert_eq!(r.distinct_packings.len(), 1);
    let p = &r.distinct_packings[0];
    let m1 = method1(
        &mut catalogue,
        p.id,
        &[0.01, 0.03, 0.1, 0.3],
        20,
        1,
        &spec.protocol,
        &engine,
        &control,
    )
    .unwrap();
    let l_c = m1.l_c.expect("small shells return fully");
    assert!(m1.shells[0].f == 1.0 && l_c >= 0.01);
    // f_n decays away from the packing.
    assert!(m1.shells.last().unwrap().f < 1.0, "{:?}", m1.shells);
    let microstates = p.polarizations_total as f64;
    let basin = p.fraction_ci[1] / microstates;
    assert!(
        m1.v_c.unwrap() <= basin,
        "V_c {} > basin {basin}",
        m1.v_c.unwrap()
    );
}

fn basins_cli(args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "basins {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The cluster workflow from the command line: two shards, then `basins merge`,
/// give the numbers of one `basins census`.
#[test]
fn cli_shards_and_merge_match_one_census() {
    let dir = tempdir("cli-shards");
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let common = [
        "census",
        "--n",
        "2",
        "--sizes",
        "bi",
        "--samples",
        "6",
        "--seed",
        "4",
        "--preset",
        "survey",
        "--backend",
        "cpu",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        common
            .iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let run = |args: Vec<String>| basins_cli(&args.iter().map(String::as_str).collect::<Vec<_>>());
    run(with(&["--json", &p("single.json")]));
    run(with(&["--shard", "0/2", "--records", &p("a.jsonl")]));
    run(with(&["--shard", "1/2", "--records", &p("b.jsonl")]));
    basins_cli(&[
        "merge",
        &p("a.jsonl"),
        &p("b.jsonl"),
        "--json",
        &p("merged.json"),
    ]);
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
    };
    let (single, merged) = (read("single.json"), read("merged.json"));
    for key in [
        "samples",
        "distinct_packings",
        "microstates_seen",
        "unstable",
        "failed",
        "average_profile",
        "mean_md_steps",
    ] {
        assert_eq!(single[key], merged[key], "{key}");
    }
    // The first 4 samples of the merged records are the census of 4 samples.
    basins_cli(&[
        "merge",
        &p("a.jsonl"),
        &p("b.jsonl"),
        "--first",
        "4",
        "--json",
        &p("first4.json"),
    ]);
    let four: Vec<String> = with(&["--json", &p("four.json")])
        .into_iter()
        .map(|a| if a == "6" { "4".to_string() } else { a })
        .collect();
    run(four);
    let (first4, four) = (read("first4.json"), read("four.json"));
    assert_eq!(first4["samples"], 4);
    assert_eq!(first4["distinct_packings"], four["distinct_packings"]);
    // A shard without a records file is refused.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(with(&["--shard", "0/2"]))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--records"));
}

/// Methods 1 and 2 measure the same f_n(l) where their ranges overlap: for the
/// most probable rattler-free N = 4 packing, every Method 2 bin with enough runs
/// agrees with Method 1 (interpolated between shells) within 3 combined
/// standard errors. (With rattlers the two differ by design: Method 2's l runs
/// to where each run's rattlers stopped.) About a minute on 2 cores.
#[test]
fn methods_1_and_2_agree_on_f_of_l_for_n4() {
    let spec = spec(4, Sizes::Bi, 800, 2);
    let (cancel, progress) = quiet();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let engine = CpuEngine::default();
    let (r, mut catalogue) = full_census(&spec);
    let p = r
        .distinct_packings
        .iter()
        .find(|p| p.rattlers == 0)
        .expect("a rattler-free packing");
    let radii = [0.3, 0.37, 0.44, 0.51];
    let m1 = method1(
        &mut catalogue,
        p.id,
        &radii,
        120,
        3,
        &spec.protocol,
        &engine,
        &control,
    )
    .unwrap();
    let mut compared = 0;
    for k in 0..p.profile.s.len() {
        let l = p.profile.centre(k);
        if p.profile.counts[k] < 15.0 || l < radii[0] || l > radii[radii.len() - 1] {
            continue;
        }
        let j = radii
            .iter()
            .rposition(|&r| r <= l)
            .unwrap()
            .min(radii.len() - 2);
        let (a, b) = (&m1.shells[j], &m1.shells[j + 1]);
        let t = (l - a.l) / (b.l - a.l);
        let f1 = a.f + t * (b.f - a.f);
        let e1 = a.f_err.max(b.f_err).max(1.0 / 120.0);
        let (f2, e2) = (p.profile.f[k], p.profile.f_err[k]);
        let sigma = (e1 * e1 + e2 * e2).sqrt();
        assert!(
            (f1 - f2).abs() < 3.0 * sigma,
            "l = {l:.3}: Method 1 {f1:.3} +- {e1:.3}, Method 2 {f2:.3} +- {e2:.3}"
        );
        compared += 1;
    }
    assert!(compared >= 2, "only {compared} bins overlap");
}

/// Fig. 4's Method 1 up to the core, every packing's shell in one batch, is
/// a prefix of Method 1 shell by shell (same streams, same runs), stops
/// right after the first shell that does not fully return, and has the
/// same `l_c`.
#[test]
fn method1_up_to_the_core_is_a_prefix_of_method1() {
    let spec = spec(4, Sizes::Bi, 120, 5);
    let (cancel, progress) = quiet();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let engine = CpuEngine::default();
    let (r, mut catalogue) = full_census(&spec);
    let packings: Vec<usize> = r.distinct_packings.iter().map(|p| p.id).take(3).collect();
    assert!(packings.len() >= 2, "{r}");
    let radii = [0.03, 0.15, 0.35, 0.6];
    let cores = method1_cores(
        &mut catalogue,
        &packings,
        &[0.6, 0.15, 0.03, 0.35], // any order: run increasing
        12,
        7,
        &spec.protocol,
        &engine,
        &control,
    )
    .unwrap();
    let mut stopped_early = false;
    for (core, &p) in cores.iter().zip(&packings) {
        let full = method1(
            &mut catalogue,
            p,
            &radii,
            12,
            7,
            &spec.protocol,
            &engine,
            &control,
        )
        .unwrap();
        let k = core.shells.len();
        assert!(k >= 1 && k <= full.shells.len());
        assert_eq!(core.shells[..], full.shells[..k], "packing {p}");
        assert_eq!(core.l_c, full.l_c, "packing {p}");
        assert_eq!(core.v_c, full.v_c, "packing {p}");
        // Every shell but the last returned fully; the last did not, unless
        // the radii ran out.
        assert!(core.shells[..k - 1].iter().all(|s| s.returned == s.points));
        if k < radii.len() {
            assert!(core.shells[k - 1].returned < core.shells[k - 1].points);
            stopped_early = true;
        }
    }
    assert!(stopped_early, "no packing left its core within {radii:?}");
}

/// The rattler figure's frame: every run of a packing, carried back by the
/// inverse of its polarization's symmetry, has its backbone on the reference
/// backbone; the runs counted are the census's; and each symmetry image of
/// the reference state itself comes back onto the reference backbone to
/// round-off.
#[test]
fn runs_carried_into_the_reference_frame_put_the_backbone_on_the_reference() {
    let spec = spec(4, Sizes::Bi, 160, 2);
    let (r, mut catalogue, records) = census_with_records(&spec);
    let packing = most_probable_with_rattlers(&r).expect("N = 4 bi has packings with rattlers");
    let snapshots = rattler_snapshots(&mut catalogue, &records, packing).unwrap();
    let entry = r
        .distinct_packings
        .iter()
        .find(|p| p.id == packing)
        .unwrap();
    assert_eq!(snapshots.runs.len() + snapshots.unexplained, entry.count);
    assert_eq!(snapshots.unexplained, 0);
    assert!(
        snapshots.max_backbone_offset < POSITION_TOL,
        "backbone off by {}",
        snapshots.max_backbone_offset
    );
    assert!(
        snapshots
            .runs
            .iter()
            .all(|run| run.rattlers.len() == entry.rattlers)
    );
    // Polarizations other than the identity were carried back too.
    let system = catalogue.system();
    let polarizations: BTreeSet<usize> = records
        .iter()
        .filter_map(|rec| {
            let a = analyze(&system, &rec.positions, rec.phi);
            match catalogue.classify(&system, &rec.positions, &a, rec.phi) {
                Outcome::Stable { microstate, .. } if microstate.packing == packing => {
                    Some(microstate.polarization)
                }
                _ => None,
            }
        })
        .collect();
    assert!(polarizations.len() >= 2, "{polarizations:?}");

    let reference = catalogue.packings[packing].reference.clone();
    let phi = catalogue.packings[packing].phi_j;
    let images: Vec<SampleRecord> = Symmetry::ALL
        .iter()
        .enumerate()
        .map(|(k, s)| SampleRecord {
            index: k as u64,
            status: basins::model::Status::Jammed,
            phi,
            v_per_n: 1.5e-16,
            compression_steps: 0,
            md_steps: 0,
            positions: s.transform(&reference),
            effects: Default::default(),
            nudged: Vec::new(),
        })
        .collect();
    let back = rattler_snapshots(&mut catalogue, &images, packing).unwrap();
    assert_eq!(back.runs.len(), 8);
    // A symmetric packing may meet an image as an earlier polarization with
    // the labels permuted: the backbone comes back as a set.
    assert!(
        back.max_backbone_offset < 1e-12,
        "an image comes back {} off",
        back.max_backbone_offset
    );
    for s in Symmetry::ALL {
        assert_eq!(inverse(s).after(s), Symmetry::Identity);
    }
}

/// The neighbour search, from a census too short to see every N = 4
/// packing, reaches all six of Table I by crossing basin edges, and then
/// stops on its own: the last round finds nothing new.
#[test]
fn the_neighbour_search_finds_every_n4_packing_from_a_short_census() {
    use basins::study::neighbours::{NeighbourOptions, neighbour_search};
    let protocol = Preset::Descent.protocol();
    let spec = CensusSpec {
        protocol,
        ..spec(4, Sizes::Bi, 6, 1)
    };
    let (census, mut catalogue) = full_census(&spec);
    let seen = census.distinct_packings.len();
    assert!(seen < 6, "the census already saw {seen} packings");
    let (cancel, progress) = quiet();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let options = NeighbourOptions {
        points: 64,
        beyond: 4,
        ..NeighbourOptions::default()
    };
    let mut rounds_seen = 0;
    let report = neighbour_search(
        &mut catalogue,
        &[],
        &options,
        &protocol,
        &CpuEngine::default(),
        &control,
        &mut |round, catalogue| {
            rounds_seen += 1;
            assert_eq!(round.packings, catalogue.packings.len());
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(report.packings_before, seen);
    assert_eq!(report.packings_after, 6, "Table I: N_s = 6 at N = 4");
    assert!(report.converged && report.rounds.last().unwrap().new_packings.is_empty());
    assert_eq!(rounds_seen, report.rounds.len());
    for round in &report.rounds {
        for climb in &round.climbs {
            // A start a hair from a packing returns to it: a core exists.
            assert!(climb.l_c.is_some(), "packing {} has no core", climb.packing);
            assert!(climb.reached.contains(&climb.packing));
        }
    }
    // Every packing found was reached from one searched before it.
    for p in seen..6 {
        assert!(
            report
                .rounds
                .iter()
                .flat_map(|r| &r.climbs)
                .any(|c| c.packing != p && c.reached.contains(&p)),
            "packing {p} came from nowhere"
        );
    }
    // An interrupt is an error, not a short report.
    cancel.store(true, Ordering::Relaxed);
    let interrupted = neighbour_search(
        &mut catalogue,
        &[0],
        &options,
        &protocol,
        &CpuEngine::default(),
        &control,
        &mut |_, _| Ok(()),
    );
    assert!(matches!(interrupted, Err(basins::BasinsError::Interrupted)));
}

/// `basins sweep --catalogue`: every damping classifies into one catalogue,
/// so one packing keeps one number across the sweep and the union is
/// counted; `basins neighbours` then searches from that catalogue and saves
/// what it adds.
#[test]
fn cli_sweep_shares_one_catalogue_and_neighbours_extend_it() {
    let dir = tempdir("cli-union");
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (out, union) = (p("sweep"), p("union.json"));
    let printed = basins_cli(&[
        "sweep",
        "--n",
        "4",
        "--sizes",
        "bi",
        "--b-tilde",
        "0.3,3",
        "--samples",
        "24",
        "--preset",
        "descent",
        "--backend",
        "cpu",
        "--out",
        &out,
        "--catalogue",
        &union,
    ]);
    let read = |path: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let catalogue = read(&union);
    let packings = catalogue["packings"].as_array().unwrap();
    let mut ids = BTreeSet::new();
    for b in ["0.3", "3"] {
        let report = read(&format!("{out}/census-b{b}.json"));
        for packing in report["distinct_packings"].as_array().unwrap() {
            let id = packing["id"].as_u64().unwrap() as usize;
            // The report's phi_J is the catalogue entry's: one numbering.
            assert!(
                (packing["phi_j"].as_f64().unwrap() - packings[id]["phi_j"].as_f64().unwrap())
                    .abs()
                    < 1e-6
            );
            ids.insert(id);
        }
    }
    assert_eq!(
        ids.len(),
        packings.len(),
        "the union is what the dampings reached"
    );
    assert!(packings.len() <= 6, "Table I: N = 4 has 6 packings");
    assert!(
        printed.contains(&format!(
            "union over 2 dampings: {} distinct packings",
            ids.len()
        )),
        "{printed}"
    );
    let report = p("neighbours.json");
    basins_cli(&[
        "neighbours",
        "--catalogue",
        &union,
        "--preset",
        "descent",
        "--backend",
        "cpu",
        "--radii",
        "0.05,0.2",
        "--points",
        "8",
        "--rounds",
        "1",
        "--json",
        &report,
    ]);
    let search = read(&report);
    let after = read(&union)["packings"].as_array().unwrap().len();
    assert_eq!(
        search["packings_before"].as_u64().unwrap() as usize,
        ids.len()
    );
    assert_eq!(search["packings_after"].as_u64().unwrap() as usize, after);
    assert_eq!(search["rounds"].as_array().unwrap().len(), 1);
}
