//! Map records files: random bytes and edited records.

use super::*;

pub(crate) fn check_map_file(bytes: &[u8], catalogue: Catalogue) -> Result<bool, TestCaseError> {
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
