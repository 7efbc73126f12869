//! Helpers of every fuzz property: scratch files, and the checks that a
//! report holds no NaN, a map paints, and an error names its file and line.

use super::*;

pub(crate) fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("basins-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    })
}

/// A fresh file name under the scratch directory.
pub(crate) fn fresh(tag: &str) -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    scratch().join(format!("{tag}-{}", NEXT.fetch_add(1, Ordering::Relaxed)))
}

pub(crate) fn control() -> (AtomicBool, impl Fn(usize) + Sync) {
    (AtomicBool::new(false), |_| {})
}

/// Words of `text` that are a non-finite number as Rust prints one.
pub(crate) fn non_finite_words(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .filter(|w| matches!(w.trim_start_matches('-'), "NaN" | "inf"))
        .map(str::to_string)
        .collect()
}

/// A report holds no NaN: its JSON reads back equal (a NaN would be written
/// as `null`, which an `f64` does not read), and its text shows none.
pub(crate) fn assert_finite_report(report: &CensusReport) -> Result<(), TestCaseError> {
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
pub(crate) fn assert_paintable(map: &basins::study::map::BasinMap) -> Result<(), TestCaseError> {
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
pub(crate) fn names_file_and_line(message: &str, path: &Path) -> bool {
    message.starts_with(&format!("{}: line ", path.display()))
}
