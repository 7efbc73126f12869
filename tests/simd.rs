//! The CPU engine's SIMD lanes are the scalar finder, bit for bit.
//!
//! Every lane kind this CPU runs (AVX, SSE2, the portable arrays) against
//! the scalar engine on: a slice of the paper's Fig. 2, random starts at
//! every N the lanes run (mono and bi), the hard cases (straight columns
//! that must buckle, coincident and nearly coincident centres, starts on
//! walls and in corners), tiny and huge damping, relaxations that hit their
//! step cap, saddle retries, and batches that do not fill the last vector.
//! Equality is of the whole `RunResult`: status, every position's bits,
//! `phi`, `V/N` and both step counts.
//!
//! From N = 16 the lanes hold one trajectory's listed pairs instead
//! (`forces_listed_lanes`): its forces against the scalar list's along
//! random walks with growing diameters, and whole runs at N = 16 to 100.

mod common;

use basins::engine::cpu::{CpuEngine, Lanes};
use basins::engine::lanes::LaneKind;
use basins::engine::{Batch, Engine};
use basins::model::classify::diameters;
use basins::model::contact::{NeighbourList, forces_listed, forces_listed_in, forces_n};
use basins::model::sampling::random_starts;
use basins::model::{FinderOptions, Preset, Protocol, RunResult, Sizes, Status, System};
use common::run_quiet;
use common::slice::{paper_slice, paper_start};
use proptest::prelude::*;

fn engine(lanes: Lanes, threads: usize) -> CpuEngine {
    CpuEngine {
        threads: Some(threads),
        lanes,
        ..Default::default()
    }
}

fn bits(r: &RunResult) -> (Status, Vec<u64>, u64, u64, u64, u64) {
    (
        r.status,
        r.positions.iter().map(|x| x.to_bits()).collect(),
        r.phi.to_bits(),
        r.v_per_n.to_bits(),
        r.compression_steps,
        r.md_steps,
    )
}

/// Run `initial` on the scalar engine and on every lane kind (1 and 2
/// threads), assert every result bitwise equal; returns the scalar's.
fn assert_lanes_are_scalar(
    what: &str,
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
) -> Vec<RunResult> {
    let batch = Batch {
        system,
        protocol,
        initial,
    };
    let reference: Vec<RunResult> = run_quiet(&CpuEngine::scalar(Some(1)), &batch)
        .into_iter()
        .map(|r| r.expect("finished"))
        .collect();
    let kinds = LaneKind::available();
    assert!(kinds.contains(&LaneKind::Portable), "{kinds:?}");
    for kind in kinds {
        // Two threads for the kind the engine picks: lanes refilled across
        // workers and stragglers handed to the scalar finder.
        let threads: &[usize] = if kind == LaneKind::detect() {
            &[1, 2]
        } else {
            &[1]
        };
        for &threads in threads {
            let lanes = engine(Lanes::Simd(kind), threads);
            assert_eq!(lanes.lanes_for(system.n()), Lanes::Simd(kind));
            let runs = run_quiet(&lanes, &batch);
            assert_eq!(runs.len(), reference.len());
            for (k, (r, s)) in reference.iter().zip(&runs).enumerate() {
                let s = s.as_ref().expect("finished");
                assert_eq!(
                    bits(r),
                    bits(s),
                    "{what}: start {k} on {} ({threads} threads) differs from the scalar finder\nscalar {r:?}\nlanes  {s:?}",
                    lanes.describe()
                );
            }
        }
    }
    reference
}

#[test]
fn a_fig2_slice_is_bitwise_the_scalar_finder() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let runs = assert_lanes_are_scalar(
        "fig2 6x6",
        &system,
        &Preset::Fast.protocol(),
        &paper_slice(6, 6),
    );
    let jammed = runs.iter().filter(|r| r.status == Status::Jammed).count();
    assert!(jammed >= 30, "{jammed} of 36 jammed");
}

#[test]
fn every_n_the_lanes_run_is_bitwise_the_scalar_finder() {
    let protocol = Protocol {
        dphi: 1e-2,
        k_tol: 1e-14,
        v_tol: 1e-10,
        max_relax_steps: 200_000,
        ..Protocol::reference()
    };
    for n in 2..=15 {
        for sizes in [Sizes::Mono, Sizes::Bi] {
            let system = System::new(n, sizes).unwrap();
            // 7 starts: the last vector of every kind is part-filled.
            let initial = random_starts(n, 1000 + n as u64, 0..7);
            assert_lanes_are_scalar(&format!("N = {n} {sizes}"), &system, &protocol, &initial);
        }
    }
}

/// Straight columns (saddles that must buckle, retried along their unstable
/// mode by `escape`), coincident and nearly coincident centres (both
/// branches of the pair normal), starts on walls and in corners.
#[test]
fn hard_cases_are_bitwise_the_scalar_finder() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let starts = [
        vec![0.5, 0.2, 0.5, 0.5, 0.5, 0.8],
        vec![0.5, 0.0, 0.5, 0.5, 0.5, 1.0],
        vec![0.3, 0.0, 0.7, 0.0, 0.5, 0.6],
        vec![0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
        paper_start(0.2, 0.6),
        paper_start(0.2 + 1e-13, 0.6),
        paper_start(0.2 + 1e-9, 0.6 - 1e-9),
        paper_start(0.0, 0.0),
        paper_start(1.0, 1.0),
        paper_start(1.0, 0.3),
        vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
    ]
    .concat();
    for preset in [
        Preset::Preview,
        Preset::Escape,
        Preset::Quick,
        Preset::Descent,
        Preset::DescentFire,
    ] {
        let protocol = Protocol {
            max_relax_steps: 2_000_000,
            ..preset.protocol()
        };
        let runs = assert_lanes_are_scalar(preset.name(), &system, &protocol, &starts);
        if preset == Preset::Escape {
            // The retries ran in the lanes: the columns end beyond the saddle.
            assert!(runs.iter().all(|r| r.status == Status::Jammed), "{runs:?}");
        }
    }
}

/// `descent-fire` hands its FIRE relaxations (the resolution's resumed
/// runs) to the scalar finder inside a lane's refill: N = 10 starts 791 and
/// 393, whose resolutions cross flat valleys (tests/hard_cases.rs), and two
/// ordinary ones, end bit for bit where the scalar engine ends them.
#[test]
fn fire_resolutions_in_the_lanes_are_bitwise_the_scalar_finder() {
    let system = System::new(10, Sizes::Bi).unwrap();
    let initial = [791, 393, 0, 1]
        .map(|k| basins::model::sampling::random_start(10, 1, k))
        .concat();
    let runs = assert_lanes_are_scalar(
        "descent-fire N = 10",
        &system,
        &Preset::DescentFire.protocol(),
        &initial,
    );
    assert!(runs.iter().all(|r| r.status == Status::Jammed), "{runs:?}");
}

/// Damping from tiny to huge, and a step cap so low that relaxations fail:
/// the lanes end where the scalar finder ends, for the same reason.
#[test]
fn damping_extremes_and_step_caps_are_bitwise_the_scalar_finder() {
    let system = System::new(4, Sizes::Bi).unwrap();
    let initial = random_starts(4, 7, 0..5);
    for (b_tilde, cap) in [(1e-3, 300_000), (30.0, 300_000), (1.0, 40)] {
        let protocol = Protocol {
            b_tilde,
            max_relax_steps: cap,
            ..Preset::Quick.protocol()
        };
        let runs = assert_lanes_are_scalar(
            &format!("b_tilde {b_tilde}, cap {cap}"),
            &system,
            &protocol,
            &initial,
        );
        if cap == 40 {
            assert!(
                runs.iter().all(|r| r.status == Status::RelaxFailed),
                "{runs:?}"
            );
        }
    }
}

#[test]
fn systems_the_lanes_do_not_run_take_the_scalar_path() {
    let lanes = CpuEngine::default();
    let kind = LaneKind::detect();
    assert_eq!(lanes.lanes_for(3), Lanes::Simd(kind));
    assert!(lanes.describe().contains(kind.name()));
    // From N = 16 the lanes take the listed pairs; without a list, the
    // scalar pair loop.
    assert_eq!(lanes.lanes_for(16), Lanes::Simd(kind));
    assert_eq!(lanes.finder_options(100).pair_lanes, Some(kind));
    assert_eq!(lanes.finder_options(15).pair_lanes, None);
    let no_list = CpuEngine {
        options: FinderOptions {
            neighbour_list: false,
            ..FinderOptions::default()
        },
        ..CpuEngine::default()
    };
    assert_eq!(no_list.lanes_for(100), Lanes::Scalar);
    assert_eq!(no_list.finder_options(100).pair_lanes, None);
    assert_eq!(CpuEngine::scalar(None).finder_options(100).pair_lanes, None);
}

/// Whole runs at N = 16 to 100 under every lane kind against the scalar
/// finder with its list: every force the finder takes (compression steps,
/// relaxations, and FIRE or a descent where `standard` calls for one) comes
/// from the lanes. A bounded protocol (the
/// benches' `--dphi 5e-2 --k-tol 1e-12 --v-tol 1e-8 --max-relax-steps
/// 1500`) keeps N = 100 to a second.
#[test]
fn listed_pairs_in_lanes_are_bitwise_the_scalar_finder() {
    let protocol = Protocol {
        dphi: 5e-2,
        k_tol: 1e-12,
        v_tol: 1e-8,
        max_relax_steps: 1500,
        ..Protocol::standard()
    };
    for (n, sizes, starts) in [
        (16, Sizes::Mono, 3),
        (17, Sizes::Bi, 3),
        (23, Sizes::Bi, 3),
        (32, Sizes::Bi, 3),
        (64, Sizes::Mono, 2),
        (100, Sizes::Bi, 2),
    ] {
        let system = System::new(n, sizes).unwrap();
        let initial = random_starts(n, 2000 + n as u64, 0..starts);
        let runs =
            assert_lanes_are_scalar(&format!("N = {n} {sizes}"), &system, &protocol, &initial);
        assert!(
            runs.iter().all(|r| r.md_steps > 1000),
            "N = {n}: the runs did work: {runs:?}"
        );
    }
}

/// Disks drifting by up to `drift` a step while their diameters grow from
/// `phi0`: the lanes' listed forces equal the scalar list's, bit for bit,
/// at every step (rebuilds and new diameters included), and the pair
/// loop's wherever no coordinate is NaN.
fn assert_listed_lanes_equal_scalar(
    n: usize,
    x0: &[f64],
    kicks: &[f64],
    phi0: f64,
    drift: f64,
) -> Result<(), TestCaseError> {
    let system = System::new(n, Sizes::Bi).unwrap();
    for kind in LaneKind::available() {
        let mut x = x0.to_vec();
        let (mut scalar_list, mut lanes_list) =
            (NeighbourList::default(), NeighbourList::default());
        for step in 0..60 {
            let sigma = diameters(&system, phi0 * (1.0 + 2e-3 * step as f64));
            for (k, xk) in x.iter_mut().enumerate() {
                *xk += drift * kicks[(k + step) % kicks.len()];
            }
            let (mut scalar, mut lanes) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
            let touching = forces_listed(n, &x, &sigma, &mut scalar, &mut scalar_list);
            let touching_lanes = forces_listed_in(kind, n, &x, &sigma, &mut lanes, &mut lanes_list);
            prop_assert_eq!(touching, touching_lanes, "{} step {}", kind.name(), step);
            for k in 0..2 * n {
                prop_assert_eq!(
                    scalar[k].to_bits(),
                    lanes[k].to_bits(),
                    "{} step {} coordinate {}: scalar {:e}, lanes {:e}",
                    kind.name(),
                    step,
                    k,
                    scalar[k],
                    lanes[k]
                );
            }
            if x.iter().all(|v| v.is_finite()) {
                let mut full = vec![0.0; 2 * n];
                forces_n(n, &x, &sigma, &mut full);
                for k in 0..2 * n {
                    prop_assert_eq!(full[k].to_bits(), lanes[k].to_bits());
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random overlapping configurations (pairs and walls), N = 16 to 100
    /// so that the last block of every lane width is part-filled.
    #[test]
    fn listed_forces_in_lanes_equal_the_scalar_list(
        n in 16usize..=100,
        seed in 0u64..1000,
        kicks in prop::collection::vec(-1.0f64..1.0, 61),
        phi0 in 0.3f64..1.1,
    ) {
        let x0 = random_starts(n, seed, 0..1);
        assert_listed_lanes_equal_scalar(n, &x0, &kicks, phi0, 2e-3)?;
    }
}

/// The hard cases of the pair normal and the walls: two coincident centres
/// and two 1e-15 apart, disks on walls, in corners and outside the box, and
/// a NaN coordinate (forces NaN where the scalar list's are, bit for bit).
#[test]
fn listed_forces_in_lanes_hard_cases() {
    let n = 37;
    let still = [0.0];
    let mut x = random_starts(n, 7, 0..1);
    (x[2], x[3]) = (x[0], x[1]);
    (x[6], x[7]) = (x[4] + 1e-15, x[5]);
    (x[8], x[9]) = (0.0, 0.5);
    (x[10], x[11]) = (1.0, 1.0);
    (x[12], x[13]) = (-0.01, 1.02);
    assert_listed_lanes_equal_scalar(n, &x, &still, 0.8, 0.0).unwrap();
    let kicks: Vec<f64> = (0..29)
        .map(|k| ((k * 7919) % 13) as f64 / 6.0 - 1.0)
        .collect();
    assert_listed_lanes_equal_scalar(n, &x, &kicks, 0.8, 1e-3).unwrap();
    x[20] = f64::NAN;
    assert_listed_lanes_equal_scalar(n, &x, &still, 0.8, 0.0).unwrap();
}
