//! The packing-finder protocol: every knob of docs/model.md with its reference default.

use serde::{Deserialize, Serialize};

use crate::error::BasinsError;

/// Parameters of the packing finder (docs/model.md, "Dynamics" and "The packing finder").
///
/// `Protocol::default()` is the reference protocol: two independent
/// implementations with these values reach the same final packing from the same
/// initial point. Looser settings are named presets ([`Preset`]), never silent
/// changes of these defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// Dimensionless damping `b_tilde = b sigma_s` (`m = eps = 1`).
    /// Default `1`. The paper spans 0.01 (underdamped, inertial) to 10 (close to
    /// steepest descent); basins change shape with it.
    pub b_tilde: f64,
    /// Time step in units of the small diameter, `dt = dt_tilde sigma_s`.
    /// Default `0.05`. A contact's period is about `2 pi sigma_s`, so 0.05 resolves
    /// it with ~125 steps; values above [`DT_TILDE_MAX`] are refused as unstable.
    pub dt_tilde: f64,
    /// First compression step `dphi_0` in packing fraction. Default `1e-4`.
    /// Halved at every reversal of the bisection.
    pub dphi: f64,
    /// A relaxation ends when the kinetic energy per disk `K/N` falls below this
    /// (energy units `eps`). Default `1e-25`. Looser values stop on saddles.
    pub k_tol: f64,
    /// Jamming window: the finder stops when `V_tol <= V/N <= 2 V_tol`.
    /// Default `1e-16`, i.e. overlaps of order `1e-8` of a diameter.
    pub v_tol: f64,
    /// A relaxation that has not met `k_tol` after this many MD steps fails
    /// (`relax-failed`). Default `10^9`: saddles along walls need ~10^8.
    pub max_relax_steps: u64,
    /// Saddle escape: at the start of every relaxation that has contacts, each
    /// coordinate moves by `escape * sigma_s * u`, `u` in `[-1, 1)` from a hash
    /// of the trajectory's initial position, the compression step and the
    /// coordinate (deterministic per trajectory, the same on CPU and GPU).
    /// Default `0` (off: the reference protocol). A seed of `1e-9` gives the
    /// buckling mode of a wall saddle an amplitude that loose `K_tol` values
    /// cannot wait for; see `docs/accuracy.md` for what it buys.
    #[serde(default)]
    pub escape: f64,
    /// Jam confirmation: when the bisection is about to declare a state
    /// jammed, relax it once more, from rest at the same `phi`, until
    /// `K/N < confirm_k_tol`; only a state still in the jamming window is
    /// jammed, otherwise the compression restarts from it with `dphi_0`.
    /// Default `0` (off: the reference protocol). A loose `K_tol` ends
    /// relaxations while a disk still creeps (residual forces of order
    /// `b sqrt(2 N K_tol)`); the confirmation catches those states at the cost
    /// of one tight relaxation per trajectory. See `docs/accuracy.md`.
    #[serde(default)]
    pub confirm_k_tol: f64,
    /// Saddle resolution: a trajectory that jams in a state that is not
    /// mechanically stable and has an unstable mode (a straight column that
    /// must buckle) is displaced along that mode by `1e-6 sigma_s` and
    /// compressed again, up to this many times ([`super::saddle`]; CPU, f64,
    /// a post-pass of both engines). Default `0` (off: the reference
    /// protocol, which stops on such saddles like every `K_tol` does).
    #[serde(default)]
    pub saddle_retries: u32,
    /// Damping-scaled stopping rule: relaxations end at `K_tol` times
    /// [`Protocol::k_tol_factor`] (confirmations likewise): `b_tilde^-4`
    /// above `b_tilde = 1`, `(b_tilde / 0.1)^2` below 0.1, 1 between.
    /// Strongly damped, a disk creeps at `v ~ F / b`, so a fixed `K_tol`
    /// ends relaxations while forces are still large; weakly damped, it
    /// ends them at the turning points of oscillations. Measured with
    /// `quick` on 150 N = 4 bidisperse starts (docs/analysis.md): fixed
    /// `K_tol` leaves 23% and 52% `unstable` at `b_tilde` 3 and 10 (2% at
    /// 1, 0% at 0.1), 31% and 29% at 0.03 and 0.01 (one packing, the one
    /// with two rattlers, lost entirely); scaled, 2.0%, 1.3%, 0% and 0%.
    /// Holding the residual force (`b_tilde^-2`) was not enough (12%, 14%).
    /// Default `false` (the reference); on in `escape` and `quick`, whose
    /// measurements between 0.1 and 1 it leaves as they were.
    #[serde(default)]
    pub damping_scaled_k_tol: bool,
    /// Saddle descent ([`super::saddle`], `descent` preset): a jammed state
    /// is checked by its dynamical matrix instead of by a jam confirmation
    /// in the finder. A saddle (an unstable mode at the prestress scale,
    /// ~1e-9 of the largest eigenvalue at `V_tol = 1e-16`, where a
    /// relaxation at `b_tilde = 1` needs ~1e9 MD steps to see it move) is
    /// relaxed at the same `phi` with the damping lowered to its own
    /// curvature, `b = sqrt(|lambda_min|)`, and velocities quenched when
    /// they run against the force, until it leaves the window; the
    /// compression then restarts from it with `dphi_0`. A state without an
    /// unstable mode gets the jam confirmation (`confirm_k_tol`, at the
    /// protocol's damping) there. Up to `saddle_retries` rounds. Default
    /// `false` (the reference, and every preset but `descent`).
    #[serde(default)]
    pub saddle_descent: bool,
    /// A relaxation of the saddle resolution (a descent, its jam
    /// confirmation, or any relaxation of a resumed compression) that is
    /// still running after [`super::fire::FIRE_AFTER_STEPS`] damped MD steps
    /// goes on as a FIRE minimisation ([`super::fire`]), stopping at the
    /// same residual force: the `K/N` a damped relaxation would creep at,
    /// `sum F^2 / (2 b^2 N) < K_tol`. The first run, which decides the
    /// basin, is unchanged, and so is every relaxation that ends sooner.
    /// Needs [`Protocol::saddle_descent`]. Default `false` (every preset but
    /// `descent-fire`): at N = 100 one damped relaxation down a flat valley
    /// took 3.5e8 MD steps of a start (docs/accuracy.md).
    #[serde(default)]
    pub fire_resolution: bool,
}

/// Largest accepted `dt_tilde`: velocity Verlet on a disk pressed by several
/// stiff contacts (stiffness up to ~8/sigma^2) turns unstable near 0.7.
pub const DT_TILDE_MAX: f64 = 0.5;
/// Largest accepted saddle-escape amplitude (in units of `sigma_s`): larger
/// kicks would move basin boundaries, not just seed buckling.
pub const ESCAPE_MAX: f64 = 1e-6;
/// Saddle resolutions of the `escape` preset, and the most accepted: every
/// one costs a recompression, and a state still unstable after a few has no
/// unstable mode a displacement resolves.
pub const SADDLE_RETRIES: u32 = 4;
/// Descent rounds of the `descent` preset: each costs a recompression from
/// `dphi_0`; an N = 100 start meets a saddle one to a few times.
pub const DESCENT_ROUNDS: u32 = 8;
/// The finder fails (`overflow`) past this packing fraction.
pub const PHI_MAX: f64 = 0.95;
/// The finder fails (`bisection-stalled`) once `dphi` drops below this.
pub const DPHI_MIN: f64 = 1e-15;

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            b_tilde: 1.0,
            dt_tilde: 0.05,
            dphi: 1e-4,
            k_tol: 1e-25,
            v_tol: 1e-16,
            max_relax_steps: 1_000_000_000,
            escape: 0.0,
            confirm_k_tol: 0.0,
            saddle_retries: 0,
            damping_scaled_k_tol: false,
            saddle_descent: false,
            fire_resolution: false,
        }
    }
}

/// Named protocols. `Reference` is docs/model.md's default; the others trade
/// accuracy for time, and their looseness is stated here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The reference protocol of docs/model.md (~1.9e7 MD steps per N = 3 trajectory).
    Reference,
    /// `dphi = 1e-3`, `K_tol = 1e-20`: ~14x cheaper than the reference. On the
    /// Fig. 2 slice it reaches the reference's packing (within 1e-6) at every
    /// pixel the reference jams, but it stops on more wall saddles (N >= 4:
    /// up to a third of a slice `unstable`), so it undercounts rare packings.
    Fast,
    /// `dphi = 1e-2`, `K_tol = 1e-21`, cap 10^7: for censuses. Measured on N = 4
    /// bidisperse (1,000 starts): all 6 distinct packings and the paper's 136
    /// microstates, 4.2% unstable, ~3.2e5 MD steps per trajectory (~60x cheaper
    /// than the reference). The lower `K_tol` lets relaxations outlast the slow
    /// buckling of wall saddles that stops `fast`; the 10x coarser compression
    /// moves basin boundaries, so maps made with it differ near boundaries.
    Survey,
    /// `Fast` with the relaxation cap at 10^7 MD steps: bounded cost per
    /// trajectory for tests and previews; saddle trajectories end
    /// `relax-failed` instead of escaping.
    Preview,
    /// `Fast` with jam confirmation (`confirm_k_tol = 1e-25`, the reference's
    /// `K_tol`): a state is jammed only if it stays in the jamming window
    /// through one more relaxation at the reference tolerance; this catches
    /// the creeping states that `fast` declares jammed. Plus saddle
    /// resolution (`saddle_retries = 4`): a jammed state with an unstable
    /// mode (a straight column) is displaced along it and compressed again.
    /// Outside `0.1 <= b_tilde <= 1` both tolerances shrink with the
    /// damping ([`Protocol::damping_scaled_k_tol`]).
    /// docs/accuracy.md has the measured price and error.
    Escape,
    /// `Escape` at `dt_tilde = 0.2` (4x the reference's step): ~4x cheaper
    /// than `escape`, 92x than the reference on the Fig. 2 slice. There (at
    /// `b_tilde` 1, 0.1 and 0.01) and on the N = 4 slice (at 1) no more
    /// starts differ from the reference than with `escape`, `phi_J` within
    /// the same 1.5e-9 (docs/accuracy.md); the step stays far inside the
    /// velocity-Verlet limit ([`DT_TILDE_MAX`]).
    Quick,
    /// `Quick` with saddle descent ([`Protocol::saddle_descent`]) in place
    /// of the finder's jam confirmation and the mode steps: jammed states
    /// are checked by their dynamical matrix, saddles relaxed at their own
    /// curvature's damping. For large N, where `quick`'s confirmation
    /// creeps for ~1e7 MD steps on saddles at the prestress scale and its
    /// mode steps do not leave them (docs/accuracy.md).
    Descent,
    /// `Descent` with the resolution's long relaxations finished by FIRE
    /// ([`Protocol::fire_resolution`]): the same first runs, so the same
    /// saddles met, left in fewer MD steps along flat valleys (N = 100:
    /// 6.0e6 MD steps a start against 3.5e7). Not `descent` bit for bit: a
    /// saddle may be left down another valley (1 of 300 N = 10 starts).
    #[serde(rename = "descent-fire")]
    DescentFire,
}

impl Preset {
    pub fn protocol(self) -> Protocol {
        let reference = Protocol::default();
        match self {
            Preset::Reference => reference,
            Preset::Fast => Protocol {
                dphi: 1e-3,
                k_tol: 1e-20,
                ..reference
            },
            Preset::Survey => Protocol {
                dphi: 1e-2,
                k_tol: 1e-21,
                max_relax_steps: 10_000_000,
                ..reference
            },
            Preset::Preview => Protocol {
                dphi: 1e-3,
                k_tol: 1e-20,
                max_relax_steps: 10_000_000,
                ..reference
            },
            Preset::Escape => Protocol {
                dphi: 1e-3,
                k_tol: 1e-20,
                confirm_k_tol: 1e-25,
                saddle_retries: SADDLE_RETRIES,
                damping_scaled_k_tol: true,
                ..reference
            },
            Preset::Quick => Protocol {
                dt_tilde: 0.2,
                ..Preset::Escape.protocol()
            },
            Preset::Descent => Protocol {
                saddle_retries: DESCENT_ROUNDS,
                saddle_descent: true,
                ..Preset::Quick.protocol()
            },
            Preset::DescentFire => Protocol {
                fire_resolution: true,
                ..Preset::Descent.protocol()
            },
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Preset::Reference => "reference",
            Preset::Fast => "fast",
            Preset::Survey => "survey",
            Preset::Preview => "preview",
            Preset::Escape => "escape",
            Preset::Quick => "quick",
            Preset::Descent => "descent",
            Preset::DescentFire => "descent-fire",
        }
    }
}

impl crate::Choice for Preset {
    const ALL: &'static [Self] = &[
        Preset::Reference,
        Preset::Fast,
        Preset::Survey,
        Preset::Preview,
        Preset::Escape,
        Preset::Quick,
        Preset::Descent,
        Preset::DescentFire,
    ];
    fn name(self) -> &'static str {
        Preset::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            Preset::Reference => "the reference protocol (docs/model.md's defaults)",
            Preset::Fast => "dphi 1e-3, K_tol 1e-20: ~14x cheaper, stops on more wall saddles",
            Preset::Survey => "dphi 1e-2, K_tol 1e-21, cap 1e7: for censuses",
            Preset::Preview => "fast with a 1e7-step relaxation cap: bounded cost",
            Preset::Escape => "fast + jam confirmation + saddle resolution",
            Preset::Quick => {
                "escape at dt_tilde 0.2: the cheapest preset with no unstable start in the \
                 N <= 4 censuses; unstable at N = 6 (1 in 50,000), N = 8 (2-4%) and \
                 N = 100 (2 of 4 starts: use descent or descent-fire)"
            }
            Preset::Descent => {
                "quick with saddles checked by the dynamical matrix and descended at their own curvature: for large N"
            }
            Preset::DescentFire => {
                "descent with the resolution's relaxations finished by FIRE after 1e5 damped steps: the same first runs, N = 100 at 6e6 MD steps a start"
            }
        }
    }
}

/// A preset and the fields that override it: what the CLI's protocol flags,
/// the Python keywords and a scene's `[protocol]` table each say.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProtocolEdit {
    /// Replaces every accuracy knob; `b_tilde` stays the protocol's own
    /// (the damping is the physics under study, not an accuracy knob).
    pub preset: Option<Preset>,
    pub b_tilde: Option<f64>,
    pub dt_tilde: Option<f64>,
    pub dphi: Option<f64>,
    pub k_tol: Option<f64>,
    pub v_tol: Option<f64>,
    pub max_relax_steps: Option<u64>,
    pub escape: Option<f64>,
    pub confirm_k_tol: Option<f64>,
    pub saddle_retries: Option<u32>,
    pub damping_scaled_k_tol: Option<bool>,
    pub saddle_descent: Option<bool>,
    pub fire_resolution: Option<bool>,
}

impl ProtocolEdit {
    /// `protocol` with the preset, then every given field, applied; refused
    /// (naming the field) when the result cannot run.
    pub fn apply(&self, protocol: Protocol) -> Result<Protocol, BasinsError> {
        let mut protocol = match self.preset {
            // It used to reset b_tilde to 1, so `fig2-b0.1.toml --preset
            // reference` ran at b_tilde = 1.
            Some(p) => Protocol {
                b_tilde: protocol.b_tilde,
                ..p.protocol()
            },
            None => protocol,
        };
        let set = |v: Option<f64>, t: &mut f64| {
            if let Some(v) = v {
                *t = v;
            }
        };
        set(self.b_tilde, &mut protocol.b_tilde);
        set(self.dt_tilde, &mut protocol.dt_tilde);
        set(self.dphi, &mut protocol.dphi);
        set(self.k_tol, &mut protocol.k_tol);
        set(self.v_tol, &mut protocol.v_tol);
        set(self.escape, &mut protocol.escape);
        set(self.confirm_k_tol, &mut protocol.confirm_k_tol);
        if let Some(m) = self.max_relax_steps {
            protocol.max_relax_steps = m;
        }
        if let Some(r) = self.saddle_retries {
            protocol.saddle_retries = r;
        }
        if let Some(d) = self.damping_scaled_k_tol {
            protocol.damping_scaled_k_tol = d;
        }
        if let Some(d) = self.saddle_descent {
            protocol.saddle_descent = d;
        }
        if let Some(f) = self.fire_resolution {
            protocol.fire_resolution = f;
        }
        protocol.validate()?;
        Ok(protocol)
    }
}

/// [`Protocol::damping_scaled_k_tol`] above `b_tilde = 1`: `K_tol b_tilde^-4`.
pub const K_TOL_STRONG_POWER: i32 = 4;
/// [`Protocol::damping_scaled_k_tol`] below this damping: `K_tol (b_tilde /
/// K_TOL_WEAK_BELOW)^2`. `quick` left no N = 4 start unstable down to 0.1 unscaled.
pub const K_TOL_WEAK_BELOW: f64 = 0.1;

impl Protocol {
    /// Factor on `k_tol` and `confirm_k_tol` at this damping: 1 unless
    /// [`Protocol::damping_scaled_k_tol`] is on and `b_tilde` is outside
    /// `[K_TOL_WEAK_BELOW, 1]`.
    pub fn k_tol_factor(&self) -> f64 {
        if !self.damping_scaled_k_tol {
            1.0
        } else if self.b_tilde > 1.0 {
            self.b_tilde.powi(-K_TOL_STRONG_POWER)
        } else if self.b_tilde < K_TOL_WEAK_BELOW {
            (self.b_tilde / K_TOL_WEAK_BELOW).powi(2)
        } else {
            1.0
        }
    }

    /// The `K/N` below which a relaxation ends, at this damping.
    pub fn relax_k_tol(&self) -> f64 {
        self.k_tol * self.k_tol_factor()
    }

    /// The `K/N` below which the finder's jam confirmation ends (0: off),
    /// at this damping. Off under [`Protocol::saddle_descent`], which
    /// confirms after its check of the dynamical matrix instead
    /// ([`Protocol::confirm_k_tol_at_damping`]).
    pub fn relax_confirm_k_tol(&self) -> f64 {
        if self.saddle_descent {
            0.0
        } else {
            self.confirm_k_tol_at_damping()
        }
    }

    /// `confirm_k_tol` times [`Protocol::k_tol_factor`].
    pub fn confirm_k_tol_at_damping(&self) -> f64 {
        self.confirm_k_tol * self.k_tol_factor()
    }

    /// Refuse values the finder cannot run with, naming the field.
    pub fn validate(&self) -> Result<(), BasinsError> {
        let positive = [
            ("b_tilde", self.b_tilde),
            ("dt_tilde", self.dt_tilde),
            ("dphi", self.dphi),
            ("k_tol", self.k_tol),
            ("v_tol", self.v_tol),
        ];
        for (name, value) in positive {
            if !value.is_finite() {
                return Err(BasinsError::invalid(format!(
                    "protocol field {name} = {value} is not a finite number"
                )));
            }
            if value <= 0.0 {
                return Err(BasinsError::invalid(format!(
                    "protocol field {name} = {value} must be positive"
                )));
            }
        }
        if self.dt_tilde > DT_TILDE_MAX {
            return Err(BasinsError::invalid(format!(
                "protocol field dt_tilde = {} is above the stability limit {DT_TILDE_MAX} of the velocity-Verlet step",
                self.dt_tilde
            )));
        }
        if self.dphi > 0.1 {
            return Err(BasinsError::invalid(format!(
                "protocol field dphi = {} is too large (at most 0.1)",
                self.dphi
            )));
        }
        if !(self.escape.is_finite() && (0.0..=ESCAPE_MAX).contains(&self.escape)) {
            return Err(BasinsError::invalid(format!(
                "protocol field escape = {} must be in [0, {ESCAPE_MAX:e}] (a seed for buckling, far below the overlaps of V_tol)",
                self.escape
            )));
        }
        if !(self.confirm_k_tol.is_finite() && self.confirm_k_tol >= 0.0) {
            return Err(BasinsError::invalid(format!(
                "protocol field confirm_k_tol = {} must be 0 (off) or positive",
                self.confirm_k_tol
            )));
        }
        if self.saddle_retries > 4 * SADDLE_RETRIES {
            return Err(BasinsError::invalid(format!(
                "protocol field saddle_retries = {} is above {}",
                self.saddle_retries,
                4 * SADDLE_RETRIES
            )));
        }
        if self.saddle_descent && self.saddle_retries == 0 {
            return Err(BasinsError::invalid(
                "protocol field saddle_descent needs saddle_retries >= 1 (the descent rounds it may take; it replaces the finder's jam confirmation)",
            ));
        }
        if self.fire_resolution && !self.saddle_descent {
            return Err(BasinsError::invalid(
                "protocol field fire_resolution needs saddle_descent (FIRE finishes the long relaxations of the saddle descent's resolution)",
            ));
        }
        if self.max_relax_steps == 0 {
            return Err(BasinsError::invalid(
                "protocol field max_relax_steps must be at least 1",
            ));
        }
        Ok(())
    }

    /// The preset whose accuracy knobs these are, if any. `b_tilde` is the
    /// physics being studied, not an accuracy knob, so it may differ.
    pub fn preset_name(&self) -> Option<&'static str> {
        <Preset as crate::Choice>::ALL
            .iter()
            .copied()
            .find(|p| {
                Protocol {
                    b_tilde: self.b_tilde,
                    ..p.protocol()
                } == *self
            })
            .map(Preset::name)
    }

    /// One line for reports: preset name (or "custom") and every value.
    pub fn describe(&self) -> String {
        format!(
            "{} (b_tilde={}, dt_tilde={}, dphi={:e}, K_tol={:e}, V_tol={:e}, max_relax_steps={:e}{})",
            self.preset_name().unwrap_or("custom"),
            self.b_tilde,
            self.dt_tilde,
            self.dphi,
            self.k_tol,
            self.v_tol,
            self.max_relax_steps as f64,
            [
                (self.escape > 0.0).then(|| format!(", escape={:e}", self.escape)),
                (self.confirm_k_tol > 0.0)
                    .then(|| format!(", confirm_K_tol={:e}", self.confirm_k_tol)),
                (self.saddle_retries > 0)
                    .then(|| format!(", saddle_retries={}", self.saddle_retries)),
                self.damping_scaled_k_tol.then(|| {
                    format!(", damping-scaled K_tol (x{:.3e} here)", self.k_tol_factor())
                }),
                self.saddle_descent.then(|| ", saddle descent".to_string()),
                self.fire_resolution
                    .then(|| ", resolution by FIRE".to_string()),
            ]
            .into_iter()
            .flatten()
            .collect::<String>()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_the_reference_protocol() {
        let p = Protocol::default();
        assert_eq!(p.b_tilde, 1.0);
        assert_eq!(p.dt_tilde, 0.05);
        assert_eq!(p.dphi, 1e-4);
        assert_eq!(p.k_tol, 1e-25);
        assert_eq!(p.v_tol, 1e-16);
        assert_eq!(p.max_relax_steps, 1_000_000_000);
        assert_eq!(p.preset_name(), Some("reference"));
    }

    #[test]
    fn the_damping_scaled_k_tol_changes_nothing_between_0_1_and_1() {
        let quick = Preset::Quick.protocol();
        assert!(quick.damping_scaled_k_tol && !Protocol::default().damping_scaled_k_tol);
        for b_tilde in [0.1, 0.3, 1.0] {
            let p = Protocol { b_tilde, ..quick };
            assert_eq!((p.relax_k_tol(), p.relax_confirm_k_tol()), (1e-20, 1e-25));
        }
        let p = Protocol {
            b_tilde: 10.0,
            ..quick
        };
        assert!((p.relax_k_tol() / 1e-24 - 1.0).abs() < 1e-12);
        assert!((p.relax_confirm_k_tol() / 1e-29 - 1.0).abs() < 1e-12);
        let weak = Protocol {
            b_tilde: 0.01,
            ..quick
        };
        assert!((weak.relax_k_tol() / 1e-22 - 1.0).abs() < 1e-12);
        // The GPU kernels read the scaled values; the reference is unscaled.
        let kernel = crate::model::precision::KernelProtocol::f64(&p);
        assert_eq!(
            (kernel.k_tol, kernel.confirm_k_tol),
            (p.relax_k_tol(), p.relax_confirm_k_tol())
        );
        let reference = Protocol {
            b_tilde: 10.0,
            ..Protocol::default()
        };
        assert_eq!(reference.relax_k_tol(), 1e-25);
    }

    #[test]
    fn bad_values_are_named() {
        let p = Protocol {
            b_tilde: f64::NAN,
            ..Protocol::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("b_tilde"));
        let p = Protocol {
            dt_tilde: 2.0,
            ..Protocol::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("stability"));
    }
}
