//! The one relaxation of the model at fixed diameters: velocity-Verlet
//! steps with implicit damping `b`, handed to FIRE ([`super::fire`]) after a
//! given number of steps. The finder runs it between compression steps, a
//! step budget at a time (it is resumable); the saddle descents and jam
//! confirmations run it whole, from rest, with their own damping, quench and
//! stopping rules ([`super::descent::relax_at`]). One integrator, so that a
//! step of either is the same arithmetic; where their rules differ,
//! [`Stopping`] carries the difference.

use super::contact;
use super::effects::{Effect, Effects};
use super::fire::{self, Fire};
use super::lanes::LaneKind;

/// Options that change how the finder works but never what it computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FinderOptions {
    /// Skip the contact-free start of the schedule without evaluating forces
    /// (the exact shortcut of docs/model.md). Bitwise the same result either way.
    pub no_contact_shortcut: bool,
    /// From [`contact::NEIGHBOUR_LIST_MIN_N`] disks on, evaluate forces through
    /// an exact Verlet list. Bitwise the same result either way.
    pub neighbour_list: bool,
    /// Evaluate the neighbour list's pairs several at a time in these SIMD
    /// lanes ([`contact::forces_listed_lanes`]; the CPU must have them).
    /// Bitwise the same result either way.
    pub pair_lanes: Option<LaneKind>,
}

impl Default for FinderOptions {
    fn default() -> Self {
        FinderOptions {
            no_contact_shortcut: true,
            neighbour_list: true,
            pair_lanes: None,
        }
    }
}

/// Forces through an exact Verlet list when the options and N call for one
/// (bitwise the same as without).
#[derive(Clone, Debug, Default)]
pub(crate) struct Forces {
    list: Option<contact::NeighbourList>,
    lanes: Option<LaneKind>,
}

impl Forces {
    pub fn new(n: usize, options: FinderOptions) -> Self {
        Forces {
            list: (options.neighbour_list && n >= contact::NEIGHBOUR_LIST_MIN_N)
                .then(contact::NeighbourList::default),
            lanes: options.pair_lanes,
        }
    }

    /// The forces of `n` disks at `x` into `f`; whether any disk touches.
    #[inline(always)]
    pub fn compute(&mut self, n: usize, x: &[f64], sigma: &[f64], f: &mut [f64]) -> bool {
        match (&mut self.list, self.lanes) {
            (Some(list), Some(kind)) => contact::forces_listed_in(kind, n, x, sigma, f, list),
            (Some(list), None) => contact::forces_listed(n, x, sigma, f, list),
            (None, _) => contact::forces_n(n, x, sigma, f),
        }
    }
}

/// Per-relaxation constants of the velocity-Verlet step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RelaxConstants {
    /// Half the time step.
    pub hdt: f64,
    pub dt: f64,
    /// Damping coefficient.
    pub b: f64,
    /// `1 / (1 + b dt / 2)`, the implicit damping's factor.
    pub inv: f64,
    /// The kinetic-energy tolerance of this relaxation (`K_tol` or the
    /// confirmation's).
    pub k_tol: f64,
}

impl RelaxConstants {
    /// The constants of time step `dt`, damping `b` and tolerance `k_tol`.
    pub fn new(dt: f64, b: f64, k_tol: f64) -> Self {
        let hdt = 0.5 * dt;
        RelaxConstants {
            hdt,
            dt,
            b,
            inv: 1.0 / (1.0 + b * hdt),
            k_tol,
        }
    }
}

/// Steps between the energy checks of [`Stopping::leave_below`].
pub const ENERGY_CHECK_STEPS: u64 = 256;

/// When a relaxation stops, besides `K/N < K_tol` (checked after every
/// step). The finder's rules are [`Stopping::finder`]; the descents and
/// confirmations set every field.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stopping {
    /// `K_tol` is not checked before this many steps.
    pub min_steps: u64,
    /// The relaxation is capped (fails) at this many steps.
    pub max_steps: u64,
    /// Zero every velocity after a damped step whose power `F . v` is
    /// negative (the "quick-min" minimiser): oscillations of the stiff
    /// modes lose their energy at once, a slow unstable mode keeps growing.
    pub quench: bool,
    /// Stop as soon as `V/N` falls below this (checked every
    /// [`ENERGY_CHECK_STEPS`]; 0: never).
    pub leave_below: f64,
    /// Hand the relaxation to FIRE once it has run this many damped steps
    /// (`None`: never). FIRE then stops by the creep `K/N` at the forces
    /// left ([`fire::creep_k_per_n`]) and quenches by its own rule.
    pub fire_after: Option<u64>,
    /// An infinite `K/N` ends the relaxation as NaN does. The finder's
    /// goes on to NaN or its cap (and reports either as non-finite): the
    /// two were written apart, and the contract keeps each as it was.
    pub infinite_ends: bool,
}

impl Stopping {
    /// The finder's relaxation: `K_tol` from the first step, no quench, no
    /// energy check, capped at `max_steps`.
    pub fn finder(max_steps: u64, fire_after: Option<u64>) -> Self {
        Stopping {
            min_steps: 0,
            max_steps,
            quench: false,
            leave_below: 0.0,
            fire_after,
            infinite_ends: false,
        }
    }
}

/// A relaxation under way: the caller's disks and what it has run so far.
pub(crate) struct Relaxing<'a> {
    pub sigma: &'a [f64],
    pub x: &'a mut [f64],
    pub v: &'a mut [f64],
    /// The forces at `x` on entry and on return.
    pub f: &'a mut [f64],
    pub forces: &'a mut Forces,
    /// FIRE's state for the hand-over, fresh at the relaxation's start
    /// (needed when [`Stopping::fire_after`] is set).
    pub fire: Option<&'a mut Fire>,
    /// FIRE has taken over: its run is counted.
    pub fire_counted: &'a mut bool,
    /// Steps this relaxation ran before this call.
    pub done: u64,
}

/// What a call of [`relax`] ran.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ran {
    pub steps: u64,
    /// `K/N` after the last step (infinite when no step ran).
    pub k_per_n: f64,
    /// It stopped at [`Stopping::max_steps`] without meeting `K_tol`.
    pub capped: bool,
}

/// Run the relaxation for at most `budget` steps, until `K/N < K_tol` or
/// `stop` ends it; FIRE's runs and steps are counted into `effects`.
pub(crate) fn relax(
    r: Relaxing<'_>,
    c: RelaxConstants,
    stop: Stopping,
    budget: u64,
    effects: &mut Effects,
) -> Ran {
    let Relaxing {
        sigma,
        x,
        v,
        f,
        forces,
        mut fire,
        fire_counted,
        done,
    } = r;
    let n = sigma.len();
    let mut steps = 0;
    let mut fire_steps = 0;
    let mut k_per_n = f64::INFINITY;
    let capped = loop {
        let at = done + steps;
        if at >= stop.max_steps {
            break true;
        }
        if steps >= budget {
            break false;
        }
        // The power of a damped step, for the quench (FIRE quenches itself).
        let mut power = None;
        if stop.fire_after.is_some_and(|after| at >= after) {
            let fire = fire.as_deref_mut().expect("a FIRE state for the hand-over");
            if !std::mem::replace(fire_counted, true) {
                effects.count(Effect::Fire, 1, 0);
            }
            let sum_f2 = fire.step(x, v, f, |x, f| {
                forces.compute(n, x, sigma, f);
            });
            fire_steps += 1;
            k_per_n = fire::creep_k_per_n(sum_f2, c.b, n);
        } else {
            let (sum_v2, p) = damped_step(n, sigma, x, v, f, forces, c);
            k_per_n = 0.5 * sum_v2 / n as f64;
            power = Some(p);
        }
        steps += 1;
        if k_per_n.is_nan() || (stop.infinite_ends && k_per_n.is_infinite()) {
            break false;
        }
        if stop.leave_below > 0.0
            && (at + 1) % ENERGY_CHECK_STEPS == 0
            && contact::energy(x, sigma) / (n as f64) < stop.leave_below
        {
            break false;
        }
        if stop.quench && power.is_some_and(|p| p < 0.0) {
            v.iter_mut().for_each(|v| *v = 0.0);
            continue;
        }
        if k_per_n < c.k_tol && at + 1 >= stop.min_steps {
            break false;
        }
    };
    effects.count(Effect::Fire, 0, fire_steps);
    Ran {
        steps,
        k_per_n,
        capped,
    }
}

/// One velocity-Verlet step with implicit damping; `(sum v^2, F . v)` after it.
#[inline(always)]
fn damped_step(
    n: usize,
    sigma: &[f64],
    x: &mut [f64],
    v: &mut [f64],
    f: &mut [f64],
    forces: &mut Forces,
    c: RelaxConstants,
) -> (f64, f64) {
    let RelaxConstants {
        hdt, dt, b, inv, ..
    } = c;
    for k in 0..2 * n {
        let vh = v[k] + hdt * (f[k] - b * v[k]);
        v[k] = vh;
        x[k] += dt * vh;
    }
    forces.compute(n, x, sigma, f);
    let (mut sum_v2, mut power) = (0.0, 0.0);
    for k in 0..2 * n {
        let vk = (v[k] + hdt * f[k]) * inv;
        v[k] = vk;
        sum_v2 += vk * vk;
        power += f[k] * vk;
    }
    (sum_v2, power)
}
