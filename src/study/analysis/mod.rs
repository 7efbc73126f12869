//! Basin profiles and volumes (docs/model.md, "Basin profiles and volumes"):
//! one file per measure. [`profile`]: Method 2's weighted profile `S_n(l)`
//! and the unweighted `f_n(l)` derived from it; [`method1`]: Method 1's
//! shells around a packing, core sizes and volumes; [`gamma`]: Gamma fits;
//! [`power_law`]: scaling fits; [`line_fits`]: fig4's lines by four methods; [`volumes`]: distances and volumes in
//! configuration space; [`statistics`]: binomial and Student intervals.

use std::collections::BTreeSet;

pub mod gamma;
pub mod line_fits;
pub mod method1;
pub mod power_law;
pub mod profile;
pub mod statistics;
pub mod volumes;

pub use gamma::GammaFit;
pub use method1::{Method1, Shell, join_method1, method1, method1_cores, shell_point};
pub(crate) use method1::{method1_target, shell_starts};
pub use power_law::PowerLaw;
pub use profile::{Profile, ProfileOptions};
pub use statistics::{student_t_975, wilson_interval};
pub use volumes::{ball_volume, core_volume, distance, ln_shell_volume, sphere_area};

/// Distinct values, for reports.
pub fn distinct(values: impl Iterator<Item = usize>) -> usize {
    values.collect::<BTreeSet<_>>().len()
}

#[cfg(test)]
mod tests;
