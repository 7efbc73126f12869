//! The packing finder of docs/model.md: compression from `phi = 0` with damped
//! relaxations and bisection on `V/N`.
//!
//! Written as a resumable state machine ([`Finder::advance`] runs at most a
//! given number of MD steps) because that is the shape of the GPU kernels'
//! state machine, `shaders/shared/state.wgsl` (same function names), which
//! must stop after a bounded amount of work per dispatch. The CPU engine
//! simply advances without bound.

use super::contact::{self, Wall};
use super::descent;
use super::effects::{Effect, Effects};
use super::fire::{FIRE_AFTER_STEPS, Fire};
use super::outcome::{RunResult, Status};
use super::protocol::{DPHI_MIN, PHI_MAX, Protocol};
use super::relax::{self, FinderOptions, Forces, RelaxConstants, Relaxing, Stopping};
use super::seeds::{escape_seed, escape_unit, hash32};
use super::system::System;

/// A relaxation under way, lent to a caller that runs its MD steps: after
/// them it reports with [`Finder::relaxed`].
pub(crate) struct Relaxation<'a> {
    pub constants: RelaxConstants,
    /// MD steps before the relaxation fails (`max_relax_steps` minus those done).
    pub steps_left: u64,
    pub sigma: &'a [f64],
    pub x: &'a mut [f64],
    pub v: &'a mut [f64],
    pub f: &'a mut [f64],
}

/// One trajectory of the packing finder, resumable between MD steps.
#[derive(Clone, Debug)]
pub struct Finder {
    relative: Vec<f64>,
    sum_a2: f64,
    protocol: Protocol,
    options: FinderOptions,
    x: Vec<f64>,
    v: Vec<f64>,
    f: Vec<f64>,
    sigma: Vec<f64>,
    phi: f64,
    dphi: f64,
    direction: f64,
    /// Inside a relaxation (forces of the current diameters are in `f`).
    relaxing: bool,
    /// The current relaxation is a jam confirmation ([`Protocol::confirm_k_tol`]).
    confirming: bool,
    /// Confirmations that sent the compression back to `dphi_0`
    /// (bounded by [`MAX_CONFIRM_RESTARTS`]).
    confirm_restarts: u32,
    relax_steps: u64,
    /// Per-relaxation constants: damping, time step.
    b: f64,
    dt: f64,
    compression_steps: u64,
    md_steps: u64,
    v_per_n: f64,
    status: Status,
    /// Forces, through a neighbour list when the options and N call for one.
    forces: Forces,
    /// Hash of the initial position: the saddle-escape kicks' stream.
    seed: u32,
    /// Descend saddles after every relaxation with contacts (the resumed
    /// runs of [`Protocol::saddle_descent`]; CPU only, never the first run).
    descending: Option<Box<System>>,
    /// Every relaxation ends at this `K/N` instead of the protocol's
    /// `K_tol` ([`Finder::strict`]).
    strict_k_tol: Option<f64>,
    /// Relaxations minimise by FIRE ([`Finder::by_fire`]); its state,
    /// reset at the start of each.
    fire: Option<Fire>,
    /// The relaxation under way has been handed to FIRE.
    fire_counted: bool,
    /// What the effects did in this run.
    effects: Effects,
}

/// Jam confirmations that may restart the compression per trajectory. Under
/// weak damping a loose `K_tol` can end relaxations at the turning points of
/// an oscillation, so confirmation after confirmation finds the state below
/// the window and restarts it: unbounded, that cycled for minutes per start
/// (N = 4 at `b_tilde = 0.1`, docs/accuracy.md). Past the bound the loose
/// rule decides, as without confirmation.
pub const MAX_CONFIRM_RESTARTS: u32 = 8;

impl Finder {
    /// A run from `initial` (length `2N`, inside the box) at `phi = 0`.
    pub fn new(system: &System, protocol: &Protocol, initial: &[f64]) -> Self {
        Self::with_options(system, protocol, initial, FinderOptions::default())
    }

    pub fn with_options(
        system: &System,
        protocol: &Protocol,
        initial: &[f64],
        options: FinderOptions,
    ) -> Self {
        let n = system.n();
        assert_eq!(
            initial.len(),
            2 * n,
            "initial condition needs 2N coordinates"
        );
        Finder {
            relative: system.relative_diameters().to_vec(),
            sum_a2: system.sum_a2(),
            protocol: *protocol,
            options,
            x: initial.to_vec(),
            v: vec![0.0; 2 * n],
            f: vec![0.0; 2 * n],
            sigma: vec![0.0; n],
            phi: 0.0,
            dphi: protocol.dphi,
            direction: 1.0,
            relaxing: false,
            confirming: false,
            confirm_restarts: 0,
            relax_steps: 0,
            b: 0.0,
            dt: 0.0,
            compression_steps: 0,
            md_steps: 0,
            v_per_n: 0.0,
            status: Status::Running,
            forces: Forces::new(n, options),
            seed: escape_seed(initial),
            descending: None,
            strict_k_tol: None,
            fire: None,
            fire_counted: false,
            effects: Effects::default(),
        }
    }

    /// A run that restarts the compression from `positions` at `phi`, as
    /// if a relaxation had just left it below the jamming window: the next
    /// step compresses by `dphi_0` (see [`super::saddle`]). Counters start at
    /// zero; `seed` keeps the trajectory's kick stream.
    pub fn resume(
        system: &System,
        protocol: &Protocol,
        options: FinderOptions,
        positions: &[f64],
        phi: f64,
        seed: u32,
    ) -> Self {
        let mut finder = Self::with_options(system, protocol, positions, options);
        finder.phi = phi;
        finder.seed = seed;
        finder
    }

    /// This run with a saddle check after every relaxation that has
    /// contacts: a state with an unstable mode is relaxed down it at fixed
    /// `phi` ([`descent::descend`]) before the bisection reads its
    /// `V/N`. The bisection then brackets the packing fraction where the
    /// patiently relaxed state, not a saddle the damped relaxation cannot
    /// leave, enters the window: from above, decompression straightens
    /// force chains back into saddles at the prestress scale, so a descent
    /// at the end alone comes back to the same saddle (docs/accuracy.md).
    pub fn descending(mut self, system: &System) -> Self {
        self.descending = Some(Box::new(system.clone()));
        self
    }

    /// This run with every relaxation ended at `k_tol` (the confirmation's)
    /// rather than at `K_tol`: for a trajectory that has shown it creeps, so
    /// that the bisection reads the `V/N` of relaxed states, not of states
    /// stopped while one disk still slides (docs/accuracy.md, "Creeping
    /// states"). CPU only, like [`Finder::descending`].
    pub fn strict(mut self, k_tol: f64) -> Self {
        self.strict_k_tol = Some(k_tol);
        self
    }

    /// This run with every relaxation that is still running after
    /// [`FIRE_AFTER_STEPS`] damped steps handed to FIRE ([`super::fire`]),
    /// which stops where the damped one would, at the `K/N` of creep at the
    /// forces left ([`super::fire::creep_k_per_n`]): for the resumed runs of
    /// [`Protocol::fire_resolution`]. CPU only, and run on the scalar path
    /// (the SIMD lanes take only the relaxations of plain runs).
    pub fn by_fire(mut self) -> Self {
        self.fire = Some(Fire::new(self.dt));
        self
    }

    pub fn status(&self) -> Status {
        self.status
    }
    pub fn md_steps(&self) -> u64 {
        self.md_steps
    }
    pub fn phi(&self) -> f64 {
        self.phi
    }
    pub fn positions(&self) -> &[f64] {
        &self.x
    }

    fn n(&self) -> usize {
        self.relative.len()
    }

    /// Diameters, damping and time step at the current `phi`.
    fn set_scale(&mut self) {
        let s = (4.0 * self.phi / (std::f64::consts::PI * self.sum_a2)).sqrt();
        for (sigma, a) in self.sigma.iter_mut().zip(&self.relative) {
            *sigma = s * a;
        }
        self.b = self.protocol.b_tilde / s;
        self.dt = self.protocol.dt_tilde * s;
    }

    /// The largest scale `s` at which the current positions have no contact,
    /// minus a margin far above rounding: below it no contact can exist.
    fn contact_free_scale(&self) -> f64 {
        let n = self.n();
        let mut s_free = f64::INFINITY;
        for i in 0..n {
            let (xi, yi, ai) = (self.x[2 * i], self.x[2 * i + 1], self.relative[i]);
            for j in i + 1..n {
                let dx = xi - self.x[2 * j];
                let dy = yi - self.x[2 * j + 1];
                let r = (dx * dx + dy * dy).sqrt();
                s_free = s_free.min(2.0 * r / (ai + self.relative[j]));
            }
            for wall in Wall::ALL {
                s_free = s_free.min(2.0 * wall.distance(xi, yi) / ai);
            }
        }
        s_free * (1.0 - 1e-9)
    }

    /// Skip compression steps that cannot create a contact: each is one MD step
    /// of a relaxation in which nothing moves (docs/model.md's exact shortcut).
    fn skip_contact_free_steps(&mut self, limit: u64) {
        if self.direction != 1.0 || self.phi > PHI_MAX {
            return;
        }
        let s_free = self.contact_free_scale();
        if s_free.is_nan() || s_free <= 0.0 {
            return;
        }
        let pi_sum = std::f64::consts::PI * self.sum_a2;
        for _ in 0..limit {
            let next = self.phi + self.dphi;
            // Same expression as `set_scale`, so the decision matches stepping.
            let s = (4.0 * next / pi_sum).sqrt();
            if s >= s_free || next > PHI_MAX {
                return;
            }
            self.phi = next;
            self.compression_steps += 1;
            self.md_steps += 1;
        }
    }

    /// Advance by at most `budget` MD steps; returns the steps used.
    pub fn advance(&mut self, budget: u64) -> u64 {
        let start = self.md_steps;
        while self.status == Status::Running && self.md_steps - start < budget {
            if !self.relaxing {
                self.between_relaxations(budget - (self.md_steps - start));
            } else {
                let left = budget - (self.md_steps - start);
                self.relax(left);
            }
        }
        self.md_steps - start
    }

    /// The scalar part of the state machine: skip contact-free steps (at
    /// most `limit`) or begin the next relaxation.
    fn between_relaxations(&mut self, limit: u64) {
        if self.options.no_contact_shortcut {
            let before = self.md_steps;
            self.skip_contact_free_steps(limit);
            if self.md_steps != before {
                // Those steps left V = 0 and the direction at +1.
                self.v_per_n = 0.0;
                return;
            }
        }
        self.begin_relaxation();
    }

    /// Run the state machine until a relaxation with contacts is under way
    /// (its MD steps are the caller's: [`Finder::relaxation`]) or the run
    /// ends. The SIMD engine's lanes call this between relaxations; it does
    /// exactly what [`Finder::advance`] does there.
    /// FIRE relaxations ([`Finder::by_fire`]) are run here, to their end.
    pub(crate) fn advance_to_relaxation(&mut self) {
        while self.status == Status::Running && !self.is_relaxing() {
            if self.relaxing {
                self.relax(u64::MAX);
            } else {
                self.between_relaxations(u64::MAX);
            }
        }
    }

    /// Whether a damped relaxation is under way (its MD steps are next).
    pub(crate) fn is_relaxing(&self) -> bool {
        self.status == Status::Running && self.relaxing && self.fire.is_none()
    }

    /// The constants and state of the relaxation under way, for a caller
    /// that runs its MD steps itself (the SIMD engine).
    pub(crate) fn relaxation(&mut self) -> Relaxation<'_> {
        let n = self.n();
        Relaxation {
            constants: self.relax_constants(),
            steps_left: self.protocol.max_relax_steps - self.relax_steps,
            sigma: &self.sigma[..n],
            x: &mut self.x[..2 * n],
            v: &mut self.v[..2 * n],
            f: &mut self.f[..2 * n],
        }
    }

    /// Step 1 of the finder: `phi += direction dphi`, rescale, fresh forces.
    fn begin_relaxation(&mut self) {
        self.phi += self.direction * self.dphi;
        self.compression_steps += 1;
        self.set_scale();
        let n = self.n();
        let touching = self.forces.compute(n, &self.x, &self.sigma, &mut self.f);
        if !touching {
            // Nothing moves: a one-step relaxation with K = 0 and V = 0, exact.
            self.md_steps += 1;
            self.finish_relaxation(0.0);
            return;
        }
        if self.protocol.escape > 0.0 {
            self.kick();
            self.forces.compute(n, &self.x, &self.sigma, &mut self.f);
        }
        self.start_relaxation();
    }

    /// A relaxation from the current state begins (with a fresh FIRE state
    /// at this `phi`'s time step, for a hand-over).
    fn start_relaxation(&mut self) {
        self.relaxing = true;
        self.relax_steps = 0;
        self.fire_counted = false;
        if let Some(fire) = &mut self.fire {
            *fire = Fire::new(self.dt);
        }
    }

    /// The saddle-escape kick (see [`Protocol::escape`]): a straight column
    /// along a wall buckles only from an asymmetry, which rounding alone makes
    /// ~1e-16; this seeds it at `escape * sigma_s`, far below the overlaps
    /// that decide jamming. Contact-free steps are never kicked, so the
    /// no-contact shortcut stays exact.
    fn kick(&mut self) {
        // sigma[0] is sigma_s: small labels come first.
        let amp = self.protocol.escape * self.sigma[0];
        let n2 = self.x.len() as u32;
        let step = self.compression_steps as u32;
        for (k, x) in self.x.iter_mut().enumerate() {
            *x += amp * escape_unit(self.seed, step, k as u32, n2);
        }
    }

    fn relax_constants(&self) -> RelaxConstants {
        let k_tol = match (self.confirming, self.strict_k_tol) {
            (true, _) => self.protocol.relax_confirm_k_tol(),
            (false, Some(k_tol)) => k_tol,
            (false, None) => self.protocol.relax_k_tol(),
        };
        RelaxConstants::new(self.dt, self.b, k_tol)
    }

    /// Velocity-Verlet steps with implicit damping until `K/N < K_tol`
    /// ([`relax::relax`]); under [`Finder::by_fire`], FIRE steps from the
    /// damped steps' velocities once [`FIRE_AFTER_STEPS`] have run, until
    /// the creep `K/N` at the forces left is below `K_tol`.
    fn relax(&mut self, budget: u64) {
        let handed_over = self.relax_steps >= FIRE_AFTER_STEPS;
        let budget = match self.fire {
            // Damped up to the hand-over (then `advance` calls again).
            Some(_) if !handed_over => budget.min(FIRE_AFTER_STEPS - self.relax_steps),
            _ => budget,
        };
        let n = self.n();
        let constants = self.relax_constants();
        let stop = Stopping::finder(
            self.protocol.max_relax_steps,
            self.fire.is_some().then_some(FIRE_AFTER_STEPS),
        );
        let ran = relax::relax(
            Relaxing {
                sigma: &self.sigma[..n],
                x: &mut self.x[..2 * n],
                v: &mut self.v[..2 * n],
                f: &mut self.f[..2 * n],
                forces: &mut self.forces,
                fire: self.fire.as_mut(),
                fire_counted: &mut self.fire_counted,
                done: self.relax_steps,
            },
            constants,
            stop,
            budget,
            &mut self.effects,
        );
        self.relaxed(ran.steps, ran.k_per_n);
    }

    /// Count `steps` MD steps run by a caller in the relaxation under way,
    /// which goes on (the SIMD engine handing a trajectory back to the
    /// scalar finder mid-relaxation).
    pub(crate) fn count_relax_steps(&mut self, steps: u64) {
        self.relax_steps += steps;
        self.md_steps += steps;
        if self.confirming {
            self.effects.count(Effect::Confirmation, 0, steps);
        }
    }

    /// After `steps` MD steps of the relaxation under way, the last of
    /// which left `k_per_n`: end it if `K_tol`, a non-finite number or the
    /// step limit says so. Shared by [`Finder::relax`] and the SIMD lanes.
    pub(crate) fn relaxed(&mut self, steps: u64, k_per_n: f64) {
        let n = self.n();
        let k_tol = self.relax_constants().k_tol;
        let max = self.protocol.max_relax_steps;
        self.relax_steps += steps;
        self.md_steps += steps;
        if self.confirming {
            self.effects.count(Effect::Confirmation, 0, steps);
        }
        if !k_per_n.is_finite() {
            self.relaxing = false;
            self.status = Status::NonFinite;
        } else if k_per_n < k_tol {
            self.relaxing = false;
            let v = contact::energy(&self.x, &self.sigma) / n as f64;
            self.finish_relaxation(v);
        } else if self.relax_steps >= max {
            self.relaxing = false;
            self.status = Status::RelaxFailed;
            self.v_per_n = contact::energy(&self.x, &self.sigma) / n as f64;
        }
    }

    /// A saddle at the end of the relaxation just finished, relaxed down its
    /// unstable modes ([`Finder::descending`]); the new `V/N`.
    fn descend_saddle(&mut self, system: &System, v_per_n: f64) -> f64 {
        let seed = hash32(self.seed ^ self.compression_steps as u32);
        let descended = descent::descend(
            system,
            &self.protocol,
            self.options,
            &self.x,
            self.phi,
            seed,
        );
        self.effects += descended.effects;
        if descended.md_steps == 0 {
            return v_per_n;
        }
        self.md_steps += descended.md_steps;
        self.x = descended.positions;
        let n = self.n();
        self.forces.compute(n, &self.x, &self.sigma, &mut self.f);
        descended.v_per_n
    }

    /// Step 2 and 3 of the finder: bisection on `V/N`, then the failure checks.
    fn finish_relaxation(&mut self, v_per_n: f64) {
        self.v.iter_mut().for_each(|v| *v = 0.0);
        let v_per_n = match self.descending.take() {
            Some(system) if v_per_n > 0.0 && v_per_n.is_finite() => {
                let v = self.descend_saddle(&system, v_per_n);
                self.descending = Some(system);
                v
            }
            other => {
                self.descending = other;
                v_per_n
            }
        };
        self.v_per_n = v_per_n;
        if !v_per_n.is_finite() || self.x.iter().any(|x| !x.is_finite()) {
            self.status = Status::NonFinite;
            return;
        }
        let v_tol = self.protocol.v_tol;
        if v_per_n > 2.0 * v_tol {
            if self.direction == 1.0 {
                self.direction = -1.0;
                self.dphi *= 0.5;
            }
        } else if v_per_n < v_tol {
            if self.direction == -1.0 {
                self.direction = 1.0;
                self.dphi *= 0.5;
            }
        } else if self.protocol.relax_confirm_k_tol() > 0.0
            && !self.confirming
            && self.confirm_restarts < MAX_CONFIRM_RESTARTS
        {
            // Relax once more from rest at this phi; `f` holds the forces of
            // the current positions and diameters.
            self.confirming = true;
            self.effects.count(Effect::Confirmation, 1, 0);
            self.start_relaxation();
            return;
        } else {
            self.status = Status::Jammed;
            return;
        }
        if std::mem::take(&mut self.confirming) && v_per_n < v_tol {
            self.confirm_restarts += 1;
            // The state crept out of the window: compress again from it.
            self.direction = 1.0;
            self.dphi = self.protocol.dphi;
        }
        if self.dphi < DPHI_MIN {
            self.status = Status::BisectionStalled;
        } else if self.phi > PHI_MAX {
            self.status = Status::Overflow;
        }
    }

    pub fn result(&self) -> RunResult {
        RunResult {
            status: self.status,
            positions: self.x.clone(),
            phi: self.phi,
            v_per_n: self.v_per_n,
            compression_steps: self.compression_steps,
            md_steps: self.md_steps,
            effects: self.effects,
        }
    }
}

/// Run one trajectory to its end.
pub fn find_packing(system: &System, protocol: &Protocol, initial: &[f64]) -> RunResult {
    let mut finder = Finder::new(system, protocol, initial);
    finder.advance(u64::MAX);
    finder.result()
}
