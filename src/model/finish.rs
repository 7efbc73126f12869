//! The f64 finish of an end state computed in lower precision (the GPU's
//! f32 kernel): a mixed-precision finder.
//!
//! f32 resolves overlaps to ~1.5e-7 of a diameter, so the f32 protocol stops
//! at `V_tol' = 1e-12` and `K_tol' = 1e-16 / b_tilde^2` ([`super::F32Protocol`]):
//! its `phi_J` is off by ~2e-6 and its spectra by ~1e-6, which split one
//! packing into several under the classification's tolerances, and at weak
//! damping its `K_tol'` ends relaxations on the way to a saddle. The long
//! part of a trajectory, the compression from `phi = 0`, is where f32's
//! speed pays; where the basin is decided, the last relaxations and the
//! bisection onto the jamming window, only f64 is right. So the f32 end
//! state is taken as the start of an f64 finder at its `phi`
//! ([`Finder::resume`]) with the protocol's own tolerances and a first step
//! of [`FINISH_DPHI`]: it compresses once, walks back down past the f32
//! overshoot, and bisects onto docs/model.md's window in f64. Saddles are
//! then resolved as for any f64 run ([`super::saddle`]), by the caller.

use super::finder::Finder;
use super::outcome::{RunResult, Status};
use super::relax::FinderOptions;
use super::seeds::escape_seed;
use super::{Protocol, System};

/// First compression step of the finish: a few times f32's error in
/// `phi_J` (~2e-6), so that the first step crosses the jamming point and
/// the bisection needs ~15 halvings instead of the ~40 from `dphi_0`.
pub const FINISH_DPHI: f64 = 1e-5;

/// `coarse` (a run from `initial` in lower precision) finished in f64 under
/// `protocol`. Runs that ended without a state to finish from (non-finite,
/// past `phi_max`, unfinished) come back as they are. Step counts add up.
pub fn f64_finish(
    system: &System,
    protocol: &Protocol,
    options: FinderOptions,
    initial: &[f64],
    coarse: RunResult,
) -> RunResult {
    if matches!(
        coarse.status,
        Status::NonFinite | Status::Overflow | Status::Running
    ) || coarse.positions.iter().any(|x| !x.is_finite())
    {
        return coarse;
    }
    let finish = Protocol {
        dphi: protocol.dphi.min(FINISH_DPHI),
        ..*protocol
    };
    // A disk the f32 kernel left a rounding outside the box comes back in.
    let x: Vec<f64> = coarse.positions.iter().map(|x| x.clamp(0.0, 1.0)).collect();
    let mut finder = Finder::resume(
        system,
        &finish,
        options,
        &x,
        coarse.phi,
        escape_seed(initial),
    );
    finder.advance(u64::MAX);
    let fine = finder.result();
    RunResult {
        compression_steps: coarse.compression_steps + fine.compression_steps,
        md_steps: coarse.md_steps + fine.md_steps,
        ..fine
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::classify::analyze;
    use crate::model::{Preset, Sizes, find_packing};

    /// An f64 end state rounded to f32 and moved up by f32's phi error is
    /// finished back onto the f64 packing: the same positions to 1e-6 and
    /// `phi` within the jamming window's width (`V/N` from `V_tol` to
    /// `2 V_tol` spans ~1e-8 in `phi` at `V_tol = 1e-16`), stable.
    #[test]
    fn a_rounded_and_overcompressed_state_is_finished_onto_the_f64_packing() {
        let system = System::new(3, Sizes::Mono).unwrap();
        let protocol = Preset::Fast.protocol();
        let initial = vec![0.3, 0.3, 0.2, 0.6, 0.45, 0.85];
        let exact = find_packing(&system, &protocol, &initial);
        assert_eq!(exact.status, Status::Jammed);
        let coarse = RunResult {
            positions: exact
                .positions
                .iter()
                .map(|&x| f64::from(x as f32))
                .collect(),
            phi: exact.phi + 2e-6,
            ..exact.clone()
        };
        let fine = f64_finish(
            &system,
            &protocol,
            FinderOptions::default(),
            &initial,
            coarse,
        );
        assert_eq!(fine.status, Status::Jammed);
        assert!(
            (fine.phi - exact.phi).abs() < 1e-8,
            "{} vs {}",
            fine.phi,
            exact.phi
        );
        assert!(
            fine.v_per_n >= protocol.v_tol && fine.v_per_n <= 2.0 * protocol.v_tol,
            "V/N {:e}, V_tol {:e}",
            fine.v_per_n,
            protocol.v_tol
        );
        let dx = fine
            .positions
            .iter()
            .zip(&exact.positions)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dx < 1e-6, "positions moved by {dx}");
        assert!(analyze(&system, &fine.positions, fine.phi).stable);
        assert!(fine.md_steps > exact.md_steps);
    }

    #[test]
    fn runs_without_a_state_are_left_as_they_are() {
        let system = System::new(3, Sizes::Mono).unwrap();
        let bad = RunResult {
            status: Status::NonFinite,
            positions: vec![f64::NAN; 6],
            phi: 0.5,
            v_per_n: f64::NAN,
            compression_steps: 3,
            md_steps: 7,
            effects: Default::default(),
        };
        let out = f64_finish(
            &system,
            &Protocol::reference(),
            FinderOptions::default(),
            &[0.5; 6],
            bad.clone(),
        );
        assert_eq!(out.status, bad.status);
        assert_eq!(out.md_steps, 7);
    }
}
