//! Resolving saddles along their unstable mode (`Protocol::saddle_retries`).
//!
//! A straight column of disks jams at a saddle: every force balances, but
//! the dynamical matrix has a negative eigenvalue of the order of the contact
//! forces (`~1e-8` at `V_tol = 1e-16`), so the buckling it asks for grows by
//! `e` only every ~1e9 MD steps: no relaxation waits for it, the reference
//! protocol's included (6 of 64 N = 3 census starts, docs/accuracy.md). Here
//! a jammed state that is not mechanically stable is displaced along its
//! lowest mode by [`MODE_STEP`] `sigma_s` (sign from the trajectory's seed:
//! the two buckling directions are a fair coin, as infinitesimal noise would
//! make them), and the compression restarts from it with `dphi_0`. The
//! overshoot loads the column a thousand times more than at jamming, so it
//! buckles in ~1e5 MD steps, and the bisection finds the packing beyond.
//! CPU and f64 only, and only for the few jammed-but-unstable results, so
//! both engines run it as a post-pass.
//!
//! At large N that is not enough (docs/accuracy.md, "Saddles at the
//! prestress scale"). N = 100 starts under `quick` jam in networks of
//! straight force chains (every disk a rattler by the 3-contact rule, 15 and
//! more unstable modes of -1e-9 to -8e-9 of the largest eigenvalue). At
//! `b_tilde = 1` such a mode is overdamped by a factor ~1e4, so the jam
//! confirmation creeps for ~1.6e7 MD steps until the state leaves the
//! window, and the recompression from `dphi_0` brings it back to the same
//! saddle, up to the eight confirmation restarts: 1.2e8 MD steps a start.
//! [`Protocol::saddle_descent`] replaces that confirmation: the finder
//! stops at the window, and [`Resolution::next`] relaxes a saddle at its
//! own curvature's damping ([`descend`]) and confirms only states without
//! an unstable mode.

use super::classify::{CREEPING, analyze, diameters, force_imbalance};
use super::descent::{
    DESCENT_MAX_STEPS, MODE_STEP, MODE_STEP_GROWTH, RelaxAt, descend, descent_threshold, relax_at,
    soft_mode_step, unstable_mode, unstable_modes_below,
};
use super::effects::{Effect, Effects};
use super::finder::Finder;
use super::fire::FIRE_AFTER_STEPS;
use super::outcome::{RunResult, Status};
use super::protocol::Protocol;
use super::relax::FinderOptions;
use super::seeds::{escape_seed, hash32};
use super::system::System;

/// Checks of one settling round ([`Protocol::settle`]): each is a
/// dynamical-matrix check and at most one relaxation.
pub const SETTLE_STEPS: u32 = 6;

/// `result` (a finished trajectory from `initial`), with up to
/// `protocol.saddle_retries` resolutions of a jammed state that is not MS.
/// Returns it unchanged when it is not jammed, is MS, has no unstable mode,
/// or retries are off. Step counts accumulate over the retries.
pub fn resolve(
    system: &System,
    protocol: &Protocol,
    options: FinderOptions,
    initial: &[f64],
    result: RunResult,
) -> RunResult {
    let mut resolution = Resolution::new(initial);
    let mut result = result;
    loop {
        match resolution.next(system, protocol, options, result) {
            Next::Done(done) => return done,
            Next::Retry(mut finder) => {
                finder.advance(u64::MAX);
                result = finder.result();
            }
        }
    }
}

/// [`resolve`] as a state machine, for an engine that runs the resumed
/// trajectories itself (the SIMD engine's lanes, so that a saddle's retry
/// holds one lane and not the core).
#[derive(Clone, Debug)]
pub struct Resolution {
    seed: u32,
    attempt: u32,
    /// Soft-mode steps taken ([`Protocol::settle`]): each is
    /// [`MODE_STEP_GROWTH`] times the last, up to 1000x the first.
    soft_steps: u32,
    /// Steps of the runs before the one under way.
    compression_steps: u64,
    md_steps: u64,
    /// What the effects did before the run under way.
    effects: Effects,
}

/// What to do with a finished run.
pub enum Next {
    /// The trajectory's final result.
    Done(RunResult),
    /// Run this resumed trajectory to its end and pass its result back.
    Retry(Box<Finder>),
}

impl Resolution {
    pub fn new(initial: &[f64]) -> Self {
        Resolution {
            seed: escape_seed(initial),
            attempt: 0,
            soft_steps: 0,
            compression_steps: 0,
            md_steps: 0,
            effects: Effects::default(),
        }
    }

    /// The next step after `result`, the end of the first run or of the
    /// last retry.
    pub fn next(
        &mut self,
        system: &System,
        protocol: &Protocol,
        options: FinderOptions,
        result: RunResult,
    ) -> Next {
        let mut own = result.effects;
        if self.attempt > 0 {
            // A resumed run: its compression, beside the descents in it.
            let compression = result.md_steps.saturating_sub(result.effects.md_steps());
            own.count(Effect::Retry, 1, compression);
        }
        let mut effects = self.effects;
        effects += own;
        let mut result = RunResult {
            compression_steps: self.compression_steps + result.compression_steps,
            md_steps: self.md_steps + result.md_steps,
            effects,
            ..result
        };
        if protocol.settle {
            return self.next_settle(system, protocol, options, result);
        }
        if protocol.saddle_descent {
            return self.next_descent(system, protocol, options, result);
        }
        if self.attempt >= protocol.saddle_retries
            || result.status != Status::Jammed
            || analyze(system, &result.positions, result.phi).stable
        {
            return Next::Done(result);
        }
        result.effects.count(Effect::MatrixCheck, 1, 0);
        let Some(mode) = unstable_mode(system, &result.positions, result.phi) else {
            return Next::Done(result);
        };
        let sign = if hash32(self.seed ^ self.attempt.wrapping_mul(0x9e37_79b9)) & 1 == 0 {
            1.0
        } else {
            -1.0
        };
        let amplitude = MODE_STEP * MODE_STEP_GROWTH.powi(self.attempt as i32);
        let step = sign * amplitude * diameters(system, result.phi)[0];
        let mut x = result.positions;
        for (xi, e) in x.iter_mut().zip(&mode) {
            // A displaced disk stays inside the box (the finder's contract).
            *xi = (*xi + step * e).clamp(0.0, 1.0);
        }
        let from = RunResult {
            positions: x,
            ..result
        };
        Next::Retry(Box::new(self.retry(system, protocol, options, &from)))
    }

    /// The next run of a resolution: the compression restarted from `from`
    /// with `dphi_0`, its steps counted before the new run's.
    fn retry(
        &mut self,
        system: &System,
        protocol: &Protocol,
        options: FinderOptions,
        from: &RunResult,
    ) -> Finder {
        self.attempt += 1;
        self.compression_steps = from.compression_steps;
        self.md_steps = from.md_steps;
        self.effects = from.effects;
        Finder::resume(
            system,
            protocol,
            options,
            &from.positions,
            from.phi,
            self.seed,
        )
    }

    /// [`Resolution::next`] under [`Protocol::settle`]: the state is checked
    /// by its dynamical matrix after every relaxation that moved it, and
    /// gets what it calls for: a descent if it is a saddle, the jam
    /// confirmation if it still creeps, a step along its soft modes if it
    /// is at rest but floppy, nothing if it is MS. Once it has left the
    /// window the compression restarts from it with `dphi_0`.
    fn next_settle(
        &mut self,
        system: &System,
        protocol: &Protocol,
        options: FinderOptions,
        result: RunResult,
    ) -> Next {
        if self.attempt >= protocol.saddle_retries || result.status != Status::Jammed {
            return Next::Done(result);
        }
        let phi = result.phi;
        let b = protocol.b_tilde / system.scale_for_phi(phi);
        let mut state = result;
        let in_window =
            |state: &RunResult| (protocol.v_tol..=2.0 * protocol.v_tol).contains(&state.v_per_n);
        let mut kicked = false;
        for step in 0..SETTLE_STEPS {
            if state.status != Status::Jammed || !in_window(&state) {
                break;
            }
            let seed = self.seed ^ (self.attempt * SETTLE_STEPS + step).wrapping_mul(0x85eb_ca6b);
            // The check: `descend` runs only on a saddle.
            let descended = descend(system, protocol, options, &state.positions, phi, seed);
            if descended.effects.descent.runs > 0 {
                descended.absorb_into(&mut state);
                continue;
            }
            state.effects += descended.effects;
            let k_tol = protocol.confirm_k_tol_at_damping();
            let creeping = force_imbalance(system, &state.positions, phi)
                .is_some_and(|(imbalance, _)| imbalance > CREEPING);
            if k_tol > 0.0 && creeping {
                let confirmed = relax_at(
                    system,
                    protocol.dt_tilde,
                    options,
                    &state.positions,
                    phi,
                    RelaxAt {
                        b,
                        k_tol,
                        min_steps: 0,
                        max_steps: protocol.max_relax_steps.min(DESCENT_MAX_STEPS),
                        quench: false,
                        leave_below: protocol.v_tol,
                        fire_after: protocol.fire_resolution.then_some(FIRE_AFTER_STEPS),
                    },
                );
                let steps = confirmed.md_steps;
                confirmed.absorb_into(&mut state);
                state.effects.count(Effect::Confirmation, 1, steps);
                continue;
            }
            if analyze(system, &state.positions, phi).stable {
                return Next::Done(state);
            }
            // At rest, no saddle mode to follow, not MS: a floppy network.
            // Seed its soft modes and compress again, as the mode steps
            // of `escape` do for a column: the overshoot loads the floppy
            // mechanism until it buckles.
            let amplitude = MODE_STEP * MODE_STEP_GROWTH.powi(self.soft_steps.min(3) as i32);
            self.soft_steps += 1;
            state.effects.count(Effect::MatrixCheck, 1, 0);
            let Some(stepped) = soft_mode_step(system, &state.positions, phi, seed, amplitude)
            else {
                return Next::Done(state);
            };
            state.effects.count(Effect::SoftModes, 1, 0);
            state.positions = stepped;
            kicked = true;
            break;
        }
        if state.status != Status::Jammed || (!kicked && in_window(&state)) {
            return Next::Done(state);
        }
        let retry = self
            .retry(system, protocol, options, &state)
            .descending(system)
            .strict(protocol.confirm_k_tol_at_damping());
        Next::Retry(Box::new(if protocol.fire_resolution {
            retry.by_fire()
        } else {
            retry
        }))
    }

    /// [`Resolution::next`] under [`Protocol::saddle_descent`]: a jammed
    /// state with an unstable mode is descended ([`descend`]); one without
    /// (or a descent that stayed in the window) gets the jam confirmation at
    /// the protocol's damping. A state in the window after both is the
    /// result; one below it restarts the compression with `dphi_0`.
    fn next_descent(
        &mut self,
        system: &System,
        protocol: &Protocol,
        options: FinderOptions,
        result: RunResult,
    ) -> Next {
        if self.attempt >= protocol.saddle_retries || result.status != Status::Jammed {
            return Next::Done(result);
        }
        let phi = result.phi;
        let seed = self.seed ^ self.attempt.wrapping_mul(0x85eb_ca6b);
        let mut state = result;
        let descended = descend(system, protocol, options, &state.positions, phi, seed);
        descended.absorb_into(&mut state);
        let threshold = descent_threshold(state.v_per_n);
        if state.status == Status::Jammed
            && state.v_per_n >= protocol.v_tol
            && protocol.confirm_k_tol > 0.0
            && unstable_modes_below(system, &state.positions, phi, threshold).is_none()
        {
            let b = protocol.b_tilde / system.scale_for_phi(phi);
            let confirmed = relax_at(
                system,
                protocol.dt_tilde,
                options,
                &state.positions,
                phi,
                RelaxAt {
                    b,
                    k_tol: protocol.confirm_k_tol_at_damping(),
                    min_steps: 0,
                    max_steps: protocol.max_relax_steps.min(DESCENT_MAX_STEPS),
                    quench: false,
                    // Creeping out of the window is all the retry needs
                    // to know; the rest of the creep can take 1e8 steps.
                    leave_below: protocol.v_tol,
                    fire_after: protocol.fire_resolution.then_some(FIRE_AFTER_STEPS),
                },
            );
            let steps = confirmed.md_steps;
            confirmed.absorb_into(&mut state);
            state.effects.count(Effect::Confirmation, 1, steps);
        }
        if state.status != Status::Jammed || state.v_per_n >= protocol.v_tol {
            // In the window (or failed): the classification decides.
            return Next::Done(state);
        }
        let retry = self
            .retry(system, protocol, options, &state)
            .descending(system)
            .strict(protocol.confirm_k_tol_at_damping());
        Next::Retry(Box::new(if protocol.fire_resolution {
            retry.by_fire()
        } else {
            retry
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::contact;
    use crate::model::descent::*;
    use crate::model::{Preset, Sizes};

    /// Three disks stacked on `x = 0.5`: under `fast` they jam as a straight
    /// column spanning the box (`phi = pi / 12`), a saddle.
    fn column() -> (System, Protocol, Vec<f64>) {
        let system = System::new(3, Sizes::Mono).unwrap();
        let protocol = Preset::Fast.protocol();
        (system, protocol, vec![0.5, 0.2, 0.5, 0.5, 0.5, 0.8])
    }

    #[test]
    fn the_unstable_mode_of_a_column_has_negative_curvature() {
        let (system, protocol, start) = column();
        let jammed = crate::model::find_packing(&system, &protocol, &start);
        assert_eq!(jammed.status, Status::Jammed);
        assert!((jammed.phi - std::f64::consts::PI / 12.0).abs() < 1e-6);
        assert!(!analyze(&system, &jammed.positions, jammed.phi).stable);
        let mode = unstable_mode(&system, &jammed.positions, jammed.phi).expect("a saddle");
        let norm: f64 = mode.iter().map(|e| e * e).sum();
        assert!((norm - 1.0).abs() < 1e-12, "unit mode, |e|^2 = {norm}");
        // The energy curves down along the mode: a central second difference
        // (the first-order terms cancel at a force balance).
        let sigma = diameters(&system, jammed.phi);
        let energy_at = |t: f64| {
            let x: Vec<f64> = jammed
                .positions
                .iter()
                .zip(&mode)
                .map(|(x, e)| x + t * e)
                .collect();
            contact::energy(&x, &sigma)
        };
        let h = 1e-5;
        let curvature = (energy_at(h) + energy_at(-h) - 2.0 * energy_at(0.0)) / (h * h);
        assert!(curvature < 0.0, "curvature along the mode {curvature:e}");
    }

    /// N = 4 census start 104 (seed 1) under `quick` jams as two large
    /// disks in a row spanning the box, small disks loose above (phi =
    /// 0.59306). One retry at `MODE_STEP` comes back to the row; the
    /// growing retries reach an MS packing.
    #[test]
    fn a_row_spanning_the_box_needs_the_growing_retries() {
        let system = System::new(4, Sizes::Bi).unwrap();
        let start = crate::model::sampling::random_start(4, 1, 104);
        let quick = Preset::Quick.protocol();
        let plain = Protocol {
            saddle_retries: 0,
            ..quick
        };
        let row = crate::model::find_packing(&system, &plain, &start);
        assert_eq!(row.status, Status::Jammed);
        assert!((row.phi - 0.593056).abs() < 1e-5, "phi {}", row.phi);
        assert!(!analyze(&system, &row.positions, row.phi).stable);
        // The large disks (labels 2, 3) at one height, each half the box wide.
        let (y2, y3) = (row.positions[5], row.positions[7]);
        assert!((y2 - y3).abs() < 1e-6, "a row: y = {y2}, {y3}");
        let once = Protocol {
            saddle_retries: 1,
            ..quick
        };
        let options = FinderOptions::default();
        let r1 = resolve(&system, &once, options, &start, row.clone());
        assert!(!analyze(&system, &r1.positions, r1.phi).stable, "{r1:?}");
        let r = resolve(&system, &quick, options, &start, row);
        assert_eq!(r.status, Status::Jammed);
        assert!(analyze(&system, &r.positions, r.phi).stable, "{r:?}");
    }

    #[test]
    fn an_ms_packing_has_no_unstable_mode() {
        let system = System::new(3, Sizes::Mono).unwrap();
        let ms = crate::model::find_packing(
            &system,
            &Preset::Fast.protocol(),
            &[0.7, 0.3, 0.2, 0.6, 0.45, 0.85],
        );
        assert!(analyze(&system, &ms.positions, ms.phi).stable);
        assert_eq!(unstable_mode(&system, &ms.positions, ms.phi), None);
    }

    #[test]
    fn resolving_the_column_reaches_the_ms_packing() {
        let (system, protocol, start) = column();
        let stuck = crate::model::find_packing(&system, &protocol, &start);
        let off = resolve(
            &system,
            &protocol,
            FinderOptions::default(),
            &start,
            stuck.clone(),
        );
        assert_eq!(off, stuck, "saddle_retries = 0 leaves the result alone");
        let retries = Protocol {
            saddle_retries: 4,
            ..protocol
        };
        let resolved = resolve(
            &system,
            &retries,
            FinderOptions::default(),
            &start,
            stuck.clone(),
        );
        assert_eq!(resolved.status, Status::Jammed);
        assert!(
            analyze(&system, &resolved.positions, resolved.phi).stable,
            "{resolved:?}"
        );
        // The N = 3 mono MS packing (docs/analysis.md), within fast's error.
        assert!((resolved.phi - 0.6096448).abs() < 1e-6, "{}", resolved.phi);
        assert!(resolved.md_steps > stuck.md_steps);
        // Deterministic per trajectory.
        assert_eq!(
            resolve(&system, &retries, FinderOptions::default(), &start, stuck),
            resolved
        );
    }

    /// The `descent` preset on the straight column: the saddle has one
    /// unstable mode, the descent at fixed phi leaves the window, and the
    /// resolution reaches the N = 3 MS packing from both buckling signs.
    #[test]
    fn descent_buckles_the_column_into_the_ms_packing() {
        let (system, fast, start) = column();
        let stuck = crate::model::find_packing(&system, &fast, &start);
        let (modes, lowest) = unstable_modes(&system, &stuck.positions, stuck.phi).expect("saddle");
        assert!(!modes.is_empty() && lowest < 0.0);
        let descent = Protocol {
            b_tilde: fast.b_tilde,
            ..Preset::Descent.protocol()
        };
        for seed in [1, 2] {
            let down = descend(
                &system,
                &descent,
                FinderOptions::default(),
                &stuck.positions,
                stuck.phi,
                seed,
            );
            assert!(!down.capped);
            assert!(down.v_per_n < descent.v_tol, "V/N {:e}", down.v_per_n);
            assert!(down.md_steps > 0);
        }
        let resolved = resolve(
            &system,
            &descent,
            FinderOptions::default(),
            &start,
            stuck.clone(),
        );
        assert_eq!(resolved.status, Status::Jammed);
        assert!(analyze(&system, &resolved.positions, resolved.phi).stable);
        assert!((resolved.phi - 0.6096448).abs() < 1e-6, "{}", resolved.phi);
        assert!(resolved.md_steps > stuck.md_steps);
    }

    /// The row of two large disks spanning the box (N = 4 start 104), which
    /// needs `quick`'s growing mode steps: the descent preset resolves it
    /// from its first run, which has no jam confirmation.
    #[test]
    fn descent_resolves_the_row_spanning_the_box() {
        let system = System::new(4, Sizes::Bi).unwrap();
        let start = crate::model::sampling::random_start(4, 1, 104);
        let descent = Preset::Descent.protocol();
        assert_eq!(
            descent.relax_confirm_k_tol(),
            0.0,
            "no confirmation in the finder"
        );
        let first = crate::model::find_packing(&system, &descent, &start);
        assert!(
            !analyze(&system, &first.positions, first.phi).stable,
            "the first run ends on the row: {first:?}"
        );
        let r = resolve(
            &system,
            &descent,
            FinderOptions::default(),
            &start,
            first.clone(),
        );
        assert_eq!(r.status, Status::Jammed);
        assert!(analyze(&system, &r.positions, r.phi).stable, "{r:?}");
        // FIRE in the resolution: the same first run, the same packing.
        let fire = Preset::DescentFire.protocol();
        let first_fire = crate::model::find_packing(&system, &fire, &start);
        assert_eq!(first_fire, first, "FIRE never touches the first run");
        let f = resolve(&system, &fire, FinderOptions::default(), &start, first);
        assert_eq!(f.status, Status::Jammed);
        assert!(analyze(&system, &f.positions, f.phi).stable, "{f:?}");
        assert!((f.phi - r.phi).abs() < 1e-9, "{} vs {}", f.phi, r.phi);
        // FIRE did take over a long relaxation (measured: 1.28e6 MD steps
        // against 2.10e6), so the agreement above is not vacuous.
        assert!(f.md_steps < r.md_steps, "{} vs {}", f.md_steps, r.md_steps);
    }

    /// A relaxation from a force-balanced minimum stays there: `relax_at`
    /// ends at once below `K_tol` and moves nothing beyond rounding, by
    /// damped MD and by FIRE from the first step.
    #[test]
    fn relax_at_leaves_a_minimum_in_place() {
        let system = System::new(3, Sizes::Mono).unwrap();
        let fast = Preset::Fast.protocol();
        let ms = crate::model::find_packing(&system, &fast, &[0.7, 0.3, 0.2, 0.6, 0.45, 0.85]);
        let b = fast.b_tilde / system.scale_for_phi(ms.phi);
        for fire_after in [None, Some(0)] {
            let r = relax_at(
                &system,
                fast.dt_tilde,
                FinderOptions::default(),
                &ms.positions,
                ms.phi,
                RelaxAt {
                    b,
                    k_tol: 1e-25,
                    min_steps: 0,
                    max_steps: 10_000_000,
                    quench: false,
                    leave_below: 0.0,
                    fire_after,
                },
            );
            assert!(!r.capped);
            let dx = r
                .positions
                .iter()
                .zip(&ms.positions)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(dx < 1e-9, "FIRE after {fire_after:?}: moved {dx:e}");
            assert!((r.v_per_n - ms.v_per_n).abs() < 1e-2 * ms.v_per_n);
        }
    }
}
