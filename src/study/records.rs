//! Records files: one JSON line per finished start, after a header line that
//! says what was run. Censuses and maps append to them as they go, so a kill
//! (SIGKILL included) loses at most the batch in flight, and the same command
//! started again resumes from what is on file. Every f64 round-trips exactly
//! (serde_json's `float_roundtrip`), so a resumed run reports what an
//! uninterrupted one would, byte for byte.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::BasinsError;
use crate::model::{RunResult, Status};

/// The record of one start: its index and how its run ended.
///
/// A run that ended `non-finite` holds NaN or infinite numbers, which JSON
/// has no literal for (serde_json would write `null`, which an `f64` does not
/// read back, so such a record broke every resume): non-finite numbers are
/// written as the strings `"NaN"`, `"inf"`, `"-inf"`, and read back bit for
/// bit as far as the CSV shows them (`null`, what older files hold, reads as
/// NaN).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    pub index: u64,
    pub status: Status,
    #[serde(with = "real")]
    pub phi: f64,
    #[serde(with = "real")]
    pub v_per_n: f64,
    pub compression_steps: u64,
    pub md_steps: u64,
    /// Final positions.
    #[serde(with = "reals")]
    pub positions: Vec<f64>,
    /// What the protocol's effects did (absent: none, or a record written
    /// before they were tallied).
    #[serde(default, skip_serializing_if = "crate::model::Effects::is_empty")]
    pub effects: crate::model::Effects,
    /// The runs of the start's nudged copies (docs/determinacy.md), their
    /// `index` the nudge number `1..=K`; empty without nudges.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nudged: Vec<SampleRecord>,
}

/// An `f64` in JSON: a number when finite, else `"NaN"`, `"inf"` or `"-inf"`.
mod real {
    use serde::de::{self, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        match *v {
            v if v.is_finite() => s.serialize_f64(v),
            v if v.is_nan() => s.serialize_str("NaN"),
            v if v > 0.0 => s.serialize_str("inf"),
            _ => s.serialize_str("-inf"),
        }
    }

    struct Real;

    impl Visitor<'_> for Real {
        type Value = f64;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a number, \"NaN\", \"inf\" or \"-inf\"")
        }
        fn visit_f64<E>(self, v: f64) -> Result<f64, E> {
            Ok(v)
        }
        fn visit_i64<E>(self, v: i64) -> Result<f64, E> {
            Ok(v as f64)
        }
        fn visit_u64<E>(self, v: u64) -> Result<f64, E> {
            Ok(v as f64)
        }
        fn visit_unit<E>(self) -> Result<f64, E> {
            Ok(f64::NAN)
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
            match v {
                "NaN" => Ok(f64::NAN),
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
            }
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        d.deserialize_any(Real)
    }

    /// One element of a list, through the functions above.
    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct Element(#[serde(with = "super::real")] pub f64);
}

/// A list of numbers in which `null` (how serde_json writes a NaN) reads back
/// as NaN: report fields such as `f_n(l)`, NaN where a shell's volume
/// overflows at N = 100.
pub(crate) fn nullable_reals<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v: Vec<real::Element> = serde::Deserialize::deserialize(d)?;
    Ok(v.into_iter().map(|e| e.0).collect())
}

/// A list of [`real`]s.
mod reals {
    use super::real::Element;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|&x| Element(x)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let v: Vec<Element> = Vec::deserialize(d)?;
        Ok(v.into_iter().map(|e| e.0).collect())
    }
}

impl SampleRecord {
    pub fn from_run(index: u64, r: RunResult) -> Self {
        SampleRecord {
            index,
            status: r.status,
            phi: r.phi,
            v_per_n: r.v_per_n,
            compression_steps: r.compression_steps,
            md_steps: r.md_steps,
            positions: r.positions,
            effects: r.effects,
            nudged: Vec::new(),
        }
    }

    /// The record of a start's own run and its nudged runs, in nudge order.
    pub fn with_nudged(index: u64, own: RunResult, nudged: Vec<RunResult>) -> Self {
        SampleRecord {
            nudged: nudged
                .into_iter()
                .enumerate()
                .map(|(j, r)| SampleRecord::from_run(j as u64 + 1, r))
                .collect(),
            ..SampleRecord::from_run(index, own)
        }
    }

    /// The nudged runs (in nudge order).
    pub fn nudged_runs(&self) -> Vec<RunResult> {
        self.nudged.iter().map(SampleRecord::run).collect()
    }
    pub fn run(&self) -> RunResult {
        RunResult {
            status: self.status,
            positions: self.positions.clone(),
            phi: self.phi,
            v_per_n: self.v_per_n,
            compression_steps: self.compression_steps,
            md_steps: self.md_steps,
            effects: self.effects,
        }
    }
}

/// A records file being appended to, one JSON object per line.
pub struct RecordsWriter {
    path: PathBuf,
    file: std::fs::File,
}

impl RecordsWriter {
    pub fn append(&mut self, records: &[SampleRecord]) -> Result<(), BasinsError> {
        let mut text = String::new();
        for r in records {
            text.push_str(&to_json(r)?);
            text.push('\n');
        }
        // One write per batch, then sync: a kill leaves at most one torn last line.
        self.file
            .write_all(text.as_bytes())
            .and_then(|_| self.file.sync_data())
            .map_err(|e| BasinsError::io(&self.path, e))
    }
}

fn to_json(value: &impl Serialize) -> Result<String, BasinsError> {
    serde_json::to_string(value).map_err(|e| BasinsError::Format(e.to_string()))
}

/// What a records header says about the records under it, so that a file
/// edited by hand, cut, or copied from another run is refused at the line
/// that is wrong instead of panicking in classification later.
pub trait RecordsLayout {
    /// Whether the header itself makes sense (its message names no file or
    /// line: [`read`] adds them).
    fn check(&self) -> Result<(), String>;
    /// Disks per record: every record holds `2 * disks` coordinates.
    fn disks(&self) -> usize;
    /// The indices a record under this header may have.
    fn indices(&self) -> std::ops::Range<u64>;
    /// Nudged runs every record holds.
    fn nudges(&self) -> usize;
}

impl SampleRecord {
    /// Whether this record can be one of `layout`'s (the message names no
    /// file or line).
    ///
    /// A jammed record is classified, so it must be a state the finder can
    /// end in: finite numbers, every centre in the box, `0 < phi < 1`.
    /// Those are refused here, at read time, rather than classified as
    /// failed: a jammed record with a NaN or a centre at 1e300 is an edited
    /// or corrupted file, not a run. A record of a failed run keeps what the
    /// run ended with, NaN included (that is what `non-finite` means); it is
    /// never classified and counts as failed.
    pub fn check(&self, layout: &impl RecordsLayout) -> Result<(), String> {
        let indices = layout.indices();
        if !indices.contains(&self.index) {
            return Err(format!(
                "index {} is outside {}..{} (the indices this file's header holds)",
                self.index, indices.start, indices.end
            ));
        }
        self.check_state(&format!("record {}", self.index), layout.disks())?;
        if self.nudged.len() != layout.nudges() {
            return Err(format!(
                "record {} holds {} nudged runs, the header says {}",
                self.index,
                self.nudged.len(),
                layout.nudges()
            ));
        }
        for (j, n) in self.nudged.iter().enumerate() {
            let what = format!("nudge {} of record {}", j + 1, self.index);
            if n.index != j as u64 + 1 || !n.nudged.is_empty() {
                return Err(format!("{what} is numbered {} or nested", n.index));
            }
            n.check_state(&what, layout.disks())?;
        }
        Ok(())
    }

    /// The run's own numbers: `what` names it in the message.
    fn check_state(&self, what: &str, disks: usize) -> Result<(), String> {
        let coordinates = 2 * disks;
        if self.positions.len() != coordinates {
            return Err(format!(
                "{what} holds {} coordinates, N = {disks} needs {coordinates}",
                self.positions.len(),
            ));
        }
        if self.status == Status::Jammed {
            if let Some(c) = self.positions.iter().find(|c| !(0.0..=1.0).contains(*c)) {
                return Err(format!(
                    "{what} is jammed with a centre coordinate {c} outside the box [0, 1]"
                ));
            }
            if !(self.phi > 0.0 && self.phi < 1.0) {
                return Err(format!(
                    "{what} is jammed at phi = {}, not in (0, 1)",
                    self.phi
                ));
            }
            if !self.v_per_n.is_finite() {
                return Err(format!("{what} is jammed with V/N = {}", self.v_per_n));
            }
        }
        Ok(())
    }
}

/// Read a records file of header `H`. A torn last line (a run killed
/// mid-write: the file ends without a newline) is dropped; blank lines are
/// skipped; any other line that is not a record, or whose record does not
/// fit the header ([`SampleRecord::check`]), or repeats an index, is an
/// error naming the file and the line. `what` names the kind of file in
/// errors ("census records").
pub fn read<H: DeserializeOwned + RecordsLayout>(
    path: &Path,
    what: &str,
) -> Result<(H, Vec<SampleRecord>), BasinsError> {
    let file = std::fs::File::open(path).map_err(|e| BasinsError::io(path, e))?;
    let mut reader = std::io::BufReader::new(file);
    let bad = |line: usize, msg: String| BasinsError::Scene {
        path: path.to_path_buf(),
        message: format!("line {line}: {msg}"),
    };
    // Bytes, not `lines()`: a line that is not UTF-8 is then an error naming
    // its line (serde_json refuses it), not a bare I/O error.
    let mut next_line = |buf: &mut Vec<u8>| -> Result<Option<bool>, BasinsError> {
        buf.clear();
        let read = reader
            .read_until(b'\n', buf)
            .map_err(|e| BasinsError::io(path, e))?;
        if read == 0 {
            return Ok(None);
        }
        let ended = buf.last() == Some(&b'\n');
        if ended {
            buf.pop();
        }
        Ok(Some(ended))
    };
    let mut buf = Vec::new();
    if next_line(&mut buf)?.is_none() {
        return Err(bad(1, format!("empty file, expected a {what} header")));
    }
    let header: H =
        serde_json::from_slice(&buf).map_err(|e| bad(1, format!("not a {what} header: {e}")))?;
    header
        .check()
        .map_err(|e| bad(1, format!("a {what} header that makes no sense: {e}")))?;
    let mut records = Vec::new();
    let mut first_line = std::collections::HashMap::new();
    let mut line = 1;
    while let Some(ended) = next_line(&mut buf)? {
        line += 1;
        if buf.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let record: SampleRecord = match serde_json::from_slice(&buf) {
            Ok(r) => r,
            Err(_) if !ended => break, // torn by an interrupt: the last line
            Err(e) => return Err(bad(line, format!("not a record: {e}"))),
        };
        record.check(&header).map_err(|e| bad(line, e))?;
        if let Some(first) = first_line.insert(record.index, line) {
            return Err(bad(
                line,
                format!("index {} again (first on line {first})", record.index),
            ));
        }
        records.push(record);
    }
    Ok((header, records))
}

/// Open `path` to append records under `header`: a new file gets the header;
/// an existing one must hold the same header (else an error naming `differ`,
/// what would differ), and its records are returned so that the run resumes
/// where it stopped. A torn last line is cut off first (by rewriting the
/// file atomically) so that appends start on a fresh line.
pub fn open<H: Serialize + DeserializeOwned + PartialEq + RecordsLayout>(
    path: &Path,
    header: &H,
    what: &str,
    differ: &str,
) -> Result<(RecordsWriter, Vec<SampleRecord>), BasinsError> {
    let mut text = to_json(header)?;
    text.push('\n');
    let existing = if path.exists() {
        let (found, records): (H, _) = read(path, what)?;
        if found != *header {
            return Err(BasinsError::invalid(format!(
                "{} holds a different {differ}; use another file to start afresh",
                path.display()
            )));
        }
        for r in &records {
            text.push_str(&to_json(r)?);
            text.push('\n');
        }
        records
    } else {
        Vec::new()
    };
    crate::output::write_bytes_atomic(path, text.as_bytes())?;
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| BasinsError::io(path, e))?;
    Ok((
        RecordsWriter {
            path: path.to_path_buf(),
            file,
        },
        existing,
    ))
}
