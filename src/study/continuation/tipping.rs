//! Tipping matrices: of the starts in state i at one value, the fraction
//! that end in state j at another. Only starts run at both values count,
//! and where nudges say so only starts determined at both: a start that
//! round-off decides at either value is reported apart, never as tipping.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Class, Level, Series, StartLabel};
use crate::error::BasinsError;

/// Counts of the starts in class `classes[i]` at `from` that end in
/// `classes[j]` at `to`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tipping {
    /// The field varied (`map` for two maps compared by `basins diff`).
    pub field: String,
    /// Index and text of the first value (`a` for two maps).
    pub from: usize,
    pub to: usize,
    pub from_value: String,
    pub to_value: String,
    pub level: Level,
    /// The classes of the counted starts at either value, sorted: the rows
    /// and the columns alike (so equal values give the identity).
    pub classes: Vec<Class>,
    /// `counts[i][j]`: starts in `classes[i]` at `from` and `classes[j]` at `to`.
    pub counts: Vec<Vec<usize>>,
    /// Starts counted.
    pub counted: usize,
    /// Starts left out because they are undetermined at either value.
    pub undetermined: usize,
    /// Starts left out because they were not run at either value.
    pub not_run: usize,
    /// Whether both sides had nudges (otherwise every start run is counted
    /// and round-off cannot be told from protocol).
    pub determinacy_known: bool,
}

impl Tipping {
    /// The matrix between two lists of labels of the same starts.
    pub fn between(
        field: &str,
        (from, from_value): (usize, String),
        (to, to_value): (usize, String),
        a: &[StartLabel],
        b: &[StartLabel],
        level: Level,
    ) -> Result<Tipping, BasinsError> {
        if a.len() != b.len() {
            return Err(BasinsError::invalid(format!(
                "a tipping matrix needs the same starts: {} against {}",
                a.len(),
                b.len()
            )));
        }
        let (mut undetermined, mut not_run) = (0, 0);
        let mut pairs = Vec::new();
        for (x, y) in a.iter().zip(b) {
            match (x.class, y.class) {
                (Some(i), Some(j)) => {
                    if x.determined == Some(false) || y.determined == Some(false) {
                        undetermined += 1;
                    } else {
                        pairs.push((i, j));
                    }
                }
                _ => not_run += 1,
            }
        }
        let classes: Vec<Class> = pairs
            .iter()
            .flat_map(|&(i, j)| [i, j])
            .collect::<BTreeSet<Class>>()
            .into_iter()
            .collect();
        let index = |c: Class| classes.binary_search(&c).expect("a class of the pairs");
        let mut counts = vec![vec![0usize; classes.len()]; classes.len()];
        for &(i, j) in &pairs {
            counts[index(i)][index(j)] += 1;
        }
        let known = |labels: &[StartLabel]| labels.iter().any(|l| l.determined.is_some());
        Ok(Tipping {
            field: field.into(),
            from,
            to,
            from_value,
            to_value,
            level,
            classes,
            counts,
            counted: pairs.len(),
            undetermined,
            not_run,
            determinacy_known: known(a) && known(b),
        })
    }

    /// The matrix from value `from` to value `to` of `series`.
    pub fn of_series(series: &Series, from: usize, to: usize) -> Result<Tipping, BasinsError> {
        let n = series.labels.len();
        if from >= n || to >= n {
            return Err(BasinsError::invalid(format!(
                "value {} is not in a series of {n}",
                from.max(to)
            )));
        }
        Tipping::between(
            series.vary.field.name,
            (from, series.vary.values[from].to_string()),
            (to, series.vary.values[to].to_string()),
            &series.labels[from],
            &series.labels[to],
            series.level,
        )
    }

    /// The matrices between neighbouring values: 0 -> 1, 1 -> 2, ...
    pub fn neighbours(series: &Series) -> Vec<Tipping> {
        (1..series.labels.len())
            .map(|k| Tipping::of_series(series, k - 1, k).expect("neighbours are in the series"))
            .collect()
    }

    /// Starts in row `i` (the class's count at `from`).
    pub fn row_total(&self, i: usize) -> usize {
        self.counts[i].iter().sum()
    }

    /// The fraction of row `i` that goes to column `j` (`None` for a row
    /// with no start: a class seen only at `to`). Every row with a start
    /// sums to 1.
    pub fn fraction(&self, i: usize, j: usize) -> Option<f64> {
        let total = self.row_total(i);
        (total > 0).then(|| self.counts[i][j] as f64 / total as f64)
    }

    /// The share of counted starts that stay in their class.
    pub fn kept(&self) -> f64 {
        let diagonal: usize = (0..self.classes.len()).map(|i| self.counts[i][i]).sum();
        diagonal as f64 / self.counted.max(1) as f64
    }

    /// One row per non-zero cell: `from,to,count,fraction` (the class names
    /// of [`Class::name`]).
    pub fn write_csv(&self, path: &Path) -> Result<(), BasinsError> {
        crate::output::write_atomic(path, |out| self.write_csv_to(out))
    }

    pub fn write_csv_to(&self, out: &mut dyn Write) -> std::io::Result<()> {
        writeln!(
            out,
            "# from value {} to value {}: {} starts counted, {} undetermined left out, {} not run",
            self.from_value, self.to_value, self.counted, self.undetermined, self.not_run
        )?;
        writeln!(out, "from,to,count,fraction")?;
        for (i, row) in self.counts.iter().enumerate() {
            for (j, &count) in row.iter().enumerate() {
                if count > 0 {
                    writeln!(
                        out,
                        "{},{},{count},{}",
                        self.classes[i].name(self.level),
                        self.classes[j].name(self.level),
                        self.fraction(i, j).unwrap_or(0.0)
                    )?;
                }
            }
        }
        Ok(())
    }

    /// A summary line.
    pub fn describe(&self) -> String {
        format!(
            "{} {} -> {}: {:.1}% of {} starts keep their {}{}{}",
            self.field,
            self.from_value,
            self.to_value,
            100.0 * self.kept(),
            self.counted,
            self.level.name(),
            if self.undetermined > 0 {
                format!(", {} undetermined left out", self.undetermined)
            } else {
                String::new()
            },
            if self.determinacy_known {
                ""
            } else {
                " (no nudges: round-off not told apart)"
            }
        )
    }
}

/// Save matrices as one pretty JSON array.
pub fn save_json(matrices: &[Tipping], path: &Path) -> Result<(), BasinsError> {
    let text = serde_json::to_string_pretty(matrices)
        .map_err(|e| BasinsError::Format(format!("{}: {e}", path.display())))?;
    crate::output::write_bytes_atomic(path, text.as_bytes())
}
