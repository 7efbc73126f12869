//! The folders are the architecture: every `crate::` path in a library
//! module must lead to the same layer or a lower one, and the layers within
//! one level import each other without circles. docs/layout.md
//! section states the same order; this test is what keeps it true.
//!
//! It reads the sources as text (every `crate::a::b` and `use crate::{a, ...}`
//! mention, comments and doc links excluded), so a new dependency that breaks
//! the layering fails here with the file and the path that broke it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first. A module may use its own layer and those
/// before it. `error`, `choice` and `output` are used by every layer.
const LAYERS: &[&[&str]] = &[
    &["error", "choice", "output"],
    &["model"],
    &["engine"],
    &["paint"],
    &["gpu"],
    &["scene"],
    &["backend"],
    &["study"],
    &["render"],
    &["plots"],
    &["explore"],
];

/// Modules of one layer that must not name each other at all.
const FORBIDDEN: &[(&str, &str, &str)] = &[
    (
        "engine",
        "gpu",
        "the engine trait's module never chooses GPU engines",
    ),
    ("model", "scene", "the model knows nothing of scene files"),
];

fn layer_of(module: &str) -> usize {
    LAYERS
        .iter()
        .position(|l| l.contains(&module))
        .unwrap_or_else(|| panic!("module `{module}` is in no layer of tests/layering.rs"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Top-level module of a file under `src/` (`src/study/map.rs` -> `study`);
/// `None` for the crate root and the binary.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    match first {
        "lib.rs" | "bin" => None,
        f => Some(f.trim_end_matches(".rs").to_string()),
    }
}

/// Code of a line without its `//` comment (doc comments included).
fn code(line: &str) -> &str {
    match line.find("//") {
        Some(i) => &line[..i],
        None => line,
    }
}

/// The top-level modules a source text names through `crate::`.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    let mut in_group = false;
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    for line in text.lines().map(code) {
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            if let Some(group) = rest.strip_prefix('{') {
                // `use crate::{a::X, b}`: every item of the group, maybe over lines.
                in_group = !group.contains('}');
                for item in group.split(',') {
                    let name = ident(item.trim());
                    if !name.is_empty() {
                        refs.insert(name);
                    }
                }
            } else {
                let name = ident(rest);
                if !name.is_empty() && name != "Result" && name != "BasinsError" && name != "Choice"
                {
                    refs.insert(name);
                }
            }
        }
        if in_group && !line.contains("crate::") {
            for item in line.split(',') {
                let name = ident(item.trim());
                if !name.is_empty() {
                    refs.insert(name);
                }
            }
            if line.contains('}') {
                in_group = false;
            }
        }
    }
    // Re-exports at the crate root used by every layer.
    refs.remove("Result");
    refs.remove("BasinsError");
    refs.remove("Choice");
    refs
}

#[test]
fn no_module_imports_a_higher_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut violations = Vec::new();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let Some(module) = module_of(&src, file) else {
            continue;
        };
        let text = std::fs::read_to_string(file).expect("a readable source file");
        for target in crate_refs(&text) {
            if target == module {
                continue;
            }
            graph
                .entry(module.clone())
                .or_default()
                .insert(target.clone());
            if layer_of(&target) > layer_of(&module) {
                violations.push(format!(
                    "{}: `{module}` (layer {}) uses `crate::{target}` (layer {})",
                    file.strip_prefix(&src).unwrap().display(),
                    layer_of(&module),
                    layer_of(&target)
                ));
            }
            if let Some((_, _, why)) = FORBIDDEN
                .iter()
                .find(|(from, to, _)| *from == module && *to == target)
            {
                violations.push(format!(
                    "{}: `{module}` uses `crate::{target}`: {why}",
                    file.strip_prefix(&src).unwrap().display()
                ));
            }
        }
    }
    assert!(
        violations.is_empty(),
        "layering broken:\n{}",
        violations.join("\n")
    );
    // The graph reaches every layer but the lowest: the scan is not blind.
    assert!(graph.get("study").is_some_and(|t| t.contains("model")));
    assert!(graph.get("gpu").is_some_and(|t| t.contains("engine")));
}

#[test]
fn the_scan_sees_every_form_of_crate_path() {
    let text = "use crate::model::Protocol;\nuse crate::{engine::Batch, paint};\nlet x = crate::study::map::f(); // crate::plots\nuse crate::{\n    gpu::GpuContext,\n    scene::Scene,\n};\n";
    let refs = crate_refs(text);
    let want: BTreeSet<String> = ["model", "engine", "paint", "study", "gpu", "scene"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(refs, want);
}

/// Within `study`, the submodules form no circle either.
#[test]
fn studies_import_each_other_without_circles() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/study");
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        if name == "mod" {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let mut targets = BTreeSet::new();
        for line in text.lines().map(code) {
            for prefix in ["crate::study::", "super::"] {
                let mut rest = line;
                while let Some(i) = rest.find(prefix) {
                    rest = &rest[i + prefix.len()..];
                    let t: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !t.is_empty() && t != name {
                        targets.insert(t);
                    }
                }
            }
        }
        edges.insert(name, targets);
    }
    // Depth-first search for a back edge.
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut cycle = path[i..].to_vec();
            cycle.push(n.to_string());
            return Some(cycle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for t in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(t, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in edges.keys() {
        if let Some(cycle) = visit(n, &edges, &mut Vec::new(), &mut done) {
            panic!("study modules import in a circle: {}", cycle.join(" -> "));
        }
    }
    assert!(edges.get("map").is_some_and(|t| t.contains("budget")));
}
