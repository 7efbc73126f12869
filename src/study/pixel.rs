//! One pixel of a map, apart from the map so that the column table
//! (`columns.rs`) and the map (`map.rs`) both stand on it.

use serde::{Deserialize, Serialize};

use crate::model::RunResult;
use crate::model::classify::Outcome;
use crate::model::nudge::Determinacy;

/// One pixel of a map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PixelRecord {
    pub col: u32,
    pub row: u32,
    /// Start of the free disk.
    pub start: [f64; 2],
    /// `None` if the run was interrupted before this pixel finished.
    pub run: Option<RunResult>,
    pub outcome: Outcome,
    /// Rattlers of the final state (jammed runs only).
    pub n_rattlers: Option<usize>,
    /// Whether the pixel's nudged runs agree (`None`: run without nudges,
    /// or not finished).
    pub determinacy: Option<Determinacy>,
    /// Not run: filled from a computed pixel of the same tile border
    /// (`--refine boundary`); `run` is that pixel's.
    pub filled: bool,
}
