//! The error budget: the row of the shipped accuracy table
//! (`assets/accuracy/fig2.json`, made by `basins accuracy`) that every map
//! and census states for its protocol and precision.

use super::accuracy::{AccuracyReport, Row};
use crate::model::{Precision, Protocol};

/// The error budget of a protocol: the row of the shipped accuracy table
/// (`assets/accuracy/fig2.json`, the Fig. 2 slice) measured with the same
/// accuracy knobs (`b_tilde` may differ), or "not measured".
pub fn error_budget(protocol: &Protocol, precision: Precision) -> String {
    let Some(table) = shipped_table() else {
        return "expected error: not measured (no accuracy table shipped)".into();
    };
    let same = |r: &Row| {
        r.precision == precision
            && r.dt_tilde == protocol.dt_tilde
            && r.dphi == protocol.dphi
            && r.k_tol == protocol.k_tol
            && r.v_tol == protocol.v_tol
            && r.max_relax_steps == protocol.max_relax_steps
            && r.escape == protocol.escape
            && r.confirm_k_tol == protocol.confirm_k_tol
            && r.saddle_retries == protocol.saddle_retries
    };
    match table
        .all_rows()
        .find(|r| same(r) && !r.name.contains("halved"))
    {
        Some(r) => format!(
            "expected error (assets/accuracy/fig2.json, {} starts of {}, N = {}): {:.1}% of starts differ from the reference, {:.1}% unstable, max |phi_J err| {}",
            r.starts,
            table.starts.kind,
            table.starts.n,
            100.0 * r.differ,
            100.0 * r.unstable,
            if r.phi_j_err_max.is_finite() {
                format!("{:.1e}", r.phi_j_err_max)
            } else {
                "-".into()
            }
        ),
        None => "expected error: not measured for these settings (see docs/accuracy.md)".into(),
    }
}

/// The shipped accuracy table of the Fig. 2 slice, if it parses.
pub fn shipped_table() -> Option<AccuracyReport> {
    serde_json::from_str(SHIPPED_FIG2).ok()
}

/// `assets/accuracy/fig2.json`, made by `basins accuracy` (docs/accuracy.md).
pub const SHIPPED_FIG2: &str = include_str!("../../assets/accuracy/fig2.json");

#[cfg(test)]
mod shipped_tests {
    use super::*;

    /// The shipped table parses (a silent parse failure once made every
    /// output say "not measured") and gives `fast` in f64 a measured budget.
    #[test]
    fn the_shipped_table_parses_and_budgets_fast() {
        serde_json::from_str::<AccuracyReport>(SHIPPED_FIG2).expect("assets/accuracy/fig2.json");
        let fast = crate::model::Preset::Fast.protocol();
        let budget = error_budget(&fast, Precision::F64);
        assert!(!budget.contains("not measured"), "{budget}");
    }
}
