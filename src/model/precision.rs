//! Kernel precision and the f32 protocol.

use serde::{Deserialize, Serialize};

use crate::model::Protocol;
use crate::model::protocol::{DPHI_MIN, PHI_MAX};

/// Floating-point precision of the GPU finder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// The protocol of docs/model.md exactly, in f64 (needs `SHADER_F64`); the same
    /// expressions as the CPU engine, so the same results.
    #[default]
    F64,
    /// The f32 protocol ([`F32Protocol`]): looser tolerances, faster on
    /// consumer GPUs, final positions within ~1e-6 of the f64 ones.
    F32,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }
}

impl crate::Choice for Precision {
    const ALL: &'static [Self] = &[Precision::F64, Precision::F32];
    fn name(self) -> &'static str {
        Precision::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            Precision::F64 => "the protocol exactly (the GPU needs SHADER_F64)",
            Precision::F32 => "the f32 protocol: looser tolerances, GPU only",
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The constants a finder kernel is specialised with (docs/model.md's protocol in
/// the kernel's precision).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelProtocol {
    pub b_tilde: f64,
    pub dt_tilde: f64,
    pub dphi: f64,
    pub k_tol: f64,
    pub v_tol: f64,
    pub max_relax_steps: u64,
    /// `bisection-stalled` below this `dphi`.
    pub dphi_min: f64,
    /// `overflow` above this `phi`.
    pub phi_max: f64,
    /// Saddle-escape kick amplitude ([`Protocol::escape`]), 0 when off.
    pub escape: f64,
    /// K_tol of the jam confirmation ([`Protocol::confirm_k_tol`]), 0 when off.
    pub confirm_k_tol: f64,
}

impl KernelProtocol {
    /// The f64 kernel: the protocol as given (its tolerances at its
    /// damping, [`Protocol::relax_k_tol`]), docs/model.md's fixed limits.
    pub fn f64(protocol: &Protocol) -> KernelProtocol {
        KernelProtocol {
            b_tilde: protocol.b_tilde,
            dt_tilde: protocol.dt_tilde,
            dphi: protocol.dphi,
            k_tol: protocol.relax_k_tol(),
            v_tol: protocol.v_tol,
            max_relax_steps: protocol.max_relax_steps,
            dphi_min: DPHI_MIN,
            phi_max: PHI_MAX,
            escape: protocol.escape,
            confirm_k_tol: protocol.relax_confirm_k_tol(),
        }
    }
}

/// The f32 protocol: what the f32 kernel runs instead of a [`Protocol`].
///
/// f32 carries 24 bits: positions near 0.5 are resolved to ~6e-8, overlaps of
/// a disk of diameter ~0.4 to ~1.5e-7 of a diameter, so energies per disk
/// below ~1e-14 are rounding noise. Plain f32 also freezes a disk whose
/// update `dt v` is below half an ulp while its velocity settles at
/// `F_residual / b`, which keeps `K/N` above ~1e-12 for ever; the f32 kernel
/// therefore sums position updates with Kahan compensation (the lost low
/// part is carried to the next step), which brings the floor down to
/// ~1e-17. The reference's `V_tol = 1e-16` and `K_tol = 1e-25` stay out of
/// reach, so the f32 protocol raises them to floors that f32 resolves:
///
/// - `V_tol' = max(V_tol, 1e-12)`: jammed states with overlaps of ~1.4e-6
///   of a diameter (f64 reference: ~1.4e-8). Measured on a 6 x 4 slice of
///   the paper's N = 3 configuration (Preview): final positions within 4e-7
///   of the f64 ones in 23 of 24 runs. Spectra differ by ~1e-6 relative, so
///   compare f32 states with f64 ones by backbone positions
///   ([`F32Protocol::POSITION_TOL`]), not by docs/model.md's spectrum tolerance.
/// - `K_tol' = max(K_tol, 1e-16 / b_tilde^2)`: a decade above the measured
///   floor (the floor scales as `(F_residual / b)^2`). Relaxations stop
///   earlier than the reference's, so saddles are left less reliably than
///   in f64 (see `tests/gpu_parity.rs` for the measured agreement).
/// - `dphi_min' = max(1e-15, 1e-7)`: `phi + dphi` must still move `phi`
///   (ulp of 0.6 is 6e-8); bisections end in the jamming window long before.
/// - `b_tilde`, `dt_tilde`, `dphi`, `max_relax_steps`, `phi_max`: unchanged.
///
/// What it gives up: bitwise agreement with the CPU (trajectories near basin
/// boundaries may end in another microstate), `phi_J` beyond ~1e-6, and the
/// reference's treatment of wall saddles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F32Protocol {
    pub kernel: KernelProtocol,
}

impl F32Protocol {
    pub const V_TOL_FLOOR: f64 = 1e-12;
    /// `K_tol' >= K_TOL_FLOOR / b_tilde^2`.
    pub const K_TOL_FLOOR: f64 = 1e-16;
    pub const DPHI_MIN: f64 = 1e-7;
    /// Distance within which an f32 backbone disk counts as the f64 one.
    pub const POSITION_TOL: f64 = 1e-5;

    pub fn from_protocol(protocol: &Protocol) -> F32Protocol {
        let mut kernel = KernelProtocol::f64(protocol);
        kernel.v_tol = kernel.v_tol.max(Self::V_TOL_FLOOR);
        let b2 = protocol.b_tilde * protocol.b_tilde;
        kernel.k_tol = kernel.k_tol.max(Self::K_TOL_FLOOR / b2);
        if kernel.confirm_k_tol > 0.0 {
            kernel.confirm_k_tol = kernel.confirm_k_tol.max(Self::K_TOL_FLOOR / b2);
        }
        kernel.dphi_min = kernel.dphi_min.max(Self::DPHI_MIN);
        F32Protocol { kernel }
    }

    /// One line for reports.
    pub fn describe(&self) -> String {
        let k = &self.kernel;
        format!(
            "f32 protocol (b_tilde={}, dt_tilde={}, dphi={:e}, K_tol={:e}, V_tol={:e}, dphi_min={:e}, max_relax_steps={:e})",
            k.b_tilde, k.dt_tilde, k.dphi, k.k_tol, k.v_tol, k.dphi_min, k.max_relax_steps as f64
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_protocol_raises_tolerances_to_floors() {
        let p = F32Protocol::from_protocol(&Protocol::reference());
        assert_eq!(p.kernel.v_tol, F32Protocol::V_TOL_FLOOR);
        assert_eq!(p.kernel.k_tol, F32Protocol::K_TOL_FLOOR);
        assert_eq!(p.kernel.dphi, 1e-4);
        let under = Protocol {
            b_tilde: 0.1,
            ..Protocol::reference()
        };
        let p = F32Protocol::from_protocol(&under);
        assert!((p.kernel.k_tol - 1e-14).abs() < 1e-27);
    }

    /// The GPU kernels read the damping-scaled tolerances (here, so that the
    /// protocol's own tests need nothing above it).
    #[test]
    fn kernels_read_the_damping_scaled_k_tol() {
        let p = Protocol {
            b_tilde: 10.0,
            ..crate::model::Preset::Quick.protocol()
        };
        let kernel = KernelProtocol::f64(&p);
        assert_eq!(
            (kernel.k_tol, kernel.confirm_k_tol),
            (p.relax_k_tol(), p.relax_confirm_k_tol())
        );
    }

    #[test]
    fn loose_protocols_pass_through() {
        let loose = Protocol {
            v_tol: 1e-8,
            k_tol: 1e-10,
            ..Protocol::reference()
        };
        let p = F32Protocol::from_protocol(&loose);
        assert_eq!(p.kernel.v_tol, 1e-8);
        assert_eq!(p.kernel.k_tol, 1e-10);
    }
}
