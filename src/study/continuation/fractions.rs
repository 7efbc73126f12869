//! Basin fractions against the varied field: every state's share of the
//! starts at every value, the undetermined starts as their own band, the
//! states that appear or vanish between neighbouring values marked.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Class, Level, Series};
use crate::error::BasinsError;
use crate::study::analysis::wilson_interval;

/// A band of the stacked fractions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Band {
    /// Determined starts (or starts of unknown determinacy) in this class.
    Class(Class),
    /// Starts whose nudged copies disagree: round-off decides them.
    Undetermined,
    /// Starts not run (an interrupted map).
    NotRun,
}

impl Band {
    pub fn name(self, level: Level) -> String {
        match self {
            Band::Class(c) => c.name(level),
            Band::Undetermined => "undetermined".into(),
            Band::NotRun => "not run".into(),
        }
    }

    fn of(label: &super::StartLabel) -> Band {
        match (label.class, label.determined) {
            (None, _) => Band::NotRun,
            (Some(_), Some(false)) => Band::Undetermined,
            (Some(c), _) => Band::Class(c),
        }
    }
}

/// One band at one value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Share {
    pub band: Band,
    pub count: usize,
    /// `count / starts`.
    pub fraction: f64,
    /// 95% Wilson interval (census series only: a grid is not a sample).
    pub ci: Option<[f64; 2]>,
}

/// A state appearing or vanishing between value `at - 1` and value `at`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Change {
    pub class: Class,
    /// Index of the value where it appears (or is gone).
    pub at: usize,
}

/// The fractions of a series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fractions {
    pub field: String,
    /// The values as text, in the series' order.
    pub values: Vec<String>,
    /// The values as numbers (a count as itself, a switch 0 or 1).
    pub numbers: Vec<f64>,
    pub level: Level,
    /// Starts per value.
    pub starts: usize,
    /// Every band seen anywhere in the series, in stacking order: states by
    /// number, then unstable, failed, undetermined, not run.
    pub bands: Vec<Band>,
    /// Per value, one share per band of `bands`.
    pub shares: Vec<Vec<Share>>,
    pub appears: Vec<Change>,
    pub vanishes: Vec<Change>,
}

impl Fractions {
    pub fn of(series: &Series) -> Fractions {
        let bands: BTreeSet<Band> = series.labels.iter().flatten().map(Band::of).collect();
        let bands: Vec<Band> = bands.into_iter().collect();
        let starts = series.labels.first().map_or(0, Vec::len);
        let shares: Vec<Vec<Share>> = series
            .labels
            .iter()
            .map(|labels| {
                bands
                    .iter()
                    .map(|&band| {
                        let count = labels.iter().filter(|l| Band::of(l) == band).count();
                        Share {
                            band,
                            count,
                            fraction: count as f64 / labels.len().max(1) as f64,
                            ci: series.sampled.then(|| wilson_interval(count, labels.len())),
                        }
                    })
                    .collect()
            })
            .collect();
        let (mut appears, mut vanishes) = (Vec::new(), Vec::new());
        for at in 1..shares.len() {
            for (b, band) in bands.iter().enumerate() {
                let Band::Class(class @ Class::State(_)) = *band else {
                    continue;
                };
                let (before, now) = (shares[at - 1][b].count, shares[at][b].count);
                if before == 0 && now > 0 {
                    appears.push(Change { class, at });
                } else if before > 0 && now == 0 {
                    vanishes.push(Change { class, at });
                }
            }
        }
        Fractions {
            field: series.vary.field.name.into(),
            values: series.vary.values.iter().map(|v| v.to_string()).collect(),
            numbers: series.vary.values.iter().map(|v| v.as_f64()).collect(),
            level: series.level,
            starts,
            bands,
            shares,
            appears,
            vanishes,
        }
    }

    /// One row per value and band: `index,<field>,band,id,count,fraction,ci_lo,ci_hi`
    /// (the id blank for the bands that are not states, the interval blank
    /// for a map series).
    pub fn write_csv(&self, path: &Path) -> Result<(), BasinsError> {
        crate::output::write_atomic(path, |out| self.write_csv_to(out))
    }

    pub fn write_csv_to(&self, out: &mut dyn Write) -> std::io::Result<()> {
        writeln!(
            out,
            "index,{},band,id,count,fraction,ci_lo,ci_hi",
            self.field
        )?;
        for (k, shares) in self.shares.iter().enumerate() {
            for s in shares {
                let (band, id) = match s.band {
                    Band::Class(Class::State(id)) => {
                        (self.level.name().to_string(), id.to_string())
                    }
                    other => (other.name(self.level).replace(' ', "_"), String::new()),
                };
                let (lo, hi) = match s.ci {
                    Some([lo, hi]) => (lo.to_string(), hi.to_string()),
                    None => (String::new(), String::new()),
                };
                writeln!(
                    out,
                    "{k},{},{band},{id},{},{},{lo},{hi}",
                    self.values[k], s.count, s.fraction
                )?;
            }
        }
        Ok(())
    }

    pub fn save_json(&self, path: &Path) -> Result<(), BasinsError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| BasinsError::Format(format!("{}: {e}", path.display())))?;
        crate::output::write_bytes_atomic(path, text.as_bytes())
    }

    /// The share of `band` at value `k` (0 for a band never seen there).
    pub fn fraction(&self, k: usize, band: Band) -> f64 {
        self.bands
            .iter()
            .position(|b| *b == band)
            .map_or(0.0, |b| self.shares[k][b].fraction)
    }
}
