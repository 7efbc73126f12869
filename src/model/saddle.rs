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

use nalgebra::DMatrix;

use super::classify::{CREEPING, analyze, diameters, force_imbalance};
use super::contact;
use super::effects::{Effect, Effects};
use super::finder::{Finder, FinderOptions, RunResult, Status, escape_seed, hash32};
use super::fire::{self, FIRE_AFTER_STEPS, Fire};
use super::{Protocol, System};

/// Largest MD steps of one descent or confirmation relaxation of
/// [`Protocol::saddle_descent`] (the protocol's `max_relax_steps` if lower).
pub const DESCENT_MAX_STEPS: u64 = 100_000_000;

/// Descents within one round: a descent whose relaxation ends still on a
/// saddle (it met `K_tol` before the mode had grown) is displaced again.
pub const DESCENTS_PER_ROUND: u32 = 4;

/// A descent follows the modes below `-PRESTRESS_FRACTION sqrt(2 V/N)`
/// times the largest eigenvalue. `sqrt(2 V/N)` is the overlap of a typical
/// contact in diameters, which is also the prestress terms' share of the
/// dynamical matrix: a force chain's buckling mode sits at 0.06-0.5 of it
/// (N = 100 starts, docs/accuracy.md). Modes 1e-5 to 1e-8 of it (a rattler
/// resting on a disk, residual forces) are too slow to follow and change
/// no `V/N` the bisection reads; they are left to the classification.
pub const PRESTRESS_FRACTION: f64 = 1e-3;

/// A descent relaxation runs at least until the slowest unstable mode has
/// grown by this factor from [`MODE_STEP`], to a fraction of a diameter.
pub const DESCENT_GROWTH: f64 = 1e4;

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
    let eigen = all_disk_eigen(system, positions, phi);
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

/// Eigenvalues and eigenvectors of the dynamical matrix of all disks
/// (rattlers too: a force chain's disks are rattlers by the 3-contact rule).
fn all_disk_eigen(
    system: &System,
    positions: &[f64],
    phi: f64,
) -> nalgebra::SymmetricEigen<f64, nalgebra::Dyn> {
    let n = system.n();
    let sigma = diameters(system, phi);
    let all: Vec<usize> = (0..n).collect();
    let h = contact::hessian(positions, &sigma, &all);
    DMatrix::from_row_slice(2 * n, 2 * n, &h).symmetric_eigen()
}

/// The eigenvalues of the all-disk dynamical matrix, ascending, over the
/// largest: how an end state curves (a creeping state is positive
/// definite; a saddle has negative ones).
pub fn all_disk_spectrum(system: &System, positions: &[f64], phi: f64) -> Vec<f64> {
    let mut values: Vec<f64> = all_disk_eigen(system, positions, phi)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    values.sort_by(f64::total_cmp);
    let largest = values.last().copied().unwrap_or(1.0);
    values.iter().map(|v| v / largest).collect()
}

/// The unit eigenvectors of every eigenvalue of the all-disk dynamical
/// matrix below `-NEGATIVE_MODE` times the largest, and the lowest
/// eigenvalue; `None` when there is none.
pub fn unstable_modes(
    system: &System,
    positions: &[f64],
    phi: f64,
) -> Option<(Vec<Vec<f64>>, f64)> {
    unstable_modes_below(system, positions, phi, NEGATIVE_MODE)
}

/// [`unstable_modes`] below `-relative` times the largest eigenvalue.
pub fn unstable_modes_below(
    system: &System,
    positions: &[f64],
    phi: f64,
    relative: f64,
) -> Option<(Vec<Vec<f64>>, f64)> {
    let eigen = all_disk_eigen(system, positions, phi);
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let mut lowest = f64::INFINITY;
    let mut modes = Vec::new();
    for (k, &value) in eigen.eigenvalues.iter().enumerate() {
        if value.is_nan() {
            return None;
        }
        if value < -relative.max(NEGATIVE_MODE) * largest {
            lowest = lowest.min(value);
            modes.push(eigen.eigenvectors.column(k).iter().copied().collect());
        }
    }
    (!modes.is_empty()).then_some((modes, lowest))
}

/// Where a relaxation at fixed `phi` ([`relax_at`]) left the disks.
#[derive(Clone, Debug, PartialEq)]
pub struct Relaxed {
    pub positions: Vec<f64>,
    pub v_per_n: f64,
    pub md_steps: u64,
    /// It reached its step limit before `K_tol`.
    pub capped: bool,
    /// What it ran: FIRE's share; a descent's checks and descents.
    pub effects: Effects,
}

impl Relaxed {
    /// The state after this relaxation: its positions and volume, its MD
    /// steps and effects added, and `relax-failed` if it hit its cap.
    fn absorb_into(self, state: &mut RunResult) {
        state.positions = self.positions;
        state.v_per_n = self.v_per_n;
        state.md_steps += self.md_steps;
        state.effects += self.effects;
        if self.capped {
            state.status = Status::RelaxFailed;
        }
    }
}

/// How a relaxation at fixed `phi` runs.
#[derive(Clone, Copy, Debug)]
pub struct RelaxAt {
    /// Damping coefficient `b` (not `b_tilde`).
    pub b: f64,
    pub k_tol: f64,
    /// `K_tol` is not checked before this many steps.
    pub min_steps: u64,
    pub max_steps: u64,
    /// Zero every velocity after a step whose power `F . v` is negative
    /// (the "quick-min" minimiser): oscillations of the stiff modes lose
    /// their energy at once, the slow unstable mode keeps growing.
    pub quench: bool,
    /// Stop as soon as `V/N` falls below this (checked every
    /// [`ENERGY_CHECK_STEPS`]; 0: never): the state has left the window
    /// downwards, which is all the bisection reads.
    pub leave_below: f64,
    /// Hand the relaxation, once it has run this many damped steps, to FIRE
    /// ([`super::fire`]), which then stops by the creep `K/N` at the forces
    /// left (damping `b`) and quenches by its own rule (`None`: never; the
    /// resolution uses [`FIRE_AFTER_STEPS`]).
    pub fire_after: Option<u64>,
}

/// Steps between the energy checks of [`RelaxAt::leave_below`].
pub const ENERGY_CHECK_STEPS: u64 = 256;

/// A descent ends once `V/N` is below this fraction of `V_tol`: the chains
/// have buckled well past unjamming. Stopping at `V_tol` itself left them
/// so near the saddle that the next compression straightened them again
/// (N = 100 start 5 came back to within 1e-7 in `phi`, round after round).
pub const DESCENT_LEAVE_FRACTION: f64 = 1e-4;

/// The finder's velocity-Verlet relaxation (implicit damping `b`), from
/// rest at `phi`, but with its own damping, stopping rule and quench.
pub fn relax_at(
    system: &System,
    dt_tilde: f64,
    options: FinderOptions,
    positions: &[f64],
    phi: f64,
    how: RelaxAt,
) -> Relaxed {
    let n = system.n();
    let sigma = diameters(system, phi);
    let dt = dt_tilde * system.scale_for_phi(phi);
    let hdt = 0.5 * dt;
    let inv = 1.0 / (1.0 + how.b * hdt);
    let mut list = (options.neighbour_list && n >= contact::NEIGHBOUR_LIST_MIN_N)
        .then(contact::NeighbourList::default);
    let mut forces = |x: &[f64], f: &mut [f64]| match &mut list {
        Some(list) => contact::forces_listed(n, x, &sigma, f, list),
        None => contact::forces_n(n, x, &sigma, f),
    };
    let mut x = positions.to_vec();
    let mut v = vec![0.0; 2 * n];
    let mut f = vec![0.0; 2 * n];
    forces(&x, &mut f);
    let mut steps = 0;
    let left_window = |steps: u64, x: &[f64]| {
        how.leave_below > 0.0
            && steps % ENERGY_CHECK_STEPS == 0
            && contact::energy(x, &sigma) / (n as f64) < how.leave_below
    };
    // FIRE takes over after `fire_after` damped steps, from the velocities
    // they reached.
    let mut fire: Option<Fire> = None;
    let mut effects = Effects::default();
    let capped = loop {
        if steps >= how.max_steps {
            break true;
        }
        if how.fire_after.is_some_and(|after| steps >= after) {
            let fire = fire.get_or_insert_with(|| {
                effects.count(Effect::Fire, 1, 0);
                Fire::new(dt)
            });
            effects.count(Effect::Fire, 0, 1);
            let sum_f2 = fire.step(&mut x, &mut v, &mut f, |x, f| {
                forces(x, f);
            });
            steps += 1;
            let k_per_n = fire::creep_k_per_n(sum_f2, how.b, n);
            if !k_per_n.is_finite()
                || left_window(steps, &x)
                || (k_per_n < how.k_tol && steps >= how.min_steps)
            {
                break false;
            }
            continue;
        }
        for k in 0..2 * n {
            v[k] += hdt * (f[k] - how.b * v[k]);
            x[k] += dt * v[k];
        }
        forces(&x, &mut f);
        let (mut sum_v2, mut power) = (0.0, 0.0);
        for k in 0..2 * n {
            v[k] = (v[k] + hdt * f[k]) * inv;
            sum_v2 += v[k] * v[k];
            power += f[k] * v[k];
        }
        steps += 1;
        let k_per_n = 0.5 * sum_v2 / n as f64;
        if !k_per_n.is_finite() {
            break false;
        }
        if left_window(steps, &x) {
            break false;
        }
        if how.quench && power < 0.0 {
            v.iter_mut().for_each(|v| *v = 0.0);
            continue;
        }
        if k_per_n < how.k_tol && steps >= how.min_steps {
            break false;
        }
    };
    let v_per_n = contact::energy(&x, &sigma) / n as f64;
    Relaxed {
        positions: x,
        v_per_n,
        md_steps: steps,
        capped,
        effects,
    }
}

/// The relative eigenvalue below which [`descend`] follows a mode at
/// `V/N = v_per_n` ([`PRESTRESS_FRACTION`]).
pub fn descent_threshold(v_per_n: f64) -> f64 {
    PRESTRESS_FRACTION * (2.0 * v_per_n.max(0.0)).sqrt()
}

/// Relax a saddle at `(positions, phi)` down its unstable modes, at fixed
/// `phi`: displaced by [`MODE_STEP`] `sigma_s` along a combination of every
/// mode below [`descent_threshold`] (signs from `seed`), then relaxed with the damping at the
/// lowest mode's own rate, `b = sqrt(|lambda_min|)` (never above the
/// protocol's), quenched, at the protocol's `K_tol` once the mode has had
/// time to grow by [`DESCENT_GROWTH`]. Up to [`DESCENTS_PER_ROUND`] times
/// while a saddle remains and the state stays in the window.
pub fn descend(
    system: &System,
    protocol: &Protocol,
    options: FinderOptions,
    positions: &[f64],
    phi: f64,
    seed: u32,
) -> Relaxed {
    let sigma_s = diameters(system, phi)[0];
    let dt = protocol.dt_tilde * system.scale_for_phi(phi);
    let b_protocol = protocol.b_tilde / system.scale_for_phi(phi);
    let mut state = Relaxed {
        positions: positions.to_vec(),
        v_per_n: contact::energy(positions, &diameters(system, phi)) / system.n() as f64,
        md_steps: 0,
        capped: false,
        effects: Effects::default(),
    };
    for descent in 0..DESCENTS_PER_ROUND {
        if state.v_per_n < protocol.v_tol {
            break;
        }
        let threshold = descent_threshold(state.v_per_n);
        state.effects.count(Effect::MatrixCheck, 1, 0);
        let Some((modes, lowest)) = unstable_modes_below(system, &state.positions, phi, threshold)
        else {
            break;
        };
        let mut x = state.positions.clone();
        let scale = MODE_STEP * sigma_s / (modes.len() as f64).sqrt();
        for (k, mode) in modes.iter().enumerate() {
            let bits =
                hash32(seed ^ (descent * modes.len() as u32 + k as u32).wrapping_mul(0x9e37_79b9));
            let step = if bits & 1 == 0 { scale } else { -scale };
            for (xi, e) in x.iter_mut().zip(mode) {
                *xi += step * e;
            }
        }
        for xi in &mut x {
            *xi = xi.clamp(0.0, 1.0);
        }
        let rate = (-lowest).sqrt();
        let b = rate.min(b_protocol);
        // Growth rate of the mode under damping b: -b/2 + sqrt(b^2/4 + |lambda|)
        // (FIRE, if it takes over, grows it faster: a bound either way).
        let growth = -0.5 * b + (0.25 * b * b - lowest).sqrt();
        let min_steps = (DESCENT_GROWTH.ln() / (growth * dt)).ceil() as u64;
        let relaxed = relax_at(
            system,
            protocol.dt_tilde,
            options,
            &x,
            phi,
            RelaxAt {
                b,
                k_tol: protocol.relax_k_tol(),
                min_steps,
                max_steps: protocol.max_relax_steps.min(DESCENT_MAX_STEPS),
                quench: true,
                leave_below: DESCENT_LEAVE_FRACTION * protocol.v_tol,
                fire_after: protocol.fire_resolution.then_some(FIRE_AFTER_STEPS),
            },
        );
        let mut effects = state.effects;
        effects += relaxed.effects;
        effects.count(Effect::Descent, 1, relaxed.md_steps);
        state = Relaxed {
            md_steps: state.md_steps + relaxed.md_steps,
            effects,
            ..relaxed
        };
        if state.capped {
            break;
        }
    }
    state
}

/// Checks of one settling round ([`Protocol::settle`]): each is a
/// dynamical-matrix check and at most one relaxation.
pub const SETTLE_STEPS: u32 = 6;

/// `positions` displaced by `amplitude sigma_s` along a combination (signs
/// from `seed`) of the soft modes: eigenvectors of the dynamical matrix of
/// the disks that touch anything, with eigenvalues below
/// `classify::ZERO_MODE` times the largest. `None` without one.
pub fn soft_mode_step(
    system: &System,
    positions: &[f64],
    phi: f64,
    seed: u32,
    amplitude: f64,
) -> Option<Vec<f64>> {
    let sigma = diameters(system, phi);
    let contacts = contact::contacts(positions, &sigma);
    let mut touching = vec![false; system.n()];
    for c in &contacts {
        match *c {
            contact::Contact::Pair { i, j } => {
                touching[i] = true;
                touching[j] = true;
            }
            contact::Contact::Wall { i, .. } => touching[i] = true,
        }
    }
    let members: Vec<usize> = (0..system.n()).filter(|&i| touching[i]).collect();
    let dim = 2 * members.len();
    if dim == 0 {
        return None;
    }
    let h = contact::hessian(positions, &sigma, &members);
    let eigen = DMatrix::from_row_slice(dim, dim, &h).symmetric_eigen();
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let soft: Vec<usize> = (0..dim)
        .filter(|&k| eigen.eigenvalues[k] < super::classify::ZERO_MODE * largest)
        .collect();
    if soft.is_empty() {
        return None;
    }
    let scale = amplitude * sigma[0] / (soft.len() as f64).sqrt();
    let mut x = positions.to_vec();
    for (k, &mode) in soft.iter().enumerate() {
        let bits = hash32(seed ^ (k as u32).wrapping_mul(0x9e37_79b9));
        let step = if bits & 1 == 0 { scale } else { -scale };
        for (slot, &i) in members.iter().enumerate() {
            x[2 * i] += step * eigen.eigenvectors[(2 * slot, mode)];
            x[2 * i + 1] += step * eigen.eigenvectors[(2 * slot + 1, mode)];
        }
    }
    for xi in &mut x {
        *xi = xi.clamp(0.0, 1.0);
    }
    Some(x)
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
