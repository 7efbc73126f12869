//! Saddles relaxed down their unstable modes at fixed `phi`: the dynamical
//! matrix's unstable and soft modes, the displacement along them and the
//! relaxation that follows ([`relax_at`], the finder's integrator with its
//! own damping, quench and stopping rule). The finder calls [`descend`]
//! after its relaxations under [`Protocol::saddle_descent`]; the resolution
//! of [`super::saddle`] calls all of it between the runs it resumes
//! (docs/accuracy.md, "Saddles at the prestress scale").

use nalgebra::DMatrix;

use super::classify::{ZERO_MODE, diameters};
use super::contact;
use super::effects::{Effect, Effects};
use super::fire::{FIRE_AFTER_STEPS, Fire};
use super::outcome::{RunResult, Status};
use super::protocol::Protocol;
use super::relax::{self, FinderOptions, Forces, RelaxConstants, Relaxing, Stopping};
use super::seeds::hash32;
use super::system::System;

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
    pub(crate) fn absorb_into(self, state: &mut RunResult) {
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
    /// [`relax::ENERGY_CHECK_STEPS`]; 0: never): the state has left the window
    /// downwards, which is all the bisection reads.
    pub leave_below: f64,
    /// Hand the relaxation, once it has run this many damped steps, to FIRE
    /// ([`super::fire`]), which then stops by the creep `K/N` at the forces
    /// left (damping `b`) and quenches by its own rule (`None`: never; the
    /// resolution uses [`FIRE_AFTER_STEPS`]).
    pub fire_after: Option<u64>,
}

/// A descent ends once `V/N` is below this fraction of `V_tol`: the chains
/// have buckled well past unjamming. Stopping at `V_tol` itself left them
/// so near the saddle that the next compression straightened them again
/// (N = 100 start 5 came back to within 1e-7 in `phi`, round after round).
pub const DESCENT_LEAVE_FRACTION: f64 = 1e-4;

/// The finder's relaxation ([`relax::relax`]), from rest at `phi`, but
/// with its own damping, stopping rule and quench.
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
    let mut forces = Forces::new(n, options);
    let mut x = positions.to_vec();
    let mut v = vec![0.0; 2 * n];
    let mut f = vec![0.0; 2 * n];
    forces.compute(n, &x, &sigma, &mut f);
    // FIRE takes over after `fire_after` damped steps, from the velocities
    // they reached (its state is fresh until then).
    let mut fire = Fire::new(dt);
    let mut effects = Effects::default();
    let ran = relax::relax(
        Relaxing {
            sigma: &sigma,
            x: &mut x,
            v: &mut v,
            f: &mut f,
            forces: &mut forces,
            fire: Some(&mut fire),
            fire_counted: &mut false,
            done: 0,
        },
        RelaxConstants::new(dt, how.b, how.k_tol),
        Stopping {
            min_steps: how.min_steps,
            max_steps: how.max_steps,
            quench: how.quench,
            leave_below: how.leave_below,
            fire_after: how.fire_after,
            infinite_ends: true,
        },
        u64::MAX,
        &mut effects,
    );
    let v_per_n = contact::energy(&x, &sigma) / n as f64;
    Relaxed {
        positions: x,
        v_per_n,
        md_steps: ran.steps,
        capped: ran.capped,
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
        .filter(|&k| eigen.eigenvalues[k] < ZERO_MODE * largest)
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
