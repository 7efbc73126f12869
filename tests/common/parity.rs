//! One CPU-vs-GPU parity assertion: the GPU engine's results against the
//! CPU engine's on the same batch, at a stated tolerance.

use basins::gpu::GpuContext;
use basins::model::classify::{Catalogue, Outcome, analyze};
use basins::model::{RunResult, Status, System};

/// Final positions of GPU and CPU agree within this where they are not
/// bitwise: room for fused multiply-adds on real GPUs and for the tree
/// reductions of the workgroup layout (docs/gpu.md).
pub const F64_POSITION_TOL: f64 = 1e-9;
/// `phi` of GPU and CPU agree within this: the same compression schedule.
pub const F64_PHI_TOL: f64 = 1e-12;
/// V/N agrees within this, relative: a few ulps of summation order.
pub const V_PER_N_REL_TOL: f64 = 1e-9;

/// How final positions are compared.
#[derive(Clone, Copy, Debug)]
pub enum Positions {
    /// Bit for bit (`to_bits`), every coordinate.
    Bitwise,
    /// Every coordinate within this absolute difference.
    Within(f64),
    /// Not compared (a device whose rounding is not the CPU's).
    Unchecked,
}

/// What must agree. Status always does, and every GPU position and `phi`
/// must be finite.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance {
    pub positions: Positions,
    /// `|phi_cpu - phi_gpu|` at most this.
    pub phi: Option<f64>,
    /// `|V/N_cpu - V/N_gpu|` at most this times `|V/N_cpu|`.
    pub v_per_n_rel: Option<f64>,
    pub compression_steps: bool,
    /// MD-step counts asserted equal; otherwise differences are counted
    /// and printed ([`Parity::md_differ`]).
    pub md_steps: bool,
}

impl Tolerance {
    /// Status only (what holds on any device).
    pub const STATUS: Tolerance = Tolerance {
        positions: Positions::Unchecked,
        phi: None,
        v_per_n_rel: None,
        compression_steps: false,
        md_steps: false,
    };

    /// The thread layout in f64: the kernel repeats the CPU's expressions
    /// in the same order, so positions within [`F64_POSITION_TOL`] (bitwise
    /// on lavapipe), the same `phi` and compression steps; MD-step counts
    /// are reported (see [`Parity::assert_md_steps_on_cpu_adapter`]).
    pub const THREAD_F64: Tolerance = Tolerance {
        positions: Positions::Within(F64_POSITION_TOL),
        phi: Some(F64_PHI_TOL),
        v_per_n_rel: None,
        compression_steps: true,
        md_steps: false,
    };

    /// The workgroup layout in f64 (`tests/gpu_wide.rs`): K and V summed in
    /// trees only move V/N by a few ulps, so step counts are equal, V/N
    /// within [`V_PER_N_REL_TOL`] relative and positions within
    /// [`F64_POSITION_TOL`].
    pub const WORKGROUP_F64: Tolerance = Tolerance {
        positions: Positions::Within(F64_POSITION_TOL),
        phi: Some(F64_PHI_TOL),
        v_per_n_rel: Some(V_PER_N_REL_TOL),
        compression_steps: true,
        md_steps: true,
    };
}

/// What a parity check measured.
#[derive(Clone, Copy, Debug, Default)]
pub struct Parity {
    /// Largest position difference over every trajectory and coordinate.
    pub max_dx: f64,
    /// Trajectories whose MD-step counts differ (only where not asserted).
    pub md_differ: usize,
}

impl Parity {
    /// On lavapipe (IEEE, no contraction) the thread kernel is bitwise the
    /// CPU; on a driver that fuses multiply-adds the counts may drift, which
    /// [`assert_parity`] reports but this asserts only on a CPU adapter.
    pub fn assert_md_steps_on_cpu_adapter(&self, ctx: &GpuContext, what: &str) {
        if ctx.is_cpu() {
            assert_eq!(
                self.md_differ, 0,
                "{what}: md_steps differ on a CPU adapter"
            );
        }
    }
}

/// Assert that `gpu` matches `cpu` trajectory by trajectory at `tol`;
/// return (and print) what was measured.
///
/// # Panics
/// On a missing result or any difference beyond `tol`, naming `what` and
/// the trajectory.
pub fn assert_parity(
    what: &str,
    cpu: &[Option<RunResult>],
    gpu: &[Option<RunResult>],
    tol: Tolerance,
) -> Parity {
    assert_eq!(cpu.len(), gpu.len(), "{what}: result counts");
    let mut parity = Parity::default();
    for (k, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        let c = c.as_ref().expect("CPU finished");
        let g = g
            .as_ref()
            .unwrap_or_else(|| panic!("{what}: GPU trajectory {k} missing"));
        assert_eq!(
            c.status, g.status,
            "{what}: trajectory {k} status (cpu md {}, gpu md {})",
            c.md_steps, g.md_steps
        );
        assert!(
            g.positions.iter().all(|x| x.is_finite()) && g.phi.is_finite(),
            "{what}: trajectory {k} not finite"
        );
        assert_eq!(
            c.positions.len(),
            g.positions.len(),
            "{what}: trajectory {k}"
        );
        let dx = c
            .positions
            .iter()
            .zip(&g.positions)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        match tol.positions {
            Positions::Bitwise => {
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&c.positions),
                    bits(&g.positions),
                    "{what}: trajectory {k} positions not bitwise (max |dx| {dx:e})"
                );
            }
            Positions::Within(limit) => assert!(
                dx <= limit,
                "{what}: trajectory {k} positions differ by {dx:e}"
            ),
            Positions::Unchecked => {}
        }
        if let Some(limit) = tol.phi {
            assert!(
                (c.phi - g.phi).abs() <= limit,
                "{what}: trajectory {k} phi {} vs {}",
                c.phi,
                g.phi
            );
        }
        if let Some(rel) = tol.v_per_n_rel {
            let dv = (c.v_per_n - g.v_per_n).abs();
            assert!(
                dv <= rel * c.v_per_n.abs().max(1e-300),
                "{what}: trajectory {k} V/N {:e} vs {:e}",
                c.v_per_n,
                g.v_per_n
            );
        }
        if tol.compression_steps {
            assert_eq!(
                c.compression_steps, g.compression_steps,
                "{what}: trajectory {k} compression steps"
            );
        }
        if tol.md_steps {
            assert_eq!(c.md_steps, g.md_steps, "{what}: trajectory {k} MD steps");
        } else if c.md_steps != g.md_steps {
            parity.md_differ += 1;
            eprintln!(
                "{what}: trajectory {k}: md_steps cpu {} gpu {}",
                c.md_steps, g.md_steps
            );
        }
        parity.max_dx = parity.max_dx.max(dx);
    }
    let jammed = cpu
        .iter()
        .flatten()
        .filter(|r| r.status == Status::Jammed)
        .count();
    eprintln!(
        "{what}: {} trajectories, {jammed} jammed, max |dx| = {:e}, md_steps differ in {}",
        cpu.len(),
        parity.max_dx,
        parity.md_differ
    );
    parity
}

/// Microstate ids of both result sets, classified in one catalogue.
fn outcomes(system: &System, sets: [&[Option<RunResult>]; 2]) -> [Vec<Outcome>; 2] {
    let mut catalogue = Catalogue::new(system);
    sets.map(|set| {
        set.iter()
            .map(|r| {
                let r = r.as_ref().expect("finished");
                if r.status != Status::Jammed {
                    return Outcome::NotJammed;
                }
                let a = analyze(system, &r.positions, r.phi);
                catalogue.classify(system, &r.positions, &a, r.phi)
            })
            .collect()
    })
}

/// Assert that both result sets land in the same microstates, trajectory by
/// trajectory (one catalogue for both, so ids are comparable).
pub fn assert_same_microstates(
    system: &System,
    what: &str,
    cpu: &[Option<RunResult>],
    gpu: &[Option<RunResult>],
) {
    let [oc, og] = outcomes(system, [cpu, gpu]);
    assert_eq!(oc, og, "{what}: microstates differ");
}
