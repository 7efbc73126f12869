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

mod common;

use basins::engine::cpu::{CpuEngine, Lanes};
use basins::engine::lanes::LaneKind;
use basins::engine::{Batch, Engine};
use basins::model::sampling::random_starts;
use basins::model::{Preset, Protocol, RunResult, Sizes, Status, System};
use common::run_quiet;
use common::slice::{paper_slice, paper_start};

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
    assert_eq!(lanes.lanes_for(16), Lanes::Scalar);
    assert_eq!(lanes.lanes_for(100), Lanes::Scalar);
    assert!(matches!(lanes.lanes_for(3), Lanes::Simd(_)));
    assert!(lanes.describe().contains(LaneKind::detect().name()));
}
