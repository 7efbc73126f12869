//! Determinacy of a set of starts: each start runs beside its nudged copies
//! ([`crate::model::nudge`]) in the same engine batch, so a map or census
//! with `K` nudges costs `K + 1` times the work and nothing else.

use serde::{Deserialize, Serialize};

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::nudge::{self, Determinacy, EndState, NudgeScope};
use crate::model::{Precision, Protocol, RunResult, System};

/// How each start of a batch is nudged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nudging {
    /// Nudged copies per start (0: the starts alone).
    pub count: usize,
    pub eps: f64,
    pub scope: NudgeScope,
}

/// A start's own run and its nudged runs; `None` when any of them was left
/// unfinished by a cancel.
pub type NudgedRuns = Option<(RunResult, Vec<RunResult>)>;

impl Nudging {
    /// The round-off floor: every coordinate by a few ulp of `precision`.
    pub fn floor(count: usize, precision: Precision) -> Nudging {
        Nudging {
            count,
            eps: nudge::floor_eps(precision),
            scope: NudgeScope::All,
        }
    }

    /// Run `starts` (`2N` coordinates each, flattened) with their nudged
    /// copies in one batch; one entry per start.
    pub fn run(
        &self,
        system: &System,
        protocol: &Protocol,
        starts: &[f64],
        engine: &dyn Engine,
        control: &Control,
    ) -> Result<Vec<NudgedRuns>, BasinsError> {
        let initial = self.expand(system, starts);
        let batch = Batch {
            system,
            protocol,
            initial: &initial,
        };
        Ok(self.group(engine.run(&batch, control)?))
    }

    /// Every start of `starts` followed by its nudged copies: the batch
    /// [`Self::run`] runs (a caller with an engine of its own, the
    /// browser's WebGPU path, runs it and hands the runs to [`Self::group`]).
    pub fn expand(&self, system: &System, starts: &[f64]) -> Vec<f64> {
        starts
            .chunks_exact(2 * system.n())
            .flat_map(|s| nudge::with_nudges(s, self.count, self.eps, self.scope))
            .collect()
    }

    /// The runs of an [`Self::expand`]ed batch, one entry per start.
    pub fn group(&self, runs: Vec<Option<RunResult>>) -> Vec<NudgedRuns> {
        runs.chunks(self.count + 1)
            .map(|group| {
                let mut group = group.iter().cloned().collect::<Option<Vec<RunResult>>>()?;
                let nudged = group.split_off(1);
                Some((group.pop()?, nudged))
            })
            .collect()
    }
}

/// Determinacy of a start from its own run and its nudged runs, positions
/// compared at `precision`'s tolerance.
pub fn of_runs(
    system: &System,
    own: &RunResult,
    nudged: &[RunResult],
    precision: Precision,
) -> Determinacy {
    let ends: Vec<EndState> = std::iter::once(own)
        .chain(nudged)
        .map(|r| EndState::of(system, r))
        .collect();
    Determinacy::of(&ends, nudge::same_position_tol(precision))
}

/// `count` of `of` with its fraction and 95% Wilson interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Share {
    pub count: usize,
    pub of: usize,
    pub fraction: f64,
    pub ci95: [f64; 2],
}

impl Share {
    pub fn of(count: usize, of: usize) -> Share {
        Share {
            count,
            of,
            fraction: if of == 0 {
                0.0
            } else {
                count as f64 / of as f64
            },
            ci95: super::analysis::wilson_interval(count, of),
        }
    }
}

impl std::fmt::Display for Share {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} ({:.1}%, 95% CI {:.1}-{:.1}%)",
            self.count,
            self.of,
            100.0 * self.fraction,
            100.0 * self.ci95[0],
            100.0 * self.ci95[1]
        )
    }
}
