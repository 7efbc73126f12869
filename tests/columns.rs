//! The map CSV's columns are declared once (`basins::study::columns`): the
//! docs' table is generated from them (`BASINS_BLESS=1 cargo test --test
//! columns` rewrites it), and a written CSV has exactly their header and
//! as many fields a row. The Python arrays are checked against a CLI map by
//! `python/tests/test_columns.py`.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use basins::backend::{EngineRequest, select};
use basins::engine::Control;
use basins::model::classify::Catalogue;
use basins::model::{Preset, ProtocolEdit};
use basins::scene::{Scene, SceneEdit};
use basins::study::columns::{MAP_COLUMNS, csv_header, markdown_table};
use basins::study::map::compute_map;

const DOC: &str = "docs/cli.md";
const OPEN: &str = "<!-- <map-columns>";
const CLOSE: &str = "<!-- </map-columns> -->";

#[test]
fn the_docs_table_is_the_librarys() {
    let text = std::fs::read_to_string(Path::new(DOC)).unwrap();
    let start = text
        .find(OPEN)
        .expect("docs/cli.md has the map-columns block");
    let body_start = start + text[start..].find('\n').unwrap() + 1;
    let body_end = body_start + text[body_start..].find(CLOSE).expect("the block closes");
    let fresh = format!(
        "{}{}{}",
        &text[..body_start],
        markdown_table(),
        &text[body_end..]
    );
    if std::env::var_os("BASINS_BLESS").is_some() {
        std::fs::write(DOC, &fresh).unwrap();
        return;
    }
    assert!(
        fresh == text,
        "docs/cli.md's column table is not the library's: run BASINS_BLESS=1 cargo test --test columns"
    );
    // Every column is named in the docs, the CSV's spelling.
    for c in MAP_COLUMNS {
        assert!(text.contains(&format!("| `{}` |", c.name)), "{}", c.name);
    }
}

#[test]
fn a_written_csv_has_the_tables_header_and_fields() {
    let edit = SceneEdit {
        protocol: ProtocolEdit::preset(Preset::Fast),
        width: Some(3),
        height: Some(2),
        nudges: Some(1),
        ..SceneEdit::default()
    };
    let scene = edit.apply(&Scene::paper()).unwrap();
    let request = EngineRequest {
        backend: basins::backend::BackendChoice::Cpu,
        threads: Some(1),
        ..Default::default()
    };
    let engine = select(&request).unwrap().engine;
    let map = compute_map(
        &scene,
        engine.as_ref(),
        Catalogue::new(&scene.system),
        &Control {
            progress: &|_| {},
            cancel: &AtomicBool::new(false),
        },
    )
    .unwrap();
    let mut out = Vec::new();
    map.write_csv_to(&mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    let n = scene.system.n();
    assert_eq!(lines.next().unwrap(), csv_header(n));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 6);
    for (row, p) in rows.iter().zip(&map.pixels) {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), MAP_COLUMNS.len() + 2 * n, "{row}");
        // Finished, with nudges: every column has a value but n_rattlers
        // (set only for jammed runs).
        let named = |name: &str| fields[MAP_COLUMNS.iter().position(|c| c.name == name).unwrap()];
        assert_eq!(named("col"), p.col.to_string());
        assert_eq!(named("status"), p.run.as_ref().unwrap().status.name());
        assert_eq!(
            named("comp_steps"),
            p.run.as_ref().unwrap().compression_steps.to_string()
        );
        assert!(named("determined") == "0" || named("determined") == "1");
        assert_eq!(
            named("outcomes"),
            p.determinacy.unwrap().outcomes.to_string()
        );
        assert_eq!(named("computed"), "1");
    }
}

#[test]
fn the_header_is_the_format_files_on_disk_have() {
    // Readers (basins diff, scripts, old maps) know the columns by these
    // names in this order: the table must not rename or reorder them.
    assert_eq!(
        csv_header(2),
        "col,row,x0,y0,status,phi_j,v_per_n,comp_steps,md_steps,packing,polarization,permutation,microstate,n_rattlers,determined,outcomes,computed,fx0,fy0,fx1,fy1"
    );
}
