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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    pub index: u64,
    pub status: Status,
    pub phi: f64,
    pub v_per_n: f64,
    pub compression_steps: u64,
    pub md_steps: u64,
    /// Final positions.
    pub positions: Vec<f64>,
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
        }
    }
    pub fn run(&self) -> RunResult {
        RunResult {
            status: self.status,
            positions: self.positions.clone(),
            phi: self.phi,
            v_per_n: self.v_per_n,
            compression_steps: self.compression_steps,
            md_steps: self.md_steps,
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

/// Read a records file of header `H`; a torn last line (a run killed
/// mid-write) is dropped, any other bad line is an error naming it. `what`
/// names the kind of file in errors ("census records").
pub fn read<H: DeserializeOwned>(
    path: &Path,
    what: &str,
) -> Result<(H, Vec<SampleRecord>), BasinsError> {
    let file = std::fs::File::open(path).map_err(|e| BasinsError::io(path, e))?;
    let mut lines = std::io::BufReader::new(file).lines();
    let bad = |line: usize, msg: String| BasinsError::Scene {
        path: path.to_path_buf(),
        message: format!("line {line}: {msg}"),
    };
    let first = lines
        .next()
        .ok_or_else(|| bad(1, format!("empty file, expected a {what} header")))?
        .map_err(|e| BasinsError::io(path, e))?;
    let header: H =
        serde_json::from_str(&first).map_err(|e| bad(1, format!("not a {what} header: {e}")))?;
    let all: Vec<String> = lines
        .collect::<Result<_, _>>()
        .map_err(|e| BasinsError::io(path, e))?;
    let mut records = Vec::with_capacity(all.len());
    for (k, line) in all.iter().enumerate() {
        match serde_json::from_str::<SampleRecord>(line) {
            Ok(r) => records.push(r),
            Err(_) if k + 1 == all.len() => {} // torn by an interrupt
            Err(e) => return Err(bad(k + 2, format!("not a record: {e}"))),
        }
    }
    Ok((header, records))
}

/// Open `path` to append records under `header`: a new file gets the header;
/// an existing one must hold the same header (else an error naming `differ`,
/// what would differ), and its records are returned so that the run resumes
/// where it stopped. A torn last line is cut off first (by rewriting the
/// file atomically) so that appends start on a fresh line.
pub fn open<H: Serialize + DeserializeOwned + PartialEq>(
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
