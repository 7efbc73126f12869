//! Basin maps end to end on the CPU engine: CSV layout, the shared catalogue,
//! interruption, a golden image, and the CLI's refusals.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use basins::engine::Control;
use basins::engine::cpu::CpuEngine;
use basins::model::classify::{Catalogue, Outcome};
use basins::paint::ColorMode;
use basins::render::figure;
use basins::scene::Scene;
use basins::study::map::{BasinMap, compute_map};

mod common;

use common::golden;

/// The Fig. 2 slice at `side x side` with a loose protocol (tests only).
fn small_fig2(side: u32) -> Scene {
    Scene {
        protocol: common::protocols::preview_coarse(),
        ..common::slice::paper(side)
    }
}

fn run(scene: &Scene, catalogue: Catalogue) -> BasinMap {
    common::with_quiet_control(|control| {
        compute_map(scene, &CpuEngine::default(), catalogue, control)
    })
    .unwrap()
}

#[test]
fn csv_has_the_documented_columns_and_one_row_per_pixel() {
    let scene = small_fig2(4);
    let map = run(&scene, Catalogue::new(&scene.system));
    let mut buf = Vec::new();
    map.write_csv_to(&mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "col,row,x0,y0,status,phi_j,v_per_n,comp_steps,md_steps,packing,polarization,permutation,microstate,n_rattlers,determined,outcomes,computed,fx0,fy0,fx1,fy1,fx2,fy2"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 16);
    // Row 0 is the top of the image: pixel (1, 0) starts at (0.375, 0.875).
    let r = &rows[1];
    assert_eq!((r[0], r[1], r[2], r[3]), ("1", "0", "0.375", "0.875"));
    for r in &rows {
        assert_eq!(r.len(), 23);
        // No nudges: no word on determinacy; every pixel ran.
        assert_eq!(&r[14..17], &["", "", "1"]);
        let status = r[4];
        let packing: i64 = r[9].parse().unwrap();
        if status == "jammed" && packing >= 0 {
            assert!((r[5].parse::<f64>().unwrap() - 0.6096448).abs() < 1e-6);
            let micro: i64 = r[12].parse().unwrap();
            assert!((0..24).contains(&micro));
        } else {
            assert_eq!(&r[9..13], &["-1", "-1", "-1", "-1"]);
        }
        // Partners 1 and 2 end near where the packing puts disks, inside the box.
        for c in &r[17..] {
            let v: f64 = c.parse().unwrap();
            assert!((0.0..=1.0).contains(&v));
        }
    }
}

/// Maps computed one after another with a saved-and-loaded catalogue agree on
/// packing and microstate numbers.
#[test]
fn catalogue_round_trips_and_keeps_numbers() {
    let scene = small_fig2(4);
    let first = run(&scene, Catalogue::new(&scene.system));
    let dir = tempdir();
    let path = dir.join("catalogue.json");
    first.catalogue.save(&path).unwrap();
    let loaded = Catalogue::load(&path).unwrap();
    assert_eq!(loaded, first.catalogue);
    let second = run(&scene, loaded);
    let ids = |m: &BasinMap| m.pixels.iter().map(|p| p.outcome).collect::<Vec<Outcome>>();
    assert_eq!(ids(&first), ids(&second));
    assert_eq!(
        second.catalogue.microstates.len(),
        first.catalogue.microstates.len()
    );
    assert!(Catalogue::load(&dir.join("missing.json")).is_err());
    std::fs::write(dir.join("bad.json"), "{").unwrap();
    let e = Catalogue::load(&dir.join("bad.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.json") && e.contains("catalogue"), "{e}");
}

/// A cancelled run keeps what finished and marks the rest "not run".
#[test]
fn interrupted_maps_keep_finished_pixels() {
    let scene = small_fig2(4);
    let cancel = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let progress = |k: usize| {
        if done.fetch_add(k, Ordering::SeqCst) + k >= 3 {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let map = compute_map(
        &scene,
        &CpuEngine {
            threads: Some(1),
            ..Default::default()
        },
        Catalogue::new(&scene.system),
        &control,
    )
    .unwrap();
    let finished = map.pixels.iter().filter(|p| p.run.is_some()).count();
    assert!((3..16).contains(&finished), "{finished}");
    let summary = map.summary();
    assert_eq!(summary.finished, finished);
    let mut buf = Vec::new();
    map.write_csv_to(&mut buf).unwrap();
    assert_eq!(
        String::from_utf8(buf).unwrap().matches("not-run").count(),
        16 - finished
    );
    let (field, palette, legend) = basins::render::paint_input(
        &map.scene,
        &map.catalogue,
        &map.pixels,
        ColorMode::Microstate,
    );
    let rgba = basins::paint::paint_pixels(&field, &palette);
    assert_eq!(rgba.len(), 16 * 4);
    assert!(legend.iter().any(|e| e.text.starts_with("not run")));
}

fn tempdir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "basins-test-{}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn rand_suffix() -> u64 {
    use std::time::{SystemTime, UNIX_EPOCH};
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// The figure's parts for a computed map, as `basins map` builds them but
/// with no title (it names the engine, which differs between machines).
fn figure_of(map: &BasinMap, scale: u32, title: &[String]) -> image::RgbaImage {
    let (field, palette, legend) = basins::render::paint_input(
        &map.scene,
        &map.catalogue,
        &map.pixels,
        ColorMode::Microstate,
    );
    let rgba = basins::paint::paint_pixels(&field, &palette);
    let phi = figure::partner_phi(map).map(|(phi, _)| phi);
    let partners = figure::partners(&map.scene, phi);
    let legend = figure::legend_rows(&map.scene, &map.pixels, legend);
    figure::compose(&figure::FigureParts {
        hatch: &[],
        lighten: &[],
        rgba: &rgba,
        width: map.scene.slice.width,
        height: map.scene.slice.height,
        scale,
        window: map.scene.slice.window,
        partners: &partners,
        title,
        legend: &legend,
        caption: &[],
    })
    .unwrap()
}

/// The Fig. 2 slice at 8 x 8 looks as it did when blessed (by eye: axes
/// 0.0 to 1.0 on both sides, four polarization hues in large basins, the two
/// partners as numbered rings to scale, a legend of seven microstates each
/// with a thumbnail of three disks, then "unstable" and "failed").
#[test]
fn fig2_8x8_matches_its_golden_image() {
    let scene = small_fig2(8);
    let map = run(&scene, Catalogue::new(&scene.system));
    let img = figure_of(&map, 8, &[]);
    // Text is antialiased by the system's font rasterizer: a little slack.
    golden::assert_golden(&img, &golden::golden_path("fig2-8x8.png"), 24, 40);
}

/// The map's pixels appear in the figure exactly: every map pixel is a
/// `scale x scale` block of its painted colour (nearest neighbour, no
/// smoothing), found at one offset.
#[test]
fn the_figure_shows_the_painted_pixels_exactly() {
    let scene = small_fig2(4);
    let map = run(&scene, Catalogue::new(&scene.system));
    let (field, palette, legend) = basins::render::paint_input(
        &map.scene,
        &map.catalogue,
        &map.pixels,
        ColorMode::Microstate,
    );
    let rgba = basins::paint::paint_pixels(&field, &palette);
    let scale = 5;
    let img = figure::compose(&figure::FigureParts {
        hatch: &[],
        lighten: &[],
        rgba: &rgba,
        width: 4,
        height: 4,
        scale,
        window: map.scene.slice.window,
        partners: &[],
        title: &["a title".to_string()],
        legend: &figure::legend_rows(&map.scene, &map.pixels, legend),
        caption: &[],
    })
    .unwrap();
    let matches_at = |ox: u32, oy: u32| {
        (0..4 * scale).all(|y| {
            (0..4 * scale).all(|x| {
                let i = (((y / scale) * 4 + x / scale) * 4) as usize;
                img.get_pixel(ox + x, oy + y).0[..3] == rgba[i..i + 3]
            })
        })
    };
    let found: Vec<(u32, u32)> = (0..img.height() - 4 * scale)
        .flat_map(|oy| (0..img.width() - 4 * scale).map(move |ox| (ox, oy)))
        .filter(|&(ox, oy)| matches_at(ox, oy))
        .collect();
    assert_eq!(found.len(), 1, "{found:?}");
}

/// Nothing is clipped: with a title far wider than the map, every inked
/// pixel stays inside the margins, and the title wraps rather than widening
/// the figure without bound.
#[test]
fn long_titles_wrap_and_nothing_touches_the_edges() {
    let scene = small_fig2(4);
    let map = run(&scene, Catalogue::new(&scene.system));
    let long = "a very long title line ".repeat(12);
    let short = figure_of(&map, 4, &["short".to_string()]);
    let wrapped = figure_of(&map, 4, &[long.clone(), long]);
    // Titles wrap to the figure's width, or to 420 px where it is narrower.
    assert!(
        wrapped.width() <= short.width().max(420 + 2 * 12),
        "{} vs {}",
        wrapped.width(),
        short.width()
    );
    assert!(
        wrapped.height() > short.height() + 4 * 17,
        "{}",
        wrapped.height()
    );
    for img in [&short, &wrapped] {
        let (w, h) = img.dimensions();
        for (x, y, p) in img.enumerate_pixels() {
            let inked = p.0[..3].iter().any(|&c| c < 200);
            let edge = x < 4 || y < 4 || x >= w - 4 || y >= h - 4;
            assert!(!(inked && edge), "ink at ({x}, {y}) of {w} x {h}");
        }
    }
}

fn basins_cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cli_refuses_bad_input_with_a_clear_message() {
    let out = basins_cli(&["map", "--n", "101", "--backend", "cpu", "-o", "/dev/null"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("N = 101") && err.contains("2 <= N <= 100"),
        "{err}"
    );

    let out = basins_cli(&["map", "--n", "4", "--backend", "cpu"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--partner"));

    let out = basins_cli(&["map", "--b-tilde", "NaN", "--backend", "cpu"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("b_tilde"));

    let out = basins_cli(&["map", "--partner", "0.2,nan", "--partner", "0.4,0.4"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a finite number"));

    let dir = tempdir();
    let scene = dir.join("broken.toml");
    std::fs::write(&scene, "[system]\nn = 3\nsizes = \"mono\"\n[slice]\nfree = 9\npartners = [[0.1, 0.1], [0.2, 0.2]]\nwidth = 4\nheight = 4\n").unwrap();
    let out = basins_cli(&["map", scene.to_str().unwrap(), "--backend", "cpu"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.toml") && err.contains("line 5") && err.contains("slice.free"),
        "{err}"
    );
}

/// `basins map` writes a PNG and a CSV with one row per pixel.
#[test]
fn cli_map_writes_png_and_csv() {
    let dir = tempdir();
    let png = dir.join("m.png");
    let csv = dir.join("m.csv");
    let out = basins_cli(&[
        "map",
        "--width",
        "3",
        "--height",
        "2",
        "--preset",
        "preview",
        "--dphi",
        "3e-3",
        "--backend",
        "cpu",
        "-o",
        png.to_str().unwrap(),
        "--data",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap();
    assert!(img.width() > 3 * 100);
    let text = std::fs::read_to_string(&csv).unwrap();
    // Five `# ` lines state the system, protocol, precision, backend and
    // error budget.
    let comments: Vec<&str> = text.lines().filter(|l| l.starts_with("# ")).collect();
    assert_eq!(comments.len(), 5, "{text}");
    assert!(comments[0].starts_with("# system: N = "), "{}", comments[0]);
    assert!(comments[1].contains("preview") || comments[1].contains("custom"));
    assert!(comments[4].contains("expected error"), "{}", comments[4]);
    assert_eq!(text.lines().filter(|l| !l.starts_with('#')).count(), 7);
}

#[test]
fn a_preset_keeps_the_scenes_damping() {
    let dir = std::env::temp_dir().join(format!("basins-preset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("b01.csv");
    let scene = basins::scene::shipped_scenes_dir().join("fig2-b0.1.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_basins"))
        .arg("map")
        .arg(&scene)
        .args([
            "--preset",
            "quick",
            "--width",
            "2",
            "--height",
            "1",
            "--backend",
            "cpu",
        ])
        .arg("-o")
        .arg(dir.join("b01.png"))
        .arg("--data")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let protocol = text.lines().find(|l| l.starts_with("# protocol:")).unwrap();
    assert!(protocol.contains("quick (b_tilde=0.1,"), "{protocol}");
    std::fs::remove_dir_all(&dir).ok();
}

mod boundary_refinement {
    use super::*;
    use basins::model::Preset;
    use basins::study::map::{MapRun, compute_map_resumable};
    use basins::study::refine::Refine;

    fn quick_fig2(side: u32) -> Scene {
        let mut s = common::slice::paper(side);
        s.protocol = Preset::Quick.protocol();
        s
    }

    fn refined(scene: &Scene, records: Option<&std::path::Path>) -> BasinMap {
        common::with_quiet_control(|control| {
            compute_map_resumable(
                scene,
                &CpuEngine::default(),
                Catalogue::new(&scene.system),
                control,
                &MapRun {
                    records,
                    batch: 64,
                    refine: Refine::Boundary,
                    ..Default::default()
                },
            )
        })
        .unwrap()
    }

    #[test]
    fn filled_pixels_are_marked_and_agree_with_the_full_map() {
        let scene = quick_fig2(24);
        let full = run(&scene, Catalogue::new(&scene.system));
        let map = refined(&scene, None);
        let s = map.summary();
        assert_eq!(s.finished, 576, "every pixel computed or filled");
        assert!(s.computed < 576 * 4 / 5, "{} of 576 run", s.computed);
        assert_eq!(s.computed, map.pixels.iter().filter(|p| !p.filled).count());
        // Label-free: a filled pixel's final configuration against the full map's.
        use basins::study::diff::{DiffSide, diff};
        let d = diff(
            &DiffSide::of_map("full", &full),
            &DiffSide::of_map("boundary", &map),
        )
        .unwrap();
        for (k, p) in map.pixels.iter().enumerate() {
            if !p.filled {
                // A computed pixel is the full map's run, bit for bit.
                assert_eq!(p.run, full.pixels[k].run, "pixel {k}");
            }
        }
        assert!(
            d.changed.count <= 576 / 50,
            "{} filled pixels differ from the full map",
            d.changed.count
        );
        // The CSV says which pixels ran.
        let mut buf = Vec::new();
        map.write_csv_to(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let at = header.iter().position(|c| *c == "computed").unwrap();
        let ran = text
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(at) == Some("1"))
            .count();
        assert_eq!(ran, s.computed);
    }

    #[test]
    fn a_boundary_map_resumes_to_the_same_csv() {
        let scene = quick_fig2(12);
        let dir = std::env::temp_dir().join(format!("basins-refine-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("map.jsonl");
        let _ = std::fs::remove_file(&path);
        let whole = refined(&scene, None);
        refined(&scene, Some(&path));
        let text = std::fs::read_to_string(&path).unwrap();
        let kept: Vec<&str> = text.lines().take(20).collect();
        std::fs::write(&path, kept.join("\n") + "\n").unwrap();
        let resumed = refined(&scene, Some(&path));
        let csv = |m: &BasinMap| {
            let mut b = Vec::new();
            m.write_csv_to(&mut b).unwrap();
            b
        };
        assert_eq!(csv(&resumed), csv(&whole));
        std::fs::remove_dir_all(&dir).ok();
    }
}
