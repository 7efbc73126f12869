//! The error budget: the row of the shipped accuracy table
//! (`assets/accuracy/fig2.json`, made by `basins accuracy`) that every map
//! and census states for its protocol and precision.

use super::accuracy::{AccuracyReport, Row};
use crate::model::{Precision, Protocol};

/// The error budget of a protocol: the row of the shipped accuracy table
/// (`assets/accuracy/fig2.json`, the Fig. 2 slice) measured with the same
/// accuracy knobs, the same precision and the same `b_tilde`, or "not
/// measured". A budget is never borrowed: weaker damping makes more of a
/// slice undetermined and f32 errs differently from f64, so a row measured
/// elsewhere says nothing about this map.
pub fn error_budget(protocol: &Protocol, precision: Precision) -> String {
    let Some(table) = shipped_table() else {
        return "expected error: not measured (no accuracy table shipped)".into();
    };
    if table.b_tilde != protocol.b_tilde {
        return format!(
            "expected error: not measured at b_tilde = {} (assets/accuracy/fig2.json is at b_tilde = {}; docs/accuracy.md)",
            protocol.b_tilde, table.b_tilde
        );
    }
    let same = |r: &Row| same_knobs(r, protocol, precision);
    match table.all_rows().find(|r| same(r)) {
        Some(r) => format!(
            "expected error (assets/accuracy/fig2.json, {} starts of {}, N = {}, {}{}): {:.1}% of starts differ from the reference, {:.1}% unstable, max |phi_J err| {}",
            r.starts,
            table.starts.kind,
            table.starts.n,
            precision.name(),
            match (precision, &table.f32_engine) {
                (Precision::F32, Some(engine)) => format!(" on {engine}"),
                _ => String::new(),
            },
            100.0 * r.differ,
            100.0 * r.unstable,
            if r.phi_j_err_max.is_finite() {
                format!("{:.1e}", r.phi_j_err_max)
            } else {
                "-".into()
            }
        ),
        None => format!(
            "expected error: not measured for these settings in {} (see docs/accuracy.md)",
            precision.name()
        ),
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

    /// A budget is stated only where it was measured: the precision and
    /// the damping of the table, never another's.
    #[test]
    fn a_budget_is_never_borrowed_from_another_damping_or_precision() {
        let table = shipped_table().unwrap();
        assert_eq!(table.b_tilde, 1.0);
        let quick = crate::model::Preset::Quick.protocol();
        let weak = Protocol {
            b_tilde: 0.3,
            ..quick
        };
        let budget = error_budget(&weak, Precision::F64);
        assert!(budget.contains("not measured at b_tilde = 0.3"), "{budget}");
        // The f32 rows are measured on their own (with the f64 finish).
        let f32_row = table
            .all_rows()
            .find(|r| r.precision == Precision::F32 && same_knobs(r, &quick, Precision::F32))
            .expect("an f32 quick row");
        let f64_row = table
            .all_rows()
            .find(|r| same_knobs(r, &quick, Precision::F64))
            .expect("an f64 quick row");
        let budget = error_budget(&quick, Precision::F32);
        assert!(budget.contains("f32 on "), "{budget}");
        assert!(
            budget.contains(&format!("{:.1}% of starts differ", 100.0 * f32_row.differ)),
            "{budget}"
        );
        assert_ne!(f32_row.protocol, f64_row.protocol);
    }
}

/// What a run will cost, said before it starts: the memory it holds and an
/// estimate of its work from the shipped accuracy table.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// "pixels" or "samples".
    pub what: &'static str,
    pub starts: usize,
    /// Memory the run holds at its peak, estimated.
    pub bytes: u64,
    /// Mean MD steps per start of the matching table row.
    pub md_steps_per_start: Option<f64>,
    /// Core-seconds of the whole run on the CPU engine, extrapolated.
    pub core_seconds: Option<f64>,
}

impl Plan {
    /// The plan of `starts` runs of `n` disks under `protocol`, holding
    /// `bytes_per_start` each; refused when it would not fit the memory
    /// this process may use (with the number it needed).
    pub fn new(
        what: &'static str,
        starts: usize,
        n: usize,
        bytes_per_start: u64,
        protocol: &Protocol,
        precision: Precision,
    ) -> Result<Plan, crate::error::BasinsError> {
        let bytes = (starts as u64).saturating_mul(bytes_per_start);
        if let Some(available) = available_memory()
            && bytes > available
        {
            return Err(crate::error::BasinsError::invalid(format!(
                "{starts} {what} need about {} of memory, and {} is available: use a smaller grid or fewer samples (a census can run in shards)",
                human_bytes(bytes),
                human_bytes(available)
            )));
        }
        let row = shipped_table().and_then(|table| {
            table
                .all_rows()
                .find(|r| same_knobs(r, protocol, precision))
                .map(|r| (r.md_steps_mean, r.wall_s / r.starts.max(1) as f64))
        });
        // The table is N = 3; other N cost more per MD step, roughly by the
        // number of pair and wall interactions (a guess, said as one).
        let interactions = |n: usize| (n * (n - 1) / 2 + 4 * n) as f64;
        let scale = interactions(n) / interactions(3);
        Ok(Plan {
            what,
            starts,
            bytes,
            md_steps_per_start: row.map(|r| r.0).filter(|x| x.is_finite()),
            core_seconds: row
                .map(|r| r.1 * scale * starts as f64)
                .filter(|x| x.is_finite()),
        })
    }
}

impl std::fmt::Display for Plan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "plan: {} {}, about {} in memory",
            self.starts,
            self.what,
            human_bytes(self.bytes)
        )?;
        match (self.md_steps_per_start, self.core_seconds) {
            (Some(md), Some(s)) => write!(
                f,
                "; estimated {:.2e} MD steps, {} on one CPU core (shipped accuracy table, N = 3 rates)",
                md * self.starts as f64,
                human_seconds(s)
            ),
            _ => write!(
                f,
                "; work not estimated (these settings are not in the shipped accuracy table)"
            ),
        }
    }
}

/// The accuracy knobs of `r` are `protocol`'s (`b_tilde` may differ).
fn same_knobs(r: &Row, protocol: &Protocol, precision: Precision) -> bool {
    r.precision == precision
        && r.dt_tilde == protocol.dt_tilde
        && r.dphi == protocol.dphi
        && r.k_tol == protocol.k_tol
        && r.v_tol == protocol.v_tol
        && r.max_relax_steps == protocol.max_relax_steps
        && r.escape == protocol.escape
        && r.confirm_k_tol == protocol.confirm_k_tol
        && r.saddle_retries == protocol.saddle_retries
        && !r.name.contains("halved")
}

/// Memory this process may still take: the smaller of the system's
/// available memory and what its cgroup's limit leaves (Linux); `None`
/// where neither can be read.
pub fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| t.trim().parse::<u64>().ok())
    };
    let cgroup = read("/sys/fs/cgroup/memory.max")
        .map(|max| max.saturating_sub(read("/sys/fs/cgroup/memory.current").unwrap_or(0)));
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).max(1.0))
    }
}

fn human_seconds(s: f64) -> String {
    if s >= 86_400.0 {
        format!("{:.1} days", s / 86_400.0)
    } else if s >= 3_600.0 {
        format!("{:.1} h", s / 3_600.0)
    } else if s >= 60.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{s:.1} s")
    }
}
