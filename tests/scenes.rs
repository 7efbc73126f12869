//! Scene files: the shipped ones load, bad ones are refused with the file,
//! the line and the field named.

use std::path::Path;

use basins::model::Sizes;
use basins::scene::{Scene, shipped_scenes_dir};

mod common;

fn error_of(text: &str) -> String {
    match Scene::parse(text, Path::new("bad.toml")) {
        Ok(_) => panic!("scene was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const GOOD: &str = r#"
[system]
n = 3
sizes = "mono"

[protocol]
preset = "fast"

[slice]
free = 0
partners = [[0.2, 0.6], [0.45, 0.85]]
width = 8
height = 8
"#;

#[test]
fn shipped_scenes_load() {
    for name in ["fig2-b1.toml", "fig2-b0.1.toml", "n4-bi.toml"] {
        let scene =
            Scene::load(&shipped_scenes_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        scene.check().unwrap();
    }
    let b1 = Scene::load(&shipped_scenes_dir().join("fig2-b1.toml")).unwrap();
    let b01 = Scene::load(&shipped_scenes_dir().join("fig2-b0.1.toml")).unwrap();
    assert_eq!(b1.slice.partners, vec![[0.2, 0.6], [0.45, 0.85]]);
    assert_eq!(b1.protocol.b_tilde, 1.0);
    assert_eq!(b01.protocol.b_tilde, 0.1);
    assert_eq!(b1.slice, b01.slice);
    let n4 = Scene::load(&shipped_scenes_dir().join("n4-bi.toml")).unwrap();
    assert_eq!((n4.system.n(), n4.system.n_small()), (4, 2));
}

/// `Scene::paper()`, behind the tests' paper-slice helpers, is the slice the
/// tests used to type by hand: N = 3 mono, disk 0 free, partners (0.2, 0.6)
/// and (0.45, 0.85), pixel centres row 0 at the top.
#[test]
fn the_paper_scene_is_the_tests_hand_typed_slice() {
    let paper = Scene::paper();
    assert_eq!((paper.system.n(), paper.system.sizes()), (3, Sizes::Mono));
    assert_eq!(paper.slice.free, 0);
    assert_eq!(paper.slice.window, [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(
        common::slice::paper_start(0.7, 0.3),
        vec![0.7, 0.3, 0.2, 0.6, 0.45, 0.85]
    );
    let (w, h) = (6, 4);
    let mut by_hand = Vec::new();
    for row in 0..h {
        for col in 0..w {
            let x = (col as f64 + 0.5) / w as f64;
            let y = 1.0 - (row as f64 + 0.5) / h as f64;
            by_hand.extend_from_slice(&[x, y, 0.2, 0.6, 0.45, 0.85]);
        }
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&common::slice::paper_slice(w, h)),
        bits(&by_hand),
        "pixel starts differ from the hand-typed grid"
    );
    let scene = common::slice::paper(5);
    assert_eq!((scene.slice.width, scene.slice.height), (5, 5));
    assert_eq!(scene.protocol, paper.protocol);
}

#[test]
fn the_good_scene_parses() {
    Scene::parse(GOOD, Path::new("good.toml")).unwrap();
}

#[test]
fn malformed_toml_names_file_and_line() {
    let e = error_of(&GOOD.replace("n = 3", "n = = 3"));
    assert!(e.starts_with("bad.toml: line 3"), "{e}");
}

#[test]
fn unknown_and_mistyped_fields_are_named() {
    let e = error_of(&GOOD.replace("preset = \"fast\"", "preset = \"fast\"\nbtilde = 1.0"));
    assert!(e.contains("line 8") && e.contains("btilde"), "{e}");
    let e = error_of(&GOOD.replace("width = 8", "width = \"wide\""));
    assert!(e.contains("line 12") && e.contains("width"), "{e}");
}

#[test]
fn n_out_of_range_is_refused() {
    for n in ["1", "101", "-4"] {
        let e = error_of(&GOOD.replace("n = 3", &format!("n = {n}")));
        assert!(
            e.contains("line 3") && e.contains("system.n") && e.contains("2 <= N <= 100"),
            "{e}"
        );
    }
}

#[test]
fn positions_outside_the_box_are_refused() {
    let e = error_of(&GOOD.replace("[0.45, 0.85]", "[1.45, 0.85]"));
    assert!(
        e.contains("line 11") && e.contains("slice.partners[1]") && e.contains("outside the box"),
        "{e}"
    );
}

#[test]
fn non_finite_numbers_are_refused() {
    let e = error_of(&GOOD.replace("[0.45, 0.85]", "[nan, 0.85]"));
    assert!(
        e.contains("slice.partners[1]") && e.contains("not a finite number"),
        "{e}"
    );
    let e = error_of(&GOOD.replace("preset = \"fast\"", "b_tilde = inf"));
    assert!(
        e.contains("line 7") && e.contains("protocol.b_tilde") && e.contains("finite"),
        "{e}"
    );
}

#[test]
fn a_free_label_that_does_not_exist_is_refused() {
    let e = error_of(&GOOD.replace("free = 0", "free = 3"));
    assert!(
        e.contains("line 10") && e.contains("slice.free") && e.contains("does not exist"),
        "{e}"
    );
}

#[test]
fn two_disks_on_one_position_are_refused() {
    let e = error_of(&GOOD.replace("[0.45, 0.85]", "[0.2, 0.6]"));
    assert!(
        e.contains("slice.partners[1]") && e.contains("one position"),
        "{e}"
    );
}

#[test]
fn wrong_partner_count_and_bad_values_are_refused() {
    let e = error_of(&GOOD.replace(", [0.45, 0.85]", ""));
    assert!(e.contains("slice.partners") && e.contains("needs 2"), "{e}");
    let e = error_of(&GOOD.replace("preset = \"fast\"", "dt_tilde = 3.0"));
    assert!(e.contains("line 7") && e.contains("stability"), "{e}");
    let e = error_of(&GOOD.replace("preset = \"fast\"", "preset = \"fastest\""));
    assert!(e.contains("line 7") && e.contains("unknown preset"), "{e}");
    let e = error_of(&GOOD.replace("height = 8", "height = 0"));
    assert!(e.contains("slice.height"), "{e}");
    let e = error_of(&GOOD.replace("sizes = \"mono\"", "sizes = \"tri\""));
    assert!(e.contains("system.sizes"), "{e}");
    let e = error_of(&format!("{GOOD}window = [0.5, 0.2, 0.0, 1.0]\n"));
    assert!(e.contains("slice.window") && e.contains("x0 < x1"), "{e}");
}

#[test]
fn a_missing_file_is_named() {
    let e = Scene::load(Path::new("/nonexistent/scene.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/scene.toml"), "{e}");
}

#[test]
fn saddle_retries_parse_and_bad_values_are_named() {
    let escape = GOOD.replace("preset = \"fast\"", "preset = \"escape\"");
    let scene = Scene::parse(&escape, Path::new("good.toml")).unwrap();
    assert_eq!(scene.protocol.saddle_retries, 4);
    assert_eq!(scene.protocol.preset_name(), Some("escape"));
    let off = Scene::parse(
        &escape.replace(
            "preset = \"escape\"",
            "preset = \"escape\"\nsaddle_retries = 0",
        ),
        Path::new("good.toml"),
    )
    .unwrap();
    assert_eq!(off.protocol.saddle_retries, 0);
    assert_eq!(off.protocol.preset_name(), None);
    let e = error_of(&GOOD.replace(
        "preset = \"fast\"",
        "preset = \"fast\"\nsaddle_retries = -1",
    ));
    assert!(
        e.contains("line 8") && e.contains("protocol.saddle_retries"),
        "{e}"
    );
    let e = error_of(&GOOD.replace(
        "preset = \"fast\"",
        "preset = \"fast\"\nsaddle_retries = 99",
    ));
    assert!(
        e.contains("line 8") && e.contains("saddle_retries = 99"),
        "{e}"
    );
}

#[test]
fn a_protocol_error_points_at_its_own_line() {
    // confirm_k_tol contains "k_tol": the error must still name its own line.
    let e = error_of(&GOOD.replace(
        "preset = \"fast\"",
        "preset = \"fast\"\nk_tol = 1e-20\nconfirm_k_tol = -1.0",
    ));
    assert!(e.contains("line 9") && e.contains("confirm_k_tol"), "{e}");
}
