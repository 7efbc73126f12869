//! The columns of a map's CSV (`basins map --data`), declared once: the CSV
//! writer, the Python package's arrays (`BasinMap`, `basins.run`) and the
//! table in docs/cli.md are all made from [`MAP_COLUMNS`] and
//! [`FINAL_POSITIONS`] (tests/columns.rs checks the docs).

use std::io::Write;

use super::pixel::PixelRecord;

/// How a column's values are written, and what a front end holds them in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnKind {
    /// A whole number (`int64` in Python, -1 where the CSV is empty).
    Int,
    /// A real in the shortest form that reads back to the same bits
    /// (`float64`, NaN where empty).
    Real,
    /// A real in scientific notation (`{:e}`: also exact), for values that
    /// span many decades.
    Sci,
    /// `0` or `1` (`bool` in Python, False where empty).
    Flag,
    /// A name (`str`).
    Text,
}

impl ColumnKind {
    /// The type as the docs' table names it.
    pub fn name(self) -> &'static str {
        match self {
            ColumnKind::Int => "integer",
            ColumnKind::Real => "real",
            ColumnKind::Sci => "real (e-notation)",
            ColumnKind::Flag => "0/1",
            ColumnKind::Text => "text",
        }
    }
}

/// What a column needs of a record: the pixel (its grid place, its nudges,
/// refinement), the finder's run alone, or the run's classification. A
/// front end that runs the finder on arbitrary starts (`basins.run`) has
/// the `Run` columns, and the `Class` ones when it classifies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    Pixel,
    Run,
    Class,
}

/// One value of a column (`Empty`: the CSV's empty field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell {
    Empty,
    Int(i64),
    Real(f64),
    Flag(bool),
    Text(&'static str),
}

/// One column of the map CSV.
#[derive(Clone, Copy)]
pub struct Column {
    /// The CSV header's name, and the Python array's.
    pub name: &'static str,
    pub kind: ColumnKind,
    /// `-` for a count or a pure number.
    pub unit: &'static str,
    pub scope: Scope,
    /// One line for the docs.
    pub about: &'static str,
    pub value: fn(&PixelRecord) -> Cell,
}

impl Column {
    /// Write `cell` as the CSV does (nothing for `Empty`).
    pub fn write(&self, out: &mut impl Write, cell: Cell) -> std::io::Result<()> {
        match cell {
            Cell::Empty => Ok(()),
            Cell::Int(v) => write!(out, "{v}"),
            Cell::Real(v) if self.kind == ColumnKind::Sci => write!(out, "{v:e}"),
            Cell::Real(v) => write!(out, "{v:?}"),
            Cell::Flag(v) => write!(out, "{}", v as u8),
            Cell::Text(s) => out.write_all(s.as_bytes()),
        }
    }
}

fn run_cell(p: &PixelRecord, f: impl Fn(&crate::model::RunResult) -> Cell) -> Cell {
    p.run.as_ref().map_or(Cell::Empty, f)
}

/// A classification number: -1 (not empty) for a state that is not MS.
fn class_cell(
    p: &PixelRecord,
    f: impl Fn(crate::model::classify::Microstate, usize) -> usize,
) -> Cell {
    Cell::Int(p.outcome.microstate().map_or(-1, |(m, id)| f(m, id) as i64))
}

/// The map CSV's columns in order; [`FINAL_POSITIONS`] follow them.
pub const MAP_COLUMNS: &[Column] = &[
    Column {
        name: "col",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Pixel,
        about: "pixel column, 0 at the left",
        value: |p| Cell::Int(p.col as i64),
    },
    Column {
        name: "row",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Pixel,
        about: "pixel row, 0 at the top of the image (the top of the box)",
        value: |p| Cell::Int(p.row as i64),
    },
    Column {
        name: "x0",
        kind: ColumnKind::Real,
        unit: "box side",
        scope: Scope::Pixel,
        about: "the free disk's start, x",
        value: |p| Cell::Real(p.start[0]),
    },
    Column {
        name: "y0",
        kind: ColumnKind::Real,
        unit: "box side",
        scope: Scope::Pixel,
        about: "the free disk's start, y",
        value: |p| Cell::Real(p.start[1]),
    },
    Column {
        name: "status",
        kind: ColumnKind::Text,
        unit: "-",
        scope: Scope::Run,
        about: "how the run ended (`jammed`, `relax-failed`, ...; `not-run` after an interrupt)",
        value: |p| Cell::Text(p.run.as_ref().map_or("not-run", |r| r.status.name())),
    },
    Column {
        name: "phi_j",
        kind: ColumnKind::Real,
        unit: "-",
        scope: Scope::Run,
        about: "packing fraction at the end (phi_J when jammed)",
        value: |p| run_cell(p, |r| Cell::Real(r.phi)),
    },
    Column {
        name: "v_per_n",
        kind: ColumnKind::Sci,
        unit: "eps",
        scope: Scope::Run,
        about: "energy per disk V/N after the last relaxation",
        value: |p| run_cell(p, |r| Cell::Real(r.v_per_n)),
    },
    Column {
        name: "comp_steps",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Run,
        about: "compression steps of the run",
        value: |p| run_cell(p, |r| Cell::Int(r.compression_steps as i64)),
    },
    Column {
        name: "md_steps",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Run,
        about: "MD steps of the whole run",
        value: |p| run_cell(p, |r| Cell::Int(r.md_steps as i64)),
    },
    Column {
        name: "packing",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Class,
        about: "catalogue number of the final packing (-1: not MS)",
        value: |p| class_cell(p, |m, _| m.packing),
    },
    Column {
        name: "polarization",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Class,
        about: "its polarization within the packing (-1: not MS)",
        value: |p| class_cell(p, |m, _| m.polarization),
    },
    Column {
        name: "permutation",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Class,
        about: "its label permutation within the polarization (-1: not MS)",
        value: |p| class_cell(p, |m, _| m.permutation),
    },
    Column {
        name: "microstate",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Class,
        about: "catalogue number of the microstate (-1: not MS)",
        value: |p| class_cell(p, |_, id| id),
    },
    Column {
        name: "n_rattlers",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Class,
        about: "rattlers of the final state (empty: not jammed)",
        value: |p| p.n_rattlers.map_or(Cell::Empty, |k| Cell::Int(k as i64)),
    },
    Column {
        name: "determined",
        kind: ColumnKind::Flag,
        unit: "-",
        scope: Scope::Pixel,
        about: "all nudged copies reached one final configuration (empty: no nudges, or not known)",
        value: |p| {
            p.determinacy
                .map_or(Cell::Empty, |d| Cell::Flag(d.determined()))
        },
    },
    Column {
        name: "outcomes",
        kind: ColumnKind::Int,
        unit: "-",
        scope: Scope::Pixel,
        about: "distinct final configurations among the nudged copies (empty: no nudges, or not known)",
        value: |p| {
            p.determinacy
                .map_or(Cell::Empty, |d| Cell::Int(d.outcomes as i64))
        },
    },
    Column {
        name: "computed",
        kind: ColumnKind::Flag,
        unit: "-",
        scope: Scope::Pixel,
        about: "the pixel was run (0: filled from its tile's border by `--refine boundary`, or not run)",
        value: |p| Cell::Flag(p.run.is_some() && !p.filled),
    },
];

/// The columns after [`MAP_COLUMNS`]: the final position of every label.
pub struct Positions {
    /// `{x}{i}` and `{y}{i}` for label `i`.
    pub x: &'static str,
    pub y: &'static str,
    pub kind: ColumnKind,
    pub unit: &'static str,
    pub about: &'static str,
    /// What the Python package calls them together: an array of shape
    /// (..., N, 2).
    pub python: &'static str,
}

pub const FINAL_POSITIONS: Positions = Positions {
    x: "fx",
    y: "fy",
    kind: ColumnKind::Real,
    unit: "box side",
    about: "final position of label i (empty: not run)",
    python: "final_positions",
};

/// The CSV's header line for `n` disks (no newline).
pub fn csv_header(n: usize) -> String {
    let mut names: Vec<String> = MAP_COLUMNS.iter().map(|c| c.name.to_string()).collect();
    for i in 0..n {
        names.push(format!("{}{i}", FINAL_POSITIONS.x));
        names.push(format!("{}{i}", FINAL_POSITIONS.y));
    }
    names.join(",")
}

/// The docs' table of the columns (docs/cli.md), one row per column.
pub fn markdown_table() -> String {
    let mut out = String::from("| column | type | unit | meaning |\n| --- | --- | --- | --- |\n");
    let row = |name: &str, kind: ColumnKind, unit: &str, about: &str| {
        format!("| `{name}` | {} | {unit} | {about} |\n", kind.name())
    };
    for c in MAP_COLUMNS {
        out += &row(c.name, c.kind, c.unit, c.about);
    }
    let p = &FINAL_POSITIONS;
    out += &row(&format!("{}i`, `{}i", p.x, p.y), p.kind, p.unit, p.about);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique() {
        let mut names: Vec<&str> = MAP_COLUMNS.iter().map(|c| c.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), MAP_COLUMNS.len());
    }
}
