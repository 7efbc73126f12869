//! FIRE, the fast inertial relaxation engine (Bitzek et al., PRL 97, 170201
//! (2006), with the half-step correction of FIRE 2.0, Guénolé et al.,
//! Comput. Mater. Sci. 175, 109584 (2020)): the minimiser of the saddle
//! resolution's relaxations under [`super::Protocol::fire_resolution`].
//!
//! Why: a damped relaxation at `b_tilde = 1` is a steepest descent in a
//! valley whose soft directions have curvatures ~1e-8 of the stiff ones at
//! the prestress scale, so it needs ~1e8 MD steps to slide down one (N = 100
//! start 22 of the `descent` census: 3.5e8 in one round, docs/accuracy.md).
//! FIRE runs undamped velocity Verlet, steers the velocity toward the force,
//! lengthens the step while the power `F . v` stays positive and stops dead
//! when it turns negative: the soft direction is crossed at its own, inertial
//! rate, `~sqrt(kappa)` steps instead of `~kappa`.
//!
//! Only the resolution uses it, and only for relaxations still running
//! after [`FIRE_AFTER_STEPS`] damped steps. The first run of every
//! trajectory, which decides the basin, keeps the protocol's damped
//! dynamics.

/// A relaxation of the resolution runs the protocol's damped dynamics for
/// this many MD steps before FIRE takes over. An ordinary relaxation ends
/// far sooner (N = 10 and 100 censuses: ~4e3 to 6e3 MD steps per
/// compression step on average), so it stays the protocol's, bit for bit; only
/// the crawl down a flat valley is accelerated. FIRE from the start of
/// every relaxation left 3 of 300 N = 10 starts in other packings than
/// `descent` and the reference protocol reach (docs/accuracy.md): its
/// inertia carried fresh compressions over a ridge.
pub const FIRE_AFTER_STEPS: u64 = 100_000;

/// Steps with positive power before the step may grow.
pub const FIRE_DELAY: u32 = 5;
/// Step growth per step with positive power.
pub const FIRE_GROW: f64 = 1.1;
/// Step shrink when the power turns negative.
pub const FIRE_SHRINK: f64 = 0.5;
/// The velocity's initial mixing toward the force (FIRE 2.0's value).
pub const FIRE_ALPHA: f64 = 0.25;
/// Mixing decay per step with positive power.
pub const FIRE_ALPHA_DECAY: f64 = 0.99;
/// Longest step, in units of the protocol's: velocity Verlet on the stiffest
/// contacts (~8/sigma^2) turns unstable at `dt_tilde ~ 0.7`, so `quick`'s
/// 0.2 may grow 3x at most; 2.5x keeps a margin (a step past the limit shows
/// as negative power and is halved, but costs the momentum gathered).
pub const FIRE_MAX_STEP: f64 = 2.5;
/// Shortest step, in units of the protocol's.
pub const FIRE_MIN_STEP: f64 = 0.02;

/// The minimiser's own state between steps (the positions, velocities and
/// forces are the caller's).
#[derive(Clone, Debug, PartialEq)]
pub struct Fire {
    dt: f64,
    dt_max: f64,
    dt_min: f64,
    alpha: f64,
    positive_steps: u32,
}

impl Fire {
    /// A minimiser starting from rest with the MD step `dt`.
    pub fn new(dt: f64) -> Self {
        Fire {
            dt,
            dt_max: FIRE_MAX_STEP * dt,
            dt_min: FIRE_MIN_STEP * dt,
            alpha: FIRE_ALPHA,
            positive_steps: 0,
        }
    }

    /// The step it will take next.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One step (one force evaluation): `f` holds the forces at `x` on
    /// entry and at the new `x` on return. Returns `sum F^2` at the new `x`.
    pub fn step(
        &mut self,
        x: &mut [f64],
        v: &mut [f64],
        f: &mut [f64],
        mut forces: impl FnMut(&[f64], &mut [f64]),
    ) -> f64 {
        let power: f64 = f.iter().zip(v.iter()).map(|(f, v)| f * v).sum();
        if power > 0.0 {
            self.positive_steps += 1;
            if self.positive_steps > FIRE_DELAY {
                self.dt = (self.dt * FIRE_GROW).min(self.dt_max);
                self.alpha *= FIRE_ALPHA_DECAY;
            }
        } else if power < 0.0 {
            // (From rest the power is 0: nothing to stop.)
            self.positive_steps = 0;
            self.dt = (self.dt * FIRE_SHRINK).max(self.dt_min);
            self.alpha = FIRE_ALPHA;
            // FIRE 2.0: back off half a step, where the power was last
            // positive, before stopping.
            for (x, v) in x.iter_mut().zip(v.iter_mut()) {
                *x -= 0.5 * self.dt * *v;
                *v = 0.0;
            }
        }
        let hdt = 0.5 * self.dt;
        for (v, f) in v.iter_mut().zip(f.iter()) {
            *v += hdt * f;
        }
        let v_norm = v.iter().map(|v| v * v).sum::<f64>().sqrt();
        let f_norm = f.iter().map(|f| f * f).sum::<f64>().sqrt();
        if f_norm > 0.0 {
            let steer = self.alpha * v_norm / f_norm;
            for (v, f) in v.iter_mut().zip(f.iter()) {
                *v = (1.0 - self.alpha) * *v + steer * f;
            }
        }
        for (x, v) in x.iter_mut().zip(v.iter()) {
            *x += self.dt * v;
        }
        forces(x, f);
        let mut sum_f2 = 0.0;
        for (v, f) in v.iter_mut().zip(f.iter()) {
            *v += hdt * f;
            sum_f2 += f * f;
        }
        sum_f2
    }
}

/// The `K/N` a damped relaxation (damping `b`) would show at the forces
/// `sum F^2` once it creeps at its terminal speed `v = F / b`: the quantity
/// a FIRE relaxation compares with the protocol's `K_tol`, so that both
/// minimisers stop at the same residual force.
pub fn creep_k_per_n(sum_f2: f64, b: f64, n: usize) -> f64 {
    0.5 * sum_f2 / (b * b * n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An anisotropic quadratic bowl, curvatures 1 and `1 / kappa`: FIRE
    /// reaches the bottom in far fewer steps than a damped descent, which
    /// needs ~`kappa` steps.
    #[test]
    fn fire_crosses_a_flat_valley_in_about_sqrt_kappa_steps() {
        let kappa = 1e6;
        let curvature = [1.0, 1.0 / kappa];
        let forces = |x: &[f64], f: &mut [f64]| {
            for k in 0..2 {
                f[k] = -curvature[k] * x[k];
            }
        };
        let dt = 0.2;
        let (mut x, mut v, mut f) = (vec![1.0, 1.0], vec![0.0; 2], vec![0.0; 2]);
        forces(&x, &mut f);
        let mut fire = Fire::new(dt);
        let mut steps = 0;
        // The soft coordinate must travel from 1 to 1e-3, where its force
        // starts at 1e-6 of the stiff one's.
        while x.iter().any(|x| x.abs() > 1e-3) {
            fire.step(&mut x, &mut v, &mut f, forces);
            steps += 1;
            assert!(steps < 100_000, "FIRE stalled at x = {x:?}");
        }
        // sqrt(kappa) = 1e3; a damped descent at b = 1 needs
        // ~kappa b ln(1e3) / dt ~ 3.5e7 steps.
        assert!(steps < 20_000, "{steps} steps");
    }

    #[test]
    fn a_step_that_turns_the_power_negative_stops_and_halves() {
        let forces = |x: &[f64], f: &mut [f64]| f[0] = -x[0];
        let (mut x, mut v, mut f) = (vec![1.0], vec![-5.0], vec![0.0]);
        forces(&x, &mut f);
        // F . v = 5 > 0 would grow it; a velocity against the force must not.
        v[0] = 5.0;
        let mut fire = Fire::new(0.2);
        fire.step(&mut x, &mut v, &mut f, forces);
        assert_eq!(fire.dt(), 0.1);
        // From rest, half a step of kick: v = 0.05 F at the new x.
        assert!(v[0] < 0.0, "{v:?}");
    }

    #[test]
    fn creep_k_matches_the_terminal_speed_of_damped_motion() {
        // v = F / b in each coordinate: K/N = sum (F/b)^2 / (2N).
        let f = [3e-6, -4e-6];
        let b = 0.5;
        let k: f64 = f.iter().map(|f| (f / b) * (f / b)).sum::<f64>() / (2.0 * 1.0);
        let sum_f2 = f.iter().map(|f| f * f).sum();
        assert!((creep_k_per_n(sum_f2, b, 1) - k).abs() < 1e-12 * k);
    }
}
