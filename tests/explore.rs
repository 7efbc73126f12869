//! The explorer without a window: the session's refinement against
//! `basins map`, and the egui app driven headlessly by egui_kittest (a slider
//! changes the protocol the engine gets; dragging a partner recomputes).
#![cfg(feature = "explorer")]

use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use basins::engine::cpu::CpuEngine;
use basins::engine::{Control, Engine};
use basins::explore::app::{pan_window_by_pixels, zoom_window_by_three};
use basins::explore::session::{Session, Wake};
use basins::explore::{ExploreOptions, ExplorerApp};
use basins::model::classify::Catalogue;
use basins::scene::Scene;
use basins::study::map::{MapRun, compute_map, compute_map_resumable};
use basins::study::refine::Refine;
use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

mod common;

use common::recording::{RecordedBatch, RecordingEngine};
use common::slice::paper as fig2;

/// Generous bound on waiting for a few tiny maps (never a timing assertion:
/// it only turns a hang into a failure).
const PATIENCE: Duration = Duration::from_secs(300);

fn cpu() -> Box<dyn Engine + Send> {
    Box::new(CpuEngine::default())
}

fn noop() -> Wake {
    Wake::none()
}

#[test]
fn a_refined_map_exports_exactly_what_basins_map_writes() {
    let scene = fig2(6);
    let mut session = Session::new(scene.clone(), cpu(), 8, noop()).unwrap();
    session.run_to_end(PATIENCE).unwrap();
    let ours = session.map_for_export();

    let progress = |_: usize| {};
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let engine = CpuEngine::default();
    let theirs = compute_map(&scene, &engine, Catalogue::new(&scene.system), &control).unwrap();

    let mut a = Vec::new();
    let mut b = Vec::new();
    ours.write_csv_to(&mut a).unwrap();
    theirs.write_csv_to(&mut b).unwrap();
    assert_eq!(String::from_utf8(a).unwrap(), String::from_utf8(b).unwrap());
    let png_a = basins::render::figure::map_figure(
        &ours,
        &basins::paint::CpuPainter,
        None,
        basins::model::Precision::F64,
    )
    .unwrap();
    let png_b = basins::render::figure::map_figure(
        &theirs,
        &basins::paint::CpuPainter,
        None,
        basins::model::Precision::F64,
    )
    .unwrap();
    assert_eq!(png_a.dimensions(), png_b.dimensions());
    assert!(png_a == png_b, "explorer PNG differs from basins map's");
}

/// `basins map --refine boundary` of `scene`, as CSV text.
fn boundary_map_csv(scene: &Scene) -> String {
    let progress = |_: usize| {};
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let run = MapRun {
        refine: Refine::Boundary,
        ..MapRun::default()
    };
    let map = compute_map_resumable(
        scene,
        &CpuEngine::default(),
        Catalogue::new(&scene.system),
        &control,
        &run,
    )
    .unwrap();
    let mut out = Vec::new();
    map.write_csv_to(&mut out).unwrap();
    String::from_utf8(out).unwrap()
}

fn csv_of(session: &Session) -> String {
    let mut out = Vec::new();
    session.map_for_export().write_csv_to(&mut out).unwrap();
    String::from_utf8(out).unwrap()
}

/// The explorer's default, boundary refinement, runs the pixels `basins map
/// --refine boundary` runs and fills the rest from the same borders: the
/// two CSVs (with the `computed` column) are the same text.
#[test]
fn boundary_refinement_in_the_explorer_is_basins_maps() {
    let scene = fig2(20);
    let mut session =
        Session::with_refine(scene.clone(), cpu(), 8, noop(), Refine::Boundary).unwrap();
    session.run_to_end(PATIENCE).unwrap();
    let p = session.progress();
    assert!(p.done && p.finished == 400, "{p:?}");
    assert!(p.computed < 400, "nothing was filled: {p:?}");
    assert_eq!(csv_of(&session), boundary_map_csv(&scene));
    // The map on screen marks the filled pixels.
    let shown = session.display_pixels();
    assert_eq!(shown.iter().filter(|r| r.filled).count(), 400 - p.computed);
}

/// A pan by whole pixels and a zoom by 3 on the pixel grid keep the pixels
/// whose start is still a start, and the finished map is the one computed
/// from scratch on the new window.
#[test]
fn a_pan_or_zoom_on_the_grid_reuses_the_pixels_computed() {
    let mut scene = fig2(9);
    // Inside the box, with room to pan left.
    scene.slice.window = [0.3, 0.75, 0.05, 0.5];
    let mut session = Session::new(scene.clone(), cpu(), 8, noop()).unwrap();
    session.run_to_end(PATIENCE).unwrap();
    let w = scene.slice.window;
    let pitch = (w[1] - w[0]) / 9.0;
    let mut panned = scene.clone();
    panned.slice.window = pan_window_by_pixels(w, [2.0 * pitch, 0.0], 9, 9);
    assert!(session.set_scene(panned.clone()).unwrap());
    // Content moved two columns right: 7 of 9 columns are still in view.
    assert_eq!(session.reused(), 7 * 9);
    session.run_to_end(PATIENCE).unwrap();
    let fresh = |scene: &Scene| {
        let mut s = Session::new(scene.clone(), cpu(), 8, noop()).unwrap();
        s.run_to_end(PATIENCE).unwrap();
        s
    };
    // Numbered as `basins map` numbers them (a fresh catalogue in pixel
    // order), so that two sessions' labels compare.
    let keys = |s: &Session| -> Vec<u64> {
        s.map_for_export()
            .pixels
            .iter()
            .map(|r| r.outcome.key())
            .collect()
    };
    assert_eq!(keys(&session), keys(&fresh(&panned)));
    let mut zoomed = panned.clone();
    let at = [0.5 * (panned.slice.window[0] + panned.slice.window[1]), 0.3];
    zoomed.slice.window = zoom_window_by_three(panned.slice.window, at, 9, 9, true).unwrap();
    session.set_scene(zoomed.clone()).unwrap();
    assert_eq!(session.reused(), 3 * 3);
    session.run_to_end(PATIENCE).unwrap();
    assert_eq!(keys(&session), keys(&fresh(&zoomed)));
}

#[test]
fn an_edit_cancels_stale_work_and_restarts_coarse() {
    let scene = fig2(32);
    let log: Arc<Mutex<Vec<RecordedBatch>>> = Default::default();
    let engine = RecordingEngine {
        inner: cpu(),
        log: Arc::clone(&log),
    };
    let mut session = Session::new(scene.clone(), Box::new(engine), 4, noop()).unwrap();
    // The first pass is 4x4 samples of the 32x32 map: chunks of 4 pixels,
    // all on multiples of 8.
    while session.progress().finished < 4 {
        session.poll_blocking(Duration::from_millis(200));
    }
    assert_eq!(session.progress().block, 8);
    let mut edited = scene.clone();
    edited.protocol.b_tilde = 0.1;
    let before = session.generation();
    assert!(session.set_scene(edited).unwrap());
    assert_eq!(session.generation(), before + 1);
    assert_eq!(session.progress().finished, 0, "stale pixels were kept");
    // The edit reaches the engine: a batch with the new damping.
    let deadline = Instant::now() + PATIENCE;
    while !log
        .lock()
        .unwrap()
        .iter()
        .any(|b| b.protocol.b_tilde == 0.1)
    {
        assert!(
            Instant::now() < deadline,
            "the edit never reached the engine"
        );
        session.poll_blocking(Duration::from_millis(100));
    }
    // A view-only change does not recompute.
    let mut view_only = session.scene().clone();
    view_only.view.color = basins::paint::ColorMode::Steps;
    assert!(!session.set_scene(view_only).unwrap());
    assert_eq!(session.generation(), before + 1);
    // A bad scene is refused and changes nothing.
    let mut bad = session.scene().clone();
    bad.slice.partners[0] = [2.0, 0.5];
    assert!(session.set_scene(bad).is_err());
    assert_eq!(session.scene().slice.partners[0], [0.2, 0.6]);
}

/// The app on a recording CPU engine, driven by kittest at a window's size.
fn harness(
    scene: Scene,
) -> (
    Harness<'static, ExplorerApp>,
    Arc<Mutex<Vec<RecordedBatch>>>,
) {
    let log: Arc<Mutex<Vec<RecordedBatch>>> = Default::default();
    let engine = RecordingEngine {
        inner: cpu(),
        log: Arc::clone(&log),
    };
    let app = ExplorerApp::with_engine(
        scene,
        ExploreOptions::default(),
        Box::new(engine),
        8,
        None,
        None,
    )
    .unwrap();
    let harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .build_ui_state(|ui, app: &mut ExplorerApp| app.show(ui), app);
    (harness, log)
}

fn wait_for(
    harness: &mut Harness<'static, ExplorerApp>,
    what: &str,
    done: impl Fn(&ExplorerApp) -> bool,
) {
    let deadline = Instant::now() + PATIENCE;
    while !done(harness.state()) {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
        harness.step();
    }
}

#[test]
fn the_damping_slider_sets_the_protocol_the_engine_gets() {
    let (mut harness, log) = harness(fig2(4));
    harness.step();
    harness
        .get_by_role_and_label(egui::Role::Slider, "b_tilde (damping)")
        .set_value_accesskit(0.1);
    harness.step();
    harness.step();
    let b = harness.state().session.scene().protocol.b_tilde;
    assert!((b - 0.1).abs() < 1e-12, "slider gave b_tilde = {b}");
    wait_for(&mut harness, "a batch at b_tilde 0.1", |_| {
        log.lock()
            .unwrap()
            .iter()
            .any(|batch| (batch.protocol.b_tilde - 0.1).abs() < 1e-12)
    });
    wait_for(&mut harness, "the map at b_tilde 0.1", |app| {
        app.session.progress().done
    });
    // Every pixel of the finished map ran with the new damping.
    let scene = harness.state().session.scene().clone();
    let n = scene.system.n();
    let fresh: usize = log
        .lock()
        .unwrap()
        .iter()
        .filter(|batch| (batch.protocol.b_tilde - 0.1).abs() < 1e-12)
        .map(|batch| batch.initial.len() / (2 * n))
        .sum();
    assert!(fresh >= scene.slice.pixels());
}

#[test]
fn dragging_a_partner_recomputes_the_slice() {
    let (mut harness, log) = harness(fig2(4));
    harness.step();
    harness.step();
    let start = harness
        .state()
        .partner_screen_pos(0)
        .expect("partner 0 is on the map");
    let target = harness.state().box_to_screen([0.3, 0.5]).unwrap();
    let generation = harness.state().session.generation();
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    for k in 1..=4 {
        let f = k as f32 / 4.0;
        harness.hover_at(start + (target - start) * f);
        harness.step();
    }
    harness.drop_at(target);
    harness.step();
    harness.step();
    let app = harness.state();
    assert_eq!(app.session.generation(), generation + 1, "no recompute");
    let moved = app.session.scene().slice.partners[0];
    assert!(
        (moved[0] - 0.3).abs() < 0.02 && (moved[1] - 0.5).abs() < 0.02,
        "partner 0 is at {moved:?}"
    );
    // The engine gets initial conditions with the partner (label 1) at its
    // new place.
    wait_for(&mut harness, "a batch with the moved partner", |_| {
        log.lock().unwrap().iter().any(|batch| {
            batch
                .initial
                .chunks(2 * batch.n)
                .all(|ic| ic[2] == moved[0] && ic[3] == moved[1])
        })
    });
}

#[test]
fn a_clicked_pixel_replays_its_trajectory() {
    let (mut harness, _log) = harness(fig2(4));
    wait_for(&mut harness, "the 4x4 map", |app| {
        app.session.progress().done
    });
    let scene = harness.state().session.scene().clone();
    let start = scene.slice.pixel_start(1, 2);
    let pos = harness.state().box_to_screen(start).unwrap();
    harness.hover_at(pos);
    harness.step();
    harness.get_by_label("Pixel").hover();
    harness.hover_at(pos);
    harness.step();
    harness.event(egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    harness.step();
    harness.event(egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    harness.step();
    let map_run = harness
        .state()
        .session
        .pixel(1, 2)
        .and_then(|p| p.run.clone())
        .unwrap();
    let replay = harness.state_mut().wait_replay().expect("a replay").clone();
    assert_eq!(replay.result, map_run, "the replay ended elsewhere");
    assert_eq!(
        replay.frames[0].positions,
        scene.slice.initial_condition(start)
    );
    assert!(replay.frames.len() > 100);
    harness.step();
}

#[test]
fn a_scene_saved_from_the_app_loads_back() {
    let (mut harness, _log) = harness(fig2(4));
    harness.step();
    let dir = std::env::temp_dir().join(format!("basins-explore-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("saved.toml");
    harness.state_mut().scene_path = path.display().to_string();
    harness.step();
    harness.get_by_label("save scene").click();
    harness.step();
    harness.step();
    let saved = Scene::load(Path::new(&path)).unwrap();
    assert_eq!(saved.slice, harness.state().session.scene().slice);
    assert_eq!(saved.protocol, harness.state().session.scene().protocol);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_nudges_slider_runs_nudged_copies_and_judges_every_pixel() {
    let (mut harness, log) = harness(fig2(3));
    harness.step();
    harness
        .get_by_role_and_label(egui::Role::Slider, "nudges per pixel")
        .set_value_accesskit(2.0);
    harness.step();
    harness.step();
    assert_eq!(harness.state().session.scene().slice.nudges, 2);
    wait_for(&mut harness, "the nudged map", |app| {
        app.session.progress().done
    });
    let app = harness.state();
    assert!(
        app.session
            .finished_pixels()
            .all(|p| p.determinacy.is_some())
    );
    // Every batch of the nudged generation holds 3 runs per pixel.
    let n = app.session.scene().system.n();
    let runs: usize = log
        .lock()
        .unwrap()
        .iter()
        .skip_while(|b| b.initial.len() % (3 * 2 * n) != 0)
        .map(|b| b.initial.len() / (2 * n))
        .sum();
    assert!(runs >= 3 * 9, "{runs} runs for 9 nudged pixels");
}

#[test]
fn a_pinned_map_shows_what_a_new_damping_changed() {
    let scene = fig2(4);
    let (mut harness, _log) = harness(scene.clone());
    wait_for(&mut harness, "the first map", |app| {
        app.session.progress().done
    });
    harness.step();
    harness.get_by_label("pin this map").click();
    harness.step();
    harness
        .get_by_role_and_label(egui::Role::Slider, "b_tilde (damping)")
        .set_value_accesskit(0.1);
    harness.step();
    harness.step();
    wait_for(&mut harness, "the map at b_tilde 0.1", |app| {
        app.session.progress().done
    });
    harness.step();
    harness.step();
    let shown = harness
        .state()
        .pinned_diff()
        .expect("a diff against the pinned map")
        .clone();
    // The same as `basins diff` of the two maps computed apart (at the
    // damping the slider set, to the last bit).
    let b_now = harness.state().session.scene().protocol.b_tilde;
    let map_at = |b: f64| {
        let mut s = scene.clone();
        s.protocol.b_tilde = b;
        common::with_quiet_control(|c| {
            compute_map(&s, &CpuEngine::default(), Catalogue::new(&s.system), c)
        })
        .unwrap()
    };
    use basins::study::diff::{DiffSide, diff};
    let expected = diff(
        &DiffSide::of_map("b1", &map_at(1.0)),
        &DiffSide::of_map("b0.1", &map_at(b_now)),
    )
    .unwrap();
    assert_eq!(shown.compared, 16);
    assert_eq!(shown.classes, expected.classes);
}

#[test]
fn compare_b_tilde_pins_the_first_map_and_moves_to_the_other_damping() {
    let app = ExplorerApp::with_engine(
        fig2(3),
        ExploreOptions {
            compare_b_tilde: Some(0.1),
            ..Default::default()
        },
        cpu(),
        8,
        None,
        None,
    )
    .unwrap();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .build_ui_state(|ui, app: &mut ExplorerApp| app.show(ui), app);
    wait_for(&mut harness, "the map at the other damping", |app| {
        app.session.scene().protocol.b_tilde == 0.1 && app.session.progress().done
    });
    harness.step();
    harness.step();
    let d = harness
        .state()
        .pinned_diff()
        .expect("the first map is pinned");
    assert_eq!(d.compared, 9);
    assert_eq!(d.unchanged.count + d.changed.count, 9);
}

/// The side panel's protocol fields are the protocol's table: a control
/// per row, an accepted edit reaches the engine, a refused one says why
/// and changes nothing.
#[test]
fn the_protocol_fields_are_controls_made_from_the_table() {
    use basins::model::protocol::{FIELDS, Kind};
    let (mut harness, log) = harness(fig2(4));
    harness.step();
    harness.get_by_label("protocol fields").click_accesskit();
    harness.step();
    harness.step();
    for field in FIELDS {
        let role = match field.kind() {
            Kind::Switch => egui::Role::CheckBox,
            _ => egui::Role::TextInput,
        };
        harness.get_by_role_and_label(role, field.name);
    }
    let edit = |harness: &mut Harness<'static, ExplorerApp>, name: &str, text: &str| {
        harness
            .get_by_role_and_label(egui::Role::TextInput, name)
            .focus();
        harness.step();
        harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        harness.step();
        harness
            .get_by_role_and_label(egui::Role::TextInput, name)
            .type_text(text);
        harness.step();
        harness.key_press(egui::Key::Enter);
        harness.step();
        harness.step();
    };
    edit(&mut harness, "k_tol", "3e-21");
    let protocol = harness.state().session.scene().protocol;
    assert_eq!(protocol.k_tol, 3e-21);
    assert_eq!(protocol.preset_name(), None, "an edited field: custom");
    wait_for(&mut harness, "a batch at k_tol 3e-21", |_| {
        log.lock()
            .unwrap()
            .iter()
            .any(|batch| batch.protocol.k_tol == 3e-21)
    });
    edit(&mut harness, "dt_tilde", "0.7");
    assert_eq!(
        harness.state().session.scene().protocol.dt_tilde,
        protocol.dt_tilde
    );
    harness.get_by_label_contains("dt_tilde = 0.7 is above 0.5");
    harness
        .get_by_role_and_label(egui::Role::CheckBox, "settle")
        .click_accesskit();
    harness.step();
    harness.step();
    assert!(!harness.state().session.scene().protocol.settle);
}

/// The series panel: "compute series" runs the scene at every damping as one
/// background task, and the play control shows exactly the movie's frames of
/// `basins continue` (computed once; choosing a frame runs nothing).
#[test]
fn the_series_panel_plays_the_frames_of_basins_continue() {
    use basins::render::series::movie_frames;
    use basins::study::continuation::fractions::Fractions;
    use basins::study::continuation::{SeriesRun, Vary, compute_map_series};
    let scene = fig2(4);
    let (mut harness, log) = harness(scene.clone());
    wait_for(&mut harness, "the first map", |app| {
        app.session.progress().done
    });
    let batches = log.lock().unwrap().len();
    harness.get_by_label("compute series").click();
    harness.step();
    wait_for(&mut harness, "the series' four frames", |app| {
        app.series_state().0 == 4
    });
    // Computed by the task's own engine, not the map's.
    assert_eq!(log.lock().unwrap().len(), batches);
    let vary = Vary::parse(basins::explore::app::DEFAULT_SERIES).unwrap();
    let series = common::with_quiet_control(|control| {
        compute_map_series(
            &scene,
            &vary,
            &CpuEngine::default(),
            Catalogue::new(&scene.system),
            control,
            &SeriesRun::default(),
        )
    })
    .unwrap();
    let fractions = Fractions::of(&series.series());
    let frames = movie_frames(&series, &fractions, &basins::paint::CpuPainter, Some(80)).unwrap();
    for (k, frame) in frames.iter().enumerate() {
        harness.state_mut().series_show(k);
        harness.step();
        assert_eq!(harness.state().series_state().1, Some(k));
        assert!(
            harness.state().series_frame(k) == Some(frame.as_raw().as_slice()),
            "frame {k} is not the movie's"
        );
    }
}
