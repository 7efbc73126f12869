//! Named test protocols, cheaper than the presets. Each says why it is loose
//! and what it still guarantees; a test names the one it runs, and a test
//! that needs something else states its own fields beside its reason.
//! Changing one here changes every test that names it.

use basins::model::{Preset, Protocol};

/// `dphi = 1e-2` (100x the reference's first step), `K_tol = 1e-16`,
/// `V_tol = 1e-12`, relaxations capped at 1e6 MD steps: the CPU-vs-GPU
/// batches of `gpu_parity` and `gpu_wide`, which run on lavapipe's two
/// cores and compare the engines, not the physics.
///
/// Loose: coarse compression steps and early relaxation stops put `phi_J`
/// off the reference protocol's and stop more runs on saddles. Still: a
/// valid protocol that both engines run step for step the same way (what
/// the parity tests compare), and no relaxation runs past 1e6 MD steps.
pub fn coarse() -> Protocol {
    Protocol {
        dphi: 1e-2,
        k_tol: 1e-16,
        v_tol: 1e-12,
        max_relax_steps: 1_000_000,
        ..Protocol::reference()
    }
}

/// [`coarse`] with relaxations capped at 2e4 MD steps: a jam confirmation
/// that creeps (the case it exists for) ends `relax-failed` at a bounded
/// cost on lavapipe instead of running to 1e6. Still what [`coarse`]
/// guarantees, with every relaxation under 2e4 MD steps.
pub fn coarse_capped() -> Protocol {
    Protocol {
        max_relax_steps: 20_000,
        ..coarse()
    }
}

/// `dphi = 2e-2`, `K_tol = 1e-10`, `V_tol = 1e-7`, relaxations capped at
/// 1e5 MD steps: N = 16 bidisperse on lavapipe, where every start jams in
/// ~1e5 MD steps. Loose: the tolerances are far from the physics (jammed
/// states are approximate); it only exercises the kernels over many
/// dispatches. Still: every relaxation ends within 1e5 MD steps.
pub fn bounded_n16() -> Protocol {
    Protocol {
        dphi: 2e-2,
        k_tol: 1e-10,
        v_tol: 1e-7,
        max_relax_steps: 100_000,
        ..Protocol::reference()
    }
}

/// A bounded protocol for N = 100: big compression steps (`dphi = 5e-2`),
/// loose tolerances (`K_tol = 1e-12`, `V_tol = 1e-8`) and a short
/// relaxation cap (1,500 MD steps), so every run ends (most as
/// `relax-failed`) within a few thousand MD steps. Not physics at all:
/// large-N rates and parity in seconds.
pub fn bounded() -> Protocol {
    Protocol {
        dphi: 5e-2,
        k_tol: 1e-12,
        v_tol: 1e-8,
        max_relax_steps: 1_500,
        ..Protocol::reference()
    }
}

/// `preview` with twice its compression step (`dphi = 2e-3`): small N = 3
/// maps and censuses on the CPU. Loose: half the bisection work of
/// `preview`, so more runs stop on saddles. Still: on the paper's slice a
/// jammed MS pixel has the N = 3 packing's `phi_J` within 1e-6
/// (`tests/map.rs` asserts it), and `preview`'s 1e7-step relaxation cap.
pub fn preview_coarse() -> Protocol {
    Protocol {
        dphi: 2e-3,
        ..Preset::Preview.protocol()
    }
}

/// [`preview_coarse`] with `K_tol = 1e-18` (100x `preview`'s): for tests of
/// the finder's logic (shortcuts, bounded advances) rather than its
/// physics. Loose: relaxations stop while disks still move a little. Still:
/// deterministic, and the N = 3 starts of `tests/physics.rs` jam under it.
pub fn preview_coarse_loose_k() -> Protocol {
    Protocol {
        k_tol: 1e-18,
        ..preview_coarse()
    }
}
