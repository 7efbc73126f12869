//! Census records files: random bytes and edited records.

use super::*;

/// What a read census records file must satisfy, and what follows from it:
/// it merges, and its report is `Ok` exactly when it holds every sample,
/// with no NaN in it.
pub(crate) fn check_census_file(bytes: &[u8]) -> Result<bool, TestCaseError> {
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
