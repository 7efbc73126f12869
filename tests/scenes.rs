//! Scene files: the shipped ones load, bad ones are refused with the file,
//! the line and the field named, saved ones read back to the same scene, and
//! no input makes the parser panic.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use basins::Choice;
use basins::model::protocol::{DT_TILDE_MAX, ESCAPE_MAX, SADDLE_RETRIES};
use basins::model::{Preset, Protocol, Sizes, System};
use basins::paint::ColorMode;
use basins::scene::{MAX_SIDE, Scene, Slice, View, shipped_scenes_dir};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError};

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
        e.contains("line 8") && e.contains("99 must be 0 to 16"),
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
    // A flag that needs another points at itself, not at the preset.
    let e = error_of(&GOOD.replace(
        "preset = \"fast\"",
        "preset = \"fast\"\nk_tol = 1e-20\nfire_resolution = true",
    ));
    assert!(
        e.contains("line 9")
            && e.contains("fire_resolution needs saddle_descent")
            && e.contains("which preset fast leaves off"),
        "{e}"
    );
    // Switched off here, not by the preset: the preset is not blamed.
    let e = error_of(&GOOD.replace(
        "preset = \"fast\"",
        "preset = \"standard\"\nsaddle_descent = false",
    ));
    assert!(
        e.contains("needs saddle_descent") && !e.contains("leaves off"),
        "{e}"
    );
}

#[test]
fn errors_name_the_field_by_serde_path() {
    let e = error_of(&GOOD.replace("[0.45, 0.85]", "[0.45, \"x\"]"));
    assert!(
        e.starts_with("bad.toml: line 11: field `slice.partners[1][1]`:"),
        "{e}"
    );
    let e = error_of(&GOOD.replace("height = 8", ""));
    assert!(
        e.contains("line 9: field `slice`") && e.contains("missing field `height`"),
        "{e}"
    );
    let e = error_of(&format!("{GOOD}[views]\ncolor = \"phi\"\n"));
    assert!(e.contains("line 14: field `views`"), "{e}");
    let e = error_of(&format!("{GOOD}[view]\nmark_rattlers = 3\n"));
    assert!(e.contains("line 15: field `view.mark_rattlers`"), "{e}");
    let e = error_of(&format!("title = 3\n{GOOD}"));
    assert!(e.contains("line 1: field `title`"), "{e}");
    let e = error_of(&GOOD.replace("[0.45, 0.85]", "[0.45, 0.85, 0.5]"));
    assert!(
        e.contains("line 11: field `slice.partners[1]`") && e.contains("got 3 numbers"),
        "{e}"
    );
}

/// Every number of a scene as bits, so that `-0.0` and `0.0` differ; the
/// protocol's through its table, so that a new field is compared too.
fn scene_bits(scene: &Scene) -> Vec<u64> {
    use basins::model::protocol::Value;
    let s = &scene.slice;
    scene
        .protocol
        .values()
        .into_iter()
        .map(|v| match v {
            Value::Real(x) => x.to_bits(),
            Value::Count(c) => c,
            Value::Switch(b) => b.into(),
        })
        .chain(
            s.partners
                .iter()
                .flatten()
                .copied()
                .chain(s.window)
                .map(f64::to_bits),
        )
        .collect()
}

fn assert_same_scene(again: &Scene, scene: &Scene) {
    assert_eq!(again, scene);
    assert_eq!(scene_bits(again), scene_bits(scene));
}

/// A file of its own for one save: tests run in parallel.
fn scratch_path(name: &str) -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    std::env::temp_dir().join(format!(
        "basins-scenes-{}-{}-{name}.toml",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ))
}

/// Save as the explorer does (`Scene::save`) and load the file again.
fn save_and_reload(scene: &Scene) -> (String, Scene) {
    let path = scratch_path("saved");
    scene.save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let again = Scene::load(&path);
    std::fs::remove_file(&path).unwrap();
    (
        text.clone(),
        again.unwrap_or_else(|e| panic!("{e}\nsaved text:\n{text}")),
    )
}

fn fig2_slice(width: u32) -> Slice {
    Slice {
        free: 0,
        partners: vec![[0.2, 0.6], [0.45, 0.85]],
        window: [0.0, 1.0, 0.0, 1.0],
        width,
        height: width,
        nudges: 0,
    }
}

#[test]
fn shipped_scenes_load_to_exactly_these_scenes() {
    // The shipped scenes name no preset: the default protocol.
    let standard = |b_tilde| Protocol {
        b_tilde,
        ..Preset::Standard.protocol()
    };
    let expected = [
        (
            "fig2-b1.toml",
            Scene {
                title: "Fig. 2(a): N = 3 mono, b_tilde = 1".into(),
                system: System::new(3, Sizes::Mono).unwrap(),
                protocol: standard(1.0),
                slice: fig2_slice(32),
                view: View::default(),
            },
        ),
        (
            "fig2-b0.1.toml",
            Scene {
                title: "Fig. 2(b): N = 3 mono, b_tilde = 0.1".into(),
                system: System::new(3, Sizes::Mono).unwrap(),
                protocol: standard(0.1),
                slice: fig2_slice(32),
                view: View::default(),
            },
        ),
        (
            "n4-bi.toml",
            Scene {
                title: "N = 4 bidisperse, free small disk, b_tilde = 1".into(),
                system: System::new(4, Sizes::Bi).unwrap(),
                protocol: standard(1.0),
                slice: Slice {
                    free: 0,
                    partners: vec![[0.7, 0.3], [0.3, 0.7], [0.75, 0.75]],
                    window: [0.0, 1.0, 0.0, 1.0],
                    width: 16,
                    height: 16,
                    nudges: 0,
                },
                view: View {
                    color: ColorMode::Microstate,
                    mark_rattlers: true,
                    show_filled: false,
                },
            },
        ),
    ];
    let mut names: Vec<String> = std::fs::read_dir(shipped_scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    let mut listed: Vec<&str> = expected.iter().map(|(name, _)| *name).collect();
    listed.sort();
    assert_eq!(names, listed, "a shipped scene without expected values");
    for (name, scene) in &expected {
        let loaded = Scene::load(&shipped_scenes_dir().join(name)).unwrap();
        assert_same_scene(&loaded, scene);
        assert_eq!(loaded.protocol.preset_name(), Some("standard"), "{name}");
        let (text, again) = save_and_reload(&loaded);
        assert_same_scene(&again, scene);
        assert!(text.contains("preset = \"standard\""), "{name}:\n{text}");
    }
}

#[test]
fn a_saved_scene_reads_like_a_written_one() {
    let scene = Scene::load(&shipped_scenes_dir().join("fig2-b0.1.toml")).unwrap();
    assert_eq!(
        scene.to_toml(),
        r#"# A basins scene (src/scene.rs). [protocol]: a preset, then b_tilde and
# every field whose value differs from the preset's.
title = "Fig. 2(b): N = 3 mono, b_tilde = 0.1"

[system]
n = 3
sizes = "mono"

[protocol]
preset = "standard"
b_tilde = 0.1

[slice]
free = 0
partners = [[0.2, 0.6], [0.45, 0.85]]
window = [0.0, 1.0, 0.0, 1.0]
width = 32
height = 32

[view]
color = "microstate"
mark_rattlers = false
"#
    );
}

/// The bug: `to_toml` wrote neither the preset nor confirm_k_tol,
/// saddle_retries and escape, so a `quick` scene came back as the reference
/// protocol at dt_tilde 0.2, with no jam confirmation and no saddle resolution.
#[test]
fn a_quick_scene_saved_as_the_explorer_saves_it_reloads_with_every_protocol_field() {
    let mut scene = Scene::load(&shipped_scenes_dir().join("fig2-b1.toml")).unwrap();
    for protocol in [
        Preset::Quick.protocol(),
        Protocol {
            b_tilde: 0.1,
            ..Preset::Quick.protocol()
        },
        Protocol {
            escape: 1e-9,
            ..Preset::Escape.protocol()
        },
    ] {
        scene.protocol = protocol;
        let (text, again) = save_and_reload(&scene);
        assert_same_scene(&again, &scene);
        let p = again.protocol;
        assert_eq!(
            (p.confirm_k_tol, p.saddle_retries, p.escape),
            (1e-25, SADDLE_RETRIES, protocol.escape)
        );
        assert_eq!((p.dphi, p.k_tol), (1e-3, 1e-20));
        assert_eq!(p.preset_name(), protocol.preset_name());
        assert!(
            text.contains("preset = \"quick\"") || text.contains("preset = \"escape\""),
            "{text}"
        );
    }
    assert_eq!(
        scene.protocol.preset_name(),
        None,
        "escape = 1e-9 is custom"
    );
}

/// Any positive finite `f64`, subnormals included, plus a few plain ones.
fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::POSITIVE | prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL,
        Just(1.0),
        Just(0.1),
        1e-3..10.0,
    ]
}

fn at_most(max: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(max),
        positive().prop_filter("<= max", move |v| *v <= max)
    ]
}

fn off_or(on: impl Strategy<Value = f64>) -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(-0.0), on]
}

/// A preset with random valid overrides of every field.
fn protocol() -> impl Strategy<Value = Protocol> {
    let reals = (
        prop::option::of(positive()),
        prop::option::of(at_most(DT_TILDE_MAX)),
        prop::option::of(at_most(0.1)),
        prop::option::of(positive()),
        prop::option::of(positive()),
        prop::option::of(off_or(at_most(ESCAPE_MAX))),
        prop::option::of(off_or(positive())),
    );
    let ints = (
        prop::option::of(prop_oneof![
            Just(1u64),
            Just(i64::MAX as u64),
            1..=i64::MAX as u64
        ]),
        prop::option::of(0..=4 * SADDLE_RETRIES),
        prop::option::of(any::<bool>()),
        prop::option::of(any::<bool>()),
        prop::option::of(any::<bool>()),
        prop::option::of(any::<bool>()),
    );
    (prop::sample::select(Preset::ALL), reals, ints).prop_map(
        |(
            preset,
            (b, dt, dphi, k, v, escape, confirm),
            (steps, retries, scaled, descent, fire, settle),
        )| {
            let base = preset.protocol();
            let saddle_retries = retries.unwrap_or(base.saddle_retries);
            let saddle_descent = descent.unwrap_or(base.saddle_descent) && saddle_retries > 0;
            Protocol {
                b_tilde: b.unwrap_or(base.b_tilde),
                dt_tilde: dt.unwrap_or(base.dt_tilde),
                dphi: dphi.unwrap_or(base.dphi),
                k_tol: k.unwrap_or(base.k_tol),
                v_tol: v.unwrap_or(base.v_tol),
                max_relax_steps: steps.unwrap_or(base.max_relax_steps),
                escape: escape.unwrap_or(base.escape),
                confirm_k_tol: confirm.unwrap_or(base.confirm_k_tol),
                saddle_retries,
                damping_scaled_k_tol: scaled.unwrap_or(base.damping_scaled_k_tol),
                // Descent needs a round to take, FIRE a descent
                // (`Protocol::validate`).
                saddle_descent,
                fire_resolution: fire.unwrap_or(base.fire_resolution) && saddle_descent,
                settle: settle.unwrap_or(base.settle) && saddle_descent,
            }
        },
    )
}

/// A coordinate in `[0, 1]`, the walls now and then.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![1 => Just(0.0), 1 => Just(1.0), 30 => 0.0..=1.0f64]
}

/// `[lo, hi]` with `lo < hi` in `[0, 1]`.
fn interval() -> impl Strategy<Value = [f64; 2]> {
    (coordinate(), coordinate())
        .prop_filter("a side of positive length", |(a, b)| a != b)
        .prop_map(|(a, b)| if a < b { [a, b] } else { [b, a] })
}

fn window() -> impl Strategy<Value = [f64; 4]> {
    prop_oneof![
        Just([0.0, 1.0, 0.0, 1.0]),
        (interval(), interval()).prop_map(|([x0, x1], [y0, y1])| [x0, x1, y0, y1]),
    ]
}

fn side() -> impl Strategy<Value = u32> {
    prop_oneof![Just(1), Just(MAX_SIDE), 1..=MAX_SIDE]
}

/// A random valid scene: any N, sizes, preset and overrides, slice and view.
fn scene() -> impl Strategy<Value = Scene> {
    (2usize..=100, any::<bool>())
        .prop_flat_map(|(n, bi)| {
            let sizes = if bi { Sizes::Bi } else { Sizes::Mono };
            let slice = (
                0..n,
                prop::collection::vec([coordinate(), coordinate()], n - 1),
                window(),
                side(),
                side(),
                prop_oneof![Just(0u32), 0..=basins::scene::MAX_NUDGES],
            );
            let view = (
                prop::sample::select(ColorMode::ALL),
                any::<bool>(),
                any::<bool>(),
            );
            (
                Just(System::new(n, sizes).unwrap()),
                protocol(),
                slice,
                view,
                any::<String>(),
            )
        })
        .prop_map(
            |(
                system,
                protocol,
                (free, partners, window, width, height, nudges),
                (color, mark, filled),
                title,
            )| {
                Scene {
                    title,
                    system,
                    protocol,
                    slice: Slice {
                        free,
                        partners,
                        window,
                        width,
                        height,
                        nudges,
                    },
                    view: View {
                        color,
                        mark_rattlers: mark,
                        show_filled: filled,
                    },
                }
            },
        )
        // Two partners on one corner: rare, and refused as it should be.
        .prop_filter("a valid scene", |scene| scene.check().is_ok())
}

proptest! {
    #![proptest_config(Config { cases: 512, ..Config::default() })]

    #[test]
    fn every_saved_scene_reloads_equal(scene in scene()) {
        let (text, again) = save_and_reload(&scene);
        prop_assert_eq!(&again, &scene, "saved text:\n{}", text);
        prop_assert_eq!(scene_bits(&again), scene_bits(&scene), "saved text:\n{}", text);
        if let Some(name) = scene.protocol.preset_name() {
            let line = format!("preset = \"{name}\"");
            prop_assert!(text.contains(&line), "{}", text);
        }
    }
}

/// Whatever `text` is, parsing it gives a checked scene that saves and reads
/// back equal, or an error that names the file and a line; never a panic.
fn parse_anything(text: &str) -> Result<bool, TestCaseError> {
    match Scene::parse(text, Path::new("fuzz.toml")) {
        Ok(scene) => {
            prop_assert!(scene.check().is_ok());
            let again = Scene::parse(&scene.to_toml(), Path::new("again.toml"));
            prop_assert!(again.is_ok(), "{:?}\nfrom:\n{}", again.err(), text);
            let again = again.unwrap();
            prop_assert_eq!(scene_bits(&again), scene_bits(&scene));
            prop_assert_eq!(again, scene);
            Ok(true)
        }
        Err(e) => {
            let message = e.to_string();
            prop_assert!(
                message.starts_with("fuzz.toml: line "),
                "{}\nfrom:\n{}",
                message,
                text
            );
            Ok(false)
        }
    }
}

/// Runs `cases` inputs through [`parse_anything`]; returns how many parsed.
fn fuzz<S: Strategy>(cases: u32, strategy: S, text: impl Fn(&S::Value) -> String) -> usize {
    common::fuzz::counted("scene text", cases, strategy, |input| {
        parse_anything(&text(&input))
    })
    .1
}

#[test]
fn random_bytes_never_panic() {
    fuzz(2000, prop::collection::vec(any::<u8>(), 0..600), |bytes| {
        String::from_utf8_lossy(bytes).into_owned()
    });
    // Text made of TOML's own characters reaches further than bytes.
    fuzz(2000, "[\\[\\]=\"'., a-z0-9_+\\-\n#]{0,300}", Clone::clone);
}

/// Edits of a valid scene text: bytes cut, tokens put in, lines repeated.
#[derive(Clone, Debug)]
enum Edit {
    Cut(usize, usize),
    Put(usize, &'static str),
    RepeatLine(usize, usize),
}

const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "[[",
    "\"",
    "'",
    ",",
    "\n",
    "#",
    ".",
    "0",
    "-1",
    "1e309",
    "-0.0",
    "nan",
    "inf",
    "9223372036854775808",
    "4294967296",
    "0.5",
    "1e-30",
    "true",
    " ",
    "é",
    "\u{0}",
    "preset = \"quick\"\n",
    "escape = 1e-9\n",
    "[protocol]\n",
    "[view]\n",
    "x = 1\n",
    "n = 100\n",
    "width = 8193\n",
];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1usize..12).prop_map(|(at, len)| Edit::Cut(at, len)),
        (any::<usize>(), prop::sample::select(TOKENS)).prop_map(|(at, t)| Edit::Put(at, t)),
        (any::<usize>(), any::<usize>()).prop_map(|(from, to)| Edit::RepeatLine(from, to)),
    ]
}

fn edited(text: &str, edits: &[Edit]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for edit in edits {
        let len = bytes.len().max(1);
        match *edit {
            Edit::Cut(at, n) => {
                let at = at % len;
                bytes.drain(at.min(bytes.len())..(at + n).min(bytes.len()));
            }
            Edit::Put(at, token) => {
                let at = (at % (len + 1)).min(bytes.len());
                bytes.splice(at..at, token.bytes());
            }
            Edit::RepeatLine(from, to) => {
                let lines: Vec<&[u8]> = bytes.split_inclusive(|&b| b == b'\n').collect();
                if lines.is_empty() {
                    continue;
                }
                let line = lines[from % lines.len()].to_vec();
                let to = to % lines.len();
                let mut out: Vec<u8> = lines[..to].concat();
                out.extend_from_slice(&line);
                out.extend(lines[to..].concat());
                bytes = out;
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn mutated_scenes_never_panic() {
    let mut texts: Vec<String> = ["fig2-b1.toml", "fig2-b0.1.toml", "n4-bi.toml"]
        .iter()
        .map(|name| std::fs::read_to_string(shipped_scenes_dir().join(name)).unwrap())
        .collect();
    let mut quick = Scene::load(&shipped_scenes_dir().join("n4-bi.toml")).unwrap();
    quick.protocol = Protocol {
        k_tol: 3e-22,
        ..Preset::Quick.protocol()
    };
    texts.push(quick.to_toml());
    texts.push(GOOD.to_string());
    let strategy = (
        prop::sample::select(texts),
        prop::collection::vec(edit(), 1..4),
    );
    let parsed = fuzz(4000, strategy, |(text, edits)| edited(text, edits));
    // Some edits leave a valid scene (a comment, a repeated blank line): the
    // round trip of those was checked too.
    assert!(parsed > 0, "no edited scene parsed");
}
