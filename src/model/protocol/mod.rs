//! The packing-finder protocol: every knob of docs/model.md, the reference
//! protocol that is the contract, the default protocol (`standard`) and the
//! other named presets. The fields are declared once, in [`fields`].

use serde::{Deserialize, Serialize};

pub mod edit;
pub mod fields;

pub use edit::ProtocolEdit;
pub use fields::{FIELD_COUNT, FIELDS, Field, Kind, Range, Value};

/// Parameters of the packing finder (docs/model.md, "Dynamics" and "The packing finder").
///
/// There is no `Default`: a caller names the protocol it means.
/// [`Protocol::reference`] is the contract: two independent implementations
/// with its values reach the same final packing from the same initial
/// point. [`Protocol::standard`] is what a user who names no protocol gets.
/// Other settings are named presets ([`Preset`]), never silent changes of
/// either. Every field has its row in [`fields::FIELDS`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// Dimensionless damping `b_tilde = b sigma_s` (`m = eps = 1`).
    /// `1` in both `reference` and `standard`. The paper spans 0.01 (underdamped, inertial) to 10 (close to
    /// steepest descent); basins change shape with it.
    pub b_tilde: f64,
    /// Time step in units of the small diameter, `dt = dt_tilde sigma_s`.
    /// Reference `0.05` (`standard` 0.2). A contact's period is about `2 pi sigma_s`, so 0.05 resolves
    /// it with ~125 steps; values above [`DT_TILDE_MAX`] are refused as unstable.
    pub dt_tilde: f64,
    /// First compression step `dphi_0` in packing fraction. Reference `1e-4`
    /// (`standard` 1e-3).
    /// Halved at every reversal of the bisection.
    pub dphi: f64,
    /// A relaxation ends when the kinetic energy per disk `K/N` falls below this
    /// (energy units `eps`). Reference `1e-25` (`standard` 1e-20, with the
    /// dynamical-matrix check behind it). Looser values alone stop on saddles.
    pub k_tol: f64,
    /// Jamming window: the finder stops when `V_tol <= V/N <= 2 V_tol`.
    /// `1e-16` in both, i.e. overlaps of order `1e-8` of a diameter.
    pub v_tol: f64,
    /// A relaxation that has not met `k_tol` after this many MD steps fails
    /// (`relax-failed`). `10^9` in both: saddles along walls need ~10^8.
    pub max_relax_steps: u64,
    /// Saddle escape: at the start of every relaxation that has contacts, each
    /// coordinate moves by `escape * sigma_s * u`, `u` in `[-1, 1)` from a hash
    /// of the trajectory's initial position, the compression step and the
    /// coordinate (deterministic per trajectory, the same on CPU and GPU).
    /// `0` (off) in `reference` and `standard`. A seed of `1e-9` gives the
    /// buckling mode of a wall saddle an amplitude that loose `K_tol` values
    /// cannot wait for; see `docs/accuracy.md` for what it buys.
    #[serde(default)]
    pub escape: f64,
    /// Jam confirmation: when the bisection is about to declare a state
    /// jammed, relax it once more, from rest at the same `phi`, until
    /// `K/N < confirm_k_tol`; only a state still in the jamming window is
    /// jammed, otherwise the compression restarts from it with `dphi_0`.
    /// Reference `0` (off; `standard` 1e-25). A loose `K_tol` ends
    /// relaxations while a disk still creeps (residual forces of order
    /// `b sqrt(2 N K_tol)`); the confirmation catches those states at the cost
    /// of one tight relaxation per trajectory. See `docs/accuracy.md`.
    #[serde(default)]
    pub confirm_k_tol: f64,
    /// Saddle resolution: a trajectory that jams in a state that is not
    /// mechanically stable and has an unstable mode (a straight column that
    /// must buckle) is displaced along that mode by `1e-6 sigma_s` and
    /// compressed again, up to this many times ([`super::saddle`]; CPU, f64,
    /// a post-pass of both engines). Reference `0` (off: it stops on such
    /// saddles like every `K_tol` does; `standard` 8).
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
    /// Off in the reference, on in `standard` (and every preset from
    /// `escape` on); between 0.1 and 1 it changes nothing.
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
    /// protocol's damping) there. Up to `saddle_retries` rounds. Off in
    /// the reference, on in `standard`.
    #[serde(default)]
    pub saddle_descent: bool,
    /// A relaxation of the saddle resolution (a descent, its jam
    /// confirmation, or any relaxation of a resumed compression) that is
    /// still running after [`super::fire::FIRE_AFTER_STEPS`] damped MD steps
    /// goes on as a FIRE minimisation ([`super::fire`]), stopping at the
    /// same residual force: the `K/N` a damped relaxation would creep at,
    /// `sum F^2 / (2 b^2 N) < K_tol`. The first run, which decides the
    /// basin, is unchanged, and so is every relaxation that ends sooner.
    /// Needs [`Protocol::saddle_descent`]. Off in the reference, on in
    /// `standard` and `descent-fire`: at N = 100 one damped relaxation down
    /// a flat valley took 3.5e8 MD steps of a start (docs/accuracy.md).
    #[serde(default)]
    pub fire_resolution: bool,
    /// Settle every jammed state of the saddle descent's resolution before
    /// the classification reads it: the dynamical-matrix check runs again
    /// after every relaxation that moved the state, the jam confirmation
    /// runs only on a state that still creeps (a net force on one disk
    /// above [`super::classify::CREEPING`] of the mean pair force), and a state at
    /// rest that is neither MS nor a saddle (a zero mode, an empty
    /// backbone: a floppy network) is displaced along its soft modes and
    /// relaxed again. Needs [`Protocol::saddle_descent`]. Off in the
    /// reference, on in `standard` only.
    #[serde(default)]
    pub settle: bool,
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

impl Protocol {
    /// The reference protocol: docs/model.md's defaults, bit for bit.
    pub const fn reference() -> Self {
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
            settle: false,
        }
    }

    /// The default protocol ([`Preset::Standard`]), at `b_tilde = 1`.
    pub fn standard() -> Self {
        Preset::Standard.protocol()
    }
}

/// Named protocols: `standard` (what a user who names none gets) and
/// `reference` (the contract of docs/model.md) first; the others trade
/// accuracy for time or were steps on the way to `standard`, and their
/// looseness is stated here and measured in docs/accuracy.md. docs/model.md
/// has the one table of all of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The default: `descent-fire` with every jammed state settled
    /// ([`Protocol::settle`]). Saddle-free at every N measured (N = 2 to
    /// 12 and 100, `b_tilde` 0.01 to 10 at N = 4 and 6), the reference's
    /// packing wherever the reference reaches one, at `quick`'s cost on
    /// N = 3 maps and `descent-fire`'s at N >= 8 (docs/accuracy.md).
    Standard,
    /// The reference protocol of docs/model.md: the contract, bit for bit.
    /// It stops on saddles (9.4% of N = 3 census starts on straight columns).
    Reference,
    /// `Descent` with the resolution's long relaxations finished by FIRE
    /// ([`Protocol::fire_resolution`]): the same first runs, so the same
    /// saddles met, left in fewer MD steps along flat valleys (N = 100:
    /// 6.0e6 MD steps a start against 3.5e7). Not `descent` bit for bit: a
    /// saddle may be left down another valley (1 of 300 N = 10 starts).
    #[serde(rename = "descent-fire")]
    DescentFire,
    /// `Quick` with saddle descent ([`Protocol::saddle_descent`]) in place
    /// of the finder's jam confirmation and the mode steps: jammed states
    /// are checked by their dynamical matrix, saddles relaxed at their own
    /// curvature's damping. For large N, where `quick`'s confirmation
    /// creeps for ~1e7 MD steps on saddles at the prestress scale and its
    /// mode steps do not leave them (docs/accuracy.md).
    Descent,
    /// `Escape` at `dt_tilde = 0.2` (4x the reference's step): ~4x cheaper
    /// than `escape`, 92x than the reference on the Fig. 2 slice. There (at
    /// `b_tilde` 1, 0.1 and 0.01) and on the N = 4 slice (at 1) no more
    /// starts differ from the reference than with `escape`, `phi_J` within
    /// the same 1.5e-9 (docs/accuracy.md); the step stays far inside the
    /// velocity-Verlet limit ([`DT_TILDE_MAX`]). Not saddle-free from N = 6.
    Quick,
    /// `Fast` with jam confirmation (`confirm_k_tol = 1e-25`, the reference's
    /// `K_tol`): a state is jammed only if it stays in the jamming window
    /// through one more relaxation at the reference tolerance; this catches
    /// the creeping states that `fast` declares jammed. Plus saddle
    /// resolution (`saddle_retries = 4`): a jammed state with an unstable
    /// mode (a straight column) is displaced along it and compressed again.
    /// Outside `0.1 <= b_tilde <= 1` both tolerances shrink with the
    /// damping ([`Protocol::damping_scaled_k_tol`]).
    Escape,
    /// `dphi = 1e-3`, `K_tol = 1e-20`: 23x cheaper than the reference on the
    /// Fig. 2 slice, where it reaches the reference's packing (within 1e-6)
    /// at every pixel the reference jams, but it stops on more wall saddles
    /// (N >= 4: up to a third of a slice `unstable`).
    Fast,
    /// `dphi = 1e-2`, `K_tol = 1e-21`, cap 10^7: an early census preset.
    /// It stops on saddles (1.7% of N = 6 starts) and loses packings (65 of
    /// N = 6's 80 in 17,000 starts); the 10x coarser compression moves basin
    /// boundaries.
    Survey,
    /// `Fast` with the relaxation cap at 10^7 MD steps: bounded cost per
    /// trajectory for tests and previews; saddle trajectories end
    /// `relax-failed` instead of escaping.
    Preview,
}

impl Preset {
    pub fn protocol(self) -> Protocol {
        let reference = Protocol::reference();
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
            Preset::Standard => Protocol {
                settle: true,
                ..Preset::DescentFire.protocol()
            },
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Preset::Standard => "standard",
            Preset::Reference => "reference",
            Preset::DescentFire => "descent-fire",
            Preset::Descent => "descent",
            Preset::Quick => "quick",
            Preset::Escape => "escape",
            Preset::Fast => "fast",
            Preset::Survey => "survey",
            Preset::Preview => "preview",
        }
    }

    /// The presets a newcomer is shown: the default and the contract.
    pub const PRIMARY: [Preset; 2] = [Preset::Standard, Preset::Reference];

    /// Where the whole list lives, for help lines that show only
    /// [`Preset::PRIMARY`].
    pub const MORE: &'static str = "more presets (descent-fire, descent, quick, escape, fast, survey, preview): docs/model.md, \"Presets\"";
}

impl crate::Choice for Preset {
    const ALL: &'static [Self] = &[
        Preset::Standard,
        Preset::Reference,
        Preset::DescentFire,
        Preset::Descent,
        Preset::Quick,
        Preset::Escape,
        Preset::Fast,
        Preset::Survey,
        Preset::Preview,
    ];
    fn name(self) -> &'static str {
        Preset::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            Preset::Standard => {
                "the default: saddle-free at every N, the reference's packings where it has them, at the cost of the cheapest preset that is"
            }
            Preset::Reference => {
                "docs/model.md's protocol, the contract; stops on saddles (9.4% of N = 3 census starts)"
            }
            Preset::DescentFire => "standard without settling: unstable at N = 12 (2 of 600)",
            Preset::Descent => "descent-fire without FIRE: 6x its cost at N = 100",
            Preset::Quick => "escape at dt_tilde 0.2: unstable from N = 6 (N = 8: 2%)",
            Preset::Escape => "fast + jam confirmation + saddle resolution",
            Preset::Fast => "dphi 1e-3, K_tol 1e-20: stops on wall saddles from N = 4",
            Preset::Survey => "dphi 1e-2, K_tol 1e-21, cap 1e7: loses packings (N = 6: 65 of 80)",
            Preset::Preview => "fast with a 1e7-step relaxation cap: bounded cost",
        }
    }
    fn primary(self) -> bool {
        Preset::PRIMARY.contains(&self)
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

    /// Whether [`Protocol::damping_scaled_k_tol`] changes anything at this
    /// damping.
    pub fn damping_scaled_k_tol_matters(&self) -> bool {
        self.k_tol_factor() != 1.0
    }

    /// `confirm_k_tol` times [`Protocol::k_tol_factor`].
    pub fn confirm_k_tol_at_damping(&self) -> f64 {
        self.confirm_k_tol * self.k_tol_factor()
    }

    /// The preset whose accuracy knobs these are, if any. `b_tilde` is the
    /// physics being studied, not an accuracy knob, so it may differ.
    pub fn preset_name(&self) -> Option<&'static str> {
        self.preset().map(Preset::name)
    }

    /// [`Protocol::preset_name`]'s preset.
    pub fn preset(&self) -> Option<Preset> {
        <Preset as crate::Choice>::ALL.iter().copied().find(|p| {
            Protocol {
                b_tilde: self.b_tilde,
                ..p.protocol()
            } == *self
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The contract: docs/model.md's reference protocol, every field, with
    /// every effect off; it is what `--preset reference` gives, and never
    /// what a user who names no preset gets.
    #[test]
    fn the_reference_is_model_mds_protocol_and_not_the_default() {
        let p = Protocol::reference();
        assert_eq!(p.b_tilde, 1.0);
        assert_eq!(p.dt_tilde, 0.05);
        assert_eq!(p.dphi, 1e-4);
        assert_eq!(p.k_tol, 1e-25);
        assert_eq!(p.v_tol, 1e-16);
        assert_eq!(p.max_relax_steps, 1_000_000_000);
        assert_eq!((p.escape, p.confirm_k_tol, p.saddle_retries), (0.0, 0.0, 0));
        assert!(!(p.damping_scaled_k_tol || p.saddle_descent || p.fire_resolution || p.settle));
        assert_eq!(p.preset_name(), Some("reference"));
        assert_eq!(Preset::Reference.protocol(), p);
        assert_ne!(Protocol::standard(), p);
        assert_eq!(Protocol::standard().preset_name(), Some("standard"));
    }

    #[test]
    fn the_damping_scaled_k_tol_changes_nothing_between_0_1_and_1() {
        let quick = Preset::Quick.protocol();
        assert!(quick.damping_scaled_k_tol && !Protocol::reference().damping_scaled_k_tol);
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
        // (The kernels' scaled values: precision.rs's tests.)
        let reference = Protocol {
            b_tilde: 10.0,
            ..Protocol::reference()
        };
        assert_eq!(reference.relax_k_tol(), 1e-25);
    }

    #[test]
    fn bad_values_are_named() {
        let p = Protocol {
            b_tilde: f64::NAN,
            ..Protocol::reference()
        };
        assert!(p.validate().unwrap_err().to_string().contains("b_tilde"));
        let p = Protocol {
            dt_tilde: 2.0,
            ..Protocol::reference()
        };
        assert!(p.validate().unwrap_err().to_string().contains("stability"));
    }
}
