//! Nudged starts and determinacy: does a start's outcome survive moving it
//! by a few ulp?
//!
//! A start is *determined* when it and its `K` nudged copies all reach the
//! same final configuration ([`EndState::same_as`]: compared as positions,
//! never as catalogue numbers). Where they do not, round-off decides the
//! outcome: a different order of additions, a fused multiply-add or f32
//! gives another answer, all equally right, so such a start is no evidence
//! of protocol dependence.
//!
//! The pattern (docs/determinacy.md) is fixed, so a nudged map is
//! reproducible on every engine:
//! - [`NudgeScope::All`] (the round-off floor, `--nudges K`): nudge `j`
//!   (1-based) moves coordinate `c` of the start (free disk and partners
//!   alike) by `+eps` when bit `c mod 64` of `splitmix64(j)` is set, else by
//!   `-eps`.
//! - [`NudgeScope::Free`] (the uncertainty exponent, `basins measure`):
//!   nudge `j` moves only the free disk, by `eps` along the angle
//!   `pi/4 + 2 pi (j - 1) / K`: in the slice's plane, as Grebogi, McDonald,
//!   Ott and Yorke (1983) perturb a 2-D basin.
//!
//! Coordinates are clamped into the unit box afterwards (a start on a wall
//! stays on it).

use serde::{Deserialize, Serialize};

use super::classify::{POSITION_TOL, analyze};
use super::{F32Protocol, Precision, RunResult, Status, System};

/// Which coordinates a nudge moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NudgeScope {
    /// Every coordinate, `+-eps` in a fixed sign pattern.
    All,
    /// Only the free disk (label `free`), by `eps` in the slice's plane.
    Free { free: usize },
}

/// Size of the round-off nudge at each precision: a few ulp of a coordinate
/// in `[0.25, 1]` (f64's ulp there is 5.6e-17 to 2.2e-16, f32's 3e-8 to 1.2e-7).
pub fn floor_eps(precision: Precision) -> f64 {
    match precision {
        Precision::F64 => 1e-15,
        // A 1e-15 nudge vanishes when the start is rounded to f32.
        Precision::F32 => 1e-6,
    }
}

/// Position tolerance of "the same final configuration" at each precision.
pub fn same_position_tol(precision: Precision) -> f64 {
    match precision {
        Precision::F64 => POSITION_TOL,
        Precision::F32 => F32Protocol::POSITION_TOL,
    }
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Nudge `j` (1-based) of `nudges` of the start `initial` (`2N` coordinates).
pub fn nudge(initial: &[f64], j: usize, nudges: usize, eps: f64, scope: NudgeScope) -> Vec<f64> {
    let mut out = initial.to_vec();
    match scope {
        NudgeScope::All => {
            let bits = splitmix64(j as u64);
            for (c, x) in out.iter_mut().enumerate() {
                let sign = if (bits >> (c % 64)) & 1 == 1 {
                    1.0
                } else {
                    -1.0
                };
                *x += sign * eps;
            }
        }
        NudgeScope::Free { free } => {
            let angle = std::f64::consts::FRAC_PI_4
                + std::f64::consts::TAU * (j - 1) as f64 / nudges.max(1) as f64;
            out[2 * free] += eps * angle.cos();
            out[2 * free + 1] += eps * angle.sin();
        }
    }
    for x in &mut out {
        *x = x.clamp(0.0, 1.0);
    }
    out
}

/// The `nudges` nudged copies of every start of `starts` (`w` coordinates
/// each), flattened, start by start (for runs whose own start is known).
pub fn copies(starts: &[f64], w: usize, nudges: usize, eps: f64, scope: NudgeScope) -> Vec<f64> {
    starts
        .chunks_exact(w)
        .flat_map(|s| (1..=nudges).flat_map(move |j| nudge(s, j, nudges, eps, scope)))
        .collect()
}

/// `initial` (one start) followed by its `nudges` nudged copies, flattened:
/// `(nudges + 1) * 2N` coordinates, the start's own first.
pub fn with_nudges(initial: &[f64], nudges: usize, eps: f64, scope: NudgeScope) -> Vec<f64> {
    let mut out = Vec::with_capacity((nudges + 1) * initial.len());
    out.extend_from_slice(initial);
    out.extend(copies(initial, initial.len(), nudges, eps, scope));
    out
}

/// What a final state is, for comparing outcomes without labels from a
/// catalogue: an MS packing's backbone and positions, or "not MS".
#[derive(Clone, Debug, PartialEq)]
pub struct EndState {
    pub status: Status,
    /// `Some((backbone labels, positions))` for an MS state.
    pub ms: Option<(Vec<usize>, Vec<f64>)>,
}

impl EndState {
    pub fn of(system: &System, run: &RunResult) -> EndState {
        Self::of_parts(system, run.status, &run.positions, run.phi)
    }

    pub fn of_parts(system: &System, status: Status, positions: &[f64], phi: f64) -> EndState {
        let ms = (status == Status::Jammed)
            .then(|| analyze(system, positions, phi))
            .filter(|a| a.stable)
            .map(|a| (a.backbone, positions.to_vec()));
        EndState { status, ms }
    }

    /// The same final configuration: both not MS (saddles and failures are
    /// one outcome, "no packing"), or both MS with the same backbone labels,
    /// every backbone disk within `tol` of the other's (rattlers, which end
    /// anywhere in their cage, are not compared).
    pub fn same_as(&self, other: &EndState, tol: f64) -> bool {
        match (&self.ms, &other.ms) {
            (None, None) => true,
            (Some((ab, ax)), Some((bb, bx))) => {
                ab == bb
                    && ab.iter().all(|&i| {
                        let (dx, dy) = (ax[2 * i] - bx[2 * i], ax[2 * i + 1] - bx[2 * i + 1]);
                        (dx * dx + dy * dy).sqrt() < tol
                    })
            }
            _ => false,
        }
    }
}

/// How many distinct final configurations a start and its nudges reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Determinacy {
    /// Runs compared (the start and its nudges).
    pub runs: u32,
    /// Distinct final configurations among them (1: determined).
    pub outcomes: u32,
}

impl Determinacy {
    /// Group `ends` (the start's own first) into distinct configurations,
    /// each compared with the first end of every group so far.
    pub fn of(ends: &[EndState], tol: f64) -> Determinacy {
        let mut groups: Vec<&EndState> = Vec::new();
        for e in ends {
            if !groups.iter().any(|g| g.same_as(e, tol)) {
                groups.push(e);
            }
        }
        Determinacy {
            runs: ends.len() as u32,
            outcomes: groups.len() as u32,
        }
    }

    pub fn determined(&self) -> bool {
        self.outcomes <= 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_scope_moves_every_coordinate_by_eps_in_distinct_patterns() {
        let start = vec![0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
        let starts = with_nudges(&start, 4, 1e-15, NudgeScope::All);
        assert_eq!(starts.len(), 5 * 6);
        assert_eq!(&starts[..6], &start[..]);
        let mut patterns = Vec::new();
        for j in 1..=4 {
            let s = &starts[6 * j..6 * (j + 1)];
            let signs: Vec<bool> = s.iter().zip(&start).map(|(a, b)| a > b).collect();
            for (a, b) in s.iter().zip(&start) {
                assert!(((a - b).abs() - 1e-15).abs() < 2e-16, "{a} vs {b}");
            }
            patterns.push(signs);
        }
        patterns.sort();
        patterns.dedup();
        assert_eq!(patterns.len(), 4, "two nudges share a sign pattern");
    }

    #[test]
    fn free_scope_moves_only_the_free_disk_by_eps() {
        let start = vec![0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
        for j in 1..=4 {
            let s = nudge(&start, j, 4, 1e-3, NudgeScope::Free { free: 1 });
            assert_eq!(&s[..2], &start[..2]);
            assert_eq!(&s[4..], &start[4..]);
            let d = ((s[2] - 0.5).powi(2) + (s[3] - 0.6).powi(2)).sqrt();
            assert!((d - 1e-3).abs() < 1e-12);
        }
    }

    #[test]
    fn nudges_stay_in_the_box() {
        let s = nudge(&[0.0, 1.0], 1, 1, 1e-3, NudgeScope::Free { free: 0 });
        assert!(s.iter().all(|x| (0.0..=1.0).contains(x)));
    }

    #[test]
    fn determinacy_counts_distinct_configurations() {
        let a = EndState {
            status: Status::Jammed,
            ms: Some((vec![0, 1], vec![0.1, 0.2, 0.3, 0.4])),
        };
        let mut a2 = a.clone();
        a2.ms.as_mut().unwrap().1[0] += 1e-9;
        let mut b = a.clone();
        b.ms.as_mut().unwrap().1[0] += 1e-3;
        let none = EndState {
            status: Status::Jammed,
            ms: None,
        };
        let failed = EndState {
            status: Status::RelaxFailed,
            ms: None,
        };
        assert!(Determinacy::of(&[a.clone(), a2.clone()], 1e-6).determined());
        assert_eq!(
            Determinacy::of(&[a.clone(), b.clone(), a2], 1e-6).outcomes,
            2
        );
        assert_eq!(Determinacy::of(&[a, none.clone(), b], 1e-6).outcomes, 3);
        assert!(Determinacy::of(&[none, failed], 1e-6).determined());
    }
}
