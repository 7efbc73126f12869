//! Fuzzing of every file users edit and copy between machines (issue 15):
//! scene text (extreme numbers; tests/scenes.rs has random bytes and edited
//! scenes), census records, map records, packing catalogues and merge
//! inputs. Whatever the input, the answer is `Ok` or an error naming the
//! file (and, for line-based files, the line): never a panic, a hang, an
//! abort from a huge allocation, or a NaN in a report or a painted image.
//! Each property prints how many cases it ran. Every computation fed from a
//! fuzzed file is tiny (N = 3, at most 8 samples or 6 pixels), so that no
//! input can make a case slow.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use basins::Choice;
use basins::engine::Control;
use basins::engine::cpu::CpuEngine;
use basins::model::classify::Catalogue;
use basins::model::{Precision, Preset, Sizes, Status};
use basins::paint::{ColorMode, LABEL_SCALAR};
use basins::render::legend::paint_input;
use basins::scene::{Scene, Slice};
use basins::study::analysis::ProfileOptions;
use basins::study::census::{
    CensusReport, CensusSpec, RecordsHeader, SampleRecord, Shard, merge_records, open_records,
    read_records, report, run_samples,
};
use basins::study::map::{MapRecordsHeader, MapRun, compute_map_resumable, map_plan};
use basins::study::records;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use serde_json::{Value, json};

mod common;
use common::fuzz::counted;

// ---------------------------------------------------------------- support

fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("basins-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    })
}

/// A fresh file name under the scratch directory.
fn fresh(tag: &str) -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    scratch().join(format!("{tag}-{}", NEXT.fetch_add(1, Ordering::Relaxed)))
}

fn control() -> (AtomicBool, impl Fn(usize) + Sync) {
    (AtomicBool::new(false), |_| {})
}

/// Words of `text` that are a non-finite number as Rust prints one.
fn non_finite_words(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .filter(|w| matches!(w.trim_start_matches('-'), "NaN" | "inf"))
        .map(str::to_string)
        .collect()
}

/// A report holds no NaN: its JSON reads back equal (a NaN would be written
/// as `null`, which an `f64` does not read), and its text shows none.
fn assert_finite_report(report: &CensusReport) -> Result<(), TestCaseError> {
    let path = fresh("report.json");
    report.save_json(&path).unwrap();
    let again = CensusReport::load(&path);
    prop_assert!(again.is_ok(), "{:?}", again.err());
    prop_assert_eq!(&again.unwrap(), report);
    let words = non_finite_words(&report.to_string());
    prop_assert!(words.is_empty(), "{:?} in\n{}", words, report);
    let _ = std::fs::remove_file(path);
    Ok(())
}

/// Every colour mode paints a map without a panic and without a NaN scalar.
fn assert_paintable(map: &basins::study::map::BasinMap) -> Result<(), TestCaseError> {
    for &mode in ColorMode::ALL {
        for mark in [false, true] {
            let mut scene = map.scene.clone();
            scene.view.mark_rattlers = mark;
            let (field, _, _) = paint_input(&scene, &map.catalogue, &map.pixels, mode);
            prop_assert!(
                field.range.iter().all(|v| v.is_finite()),
                "{:?}",
                field.range
            );
            for (label, value) in field.labels.iter().zip(&field.values) {
                prop_assert!(*label != LABEL_SCALAR || value.is_finite(), "{mode:?}");
            }
        }
    }
    let mut csv = Vec::new();
    map.write_csv_to(&mut csv).unwrap();
    Ok(())
}

/// `message` is an error about `path` at some line.
fn names_file_and_line(message: &str, path: &Path) -> bool {
    message.starts_with(&format!("{}: line ", path.display()))
}

// ---------------------------------------------------------------- fixtures

/// N = 3 monodisperse everywhere, so one catalogue fits the census and the map.
const N: usize = 3;
const SAMPLES: u64 = 8;

fn census_spec(seed: u64) -> CensusSpec {
    CensusSpec {
        n: N,
        sizes: Sizes::Mono,
        protocol: Preset::Survey.protocol(),
        samples: SAMPLES,
        seed,
        nudges: 0,
    }
}

fn map_scene() -> Scene {
    let system = basins::model::System::new(N, Sizes::Mono).unwrap();
    Scene {
        title: "fuzz".into(),
        system,
        protocol: Preset::Quick.protocol(),
        slice: Slice {
            free: 0,
            partners: vec![[0.2, 0.6], [0.45, 0.85]],
            window: [0.0, 1.0, 0.0, 1.0],
            width: 3,
            height: 2,
            nudges: 0,
        },
        view: Default::default(),
    }
}

/// Valid files made by real runs, once per test binary.
struct Fixtures {
    census_text: Vec<u8>,
    /// Records lines (no header) of a census with another seed.
    foreign_lines: Vec<Vec<u8>>,
    census_records: Vec<SampleRecord>,
    map_text: Vec<u8>,
    catalogue_text: String,
    /// Tokens that the mutations put in place of a JSON value.
    tokens: Vec<String>,
}

fn run_census_file(spec: &CensusSpec, shard: Shard) -> (Vec<u8>, Vec<SampleRecord>) {
    let path = fresh("census.jsonl");
    let (mut writer, _) = open_records(&path, spec, shard).unwrap();
    let (cancel, progress) = control();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let records = run_samples(
        spec,
        shard.range(spec.samples),
        &BTreeSet::new(),
        3,
        &CpuEngine::default(),
        &control,
        &mut |b| writer.append(b),
    )
    .unwrap();
    (std::fs::read(&path).unwrap(), records)
}

fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(|| {
        let spec = census_spec(5);
        let (census_text, census_records) = run_census_file(&spec, Shard::WHOLE);
        let (foreign, _) = run_census_file(&census_spec(6), Shard::WHOLE);
        let foreign_lines = lines(&foreign)[1..].to_vec();
        let scene = map_scene();
        let map_path = fresh("map.jsonl");
        let (cancel, progress) = control();
        let control = Control {
            progress: &progress,
            cancel: &cancel,
        };
        let map = compute_map_resumable(
            &scene,
            &CpuEngine::default(),
            Catalogue::new(&scene.system),
            &control,
            &MapRun {
                records: Some(&map_path),
                batch: 2,
                resumed: None,
                ..Default::default()
            },
        )
        .unwrap();
        let mut catalogue = map.catalogue.clone();
        let census = report(
            &spec,
            &census_records,
            &mut catalogue,
            &ProfileOptions::default(),
        )
        .unwrap();
        assert!(
            census.distinct_packings.len() + map.summary().packings > 0,
            "the fixtures found no packing: the catalogue would be empty"
        );
        let mut tokens: Vec<String> = [
            "NaN",
            "Infinity",
            "-Infinity",
            "null",
            "\"NaN\"",
            "\"inf\"",
            "\"-inf\"",
            "\"nan\"",
            "1e999",
            "-1e999",
            "1e308",
            "-1e308",
            "1.7976931348623157e308",
            "5e-324",
            "2.2250738585072014e-308",
            "-0.0",
            "0",
            "-1",
            "0.5",
            "1.0000000000000002",
            "2",
            "3",
            "7",
            "8",
            "100",
            "4294967296",
            "18446744073709551615",
            "18446744073709551616",
            "1e20",
            "[]",
            "{}",
            "\"\"",
            "true",
            "\"mono\"",
            "\"bi\"",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        tokens.extend(
            Status::ALL
                .iter()
                .map(|s| serde_json::to_string(s).unwrap()),
        );
        Fixtures {
            census_text,
            foreign_lines,
            census_records,
            map_text: std::fs::read(&map_path).unwrap(),
            catalogue_text: serde_json::to_string_pretty(&catalogue).unwrap(),
            tokens,
        }
    })
}

/// Lines with their newline.
fn lines(text: &[u8]) -> Vec<Vec<u8>> {
    text.split_inclusive(|&b| b == b'\n')
        .map(<[u8]>::to_vec)
        .collect()
}

// ---------------------------------------------------------------- edits of records files

/// One edit of a records file.
#[derive(Clone, Debug)]
enum LineEdit {
    FlipBit(usize, u8),
    Truncate(usize),
    Swap(usize, usize),
    Duplicate(usize, usize),
    /// A line of another census, put at a line.
    Foreign(usize, usize),
    /// Field of a record line set to a token's raw JSON.
    Field(usize, &'static str, usize),
    /// Positions of a record line cut or grown to this many coordinates.
    Positions(usize, usize),
    /// One coordinate of a record line set to a token's raw JSON.
    Coordinate(usize, usize, usize),
    /// A field of the header set to a JSON value.
    Header(&'static str, usize),
}

const RECORD_FIELDS: &[&str] = &[
    "index",
    "status",
    "phi",
    "v_per_n",
    "compression_steps",
    "md_steps",
    "positions",
];
const HEADER_FIELDS: &[&str] = &[
    "format", "n", "sizes", "samples", "seed", "shard", "index", "count", "b_tilde", "dphi",
    "width", "free", "partners", "window", "protocol",
];

fn line_edit() -> impl Strategy<Value = LineEdit> {
    let token = 0usize..64;
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| LineEdit::FlipBit(at, bit)),
        any::<usize>().prop_map(LineEdit::Truncate),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Swap(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Duplicate(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Foreign(a, b)),
        (
            any::<usize>(),
            prop::sample::select(RECORD_FIELDS),
            token.clone()
        )
            .prop_map(|(l, f, t)| LineEdit::Field(l, f, t)),
        (any::<usize>(), 0usize..(2 * N + 4)).prop_map(|(l, k)| LineEdit::Positions(l, k)),
        (any::<usize>(), 0usize..(2 * N), token.clone())
            .prop_map(|(l, k, t)| LineEdit::Coordinate(l, k, t)),
        (prop::sample::select(HEADER_FIELDS), token).prop_map(|(f, t)| LineEdit::Header(f, t)),
    ]
}

/// `value` with every key `field` (at any depth) set to `raw` JSON text.
fn set_raw(line: &[u8], field: &str, raw: &str) -> Option<Vec<u8>> {
    let mut value: Value = serde_json::from_slice(line.trim_ascii_end()).ok()?;
    const MARK: &str = "@@fuzz@@";
    fn visit(v: &mut Value, field: &str) -> bool {
        match v {
            Value::Object(map) => {
                let mut hit = false;
                for (k, child) in map.iter_mut() {
                    if k == field {
                        *child = Value::String(MARK.into());
                        hit = true;
                    } else {
                        hit |= visit(child, field);
                    }
                }
                hit
            }
            _ => false,
        }
    }
    if !visit(&mut value, field) {
        return None;
    }
    let text = value.to_string().replace(&format!("\"{MARK}\""), raw);
    let mut out = text.into_bytes();
    out.push(b'\n');
    Some(out)
}

fn positions_of(line: &[u8]) -> Option<Vec<String>> {
    let value: Value = serde_json::from_slice(line.trim_ascii_end()).ok()?;
    let list = value.get("positions")?.as_array()?;
    Some(list.iter().map(Value::to_string).collect())
}

fn edited_records(text: &[u8], edits: &[LineEdit]) -> Vec<u8> {
    let f = fixtures();
    let mut lines = lines(text);
    for edit in edits {
        let count = lines.len().max(1);
        // Record lines are 1.. (line 0 is the header), when there are any.
        let record = |at: usize| {
            if lines.len() > 1 {
                1 + at % (lines.len() - 1)
            } else {
                0
            }
        };
        match *edit {
            LineEdit::FlipBit(at, bit) => {
                let mut bytes = lines.concat();
                if !bytes.is_empty() {
                    let at = at % bytes.len();
                    bytes[at] ^= 1 << bit;
                }
                lines = self::lines(&bytes);
            }
            LineEdit::Truncate(at) => {
                let mut bytes = lines.concat();
                bytes.truncate(at % (bytes.len() + 1));
                lines = self::lines(&bytes);
            }
            LineEdit::Swap(a, b) => {
                if !lines.is_empty() {
                    lines.swap(a % count, b % count);
                }
            }
            LineEdit::Duplicate(from, to) => {
                if !lines.is_empty() {
                    let line = lines[from % lines.len()].clone();
                    lines.insert(to % (lines.len() + 1), line);
                }
            }
            LineEdit::Foreign(from, to) => {
                let line = f.foreign_lines[from % f.foreign_lines.len()].clone();
                lines.insert(to % (lines.len() + 1), line);
            }
            LineEdit::Field(at, field, token) => {
                let k = record(at);
                if let Some(l) = lines.get(k)
                    && let Some(new) = set_raw(l, field, &f.tokens[token % f.tokens.len()])
                {
                    lines[k] = new;
                }
            }
            LineEdit::Positions(at, len) => {
                let k = record(at);
                if let Some(l) = lines.get(k)
                    && let Some(mut p) = positions_of(l)
                {
                    p.resize(len, "0.5".into());
                    if let Some(new) = set_raw(l, "positions", &format!("[{}]", p.join(","))) {
                        lines[k] = new;
                    }
                }
            }
            LineEdit::Coordinate(at, c, token) => {
                let k = record(at);
                if let Some(l) = lines.get(k)
                    && let Some(mut p) = positions_of(l)
                    && c < p.len()
                {
                    p[c] = f.tokens[token % f.tokens.len()].clone();
                    if let Some(new) = set_raw(l, "positions", &format!("[{}]", p.join(","))) {
                        lines[k] = new;
                    }
                }
            }
            LineEdit::Header(field, token) => {
                if let Some(l) = lines.first()
                    && let Some(new) = set_raw(l, field, &f.tokens[token % f.tokens.len()])
                {
                    lines[0] = new;
                }
            }
        }
    }
    lines.concat()
}

// ---------------------------------------------------------------- census records

/// What a read census records file must satisfy, and what follows from it:
/// it merges, and its report is `Ok` exactly when it holds every sample,
/// with no NaN in it.
fn check_census_file(bytes: &[u8]) -> Result<bool, TestCaseError> {
    let path = fresh("census.jsonl");
    std::fs::write(&path, bytes).unwrap();
    let read = read_records(&path);
    let result = match read {
        Err(e) => {
            let message = e.to_string();
            prop_assert!(names_file_and_line(&message, &path), "{}", message);
            Ok(false)
        }
        Ok((header, records)) => {
            prop_assert!(header.spec.validate().is_ok());
            let range = header.shard.range(header.spec.samples);
            let mut seen = BTreeSet::new();
            for r in &records {
                prop_assert!(range.contains(&r.index), "{} outside {:?}", r.index, range);
                prop_assert!(seen.insert(r.index), "index {} twice", r.index);
                prop_assert_eq!(r.positions.len(), 2 * header.spec.n);
                if r.status == Status::Jammed {
                    prop_assert!(r.positions.iter().all(|c| (0.0..=1.0).contains(c)));
                    prop_assert!(r.phi > 0.0 && r.phi < 1.0);
                }
            }
            // Resuming from it keeps what it holds.
            let reopened = open_records(&path, &header.spec, header.shard);
            prop_assert!(reopened.is_ok(), "{:?}", reopened.err());
            let (_, again) = read_records(&path).unwrap();
            prop_assert_eq!(&again, &records);
            let (spec, merged) = merge_records(vec![(header.clone(), records.clone())])
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let complete = merged.len() as u64 == spec.samples;
            if complete || spec.n == N {
                let mut catalogue = Catalogue::new(&spec.system().unwrap());
                for exclude_rattlers in [false, true] {
                    let options = ProfileOptions {
                        exclude_rattlers,
                        ..ProfileOptions::default()
                    };
                    match report(&spec, &merged, &mut catalogue, &options) {
                        Ok(r) => {
                            prop_assert!(complete);
                            assert_finite_report(&r)?;
                        }
                        Err(e) => prop_assert!(!complete, "{}", e),
                    }
                }
            }
            Ok(true)
        }
    };
    let _ = std::fs::remove_file(&path);
    result
}

#[test]
fn census_records_of_random_bytes_are_refused_at_a_line() {
    let (_, accepted) = counted(
        "census records: random bytes",
        500,
        prop::collection::vec(any::<u8>(), 0..400),
        |bytes| check_census_file(&bytes),
    );
    assert_eq!(accepted, 0, "random bytes made a census header");
    // A real header, then random bytes.
    let header = lines(&fixtures().census_text)[0].clone();
    counted(
        "census records: header + random bytes",
        300,
        prop::collection::vec(any::<u8>(), 0..400),
        |bytes| check_census_file(&[header.clone(), bytes].concat()),
    );
}

#[test]
fn edited_census_records_never_panic() {
    let text = fixtures().census_text.clone();
    let (_, accepted) = counted(
        "census records: edited lines",
        800,
        prop::collection::vec(line_edit(), 1..4),
        |edits| check_census_file(&edited_records(&text, &edits)),
    );
    assert!(accepted > 0, "no edited census records file was accepted");
}

// ---------------------------------------------------------------- map records

fn check_map_file(bytes: &[u8], catalogue: Catalogue) -> Result<bool, TestCaseError> {
    let path = fresh("map.jsonl");
    std::fs::write(&path, bytes).unwrap();
    let scene = map_scene();
    match records::read::<MapRecordsHeader>(&path, "map records") {
        Err(e) => {
            let message = e.to_string();
            prop_assert!(names_file_and_line(&message, &path), "{}", message);
        }
        Ok((header, records)) => {
            let mut seen = BTreeSet::new();
            for r in &records {
                prop_assert!(r.index < header.slice.pixels() as u64);
                prop_assert!(seen.insert(r.index));
                prop_assert_eq!(r.positions.len(), 2 * header.n);
            }
        }
    }
    let (cancel, progress) = control();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let map = compute_map_resumable(
        &scene,
        &CpuEngine::default(),
        catalogue,
        &control,
        &MapRun {
            records: Some(&path),
            batch: 0,
            resumed: None,
            ..Default::default()
        },
    );
    let accepted = match map {
        Err(e) => {
            let message = e.to_string();
            prop_assert!(message.contains(&path.display().to_string()), "{}", message);
            false
        }
        Ok(map) => {
            let s = map.summary();
            prop_assert_eq!(s.pixels, scene.slice.pixels());
            prop_assert_eq!(s.finished, s.pixels);
            prop_assert_eq!(s.stable + s.unstable + s.failed, s.finished);
            assert_paintable(&map)?;
            true
        }
    };
    let _ = std::fs::remove_file(&path);
    Ok(accepted)
}

#[test]
fn map_records_of_random_bytes_are_refused_at_a_line() {
    let scene = map_scene();
    counted(
        "map records: random bytes",
        300,
        prop::collection::vec(any::<u8>(), 0..400),
        |bytes| {
            let accepted = check_map_file(&bytes, Catalogue::new(&scene.system))?;
            // An empty file (0 bytes) is not "a new file": refused too.
            prop_assert!(!accepted);
            Ok(accepted)
        },
    );
}

#[test]
fn edited_map_records_never_panic() {
    let f = fixtures();
    let scene = map_scene();
    // Census lines are foreign here too: same N, indices past the 6 pixels.
    let (_, accepted) = counted(
        "map records: edited lines",
        400,
        prop::collection::vec(line_edit(), 1..4),
        |edits| {
            check_map_file(
                &edited_records(&f.map_text, &edits),
                Catalogue::new(&scene.system),
            )
        },
    );
    assert!(accepted > 0, "no edited map records file was accepted");
}

// ---------------------------------------------------------------- catalogues

/// One edit of a catalogue's JSON.
#[derive(Clone, Debug)]
enum JsonEdit {
    /// The `k`-th value (depth first) set to a token.
    Set(usize, usize),
    /// The `k`-th list loses an element.
    Drop(usize, usize),
    /// The `k`-th list repeats an element.
    Repeat(usize, usize),
    /// The `k`-th list emptied.
    Empty(usize),
    /// Bytes of the text cut.
    Cut(usize, usize),
}

fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        3 => (any::<usize>(), 0usize..64).prop_map(|(k, t)| JsonEdit::Set(k, t)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(k, e)| JsonEdit::Drop(k, e)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(k, e)| JsonEdit::Repeat(k, e)),
        1 => any::<usize>().prop_map(JsonEdit::Empty),
        1 => (any::<usize>(), 1usize..16).prop_map(|(at, n)| JsonEdit::Cut(at, n)),
    ]
}

fn count_values(v: &Value, lists_only: bool) -> usize {
    let here = usize::from(!lists_only || v.is_array());
    here + match v {
        Value::Array(a) => a.iter().map(|c| count_values(c, lists_only)).sum(),
        Value::Object(m) => m.values().map(|c| count_values(c, lists_only)).sum(),
        _ => 0,
    }
}

/// Apply `edit` to the `k`-th value (depth first, lists only if asked).
fn edit_nth(
    v: &mut Value,
    k: &mut usize,
    lists_only: bool,
    edit: &mut dyn FnMut(&mut Value),
) -> bool {
    if !lists_only || v.is_array() {
        if *k == 0 {
            edit(v);
            return true;
        }
        *k -= 1;
    }
    match v {
        Value::Array(a) => a.iter_mut().any(|c| edit_nth(c, k, lists_only, edit)),
        Value::Object(m) => m.values_mut().any(|c| edit_nth(c, k, lists_only, edit)),
        _ => false,
    }
}

fn edited_catalogue(text: &str, edits: &[JsonEdit]) -> Vec<u8> {
    let tokens = &fixtures().tokens;
    let mut text = text.as_bytes().to_vec();
    for edit in edits {
        if let JsonEdit::Cut(at, n) = *edit {
            let at = at % (text.len() + 1);
            text.drain(at..(at + n).min(text.len()));
            continue;
        }
        let Ok(mut value) = serde_json::from_slice::<Value>(&text) else {
            continue;
        };
        const MARK: &str = "@@fuzz@@";
        let mut raw = None;
        let lists_only = !matches!(edit, JsonEdit::Set(..));
        let total = count_values(&value, lists_only);
        if total == 0 {
            continue;
        }
        let k = match *edit {
            JsonEdit::Set(k, _)
            | JsonEdit::Drop(k, _)
            | JsonEdit::Repeat(k, _)
            | JsonEdit::Empty(k) => k % total,
            JsonEdit::Cut(..) => unreachable!(),
        };
        edit_nth(
            &mut value,
            &mut { k },
            lists_only,
            &mut |target| match *edit {
                JsonEdit::Set(_, t) => {
                    raw = Some(tokens[t % tokens.len()].clone());
                    *target = Value::String(MARK.into());
                }
                JsonEdit::Drop(_, e) => {
                    if let Value::Array(a) = target
                        && !a.is_empty()
                    {
                        let e = e % a.len();
                        a.remove(e);
                    }
                }
                JsonEdit::Repeat(_, e) => {
                    if let Value::Array(a) = target
                        && !a.is_empty()
                    {
                        let e = e % a.len();
                        a.insert(e, a[e].clone());
                    }
                }
                JsonEdit::Empty(_) => *target = json!([]),
                JsonEdit::Cut(..) => {}
            },
        );
        let mut out = serde_json::to_string_pretty(&value).unwrap();
        if let Some(raw) = raw {
            out = out.replace(&format!("\"{MARK}\""), &raw);
        }
        text = out.into_bytes();
    }
    text
}

/// A loaded catalogue classifies the census and paints the map (from the
/// map's records, so nothing runs) without a panic or a NaN.
fn check_catalogue_file(bytes: &[u8]) -> Result<bool, TestCaseError> {
    let path = fresh("catalogue.json");
    std::fs::write(&path, bytes).unwrap();
    let loaded = Catalogue::load(&path);
    let _ = std::fs::remove_file(&path);
    let catalogue = match loaded {
        Err(e) => {
            let message = e.to_string();
            prop_assert!(
                message.starts_with(&format!("{}: ", path.display())),
                "{}",
                message
            );
            return Ok(false);
        }
        Ok(c) => c,
    };
    prop_assert!(catalogue.check().is_ok());
    let f = fixtures();
    let spec = census_spec(5);
    let fits = catalogue.n == N && catalogue.sizes == Sizes::Mono;
    for exclude_rattlers in [false, true] {
        let options = ProfileOptions {
            exclude_rattlers,
            ..ProfileOptions::default()
        };
        let mut c = catalogue.clone();
        match report(&spec, &f.census_records, &mut c, &options) {
            Ok(r) => {
                prop_assert!(fits);
                assert_finite_report(&r)?;
            }
            Err(e) => prop_assert!(!fits, "{}", e),
        }
    }
    let map_path = fresh("map.jsonl");
    std::fs::write(&map_path, &f.map_text).unwrap();
    let (cancel, progress) = control();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let map = compute_map_resumable(
        &map_scene(),
        &CpuEngine::default(),
        catalogue,
        &control,
        &MapRun {
            records: Some(&map_path),
            batch: 0,
            resumed: None,
            ..Default::default()
        },
    );
    let _ = std::fs::remove_file(&map_path);
    match map {
        Ok(map) => {
            prop_assert!(fits);
            assert_paintable(&map)?;
        }
        Err(e) => prop_assert!(!fits, "{}", e),
    }
    Ok(true)
}

#[test]
fn catalogues_of_random_bytes_are_refused() {
    let (_, accepted) = counted(
        "catalogue: random bytes",
        300,
        prop::collection::vec(any::<u8>(), 0..400),
        |bytes| check_catalogue_file(&bytes),
    );
    assert_eq!(accepted, 0);
}

#[test]
fn edited_catalogues_never_panic() {
    let text = fixtures().catalogue_text.clone();
    // The catalogue as saved is accepted.
    assert!(check_catalogue_file(text.as_bytes()).unwrap());
    let (_, accepted) = counted(
        "catalogue: edited JSON",
        800,
        prop::collection::vec(json_edit(), 1..4),
        |edits| check_catalogue_file(&edited_catalogue(&text, &edits)),
    );
    assert!(accepted > 0, "no edited catalogue was accepted");
}

// ---------------------------------------------------------------- merges

/// One part of a merge: which spec its header holds, which shard, which
/// samples (by index; an index past the census is out of range).
#[derive(Clone, Debug)]
struct Part {
    spec: usize,
    shard: (u32, u32),
    indices: Vec<u64>,
}

fn part() -> impl Strategy<Value = Part> {
    (
        prop_oneof![4 => Just(0usize), 1 => 1usize..4],
        prop_oneof![3 => Just((0u32, 1u32)), 1 => (0u32..3, 1u32..4)],
        prop::collection::vec(0u64..(SAMPLES + 3), 0..10),
    )
        .prop_map(|(spec, shard, indices)| Part {
            spec,
            shard,
            indices,
        })
}

fn merge_specs() -> [CensusSpec; 4] {
    let base = census_spec(5);
    [
        base,
        census_spec(6),
        CensusSpec {
            samples: SAMPLES + 1,
            ..base
        },
        CensusSpec {
            protocol: Preset::Quick.protocol(),
            ..base
        },
    ]
}

#[test]
fn merges_of_any_parts_are_exact_or_refused() {
    let f = fixtures();
    let specs = merge_specs();
    let (_, accepted) = counted(
        "merge: parts",
        400,
        prop::collection::vec(part(), 0..4),
        |parts| {
            // Write each part as a file, as shards would.
            let mut read = Vec::new();
            let mut files_ok = true;
            for p in &parts {
                let header = RecordsHeader {
                    format: "basins-census-records/1".into(),
                    spec: specs[p.spec],
                    shard: Shard {
                        index: p.shard.0,
                        count: p.shard.1,
                    },
                };
                let mut text = serde_json::to_string(&header).unwrap() + "\n";
                for &i in &p.indices {
                    // Sample `i`'s record (an index past the fixture's
                    // samples reuses a record under the wrong index).
                    let mut r = f.census_records[(i % SAMPLES) as usize].clone();
                    r.index = i;
                    text += &(serde_json::to_string(&r).unwrap() + "\n");
                }
                let path = fresh("part.jsonl");
                std::fs::write(&path, text).unwrap();
                let result = read_records(&path);
                let _ = std::fs::remove_file(&path);
                // A file is refused exactly when its header or a record
                // does not fit: a shard beyond its count, an index outside
                // the shard, an index twice.
                let shard_ok = p.shard.0 < p.shard.1;
                let range = header.shard.range(header.spec.samples);
                let unique: BTreeSet<u64> = p.indices.iter().copied().collect();
                let expect_ok = shard_ok
                    && unique.len() == p.indices.len()
                    && p.indices.iter().all(|i| range.contains(i));
                match result {
                    Ok(part) => {
                        prop_assert!(expect_ok, "{:?} read", p);
                        read.push(part);
                    }
                    Err(e) => {
                        prop_assert!(!expect_ok, "{:?}: {}", p, e);
                        prop_assert!(e.to_string().contains(": line "), "{}", e);
                        files_ok = false;
                    }
                }
            }
            if !files_ok {
                return Ok(false);
            }
            let same_spec = parts.iter().all(|p| p.spec == parts[0].spec);
            let mut all = Vec::new();
            for p in &parts {
                all.extend(p.indices.iter().copied());
            }
            let union: BTreeSet<u64> = all.iter().copied().collect();
            let expect_ok = !parts.is_empty() && same_spec && union.len() == all.len();
            match merge_records(read) {
                Ok((spec, merged)) => {
                    prop_assert!(expect_ok, "{:?} merged", parts);
                    prop_assert_eq!(spec, specs[parts[0].spec]);
                    let indices: Vec<u64> = merged.iter().map(|r| r.index).collect();
                    prop_assert_eq!(indices, union.iter().copied().collect::<Vec<_>>());
                    let complete = merged.len() as u64 == spec.samples;
                    let mut catalogue = Catalogue::new(&spec.system().unwrap());
                    match report(&spec, &merged, &mut catalogue, &ProfileOptions::default()) {
                        Ok(r) => {
                            prop_assert!(complete);
                            prop_assert_eq!(r.samples as u64, spec.samples);
                            assert_finite_report(&r)?;
                        }
                        Err(e) => prop_assert!(!complete, "{}", e),
                    }
                    Ok(true)
                }
                Err(e) => {
                    prop_assert!(!expect_ok, "{:?}: {}", parts, e);
                    Ok(false)
                }
            }
        },
    );
    assert!(accepted > 0);
}

// ---------------------------------------------------------------- scenes: extreme numbers

/// A valid scene with every number on its own line, as `{name}` holes.
const SCENE_TEMPLATE: &str = "\
[system]
n = {n}
sizes = \"mono\"
[protocol]
preset = \"quick\"
b_tilde = {b_tilde}
dt_tilde = {dt_tilde}
dphi = {dphi}
k_tol = {k_tol}
v_tol = {v_tol}
max_relax_steps = {max_relax_steps}
escape = {escape}
confirm_k_tol = {confirm_k_tol}
saddle_retries = {saddle_retries}
[slice]
free = {free}
partners = [
  [{p0x}, {p0y}],
  [{p1x}, {p1y}],
]
window = [{w0}, {w1}, {w2}, {w3}]
width = {width}
height = {height}
nudges = {nudges}
";

/// Each hole: its value in the valid scene and the field an error must name.
const HOLES: &[(&str, &str, &str)] = &[
    ("n", "3", "system.n"),
    ("b_tilde", "1.0", "protocol.b_tilde"),
    ("dt_tilde", "0.2", "protocol.dt_tilde"),
    ("dphi", "0.001", "protocol.dphi"),
    ("k_tol", "1e-20", "protocol.k_tol"),
    ("v_tol", "1e-16", "protocol.v_tol"),
    ("max_relax_steps", "100000", "protocol.max_relax_steps"),
    ("escape", "0.0", "protocol.escape"),
    ("confirm_k_tol", "0.0", "protocol.confirm_k_tol"),
    ("saddle_retries", "0", "protocol.saddle_retries"),
    ("free", "0", "slice.free"),
    ("p0x", "0.2", "slice.partners[0]"),
    ("p0y", "0.6", "slice.partners[0]"),
    ("p1x", "0.45", "slice.partners[1]"),
    ("p1y", "0.85", "slice.partners[1]"),
    ("w0", "0.0", "slice.window"),
    ("w1", "1.0", "slice.window"),
    ("w2", "0.0", "slice.window"),
    ("w3", "1.0", "slice.window"),
    ("width", "8", "slice.width"),
    ("height", "8", "slice.height"),
    ("nudges", "4", "slice.nudges"),
];

const EXTREMES: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "-0.0",
    "0.0",
    "0",
    "-0",
    "-1",
    "-1.0",
    "1",
    "2",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "5e-324",
    "-5e-324",
    "2.2250738585072014e-308",
    "1e-310",
    "0.1",
    "0.5",
    "1.0000000000000002",
    "0.9999999999999999",
    "100",
    "101",
    "8192",
    "8193",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "18446744073709551615",
    "1e400",
    "0x7fffffff",
    "1_000_000",
];

fn scene_text(hole: usize, value: &str) -> (String, usize) {
    let mut text = SCENE_TEMPLATE.to_string();
    for (k, (name, valid, _)) in HOLES.iter().enumerate() {
        let v = if k == hole { value } else { valid };
        text = text.replace(&format!("{{{name}}}"), v);
    }
    let name = HOLES[hole].0;
    let line = SCENE_TEMPLATE
        .lines()
        .position(|l| l.contains(&format!("{{{name}}}")))
        .unwrap()
        + 1;
    (text, line)
}

#[test]
fn the_scene_template_is_valid() {
    let (text, _) = scene_text(0, "3");
    Scene::parse(&text, Path::new("fuzz.toml")).unwrap();
}

/// Any extreme number in any numeric field gives a checked scene (whose plan
/// can be asked for) or an error naming the file, the field's line and the
/// field; a change of N may instead be refused at the partners, whose count
/// no longer fits.
#[test]
fn extreme_numbers_in_scenes_are_named_or_valid() {
    let partners_line = SCENE_TEMPLATE
        .lines()
        .position(|l| l.starts_with("partners"))
        .unwrap()
        + 1;
    let (_, accepted) = counted(
        "scene: extreme numbers",
        1000,
        (0..HOLES.len(), prop::sample::select(EXTREMES)),
        |(hole, value)| {
            let (text, line) = scene_text(hole, value);
            let field = HOLES[hole].2;
            match Scene::parse(&text, Path::new("fuzz.toml")) {
                Ok(scene) => {
                    prop_assert!(scene.check().is_ok());
                    let again = Scene::parse(&scene.to_toml(), Path::new("again.toml")).unwrap();
                    prop_assert_eq!(&again, &scene);
                    // A huge grid is refused by its plan, never by a panic.
                    let _ = map_plan(&scene, Precision::F64, None);
                    let _ = map_plan(&scene, Precision::F32, Some(64));
                    Ok(true)
                }
                Err(e) => {
                    let message = e.to_string();
                    let here = format!("fuzz.toml: line {line}: field `{field}");
                    let at_partners =
                        format!("fuzz.toml: line {partners_line}: field `slice.partners`");
                    prop_assert!(
                        message.starts_with(&here)
                            || (field == "system.n" && message.starts_with(&at_partners)),
                        "{} = {}: {}",
                        field,
                        value,
                        message
                    );
                    Ok(false)
                }
            }
        },
    );
    assert!(accepted > 0);
}

// ---------------------------------------------------------------- regressions

fn write_lines(tag: &str, lines: &[String]) -> PathBuf {
    let path = fresh(tag);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

fn census_lines() -> Vec<String> {
    String::from_utf8(fixtures().census_text.clone())
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

/// Bug: a run that ended `non-finite` (NaN positions) was written with
/// `null`s, which an `f64` does not read: every resume after it failed.
#[test]
fn a_non_finite_run_record_reads_back() {
    let spec = census_spec(5);
    let path = fresh("nonfinite.jsonl");
    let (mut writer, _) = open_records(&path, &spec, Shard::WHOLE).unwrap();
    let mut broken = fixtures().census_records[0].clone();
    broken.status = Status::NonFinite;
    broken.positions[1] = f64::NAN;
    broken.positions[2] = f64::INFINITY;
    broken.positions[3] = f64::NEG_INFINITY;
    broken.v_per_n = f64::NAN;
    let next = fixtures().census_records[1].clone();
    writer.append(&[broken.clone(), next.clone()]).unwrap();
    let (_, records) = read_records(&path).unwrap();
    assert_eq!(records.len(), 2);
    assert!(records[0].positions[1].is_nan() && records[0].v_per_n.is_nan());
    assert_eq!(records[0].positions[2], f64::INFINITY);
    assert_eq!(records[0].positions[3], f64::NEG_INFINITY);
    assert_eq!(records[1], next);
    // What older files hold (`null`) reads as NaN.
    let mut lines = census_lines();
    lines[1] = set_raw(lines[1].as_bytes(), "v_per_n", "null")
        .map(|l| String::from_utf8(l).unwrap().trim_end().to_string())
        .unwrap();
    lines[1] = lines[1].replace("\"jammed\"", "\"non-finite\"");
    let (_, records) = read_records(&write_lines("null.jsonl", &lines)).unwrap();
    assert!(records[0].v_per_n.is_nan());
}

/// Bug: a record with too few positions reached classification, which
/// indexed past its end (a panic in `report`).
#[test]
fn a_record_with_too_few_positions_is_refused_at_its_line() {
    let mut lines = census_lines();
    let mut r: Value = serde_json::from_str(&lines[3]).unwrap();
    r["positions"].as_array_mut().unwrap().pop();
    lines[3] = r.to_string();
    let path = write_lines("short.jsonl", &lines);
    let e = read_records(&path).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: line 4: ", path.display())) && e.contains("5 coordinates"),
        "{e}"
    );
    // Records made in memory are held to the same.
    let mut records = fixtures().census_records.clone();
    records[2].positions.truncate(4);
    let e = report(
        &census_spec(5),
        &records,
        &mut Catalogue::new(&census_spec(5).system().unwrap()),
        &ProfileOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("sample 2") && e.contains("4 coordinates"), "{e}");
}

/// Bug: a header with a shard count of 0 (or an index past its count) was
/// read without a word; `Shard::range`, which the read now uses to check the
/// indices, divides by the count.
#[test]
fn a_shard_count_of_zero_is_refused_not_divided_by() {
    let mut lines = census_lines();
    lines[0] = lines[0].replace("\"count\":1", "\"count\":0");
    let path = write_lines("count0.jsonl", &lines);
    let e = read_records(&path).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: line 1: ", path.display())) && e.contains("shard 0/0"),
        "{e}"
    );
    assert_eq!(Shard { index: 0, count: 0 }.range(10), 0..10);
}

/// Bug: `Shard::range` multiplied in `u64`, which overflows (a panic in a
/// debug build, a wrong range in release) beyond 2^32 samples.
#[test]
fn shard_range_of_a_huge_census_does_not_overflow() {
    let shard = Shard { index: 3, count: 4 };
    let range = shard.range(u64::MAX);
    assert_eq!(range.end, u64::MAX);
    assert_eq!(range.start, (u64::MAX as u128 * 3 / 4) as u64);
}

/// Bug: a records file with a line repeated (a copy-paste, two files
/// concatenated by hand) was read; the census then said samples were
/// missing, or a merge blamed "two parts". Refused at the repeated line.
#[test]
fn a_repeated_record_line_is_refused_at_its_line() {
    let mut lines = census_lines();
    lines.insert(5, lines[2].clone());
    let path = write_lines("repeat.jsonl", &lines);
    let e = read_records(&path).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: line 6: ", path.display())) && e.contains("first on line 3"),
        "{e}"
    );
}

/// Bug: a record of a sample outside the file's shard was read as part of
/// it (found only at the merge, if at all).
#[test]
fn a_record_outside_its_shard_is_refused() {
    let spec = census_spec(5);
    let shard = Shard { index: 0, count: 2 };
    let (text, _) = run_census_file(&spec, shard);
    let mut lines: Vec<String> = String::from_utf8(text)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    let mut outside = fixtures().census_records[6].clone();
    outside.index = 6;
    lines.push(serde_json::to_string(&outside).unwrap());
    let path = write_lines("outside.jsonl", &lines);
    let e = read_records(&path).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: line {}: ", path.display(), lines.len()))
            && e.contains("index 6 is outside 0..4"),
        "{e}"
    );
}

/// Bug: any bad last line was dropped as torn, a whole line that was
/// edited wrong included. Only a line without its newline (a write cut by a
/// kill) is torn now.
#[test]
fn a_bad_whole_last_line_is_an_error_not_dropped() {
    let mut lines = census_lines();
    let last = lines.len() - 1;
    lines[last] = lines[last].replace("\"index\"", "\"indx\"");
    let path = write_lines("badlast.jsonl", &lines);
    let e = read_records(&path).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{}: line {}: not a record",
            path.display(),
            last + 1
        )),
        "{e}"
    );
    // Without its newline it is torn: dropped.
    let text = lines.join("\n");
    std::fs::write(&path, &text[..text.len() - 7]).unwrap();
    let (_, records) = read_records(&path).unwrap();
    assert_eq!(records.len(), last - 1);
}

/// Bug: a jammed record with a centre far outside the box (an edited file)
/// was read and classified as if a run had ended there (it counted as a
/// saddle). A jammed state has every centre in the box: refused at its line.
#[test]
fn a_jammed_record_outside_the_box_is_refused() {
    let mut lines = census_lines();
    let (k, _) = fixtures()
        .census_records
        .iter()
        .enumerate()
        .find(|(_, r)| r.status == Status::Jammed)
        .expect("a jammed sample");
    let line = lines[k + 1].as_bytes().to_vec();
    let mut p = positions_of(&line).unwrap();
    p[0] = "-1e300".into();
    lines[k + 1] =
        String::from_utf8(set_raw(&line, "positions", &format!("[{}]", p.join(","))).unwrap())
            .unwrap()
            .trim_end()
            .to_string();
    let path = write_lines("outside-box.jsonl", &lines);
    let e = read_records(&path).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: line {}: ", path.display(), k + 2))
            && e.contains("outside the box"),
        "{e}"
    );
}

fn catalogue_value() -> Value {
    serde_json::from_str(&fixtures().catalogue_text).unwrap()
}

fn load_value(tag: &str, value: &Value) -> Result<Catalogue, String> {
    let path = fresh(tag);
    std::fs::write(&path, value.to_string()).unwrap();
    Catalogue::load(&path).map_err(|e| e.to_string())
}

/// Bug: a catalogue whose backbone named a label past N was loaded, and
/// classification indexed past the positions with it (a panic).
#[test]
fn a_catalogue_label_out_of_range_is_refused() {
    let mut v = catalogue_value();
    v["packings"][0]["backbone"][0] = json!(7);
    let e = load_value("label.json", &v).unwrap_err();
    assert!(e.contains("packings[0].backbone[0]: label 7"), "{e}");
    let mut v = catalogue_value();
    v["packings"][0]["polarizations"][0]["image"]
        .as_array_mut()
        .unwrap()
        .pop();
    let e = load_value("image.json", &v).unwrap_err();
    assert!(
        e.contains("packings[0].polarizations[0].image: 5 coordinates"),
        "{e}"
    );
}

/// Bug: a catalogue whose microstate named a packing that does not exist
/// was loaded; painting the map indexed past the packings (a panic).
#[test]
fn a_catalogue_microstate_of_a_missing_packing_is_refused() {
    let mut v = catalogue_value();
    v["microstates"][0]["packing"] = json!(99);
    let e = load_value("micro.json", &v).unwrap_err();
    assert!(
        e.contains("microstates[0]: packing 99 does not exist"),
        "{e}"
    );
}

/// Bug: a catalogue with more rattlers than disks was loaded; a census
/// measuring distances without rattlers computed `2 (N - rattlers)` in
/// `usize` (a panic in a debug build, a huge dimension in release).
#[test]
fn a_catalogue_with_more_rattlers_than_disks_is_refused() {
    let mut v = catalogue_value();
    v["packings"][0]["n_rattlers"] = json!(5);
    let e = load_value("rattlers.json", &v).unwrap_err();
    assert!(e.contains("packings[0].n_rattlers: 5"), "{e}");
}

/// Bug: `report` classified a census with a catalogue made for another N
/// (only the binary checked), indexing past the positions.
#[test]
fn report_refuses_a_catalogue_for_another_n() {
    let spec = census_spec(5);
    let mut other = Catalogue::new(&basins::model::System::new(4, Sizes::Mono).unwrap());
    let e = report(
        &spec,
        &fixtures().census_records,
        &mut other,
        &ProfileOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("catalogue is for N = 4"), "{e}");
}

/// Map records are held to their header as census records are: a pixel
/// with positions of the wrong length is refused at its line before the
/// map classifies it.
#[test]
fn a_map_record_of_the_wrong_size_is_refused_at_its_line() {
    let mut lines: Vec<String> = String::from_utf8(fixtures().map_text.clone())
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    let mut r: Value = serde_json::from_str(&lines[2]).unwrap();
    r["positions"].as_array_mut().unwrap().push(json!(0.5));
    lines[2] = r.to_string();
    let path = write_lines("map-size.jsonl", &lines);
    let e = records::read::<MapRecordsHeader>(&path, "map records")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&format!("{}: line 3: ", path.display())) && e.contains("7 coordinates"),
        "{e}"
    );
}

/// Bug: a catalogue whose packing had no polarization explained by a
/// symmetry (an emptied list, symmetries set to null) was loaded; the
/// census's `f_n(l)` divided by `P_pol_n = 0` and wrote NaN (as `null`) into
/// the report, which then did not read back.
#[test]
fn a_catalogue_packing_without_a_symmetric_polarization_is_refused() {
    let mut v = catalogue_value();
    v["packings"][0]["polarizations"] = json!([]);
    v["microstates"] = json!([]);
    let e = load_value("nopol.json", &v).unwrap_err();
    assert!(e.contains("packings[0].polarizations"), "{e}");
    let mut v = catalogue_value();
    for pol in v["packings"][0]["polarizations"].as_array_mut().unwrap() {
        pol["symmetry"] = Value::Null;
    }
    let e = load_value("nullsym.json", &v).unwrap_err();
    assert!(e.contains("packings[0].polarizations"), "{e}");
}
