//! The GPU finder against its CPU twin (`CpuEngine`, `Finder::advance`).
//!
//! f64: the kernel repeats the CPU's expressions in the same order, so final
//! positions must agree within 1e-9 (on lavapipe they agree bit for bit),
//! with the same status, MD-step count and microstate. f32: an honest
//! status, no NaN, and the f64 microstate on most of a small slice.
//!
//! Without an adapter these tests print "skipped" and pass, unless
//! `BASINS_REQUIRE_GPU=1` (CI), where they fail.

mod common;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use basins::engine::cpu::CpuEngine;
use basins::engine::{Batch, Control, Engine};
use basins::gpu::GpuOptions;
use basins::model::classify::analyze;
use basins::model::sampling::random_starts;
use basins::model::{F32Protocol, Precision};
use basins::model::{Preset, Protocol, RunResult, Sizes, Status, System};
use common::parity::{self, Parity, Tolerance};
use common::protocols::{coarse, coarse_capped};
use common::slice::{paper_slice, paper_start as paper};
use common::{f64_context as context, gpu_engine as engine, run_quiet};

/// The thread layout's parity ([`Tolerance::THREAD_F64`]) and the same
/// microstates; returns the measurements.
fn assert_parity(
    system: &System,
    what: &str,
    cpu: &[Option<RunResult>],
    gpu: &[Option<RunResult>],
) -> Parity {
    let measured = parity::assert_parity(what, cpu, gpu, Tolerance::THREAD_F64);
    parity::assert_same_microstates(system, what, cpu, gpu);
    measured
}

#[test]
fn f64_matches_cpu_on_hard_starts() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Preset::Preview.protocol();
    let starts = [
        paper(0.7, 0.3),
        // Free disk on its partner's centre: the fixed +x normal rule.
        paper(0.2, 0.6),
        // Free disk in the corner, touching two walls at once.
        paper(0.0, 0.0),
        // Free disk on the top wall and on the box edge.
        paper(0.5, 1.0),
        // All three disks on one vertical line (a wall-column saddle start).
        vec![0.5, 0.2, 0.5, 0.5, 0.5, 0.8],
    ];
    let initial: Vec<f64> = starts.concat();
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    let gpu_engine = engine(&ctx, GpuOptions::default());
    let gpu = run_quiet(&gpu_engine, &batch);
    let parity = assert_parity(&system, "hard starts (preview)", &cpu, &gpu);
    parity.assert_md_steps_on_cpu_adapter(&ctx, "hard starts");
    // Every one of them crosses lavapipe's 65,535-iteration cap many times:
    // a truncated invocation would lose steps and break the parity above.
    let steps = gpu_engine.shape(3, initial.len() / 6).steps_per_dispatch as u64;
    let md: Vec<u64> = cpu.iter().flatten().map(|r| r.md_steps).collect();
    assert!(
        md.iter().all(|&m| m > 20 * steps),
        "MD steps per start: {md:?}"
    );
    assert!(
        md.iter().any(|&m| m > 1000 * steps),
        "MD steps per start: {md:?}"
    );
    let stats = gpu_engine.last_stats();
    assert!(
        stats.dispatches > 100,
        "only {} dispatches",
        stats.dispatches
    );
}

#[test]
fn f64_matches_cpu_at_extreme_damping() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    let initial: Vec<f64> = [paper(0.7, 0.3), paper(0.3, 0.2), paper(0.9, 0.9)].concat();
    for b_tilde in [0.01, 10.0] {
        let protocol = Protocol {
            b_tilde,
            ..coarse()
        };
        let batch = Batch {
            system: &system,
            protocol: &protocol,
            initial: &initial,
        };
        let cpu = run_quiet(&CpuEngine::default(), &batch);
        // Asking for far more steps per dispatch than lavapipe allows must
        // be capped on a CPU adapter, not silently truncate trajectories.
        let gpu = run_quiet(
            &engine(
                &ctx,
                GpuOptions {
                    steps_per_dispatch: Some(1_000_000),
                    ..Default::default()
                },
            ),
            &batch,
        );
        let what = format!("b_tilde = {b_tilde}");
        let parity = assert_parity(&system, &what, &cpu, &gpu);
        parity.assert_md_steps_on_cpu_adapter(&ctx, &what);
    }
}

#[test]
fn f64_queue_refills_slots_in_batch_order() {
    let Some(ctx) = context() else { return };
    let protocol = coarse();
    for (n, sizes, count) in [(2, Sizes::Mono, 12), (4, Sizes::Bi, 40), (7, Sizes::Bi, 6)] {
        let system = System::new(n, sizes).unwrap();
        let initial = random_starts(n, 17 + n as u64, 0..count as u64);
        let batch = Batch {
            system: &system,
            protocol: &protocol,
            initial: &initial,
        };
        let cpu = run_quiet(&CpuEngine::default(), &batch);
        // Few slots and short dispatches: every slot is refilled many times.
        let gpu_engine = engine(
            &ctx,
            GpuOptions {
                slots: Some(5),
                steps_per_dispatch: Some(97),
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
        let gpu = gpu_engine.try_run(&batch, &control).expect("GPU run");
        assert_eq!(
            done.load(Ordering::Relaxed),
            count,
            "progress must count every trajectory once"
        );
        let what = format!("N = {n} {sizes}, 5 slots");
        let parity = assert_parity(&system, &what, &cpu, &gpu);
        parity.assert_md_steps_on_cpu_adapter(&ctx, &what);
    }
}

/// The saddle-escape options (jam confirmation, seeded kicks) are in both
/// finders: same bits on lavapipe, also when a confirmation or a kick
/// straddles a dispatch boundary (short dispatches, few slots).
#[test]
fn f64_escape_options_match_cpu() {
    let Some(ctx) = context() else { return };
    let system = System::new(4, Sizes::Bi).unwrap();
    // Two starts on which the options change the run (the assertion at the
    // end): the first 16 draws of the 64-bit LCG this test used to carry.
    let initial = [
        0.08322361871645578,
        0.9252505553176928,
        0.8533693914329494,
        0.868984621271125,
        0.32646242300183304,
        0.810757467705691,
        0.8490356631652703,
        0.9297363962067859,
        0.833837636779891,
        0.2505878391109724,
        0.8947320935643187,
        0.31156163907195056,
        0.3649037351172205,
        0.469856730623901,
        0.4988116471809406,
        0.21203447702305023,
    ];
    for (what, protocol) in [
        (
            "jam confirmation",
            Protocol {
                confirm_k_tol: 1e-17,
                ..coarse_capped()
            },
        ),
        (
            "kick 1e-9 + confirmation",
            Protocol {
                escape: 1e-9,
                confirm_k_tol: 1e-17,
                ..coarse_capped()
            },
        ),
    ] {
        let batch = Batch {
            system: &system,
            protocol: &protocol,
            initial: &initial,
        };
        let cpu = run_quiet(&CpuEngine::default(), &batch);
        let gpu = run_quiet(
            &engine(
                &ctx,
                GpuOptions {
                    slots: Some(2),
                    steps_per_dispatch: Some(1999),
                    ..Default::default()
                },
            ),
            &batch,
        );
        let parity = assert_parity(&system, what, &cpu, &gpu);
        parity.assert_md_steps_on_cpu_adapter(&ctx, what);
        // The options must have changed something, or the test is empty.
        let plain = run_quiet(
            &CpuEngine::default(),
            &Batch {
                system: &system,
                protocol: &coarse_capped(),
                initial: &initial,
            },
        );
        let changed = plain
            .iter()
            .zip(&cpu)
            .filter(|(a, b)| a.as_ref().unwrap().md_steps != b.as_ref().unwrap().md_steps)
            .count();
        assert!(changed > 0, "{what}: no trajectory changed");
    }
}

#[test]
fn without_shortcut_gives_the_same_result() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = coarse();
    let initial: Vec<f64> = [paper(0.7, 0.3), paper(0.1, 0.9)].concat();
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    let mut options = GpuOptions::default();
    options.finder.no_contact_shortcut = false;
    let gpu = run_quiet(&engine(&ctx, options), &batch);
    let parity = assert_parity(&system, "no shortcut", &cpu, &gpu);
    parity.assert_md_steps_on_cpu_adapter(&ctx, "no shortcut");
}

/// The ablation's unspecialised kernel (N, sizes, protocol, flags read at
/// run time, private arrays for 16 disks) must reach the same packings as
/// the specialised one and the CPU, or its timing would not measure
/// specialisation alone. Not bitwise: with the constants unknown the shader
/// compiler rounds some expressions differently (on lavapipe the MD-step
/// counts of the Fig. 2 slice move by ~0.1%), so statuses, compression
/// steps, phi and positions are compared at the f64 parity tolerances.
/// N = 4 bidisperse, so both size classes are read at run time.
#[test]
fn unspecialised_kernel_reaches_the_same_packings() {
    let Some(ctx) = context() else { return };
    let system = System::new(4, Sizes::Bi).unwrap();
    let protocol = coarse();
    let initial = random_starts(4, 7, 0..3);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    let options = GpuOptions {
        unspecialised: true,
        ..GpuOptions::default()
    };
    let generic = engine(&ctx, options);
    assert!(generic.describe().contains("unspecialised"));
    let gpu = run_quiet(&generic, &batch);
    assert_parity(&system, "unspecialised", &cpu, &gpu);
}

#[test]
fn cancel_stops_early_with_none_for_the_rest() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Preset::Preview.protocol();
    let initial = random_starts(3, 5, 0..64);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| cancel.store(true, Ordering::Relaxed),
        cancel: &cancel,
    };
    let gpu = engine(
        &ctx,
        GpuOptions {
            slots: Some(4),
            ..Default::default()
        },
    );
    let start = std::time::Instant::now();
    let results = gpu.try_run(&batch, &control).expect("GPU run");
    let done = results.iter().filter(|r| r.is_some()).count();
    assert_eq!(results.len(), 64);
    assert!(
        (1..64).contains(&done),
        "{done} of 64 finished after cancel"
    );
    eprintln!("cancelled after {done} of 64 in {:?}", start.elapsed());
}

#[test]
fn f32_is_honest_and_mostly_agrees_with_f64() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Preset::Preview.protocol();
    let (w, h) = (6, 4);
    let initial = paper_slice(w, h);
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let f64_results = run_quiet(&engine(&ctx, GpuOptions::default()), &batch);
    // The raw kernel: what its own floors promise, before any f64 finish.
    let f32_engine = engine(
        &ctx,
        GpuOptions {
            precision: Precision::F32,
            f64_finish: false,
            ..Default::default()
        },
    );
    let f32_results = run_quiet(&f32_engine, &batch);
    let kernel = F32Protocol::from_protocol(&protocol).kernel;
    let mut agree = 0;
    let mut stable = 0;
    let mut max_dx: f64 = 0.0;
    for (k, (a, b)) in f64_results.iter().zip(&f32_results).enumerate() {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert!(
            b.positions.iter().all(|x| x.is_finite()),
            "f32 run {k}: NaN position"
        );
        assert!(
            b.v_per_n.is_finite() && b.phi.is_finite(),
            "f32 run {k}: NaN energy or phi"
        );
        assert_ne!(b.status, Status::NonFinite, "f32 run {k}");
        assert_ne!(b.status, Status::Running, "f32 run {k}");
        if b.status == Status::Jammed {
            // Honest: the f32 window it claims, within f32 rounding of V.
            assert!(
                b.v_per_n >= kernel.v_tol * 0.999 && b.v_per_n <= 2.0 * kernel.v_tol * 1.001,
                "f32 run {k}: jammed with V/N = {:e}",
                b.v_per_n
            );
        }
        if a.status != Status::Jammed {
            continue;
        }
        let aa = analyze(&system, &a.positions, a.phi);
        if !aa.stable {
            continue;
        }
        stable += 1;
        if b.status != Status::Jammed {
            continue;
        }
        let ab = analyze(&system, &b.positions, b.phi);
        // Same microstate: same backbone, every backbone disk label by label
        // within the f32 position tolerance.
        let dx = aa
            .backbone
            .iter()
            .map(|&i| {
                (a.positions[2 * i] - b.positions[2 * i])
                    .hypot(a.positions[2 * i + 1] - b.positions[2 * i + 1])
            })
            .fold(0.0, f64::max);
        if ab.stable && ab.backbone == aa.backbone && dx < F32Protocol::POSITION_TOL {
            agree += 1;
            max_dx = max_dx.max(dx);
        }
    }
    let fraction = agree as f64 / stable.max(1) as f64;
    eprintln!(
        "f32 vs f64 on a {w}x{h} slice (preview): {agree} of {stable} MS states agree ({:.0}%), max backbone distance {max_dx:e}",
        100.0 * fraction
    );
    // Measured on lavapipe: 23 of 23 (100%; 23 of the 24 f64 runs are MS states).
    assert!(stable >= 20, "only {stable} f64 MS states on the slice");
    assert!(
        fraction >= 0.8,
        "f32 agrees with f64 on only {:.0}% of the slice",
        100.0 * fraction
    );
}

#[test]
fn describe_names_adapter_and_precision() {
    let Some(ctx) = context() else { return };
    let e = engine(&ctx, GpuOptions::default());
    let d = e.describe();
    assert!(d.contains(&ctx.info().name) && d.contains("f64"), "{d}");
}

/// f32 with its f64 finish against f64 on every shipped scene (6 x 6, on
/// lavapipe), under the saddle-free `quick` preset at the scene's damping.
/// Not under the scenes' own `fast`: it declares jammed some creeping
/// states, which only its own trajectory reproduces. On n4-bi, 5 of 36
/// starts end with disk 0 still 2e-10 short of its contacts with disk 2
/// and the left wall, an empty backbone, so `unstable`; the f32 run's f64
/// finish compresses once more, which confirms the jam as `quick` does, and
/// reaches the packing of disks 0, 2 and 3 that `quick` reaches in f64.
/// Judged where f32 can be judged: f32 rounds each start by
/// ~3e-8 and every step by its precision, so a pixel whose outcome changes
/// under nudges of that scale (`floor_eps(F32)` = 1e-6, 4 nudged copies,
/// both in the f64 engine and in the f32 map itself) is undetermined at f32
/// and may end anywhere its neighbourhood does. On the determined
/// pixels f32 must reach f64's final configuration (to f64's tolerance)
/// on at least 99%, and the packings and microstates reached from them
/// must be as many. Without the finish the same f32 kernel splits one
/// packing into several (the spectra differ by ~1e-6), which the raw-kernel
/// count printed here shows.
#[test]
fn f32_with_the_f64_finish_has_the_f64_counts_on_every_shipped_scene() {
    use basins::model::classify::{Catalogue, classify_runs};
    use basins::model::nudge::{EndState, NudgeScope, floor_eps, same_position_tol};
    use basins::scene::{Scene, shipped_scenes_dir};
    use basins::study::determinacy::{Nudging, of_runs};
    use basins::study::map::compute_map;
    let Some(ctx) = context() else { return };
    let mut scenes: Vec<_> = std::fs::read_dir(shipped_scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 3, "{scenes:?}");
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    for path in scenes {
        let mut scene = Scene::load(&path).unwrap();
        scene.slice.width = 6;
        scene.slice.height = 6;
        scene.protocol = basins::model::Protocol {
            b_tilde: scene.protocol.b_tilde,
            ..basins::model::Preset::Quick.protocol()
        };
        let (system, protocol) = (&scene.system, &scene.protocol);
        let starts: Vec<f64> = (0..36u32)
            .flat_map(|k| {
                scene
                    .slice
                    .initial_condition(scene.slice.pixel_start(k % 6, k / 6))
            })
            .collect();
        let at_f32_scale = Nudging {
            count: 4,
            eps: floor_eps(Precision::F32),
            scope: NudgeScope::All,
        };
        let f64_runs: Vec<(RunResult, Vec<RunResult>)> = at_f32_scale
            .run(system, protocol, &starts, &CpuEngine::default(), &control)
            .unwrap()
            .into_iter()
            .map(|r| r.expect("finished"))
            .collect();
        let determined: Vec<bool> = f64_runs
            .iter()
            .map(|(own, nudged)| of_runs(system, own, nudged, Precision::F64).outcomes == 1)
            .collect();
        let finished = engine(
            &ctx,
            GpuOptions {
                precision: Precision::F32,
                ..Default::default()
            },
        );
        let raw = engine(
            &ctx,
            GpuOptions {
                precision: Precision::F32,
                f64_finish: false,
                ..Default::default()
            },
        );
        let map = |engine: &dyn Engine, nudges: u32| {
            let mut scene = scene.clone();
            scene.slice.nudges = nudges;
            compute_map(&scene, engine, Catalogue::new(system), &control).unwrap()
        };
        // The f32 map's own nudges (1e-6, in f32): f32's error is not only
        // the rounded start but every step's, which start nudges in f64 do
        // not sample.
        let f32_map = map(&finished, 4);
        let raw_map = map(&raw, 0);
        let determined: Vec<bool> = determined
            .iter()
            .zip(&f32_map.pixels)
            .map(|(d, p)| *d && p.determinacy.is_some_and(|d| d.outcomes == 1))
            .collect();
        let f32_runs: Vec<RunResult> = f32_map
            .pixels
            .iter()
            .map(|p| p.run.clone().expect("run"))
            .collect();
        let tol = same_position_tol(Precision::F64);
        let on_determined = |runs: &mut dyn Iterator<Item = &RunResult>| -> Vec<Option<RunResult>> {
            runs.zip(&determined)
                .filter(|(_, d)| **d)
                .map(|(r, _)| Some(r.clone()))
                .collect()
        };
        let f64_det = on_determined(&mut f64_runs.iter().map(|(own, _)| own));
        let f32_det = on_determined(&mut f32_runs.iter());
        let same = f64_det
            .iter()
            .zip(&f32_det)
            .filter(|(a, b)| {
                let end = |r: &Option<RunResult>| EndState::of(system, r.as_ref().unwrap());
                end(a).same_as(&end(b), tol)
            })
            .count();
        let counts_of = |runs: &[Option<RunResult>]| {
            let mut catalogue = Catalogue::new(system);
            classify_runs(&mut catalogue, runs);
            (catalogue.packings.len(), catalogue.microstates.len())
        };
        let whole = |m: &basins::study::map::BasinMap| {
            (m.catalogue.packings.len(), m.catalogue.microstates.len())
        };
        let all_f64: Vec<Option<RunResult>> =
            f64_runs.iter().map(|(own, _)| Some(own.clone())).collect();
        let n_det = f64_det.len();
        eprintln!(
            "{}: {n_det} of 36 determined at f32's scale (f64 and f32 nudges); on them f32 + f64 finish reaches \
             f64's final configuration on {same}, counts (packings, microstates) f64 {:?}, \
             f32 {:?}; whole map f64 {:?}, f32 + f64 finish {:?}, raw f32 {:?}",
            path.display(),
            counts_of(&f64_det),
            counts_of(&f32_det),
            counts_of(&all_f64),
            whole(&f32_map),
            whole(&raw_map)
        );
        // Most of a 6 x 6 slice is inside a basin; fewer would make the
        // comparison empty rather than passed.
        assert!(n_det >= 24, "{}: {n_det} of 36 determined", path.display());
        assert!(
            same as f64 >= 0.99 * n_det as f64,
            "{}: f32 agrees with f64 on {same} of {n_det} determined pixels",
            path.display()
        );
        assert_eq!(
            counts_of(&f32_det),
            counts_of(&f64_det),
            "{}: packings and microstates on the determined pixels",
            path.display()
        );
    }
}
