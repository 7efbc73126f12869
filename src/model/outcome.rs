//! What a trajectory comes to: its [`Status`] and its [`RunResult`]. Below
//! the finder, the saddle descents and the classification, which all read
//! or write them, so that none of those needs another for its types.

use serde::{Deserialize, Serialize};

use super::effects::Effects;

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Still compressing (only seen in unfinished GPU slots).
    Running,
    /// `V_tol <= V/N <= 2 V_tol` after a relaxation.
    Jammed,
    /// A relaxation did not meet `K_tol` within `max_relax_steps`.
    RelaxFailed,
    /// `dphi` fell below `1e-15` before the jamming window was hit.
    BisectionStalled,
    /// `phi` went past 0.95.
    Overflow,
    /// A position, velocity or energy stopped being a finite number.
    NonFinite,
}

impl Status {
    pub const ALL: [Status; 6] = [
        Status::Running,
        Status::Jammed,
        Status::RelaxFailed,
        Status::BisectionStalled,
        Status::Overflow,
        Status::NonFinite,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Jammed => "jammed",
            Status::RelaxFailed => "relax-failed",
            Status::BisectionStalled => "bisection-stalled",
            Status::Overflow => "overflow",
            Status::NonFinite => "non-finite",
        }
    }
    /// Stable numeric code, shared with the GPU kernels.
    pub fn code(self) -> u32 {
        Status::ALL.iter().position(|&s| s == self).unwrap() as u32
    }
    pub fn from_code(code: u32) -> Option<Status> {
        Status::ALL.get(code as usize).copied()
    }
    pub fn from_name(name: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.name() == name)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The record of one finished run (docs/model.md, "The packing finder").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub status: Status,
    /// Final positions `(x_0, y_0, x_1, y_1, ...)`.
    pub positions: Vec<f64>,
    /// Packing fraction at the end (`phi_J` when jammed).
    pub phi: f64,
    /// `V/N` after the last relaxation.
    pub v_per_n: f64,
    pub compression_steps: u64,
    pub md_steps: u64,
    /// What the protocol's effects did on the way ([`Effects`]); all zero
    /// for a run that needed none. Always written (postcard, see `Effects`).
    #[serde(default)]
    pub effects: Effects,
}
