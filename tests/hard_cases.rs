//! The hard cases of the numerics, each with the reason it is hard beside it.
//!
//! Every case asserts: no NaN or infinity anywhere in the result, an honest
//! status (never `running`, and `non-finite` only where the case is about a
//! refused input), bounded work (MD steps under a stated bound), and the same
//! on the CPU engine and on the GPU engine (lavapipe in CI: f64 bit for bit
//! with the CPU, f32 on its own floors). Protocols are loose named ones and
//! budgets small, so the suite fits CI's two cores.

mod common;

use basins::engine::Batch;
use basins::engine::cpu::CpuEngine;
use basins::gpu::{GpuOptions, KernelLayout};
use basins::model::Precision;
use basins::model::classify::{Catalogue, Outcome, analyze};
use basins::model::finder::Finder;
use basins::model::sampling::{random_start, random_starts};
use basins::model::{Preset, Protocol, RunResult, Sizes, Status, System};
use basins::scene::shipped_scenes_dir;
use common::parity::{F64_POSITION_TOL, Positions, Tolerance, assert_parity};
use common::slice::paper_start as paper;
use common::{f64_context as context, gpu_engine, run_quiet};

/// The densest three-disk packing of the square (docs/model.md).
const PHI_N3: f64 = 0.6096448;

/// Finite numbers, an honest status, bounded work.
fn assert_honest(what: &str, r: &RunResult, max_md: u64) {
    assert!(
        r.positions.iter().all(|x| x.is_finite()),
        "{what}: non-finite positions {:?}",
        r.positions
    );
    assert!(
        r.phi.is_finite() && r.v_per_n.is_finite(),
        "{what}: phi {} V/N {}",
        r.phi,
        r.v_per_n
    );
    assert!(
        r.status != Status::Running && r.status != Status::NonFinite,
        "{what}: status {}",
        r.status
    );
    assert!(
        r.md_steps <= max_md,
        "{what}: {} MD steps, bound {max_md}",
        r.md_steps
    );
    if r.status == Status::Jammed {
        assert!(
            r.v_per_n >= 0.0 && r.phi > 0.0 && r.phi < 0.95,
            "{what}: {r:?}"
        );
    }
}

/// Run `starts` on the CPU and (when a device exists) the GPU f64 engine;
/// assert every result honest and the GPU bitwise the CPU. Returns the CPU's.
fn both(
    what: &str,
    system: &System,
    protocol: &Protocol,
    starts: &[Vec<f64>],
    max_md: u64,
) -> Vec<RunResult> {
    let initial: Vec<f64> = starts.concat();
    let batch = Batch {
        system,
        protocol,
        initial: &initial,
    };
    let cpu = cpu_runs(what, &batch, max_md);
    if let Some(ctx) = context() {
        let engine = gpu_engine(&ctx, GpuOptions::default());
        // The thread layout is bitwise the CPU on lavapipe; the workgroup
        // layout (auto from N = 24) sums its reductions in a tree, so its
        // positions agree to rounding (tests/gpu_wide.rs, docs/gpu.md).
        // Elsewhere only the statuses are compared.
        let tol = if !ctx.is_cpu() {
            Tolerance::STATUS
        } else if engine.layout(system.n()) == KernelLayout::Thread {
            Tolerance {
                positions: Positions::Bitwise,
                md_steps: true,
                ..Tolerance::STATUS
            }
        } else {
            Tolerance {
                positions: Positions::Within(F64_POSITION_TOL),
                md_steps: true,
                ..Tolerance::STATUS
            }
        };
        let gpu = run_quiet(&engine, &batch);
        for (k, g) in gpu.iter().enumerate() {
            let g = g.as_ref().expect("GPU finished");
            assert_honest(&format!("{what} [gpu {k}]"), g, max_md);
        }
        let cpu: Vec<Option<RunResult>> = cpu.iter().cloned().map(Some).collect();
        assert_parity(what, &cpu, &gpu, tol);
    }
    cpu
}

/// `batch` on the CPU engine, every result asserted honest.
fn cpu_runs(what: &str, batch: &Batch, max_md: u64) -> Vec<RunResult> {
    let cpu: Vec<RunResult> = run_quiet(&CpuEngine::default(), batch)
        .into_iter()
        .map(|r| r.expect("finished"))
        .collect();
    for (k, r) in cpu.iter().enumerate() {
        assert_honest(&format!("{what} [cpu {k}]"), r, max_md);
    }
    cpu
}

fn is_ms(system: &System, r: &RunResult) -> bool {
    r.status == Status::Jammed && analyze(system, &r.positions, r.phi).stable
}

/// A straight column: three disks on one vertical line, the lower one on the
/// bottom wall. To compress further the column must buckle sideways, and
/// only asymmetries of order 1e-16 drive that (docs/model.md, "Saddles"). It must
/// end in an MS packing or an honest status, never hang: `preview`'s cap
/// bounds every relaxation at 1e7 steps, and `preview` stops on the column
/// (`unstable`). `escape` resolves it along its unstable mode
/// (`saddle_retries`) and must reach an MS packing from every column.
#[test]
fn straight_column_along_a_wall_ends_honestly() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let starts = vec![
        vec![0.5, 0.2, 0.5, 0.5, 0.5, 0.8],
        vec![0.5, 0.0, 0.5, 0.5, 0.5, 1.0],
        // Two disks side by side on the bottom wall, one above: a horizontal column.
        vec![0.3, 0.0, 0.7, 0.0, 0.5, 0.6],
    ];
    for preset in [Preset::Preview, Preset::Escape] {
        let protocol = Protocol {
            max_relax_steps: 10_000_000,
            ..preset.protocol()
        };
        let runs = both(preset.name(), &system, &protocol, &starts, 200_000_000);
        for (k, r) in runs.iter().enumerate() {
            eprintln!(
                "column {k} ({}): {} phi {} MS {} md {}",
                preset.name(),
                r.status,
                r.phi,
                is_ms(&system, r),
                r.md_steps
            );
            if preset == Preset::Escape {
                assert!(
                    is_ms(&system, r),
                    "escape left column {k} on a saddle: {r:?}"
                );
            }
        }
    }
}

/// Coincident centres have no pair normal: docs/model.md fixes it to +x on the
/// lower label, never NaN. Nearly coincident ones (1e-13 apart, below the
/// 1e-12 sigma threshold, and 1e-9 apart, above it) take the two branches.
#[test]
fn coincident_and_nearly_coincident_starts() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let starts = vec![
        vec![0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
        paper(0.2, 0.6),
        paper(0.2 + 1e-13, 0.6),
        paper(0.2 + 1e-9, 0.6 - 1e-9),
    ];
    let runs = both(
        "coincident",
        &system,
        &Preset::Preview.protocol(),
        &starts,
        50_000_000,
    );
    // The paper's partners: all three reach the one packing of N = 3.
    for r in &runs[1..] {
        assert!(is_ms(&system, r), "{r:?}");
        assert!((r.phi - PHI_N3).abs() < 1e-6, "phi {}", r.phi);
    }
}

/// A centre exactly on a wall or in a corner starts with half a disk outside
/// the box: the signed wall distance pushes it back in.
#[test]
fn starts_on_walls_and_in_corners() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let starts = vec![
        paper(0.0, 0.0),
        paper(1.0, 1.0),
        paper(0.0, 0.5),
        paper(1.0, 0.3),
        paper(0.5, 1.0),
        vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
    ];
    let runs = both(
        "walls",
        &system,
        &Preset::Preview.protocol(),
        &starts,
        50_000_000,
    );
    for r in &runs[..5] {
        assert!(is_ms(&system, r), "{r:?}");
        assert!((r.phi - PHI_N3).abs() < 1e-6, "phi {}", r.phi);
    }
}

/// The damping extremes: b_tilde = 0.01 is inertial (disks bounce for a long
/// time), b_tilde = 10 overdamped (they creep, and a loose K_tol stops them on
/// a saddle: `fast` jams an unstable state at phi = 0.595, which the jam
/// confirmation of `escape` resolves into the MS packing).
#[test]
fn extreme_damping() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let start = vec![paper(0.7, 0.3)];
    let inertial = Protocol {
        b_tilde: 0.01,
        ..Preset::Preview.protocol()
    };
    let r = &both("b_tilde = 0.01", &system, &inertial, &start, 100_000_000)[0];
    assert!(is_ms(&system, r), "{r:?}");
    let fast = Protocol {
        b_tilde: 10.0,
        ..Preset::Fast.protocol()
    };
    let r = &both("b_tilde = 10 fast", &system, &fast, &start, 100_000_000)[0];
    assert!(!is_ms(&system, r) && r.phi < 0.6, "fast: {r:?}");
    let escape = Protocol {
        b_tilde: 10.0,
        ..Preset::Escape.protocol()
    };
    let r = &both("b_tilde = 10 escape", &system, &escape, &start, 200_000_000)[0];
    assert!(is_ms(&system, r), "escape: {r:?}");
    assert!((r.phi - PHI_N3).abs() < 1e-6, "escape: phi {}", r.phi);
}

/// dt_tilde near the stability limit of velocity Verlet: just below the
/// accepted maximum it still runs honestly; above it the protocol is refused
/// with an error naming the field, and a finder forced to run anyway ends
/// with a status (here: whatever it reaches), never a hang or a panic.
#[test]
fn dt_tilde_near_the_stability_limit() {
    use basins::model::protocol::DT_TILDE_MAX;
    let system = System::new(3, Sizes::Mono).unwrap();
    let near = Protocol {
        dt_tilde: 0.45,
        ..Preset::Preview.protocol()
    };
    near.validate().unwrap();
    let runs = both(
        "dt_tilde = 0.45",
        &system,
        &near,
        &[paper(0.7, 0.3)],
        50_000_000,
    );
    assert!(is_ms(&system, &runs[0]), "{:?}", runs[0]);
    let above = Protocol {
        dt_tilde: 2.5,
        ..near
    };
    let e = above.validate().unwrap_err().to_string();
    assert!(
        e.contains("dt_tilde") && e.contains("stability") && e.contains(&DT_TILDE_MAX.to_string()),
        "{e}"
    );
    // Unvalidated on purpose: the finder itself must not explode either.
    let mut finder = Finder::new(&system, &above, &paper(0.7, 0.3));
    finder.advance(5_000_000);
    let r = finder.result();
    assert!(
        r.status != Status::Running || r.md_steps == 5_000_000,
        "{r:?}"
    );
    if r.status != Status::NonFinite {
        assert!(r.positions.iter().all(|x| x.is_finite()), "{r:?}");
    }
}

/// f32 near jamming: overlaps of 1e-6 of a diameter are a few ulps, so the
/// f32 protocol's floors (V_tol >= 1e-12, K_tol >= 1e-16/b^2, Kahan-summed
/// positions) must still end jammed near the f64 phi_J, not stall.
#[test]
fn f32_near_jamming() {
    let Some(ctx) = context() else { return };
    let system = System::new(3, Sizes::Mono).unwrap();
    let initial: Vec<f64> = [paper(0.7, 0.3), paper(0.1, 0.9), paper(0.0, 0.0)].concat();
    for preset in [Preset::Preview, Preset::Escape] {
        let protocol = preset.protocol();
        let batch = Batch {
            system: &system,
            protocol: &protocol,
            initial: &initial,
        };
        let f32_engine = gpu_engine(
            &ctx,
            GpuOptions {
                precision: Precision::F32,
                ..Default::default()
            },
        );
        let gpu = run_quiet(&f32_engine, &batch);
        for (k, r) in gpu.iter().enumerate() {
            let r = r.as_ref().expect("finished");
            let what = format!("f32 {} [{k}]", preset.name());
            assert_honest(&what, r, 50_000_000);
            assert_eq!(r.status, Status::Jammed, "{what}");
            assert!((r.phi - PHI_N3).abs() < 1e-5, "{what}: phi {}", r.phi);
        }
    }
}

/// N = 100, the model's largest system: 4950 pairs per force evaluation.
/// A bounded budget only (a full run is a benchmark, not a test): finite
/// numbers and an honest status on both engines.
#[test]
fn n100_bounded_run() {
    let system = System::new(100, Sizes::Bi).unwrap();
    let start = random_start(100, 7, 0);
    let protocol = Protocol {
        dphi: 1e-2,
        k_tol: 1e-14,
        v_tol: 1e-10,
        max_relax_steps: 2_000,
        ..Protocol::reference()
    };
    both("N = 100", &system, &protocol, &[start], 400_000);
}

/// The N = 4 bidisperse packing with two rattlers (a small disk in a corner
/// and one caged by the large disks), reached from a slice pixel: the
/// rattler pruning must run to its fixed point and the backbone stay MS.
/// Then the classification must be stable under 1e-12 perturbations of the
/// final state (its spectrum has close eigenvalues: the sort and the 1e-6
/// matching must not flip).
#[test]
fn several_rattlers_and_perturbed_classification() {
    let system = System::new(4, Sizes::Bi).unwrap();
    let start = vec![vec![
        0.041666666666666664,
        0.9583333333333334,
        0.7,
        0.3,
        0.3,
        0.7,
        0.75,
        0.75,
    ]];
    let r = both(
        "rattlers",
        &system,
        &Preset::Preview.protocol(),
        &start,
        50_000_000,
    )
    .remove(0);
    let a = analyze(&system, &r.positions, r.phi);
    assert!(a.stable, "{r:?}");
    assert_eq!(a.n_rattlers(), 2, "{r:?}");
    let n3 = System::new(3, Sizes::Mono).unwrap();
    let r3 = both(
        "N = 3",
        &n3,
        &Preset::Preview.protocol(),
        &[paper(0.7, 0.3)],
        50_000_000,
    )
    .remove(0);
    for (system, r) in [(&system, &r), (&n3, &r3)] {
        let mut catalogue = Catalogue::new(system);
        let a = analyze(system, &r.positions, r.phi);
        let first = catalogue.classify(system, &r.positions, &a, r.phi);
        assert!(matches!(first, Outcome::Stable { .. }));
        // Deterministic +-1e-12 perturbations, 16 of them.
        let n = system.n();
        let uniform = random_starts(n, 1, 0..16);
        for u in uniform.chunks(2 * n) {
            let x: Vec<f64> = r
                .positions
                .iter()
                .zip(u)
                .map(|(&x, &u)| x + 1e-12 * (2.0 * u - 1.0))
                .collect();
            let b = analyze(system, &x, r.phi);
            assert_eq!(b.backbone, a.backbone);
            assert_eq!(b.n_rattlers(), a.n_rattlers());
            let again = catalogue.classify(system, &x, &b, r.phi);
            assert_eq!(again, first, "perturbed state classified differently");
        }
        assert_eq!(catalogue.packings.len(), 1);
        assert_eq!(catalogue.microstates.len(), 1);
    }
}

/// Weak damping and jam confirmation: at `b_tilde = 0.1` a loose `K_tol`
/// can end relaxations at the turning points of an oscillation, and every
/// confirmation then found the state below the window and restarted the
/// compression, for minutes per start (the first pixel of a 4 x 4 N = 4
/// slice). `MAX_CONFIRM_RESTARTS` bounds that: `escape` must end there
/// honestly within a few million MD steps, on CPU and GPU alike.
#[test]
fn confirmation_under_weak_damping_is_bounded() {
    let mut scene = basins::scene::Scene::load(&shipped_scenes_dir().join("n4-bi.toml")).unwrap();
    scene.slice.width = 4;
    scene.slice.height = 4;
    let start = scene.slice.initial_conditions()[..8].to_vec();
    let protocol = Protocol {
        b_tilde: 0.1,
        ..Preset::Escape.protocol()
    };
    let r = &both(
        "b_tilde = 0.1 escape",
        &scene.system,
        &protocol,
        &[start],
        20_000_000,
    )[0];
    assert_eq!(r.status, Status::Jammed, "{r:?}");
}

/// Strong damping: a disk creeps at `v ~ F / b`, so at `b_tilde = 10` a
/// fixed `K_tol = 1e-20` ends relaxations while forces are still ~10x those
/// it leaves at `b_tilde = 1`, and `quick` without its damping-scaled rule
/// declares creeping states jammed (52% of 150 N = 4 census starts
/// `unstable`, docs/analysis.md). With the rule (`K_tol b_tilde^-4` here, on in
/// `quick`) the same starts reach MS packings. CPU only: the GPU kernels
/// read the same scaled constants (`KernelProtocol::f64`, unit-tested).
#[test]
fn strong_damping_needs_the_damping_scaled_k_tol() {
    let system = System::new(4, Sizes::Bi).unwrap();
    let starts = random_starts(4, 1, 0..12);
    let not_ms = |protocol: &Protocol| {
        let batch = Batch {
            system: &system,
            protocol,
            initial: &starts,
        };
        cpu_runs("b_tilde = 10", &batch, 200_000_000)
            .iter()
            .filter(|r| !is_ms(&system, r))
            .count()
    };
    let quick = Protocol {
        b_tilde: 10.0,
        ..Preset::Quick.protocol()
    };
    assert!(quick.damping_scaled_k_tol);
    let fixed = not_ms(&Protocol {
        damping_scaled_k_tol: false,
        ..quick
    });
    let scaled = not_ms(&quick);
    eprintln!("b_tilde = 10, 12 N = 4 starts not MS: {fixed} fixed K_tol, {scaled} scaled");
    assert!(fixed >= 3, "fixed K_tol: {fixed} of 12 not MS");
    assert!(scaled <= 1, "scaled K_tol: {scaled} of 12 not MS");
}

/// Saddles at the prestress scale (docs/accuracy.md). N = 100 census start
/// 1 under `quick` jams in a network of straight force chains: every disk
/// a rattler by the 3-contact rule, 15 unstable modes between -8e-9 and
/// -1e-9 of the largest eigenvalue (the prestress of `V_tol = 1e-16`). At
/// `b_tilde = 1` those modes grow by `e` only every ~1e9 MD steps, and a
/// descent at the end alone comes back to the same saddle (decompression
/// straightens the chains again). The state is stored
/// (`tests/data/n100-chain-saddle.json`) because reaching it costs 1.2e8
/// MD steps. The `descent` preset must leave it within a fixed `phi` at
/// once and then reach an MS packing within 6e7 MD steps, and
/// `descent-fire` must reach one in half those steps. CPU only: both
/// engines run this resolution as the same CPU post-pass
/// (`finish_on_cpu`).
#[test]
fn force_chain_saddle_at_n100_is_descended_to_an_ms_packing() {
    use basins::model::FinderOptions;
    use basins::model::descent::{descend, unstable_modes};
    use basins::model::saddle::resolve;
    #[derive(serde::Deserialize)]
    struct Stored {
        phi: f64,
        v_per_n: f64,
        positions: Vec<f64>,
    }
    let stored: Stored =
        serde_json::from_str(include_str!("data/n100-chain-saddle.json")).expect("stored saddle");
    let system = System::new(100, Sizes::Bi).unwrap();
    let (x, phi) = (&stored.positions, stored.phi);
    let a = analyze(&system, x, phi);
    assert!(a.backbone.is_empty() && !a.stable, "a chain network");
    let (modes, lowest) = unstable_modes(&system, x, phi).expect("a saddle");
    let sigma = basins::model::classify::diameters(&system, phi);
    let all: Vec<usize> = (0..100).collect();
    let h = basins::model::contact::hessian(x, &sigma, &all);
    let largest = nalgebra::DMatrix::from_row_slice(200, 200, &h)
        .symmetric_eigenvalues()
        .max();
    let relative = lowest / largest;
    eprintln!(
        "{} unstable modes, lowest {relative:.3e} of the largest",
        modes.len()
    );
    assert!(modes.len() >= 10, "{} unstable modes", modes.len());
    assert!((-1e-8..-1e-9).contains(&relative), "lowest {relative:e}");

    let protocol = Preset::Descent.protocol();
    let options = FinderOptions::default();
    // At fixed phi the descent leaves the window: the chains buckle and
    // every stressed contact opens.
    let descended = descend(&system, &protocol, options, x, phi, 1);
    eprintln!(
        "descent: V/N {:.3e} -> {:.3e} in {} MD steps",
        stored.v_per_n, descended.v_per_n, descended.md_steps
    );
    assert!(!descended.capped);
    assert!(
        descended.v_per_n < 1e-3 * protocol.v_tol,
        "{:e}",
        descended.v_per_n
    );
    assert!(descended.md_steps < 2_000_000, "{}", descended.md_steps);

    let jammed_at_saddle = |stored: &Stored| RunResult {
        status: Status::Jammed,
        positions: stored.positions.clone(),
        phi: stored.phi,
        v_per_n: stored.v_per_n,
        compression_steps: 0,
        md_steps: 0,
        effects: Default::default(),
    };
    let start = random_start(100, 1, 1);
    let r = resolve(
        &system,
        &protocol,
        options,
        &start,
        jammed_at_saddle(&stored),
    );
    assert_honest("N = 100 chain saddle", &r, 60_000_000);
    let a = analyze(&system, &r.positions, r.phi);
    eprintln!(
        "resolved: phi {:.9} (saddle {phi:.9}), {} MD steps, {} rattlers",
        r.phi,
        r.md_steps,
        a.n_rattlers()
    );
    assert!(is_ms(&system, &r), "{:?} stable {}", r.status, a.stable);
    // The packing lies above the saddle's phi, within a compression step.
    assert!(r.phi > phi && r.phi < phi + protocol.dphi, "phi {}", r.phi);

    // `descent-fire` leaves the same saddle by FIRE: MS, above it, and in
    // half the damped resolution's MD steps or fewer (measured: 1.03e7
    // against 3.43e7, the same phi to 1e-9).
    let fire = Preset::DescentFire.protocol();
    let f = resolve(&system, &fire, options, &start, jammed_at_saddle(&stored));
    assert_honest("N = 100 chain saddle, FIRE", &f, 60_000_000);
    eprintln!(
        "by FIRE: phi {:.9}, {} MD steps (damped: {})",
        f.phi, f.md_steps, r.md_steps
    );
    assert!(is_ms(&system, &f), "{:?}", f.status);
    assert!(f.phi > phi && f.phi < phi + fire.dphi, "phi {}", f.phi);
    assert!(
        2 * f.md_steps < r.md_steps,
        "{} vs {}",
        f.md_steps,
        r.md_steps
    );
}

/// A flat valley: N = 10 census starts 791 and 393 (seed 1), under the
/// `descent` census 5.3e8 MD steps and `relax-failed` at 1e8
/// (docs/analysis.md). 791 first jams with an empty backbone, one unstable
/// mode and a net force of 4.4e-2 of the mean pair force; 393 as an MS
/// state still creeping (2.7e-2). A damped relaxation at `b_tilde = 1`
/// slides down such a valley at the speed of its softest curvature; FIRE
/// gathers momentum along it, once a relaxation has run `FIRE_AFTER_STEPS`
/// damped steps. `descent-fire` must keep the first runs bit for bit and
/// end both in force-balanced MS packings above their first jams within
/// 1e7 MD steps of resolution (measured: 1.53e6 and 1.2e5).
#[test]
fn fire_crosses_the_flat_valleys_of_n10() {
    use basins::model::FinderOptions;
    use basins::model::classify::{CREEPING, force_imbalance};
    let system = System::new(10, Sizes::Bi).unwrap();
    let descent = Preset::Descent.protocol();
    let fire = Preset::DescentFire.protocol();
    for sample in [791, 393] {
        let start = random_start(10, 1, sample);
        let first = basins::model::find_packing(&system, &fire, &start);
        assert_eq!(
            first,
            basins::model::find_packing(&system, &descent, &start),
            "sample {sample}: the first run is the protocol's"
        );
        let (creep, _) = force_imbalance(&system, &first.positions, first.phi).unwrap();
        assert!(creep > 10.0 * CREEPING, "sample {sample}: {creep:e}");
        let r = basins::model::saddle::resolve(
            &system,
            &fire,
            FinderOptions::default(),
            &start,
            first.clone(),
        );
        assert_honest("N = 10 flat valley", &r, first.md_steps + 10_000_000);
        let (balanced, _) = force_imbalance(&system, &r.positions, r.phi).unwrap();
        eprintln!(
            "sample {sample}: MS at phi {:.9} (first jam {:.9}), {} MD steps of resolution, net force {balanced:.2e}",
            r.phi,
            first.phi,
            r.md_steps - first.md_steps
        );
        assert!(is_ms(&system, &r), "sample {sample}: {:?}", r.status);
        assert!(balanced < CREEPING, "sample {sample}: {balanced:e}");
        assert!(
            r.phi >= first.phi && r.phi < first.phi + fire.dphi,
            "sample {sample}: phi {} from {}",
            r.phi,
            first.phi
        );
    }
}

/// A creeping end state: N = 8 census start 287 (seed 5). Under `quick`
/// the bisection comes back eight times (`MAX_CONFIRM_RESTARTS`) to a
/// state in the jamming window where disk 4 touches the left wall and
/// disk 2 along lines 27 degrees apart, so it cannot be in force balance:
/// it slides too slowly for `K/N` to reach `K_tol`, and out of the window
/// whenever the jam confirmation lets it. The all-disk dynamical matrix is
/// positive definite, but the 3-contact rule empties the backbone: the
/// state counts as unstable, and its net force says why. `descent`'s
/// strict retries (every relaxation of a resumed run at the confirmation's
/// `K_tol`) let the bisection read relaxed states and reach an MS packing
/// in force balance (docs/accuracy.md, "Creeping states").
#[test]
fn a_creeping_n8_state_is_told_apart_and_descent_resolves_it() {
    use basins::model::classify::{CREEPING, force_imbalance};
    let system = System::new(8, Sizes::Bi).unwrap();
    let start = random_start(8, 5, 287);
    // The census's trajectory: the finder, then the saddle resolution.
    let trajectory = |preset: Preset| {
        let protocol = preset.protocol();
        let first = basins::model::find_packing(&system, &protocol, &start);
        let options = basins::model::FinderOptions::default();
        basins::model::saddle::resolve(&system, &protocol, options, &start, first)
    };
    let quick = trajectory(Preset::Quick);
    assert_eq!(quick.status, Status::Jammed);
    let a = analyze(&system, &quick.positions, quick.phi);
    assert!(!a.stable && a.backbone.is_empty(), "an emptied backbone");
    let (imbalance, disk) = force_imbalance(&system, &quick.positions, quick.phi).unwrap();
    eprintln!("quick: net force {imbalance:.3e} of the mean pair force on disk {disk}");
    assert!(
        imbalance > 10.0 * CREEPING && disk == 4,
        "{imbalance:e} on disk {disk}"
    );
    // Positive definite all the same: no mode to resolve along.
    let spectrum = basins::model::descent::all_disk_spectrum(&system, &quick.positions, quick.phi);
    assert!(
        spectrum[0] > 1e-6,
        "lowest {:e} of the largest",
        spectrum[0]
    );

    let descent = trajectory(Preset::Descent);
    assert_eq!(descent.status, Status::Jammed);
    assert!(analyze(&system, &descent.positions, descent.phi).stable);
    let (balanced, _) = force_imbalance(&system, &descent.positions, descent.phi).unwrap();
    eprintln!(
        "descent: MS at phi {:.9} in {} MD steps, net force {balanced:.2e}",
        descent.phi, descent.md_steps
    );
    assert!(balanced < CREEPING, "{balanced:e}");
    assert!(descent.phi > quick.phi, "jammed above the creeping state");
}
