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

use nalgebra::DMatrix;

use super::classify::{analyze, diameters};
use super::contact;
use super::finder::{Finder, FinderOptions, RunResult, Status, escape_seed, hash32};
use super::{Protocol, System};

/// Displacement along the unstable mode, in units of `sigma_s`: large enough
/// that the buckling's kinetic energy exceeds `K_tol = 1e-20` from the first
/// relaxation on (a growth rate of ~1e-3 per unit time after a `dphi_0 =
/// 1e-3` overshoot needs an amplitude above ~1e-7), small next to the
/// distances the buckling then travels (a fraction of a diameter).
pub const MODE_STEP: f64 = 1e-6;

/// Each further retry displaces [`MODE_STEP_GROWTH`] times further than the
/// last (`1e-6`, `1e-5`, `1e-4`, `1e-3` `sigma_s` for the four of
/// `escape`). A saddle whose forces nearly cancel (two large disks in a row
/// spanning the box, each touching a side wall and the other: the
/// overshoot loads both contacts alike, so only the mode's own force
/// drives it) starts its buckling with `K/N ~ 3e-22` at `1e-6`, below
/// `K_tol = 1e-20`: the relaxation ends after one step and the bisection
/// comes back to the row. 39 of 2,000 N = 4 census starts ended there
/// under `quick` after four retries at `1e-6`; the first retry is the same
/// as before, so every saddle it resolved is resolved as before.
pub const MODE_STEP_GROWTH: f64 = 10.0;

/// Eigenvalues above `-NEGATIVE_MODE` times the largest count as zero. The
/// negative curvature of a column at `V_tol = 1e-16` is ~2e-8 of the
/// largest eigenvalue, too close to `classify::ZERO_MODE` to use that; the
/// eigensolver's rounding is ~1e-15 of the largest.
pub const NEGATIVE_MODE: f64 = 1e-12;

/// The unit eigenvector of the lowest eigenvalue of the dynamical matrix of
/// all disks at `(positions, phi)`, if that eigenvalue is negative beyond
/// rounding ([`NEGATIVE_MODE`]): the direction a saddle falls along. `None`
/// for a minimum (or only zero modes: rattlers, floppy backbones without
/// prestress, which a displacement would not resolve).
pub fn unstable_mode(system: &System, positions: &[f64], phi: f64) -> Option<Vec<f64>> {
    let n = system.n();
    let sigma = diameters(system, phi);
    let all: Vec<usize> = (0..n).collect();
    let h = contact::hessian(positions, &sigma, &all);
    let eigen = DMatrix::from_row_slice(2 * n, 2 * n, &h).symmetric_eigen();
    let (lowest, value) = eigen
        .eigenvalues
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    // NaN (a non-finite state) is no saddle either.
    if value.is_nan() || value >= -NEGATIVE_MODE * largest {
        return None;
    }
    Some(eigen.eigenvectors.column(lowest).iter().copied().collect())
}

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
    /// Steps of the runs before the one under way.
    compression_steps: u64,
    md_steps: u64,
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
            compression_steps: 0,
            md_steps: 0,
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
        let result = RunResult {
            compression_steps: self.compression_steps + result.compression_steps,
            md_steps: self.md_steps + result.md_steps,
            ..result
        };
        if self.attempt >= protocol.saddle_retries
            || result.status != Status::Jammed
            || analyze(system, &result.positions, result.phi).stable
        {
            return Next::Done(result);
        }
        let Some(mode) = unstable_mode(system, &result.positions, result.phi) else {
            return Next::Done(result);
        };
        let sign = if hash32(self.seed ^ self.attempt.wrapping_mul(0x9e37_79b9)) & 1 == 0 {
            1.0
        } else {
            -1.0
        };
        self.attempt += 1;
        self.compression_steps = result.compression_steps;
        self.md_steps = result.md_steps;
        let amplitude = MODE_STEP * MODE_STEP_GROWTH.powi(self.attempt as i32 - 1);
        let step = sign * amplitude * diameters(system, result.phi)[0];
        let mut x = result.positions;
        for (xi, e) in x.iter_mut().zip(&mode) {
            // A displaced disk stays inside the box (the finder's contract).
            *xi = (*xi + step * e).clamp(0.0, 1.0);
        }
        Next::Retry(Box::new(Finder::resume(
            system, protocol, options, &x, result.phi, self.seed,
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
}
