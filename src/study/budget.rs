//! The error budget: the row of the shipped accuracy table
//! (`assets/accuracy/fig2.json`, made by `basins accuracy`) that every map
//! and census states for its protocol and precision.

use super::accuracy::{AccuracyReport, Row};
use crate::model::{Precision, Protocol};
use serde::{Deserialize, Serialize};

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
/// estimate of its work from a shipped table of measured runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// "pixels" or "samples".
    pub what: &'static str,
    pub starts: usize,
    /// Memory the run holds at its peak, estimated.
    pub bytes: u64,
    /// Mean MD steps per start of the matching measurement.
    pub md_steps_per_start: Option<f64>,
    /// Core-seconds of the whole run on the CPU engine, extrapolated.
    pub core_seconds: Option<f64>,
    /// Which measurement the estimate comes from, said with it.
    pub source: String,
}

/// What a run's starts are, which picks the measurement its plan uses: a
/// slice of one scene (the accuracy table's Fig. 2 slice at N = 3) or
/// random starts (the censuses by N).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Starts {
    Slice,
    Random,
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
        kind: Starts,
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
        let accuracy_row = || {
            shipped_table().and_then(|table| {
                table
                    .all_rows()
                    .find(|r| same_knobs(r, protocol, precision))
                    .map(|r| (r.md_steps_mean, r.wall_s / r.starts.max(1) as f64))
            })
        };
        // The slice's own table where it applies; random starts and other N
        // take the censuses by N, which know how the cost grows with N.
        let by_n = || shipped_costs().and_then(|t| t.estimate(n, protocol, precision));
        let estimate = match (kind, n) {
            (Starts::Slice, 3) => accuracy_row()
                .map(|(md, s)| {
                    (
                        md,
                        s,
                        "shipped accuracy table, the N = 3 Fig. 2 slice".to_string(),
                    )
                })
                .or_else(by_n),
            _ => by_n().or_else(|| {
                // Neither table has this N: the N = 3 rate scaled by the
                // number of pair and wall interactions (a guess, said as one).
                let interactions = |n: usize| (n * (n - 1) / 2 + 4 * n) as f64;
                let scale = interactions(n) / interactions(3);
                accuracy_row().map(|(md, s)| {
                    (
                        md,
                        s * scale,
                        "shipped accuracy table, N = 3 rates: a guess at this N".to_string(),
                    )
                })
            }),
        };
        let finite = |x: f64| Some(x).filter(|x| x.is_finite());
        Ok(Plan {
            what,
            starts,
            bytes,
            md_steps_per_start: estimate.as_ref().and_then(|e| finite(e.0)),
            core_seconds: estimate.as_ref().and_then(|e| finite(e.1 * starts as f64)),
            source: estimate.map(|e| e.2).unwrap_or_default(),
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
                "; estimated {:.2e} MD steps, {} on one CPU core ({})",
                md * self.starts as f64,
                human_seconds(s),
                self.source
            ),
            _ => write!(
                f,
                "; work not estimated (these settings are in no shipped cost table)"
            ),
        }
    }
}

/// Measured costs of random starts by N (`assets/cost/by-n.json`, made by
/// `scripts/cost-by-n.py` from `basins census` runs on one core).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CostTable {
    /// The command that made the table, and where.
    pub made_by: String,
    pub machine: String,
    pub rows: Vec<CostRow>,
}

/// One census of the cost table.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CostRow {
    pub n: usize,
    pub sizes: String,
    pub samples: usize,
    pub seed: u64,
    pub protocol: Protocol,
    pub md_steps_per_start: f64,
    /// Wall seconds per start on one thread.
    pub core_s_per_start: f64,
    pub unstable: usize,
    /// The command that measured the row.
    #[serde(default)]
    pub note: String,
}

impl CostTable {
    /// MD steps and core-seconds per start of `n` disks under `protocol`,
    /// with where they come from: the row at `n`, a power law between the
    /// measured N on either side (costs grow smoothly with N), or beyond the
    /// largest measured N the last two rows' power law, said as an
    /// extrapolation. `None` where no row has these knobs (the table is
    /// CPU f64).
    pub fn estimate(
        &self,
        n: usize,
        protocol: &Protocol,
        precision: Precision,
    ) -> Option<(f64, f64, String)> {
        if precision != Precision::F64 {
            return None;
        }
        let mut rows: Vec<&CostRow> = self
            .rows
            .iter()
            .filter(|r| same_protocol_knobs(&r.protocol, protocol))
            .collect();
        rows.sort_by_key(|r| r.n);
        rows.dedup_by_key(|r| r.n);
        let source = |what: String| format!("assets/cost/by-n.json, {what}");
        if let Some(r) = rows.iter().find(|r| r.n == n) {
            return Some((
                r.md_steps_per_start,
                r.core_s_per_start,
                source(format!("measured at N = {n}")),
            ));
        }
        let power_law = |a: &CostRow, b: &CostRow| {
            let t = ((n as f64).ln() - (a.n as f64).ln()) / ((b.n as f64).ln() - (a.n as f64).ln());
            let mix = |x: f64, y: f64| (x.ln() + t * (y.ln() - x.ln())).exp();
            (
                mix(a.md_steps_per_start, b.md_steps_per_start),
                mix(a.core_s_per_start, b.core_s_per_start),
            )
        };
        let above = rows.iter().position(|r| r.n > n);
        match above {
            Some(0) => None,
            Some(i) => {
                let (md, s) = power_law(rows[i - 1], rows[i]);
                Some((
                    md,
                    s,
                    source(format!("between N = {} and {}", rows[i - 1].n, rows[i].n)),
                ))
            }
            None if rows.len() >= 2 => {
                let (a, b) = (rows[rows.len() - 2], rows[rows.len() - 1]);
                let (md, s) = power_law(a, b);
                Some((
                    md,
                    s,
                    source(format!(
                        "extrapolated beyond N = {} from N = {} and {}",
                        b.n, a.n, b.n
                    )),
                ))
            }
            None => None,
        }
    }
}

/// The shipped cost table by N, if it parses.
pub fn shipped_costs() -> Option<CostTable> {
    serde_json::from_str(SHIPPED_COSTS).ok()
}

/// `assets/cost/by-n.json`, made by `scripts/cost-by-n.py` (docs/analysis.md).
pub const SHIPPED_COSTS: &str = include_str!("../../assets/cost/by-n.json");

#[cfg(test)]
mod cost_tests {
    use super::*;
    use crate::model::Preset;

    fn row(n: usize, md: f64, s: f64) -> CostRow {
        CostRow {
            n,
            sizes: "bi".into(),
            samples: 10,
            seed: 1,
            protocol: Preset::Quick.protocol(),
            md_steps_per_start: md,
            core_s_per_start: s,
            unstable: 0,
            note: String::new(),
        }
    }

    /// The shipped table parses and covers `quick` from N = 2 to the
    /// largest N the model allows that it measured, growing with N.
    #[test]
    fn the_shipped_cost_table_parses_and_grows_with_n() {
        let table: CostTable = serde_json::from_str(SHIPPED_COSTS).expect("assets/cost/by-n.json");
        let quick = Preset::Quick.protocol();
        let mut last = 0.0;
        for n in [2, 3, 4, 6, 8, 12, 100] {
            let (md, s, source) = table.estimate(n, &quick, Precision::F64).unwrap();
            assert!(source.contains(&format!("measured at N = {n}")), "{source}");
            assert!(
                md > 0.0 && s > last,
                "N = {n}: {md} MD steps, {s} s after {last} s"
            );
            last = s;
        }
    }

    /// Between measured N a power law; beyond the last, the last two rows'
    /// power law, said as an extrapolation; other knobs and f32 get none.
    #[test]
    fn estimates_interpolate_in_log_log_and_say_so() {
        let table = CostTable {
            made_by: String::new(),
            machine: String::new(),
            rows: vec![row(4, 1e6, 1.0), row(16, 4e6, 16.0)],
        };
        let quick = Preset::Quick.protocol();
        let (md, s, source) = table.estimate(8, &quick, Precision::F64).unwrap();
        assert!((md - 2e6).abs() < 1e-6 * md, "{md}");
        assert!((s - 4.0).abs() < 1e-9, "{s}");
        assert!(source.contains("between N = 4 and 16"), "{source}");
        let (_, s, source) = table.estimate(64, &quick, Precision::F64).unwrap();
        assert!((s - 256.0).abs() < 1e-9, "{s}");
        assert!(source.contains("extrapolated"), "{source}");
        assert!(table.estimate(2, &quick, Precision::F64).is_none());
        assert!(table.estimate(8, &quick, Precision::F32).is_none());
        let reference = Preset::Reference.protocol();
        assert!(table.estimate(8, &reference, Precision::F64).is_none());
        // The damping is the physics, not a knob: the table still applies.
        let weak = Protocol {
            b_tilde: 0.1,
            ..quick
        };
        assert!(table.estimate(8, &weak, Precision::F64).is_some());
    }

    /// A census plan at large N no longer uses the N = 3 rates, and a map
    /// of the N = 3 slice still uses its own table.
    #[test]
    fn plans_take_the_measurement_that_fits_the_starts() {
        let quick = Preset::Quick.protocol();
        let census =
            Plan::new("samples", 4, 100, 1, &quick, Precision::F64, Starts::Random).unwrap();
        let slice = Plan::new("pixels", 4, 3, 1, &quick, Precision::F64, Starts::Slice).unwrap();
        assert!(
            census.source.contains("measured at N = 100"),
            "{}",
            census.source
        );
        assert!(slice.source.contains("accuracy table"), "{}", slice.source);
        assert!(census.core_seconds.unwrap() > 100.0 * slice.core_seconds.unwrap());
        assert!(
            census
                .to_string()
                .contains("on one CPU core (assets/cost/by-n.json"),
            "{census}"
        );
    }
}

/// Two protocols with the same accuracy knobs (`b_tilde` may differ: the
/// cost tables are at the reference damping).
fn same_protocol_knobs(a: &Protocol, b: &Protocol) -> bool {
    Protocol {
        b_tilde: b.b_tilde,
        ..*a
    } == *b
}

/// The accuracy knobs of `r` are `protocol`'s (`b_tilde` may differ).
fn same_knobs(r: &Row, protocol: &Protocol, precision: Precision) -> bool {
    if let Some(settings) = &r.settings {
        // Every field of the table but the damping, which the table's
        // `b_tilde` holds.
        return r.precision == precision
            && !r.name.contains("halved")
            && Protocol {
                b_tilde: protocol.b_tilde,
                ..*settings
            } == *protocol;
    }
    // A row of an older table names only these knobs: the fields it does
    // not name must be off, or it says nothing about this protocol.
    let unnamed_off = !protocol.damping_scaled_k_tol_matters()
        && !protocol.saddle_descent
        && !protocol.fire_resolution
        && !protocol.settle;
    unnamed_off
        && r.precision == precision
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
