//! The workgroup-per-trajectory kernel (`shaders/finder_wide.wgsl`) against
//! the CPU engine.
//!
//! Tolerance: the wide kernel sums the force on each disk in the CPU's order
//! of additions, but sums K and V with tree reductions, which round
//! differently in the last bits. Those sums only feed the comparisons with
//! K_tol and V_tol and the reported V/N: a decision flips only if K or V
//! lands within ~1e-15 (relative) of its threshold, so status, step counts
//! and `phi` must come out equal, positions within 1e-9 (the f64 tolerance
//! of `tests/gpu_parity.rs`, room for fused multiply-adds on real GPUs) and
//! V/N within 1e-9 relative (a few ulps of summation order).
//!
//! Measured on lavapipe: positions bitwise equal at N = 3 and for the first
//! ~10 MD steps at N = 16, then 1-ulp differences appear and grow to ~6e-15
//! at N = 16 and ~8e-16 at N = 100 over a run (the thread layout stays
//! bitwise on the same starts); step counts and statuses identical.
//!
//! Without an adapter these tests print "skipped" and pass, unless
//! `BASINS_REQUIRE_GPU=1` (CI), where they fail.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use basins::engine::cpu::CpuEngine;
use basins::engine::{Batch, Control};
use basins::gpu::{GpuContext, GpuEngine, GpuOptions, KernelLayout};
use basins::model::Precision;
use basins::model::sampling::random_starts;
use basins::model::{Protocol, RunResult, Sizes, Status, System};
use common::parity::{self, Tolerance};
use common::protocols::{bounded, bounded_n16, coarse};
use common::slice::paper_start as paper;
use common::{f64_context as context, gpu_engine, run_quiet};

fn wide(ctx: &Arc<GpuContext>, options: GpuOptions) -> GpuEngine {
    gpu_engine(
        ctx,
        GpuOptions {
            layout: KernelLayout::Workgroup,
            ..options
        },
    )
}

/// The parity of the header ([`Tolerance::WORKGROUP_F64`]); returns the
/// largest position difference.
fn assert_parity(what: &str, cpu: &[Option<RunResult>], gpu: &[Option<RunResult>]) -> f64 {
    parity::assert_parity(what, cpu, gpu, Tolerance::WORKGROUP_F64).max_dx
}

#[test]
fn wide_matches_cpu_on_paper_slice_pixels() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    // Coarse rather than preview: lavapipe runs 32 invocations per N = 3
    // trajectory, ~10x slower than the thread layout there.
    let protocol = coarse();
    let starts = [
        paper(0.7, 0.3),
        // Free disk on its partner's centre: the fixed +x normal rule.
        paper(0.2, 0.6),
        // Free disk in the corner, touching two walls at once.
        paper(0.0, 0.0),
        paper(0.5, 1.0),
        paper(0.15625, 0.84375),
        paper(0.9, 0.9),
    ];
    let initial: Vec<f64> = starts.concat();
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    let engine = wide(&ctx, GpuOptions::default());
    let gpu = run_quiet(&engine, &batch);
    assert_parity("N = 3 paper slice (coarse), workgroup layout", &cpu, &gpu);
    // Runs span many dispatches, so resumption is exercised.
    let stats = engine.last_stats();
    assert!(
        stats.dispatches > 10,
        "only {} dispatches",
        stats.dispatches
    );
}

#[test]
fn wide_matches_cpu_at_n16_with_refills_and_strided_disks() {
    let Some(ctx) = context() else { return };
    let system = System::new(16, Sizes::Bi).unwrap();
    let protocol = bounded_n16();
    let count = 4;
    let initial = random_starts(16, 11, 0..count as u64);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    // Default width (32: disks 16..31 idle), and width 4 (4 disks per
    // invocation, the strided path of N > 128) with few slots and short
    // dispatches, so every slot is refilled and resumed many times.
    for (wg, slots, steps) in [(None, None, None), (Some(4), Some(2), Some(97))] {
        let engine = wide(
            &ctx,
            GpuOptions {
                wide_workgroup: wg,
                slots,
                steps_per_dispatch: steps,
                ..Default::default()
            },
        );
        let done = AtomicUsize::new(0);
        let cancel = AtomicBool::new(false);
        let control = Control {
            progress: &|k| {
                done.fetch_add(k, Ordering::Relaxed);
            },
            cancel: &cancel,
        };
        let gpu = engine.try_run(&batch, &control).expect("GPU run");
        assert_eq!(done.load(Ordering::Relaxed), count);
        let what = format!("N = 16 bi, workgroup {wg:?}, slots {slots:?}");
        assert_parity(&what, &cpu, &gpu);
    }
}

/// The saddle-escape options (seeded kicks, jam confirmation) in the wide
/// kernel: the kicks follow the thread layout's stream (same seed, same
/// coordinate labels), the confirmation flag and the seed cross dispatch
/// boundaries in `SlotMeta`. Checked against the CPU with one disk per
/// invocation and with two (workgroups of 4 for 8 disks), at 97 MD steps
/// per dispatch so that confirmations straddle dispatches. Two N = 8 starts
/// that jam under this loose protocol (1.5e5 and 2.3e5 MD steps), so the
/// confirmation runs and decides.
#[test]
fn wide_layout_runs_the_escape_options_like_the_cpu() {
    let Some(ctx) = context() else { return };
    let system = System::new(8, Sizes::Bi).unwrap();
    let protocol = Protocol {
        escape: 1e-9,
        confirm_k_tol: 1e-16,
        max_relax_steps: 100_000,
        dphi: 1e-2,
        k_tol: 1e-12,
        v_tol: 1e-8,
        ..Protocol::reference()
    };
    let initial = random_starts(8, 1, 1..3);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    for wg in [None, Some(4)] {
        let engine = wide(
            &ctx,
            GpuOptions {
                wide_workgroup: wg,
                steps_per_dispatch: Some(97),
                ..Default::default()
            },
        );
        assert_eq!(engine.layout(8), KernelLayout::Workgroup);
        let gpu = run_quiet(&engine, &batch);
        assert_parity(&format!("escape options, workgroup {wg:?}"), &cpu, &gpu);
    }
}

/// The wide kernel's exact Verlet list (from `WIDE_LIST_MIN_N = 32` disks)
/// against its own pair loop: bitwise the same runs (positions, `phi`, V/N,
/// statuses and MD steps), through compressions, bisections and jamming,
/// with one disk per invocation and with four (workgroups of 8), at 89 MD
/// steps per dispatch so every dispatch rebuilds the list mid-run; and both
/// within the workgroup parity of the CPU.
#[test]
fn wide_neighbour_list_is_bitwise_its_pair_loop_at_n32() {
    use basins::gpu::shader::WIDE_LIST_MIN_N;
    use basins::model::FinderOptions;
    let Some(ctx) = context() else { return };
    let n = WIDE_LIST_MIN_N;
    let system = System::new(n, Sizes::Bi).unwrap();
    let protocol = bounded_n16();
    let initial = random_starts(n, 2, 0..2);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    assert!(
        cpu.iter().flatten().any(|r| r.status == Status::Jammed),
        "no start jams: the list would not be tried near contact"
    );
    for wg in [None, Some(8)] {
        let run = |neighbour_list: bool| {
            let engine = wide(
                &ctx,
                GpuOptions {
                    wide_workgroup: wg,
                    steps_per_dispatch: Some(89),
                    finder: FinderOptions {
                        neighbour_list,
                        ..FinderOptions::default()
                    },
                    ..Default::default()
                },
            );
            let spec = engine.spec(&system, &protocol);
            assert_eq!(spec.listed(), neighbour_list);
            assert!(
                spec.prelude()
                    .contains(&format!("const LISTED: bool = {neighbour_list};"))
            );
            run_quiet(&engine, &batch)
        };
        let (listed, looped) = (run(true), run(false));
        for (k, (a, b)) in listed.iter().zip(&looped).enumerate() {
            let (a, b) = (
                a.as_ref().expect("listed run"),
                b.as_ref().expect("looped run"),
            );
            assert_eq!(
                (a.status, a.md_steps),
                (b.status, b.md_steps),
                "start {k}, workgroup {wg:?}"
            );
            assert_eq!(
                a.phi.to_bits(),
                b.phi.to_bits(),
                "start {k}, workgroup {wg:?}: phi"
            );
            assert_eq!(a.v_per_n.to_bits(), b.v_per_n.to_bits(), "start {k}: V/N");
            let same = a
                .positions
                .iter()
                .zip(&b.positions)
                .all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "start {k}, workgroup {wg:?}: positions differ");
        }
        assert_parity(
            &format!("N = {n} bi, listed, workgroup {wg:?}"),
            &cpu,
            &listed,
        );
    }
}

#[test]
fn wide_matches_cpu_at_n100_on_a_bounded_protocol() {
    let Some(ctx) = context() else { return };
    let system = System::new(100, Sizes::Bi).unwrap();
    let protocol = bounded();
    let initial = random_starts(100, 3, 0..2);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    let engine = wide(&ctx, GpuOptions::default());
    assert_eq!(engine.spec(&system, &protocol).workgroup, 128);
    let gpu = run_quiet(&engine, &batch);
    assert_parity("N = 100 bi (bounded), workgroup layout", &cpu, &gpu);
    let md: Vec<u64> = cpu.iter().flatten().map(|r| r.md_steps).collect();
    let steps = u64::from(engine.shape(100, 2).steps_per_dispatch);
    assert!(
        md.iter().all(|&m| m > 3 * steps),
        "MD steps {md:?} vs {steps} per dispatch"
    );
}

#[test]
fn wide_f32_is_honest_at_n16() {
    let Some(ctx) = context() else { return };
    let system = System::new(16, Sizes::Bi).unwrap();
    let protocol = bounded_n16();
    let initial = random_starts(16, 5, 0..3);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let engine = wide(
        &ctx,
        GpuOptions {
            precision: Precision::F32,
            ..Default::default()
        },
    );
    for (k, r) in run_quiet(&engine, &batch).iter().enumerate() {
        let r = r.as_ref().expect("finished");
        assert!(
            r.positions.iter().all(|x| x.is_finite()) && r.phi.is_finite(),
            "f32 run {k}: not finite"
        );
        assert!(
            !matches!(r.status, Status::Running | Status::NonFinite),
            "f32 run {k}: {}",
            r.status
        );
    }
}

#[test]
fn wide_layout_refuses_a_bad_workgroup_size() {
    let Some(ctx) = context() else { return };
    let err = GpuEngine::with_context(
        Arc::clone(&ctx),
        GpuOptions {
            layout: KernelLayout::Workgroup,
            wide_workgroup: Some(48),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("power of two"), "{err}");
}
