//! One test per bug the fuzzing found, each at the input that showed it.

use super::*;

pub(crate) fn write_lines(tag: &str, lines: &[String]) -> PathBuf {
    let path = fresh(tag);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

pub(crate) fn census_lines() -> Vec<String> {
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

pub(crate) fn catalogue_value() -> Value {
    serde_json::from_str(&fixtures().catalogue_text).unwrap()
}

pub(crate) fn load_value(tag: &str, value: &Value) -> Result<Catalogue, String> {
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
