//! The folders are the architecture: every `crate::` path in a library
//! module must lead to the same layer or a lower one, and the layers within
//! one level import each other without circles. docs/layout.md
//! section states the same order; this test is what keeps it true.
//!
//! It reads the sources as text (every `crate::a::b` and `use crate::{a, ...}`
//! mention, comments and doc links excluded), so a new dependency that breaks
//! the layering fails here with the file and the path that broke it.
//!
//! Below the layers, every file of `src/` is a node of one import graph
//! (`use` trees and `crate::`/`super::`/`self::` paths, resolved through
//! re-exports to the file that defines the item); a circle anywhere in it
//! fails, named file by file. And no function in `src/study` may grow past
//! 100 lines: a study is a list of named steps.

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

/// The source files of `src/`, by path relative to `src/`, comments removed.
fn sources() -> BTreeMap<PathBuf, String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files
        .into_iter()
        .map(|f| {
            let text = std::fs::read_to_string(&f).expect("a readable source file");
            (
                f.strip_prefix(&src).unwrap().to_path_buf(),
                without_comments(&text),
            )
        })
        .collect()
}

/// The text without `//` and `/* */` comments (string contents are kept;
/// no source here puts `//` inside a string that names a path).
fn without_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut block = 0usize;
    for line in text.lines() {
        let mut rest = line;
        loop {
            if block > 0 {
                match (rest.find("/*"), rest.find("*/")) {
                    (Some(o), Some(c)) if o < c => {
                        block += 1;
                        rest = &rest[o + 2..];
                    }
                    (_, Some(c)) => {
                        block -= 1;
                        rest = &rest[c + 2..];
                    }
                    _ => break,
                }
            } else {
                let line_at = rest.find("//");
                match rest.find("/*") {
                    Some(o) if line_at.is_none_or(|l| o < l) => {
                        out.push_str(&rest[..o]);
                        block = 1;
                        rest = &rest[o + 2..];
                    }
                    _ => {
                        out.push_str(&rest[..line_at.unwrap_or(rest.len())]);
                        break;
                    }
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The module tree of the sources: which file is the module of a folder.
struct Tree<'a> {
    files: &'a BTreeMap<PathBuf, String>,
}

impl Tree<'_> {
    /// The folder a module's children live in: `a/mod.rs` and `a.rs` -> `a/`.
    fn children_dir(file: &Path) -> PathBuf {
        let name = file.file_name().unwrap().to_str().unwrap();
        let parent = file.parent().unwrap().to_path_buf();
        match name {
            "mod.rs" | "lib.rs" | "main.rs" => parent,
            _ => parent.join(name.trim_end_matches(".rs")),
        }
    }

    /// The file of the child module `name` of `module`.
    fn child(&self, module: &Path, name: &str) -> Option<PathBuf> {
        let dir = Self::children_dir(module);
        [
            dir.join(format!("{name}.rs")),
            dir.join(name).join("mod.rs"),
        ]
        .into_iter()
        .find(|f| self.files.contains_key(f))
    }

    /// The file of the module that declares `file` (`None` for a crate root).
    fn parent(&self, file: &Path) -> Option<PathBuf> {
        if self.is_root(file) {
            return None;
        }
        let dir = match file.file_name().unwrap().to_str().unwrap() {
            "mod.rs" => file.parent()?.parent()?,
            _ => file.parent()?,
        };
        let mut candidates = vec![dir.join("mod.rs"), dir.join("lib.rs"), dir.join("main.rs")];
        if let (Some(up), Some(stem)) = (dir.parent(), dir.file_name()) {
            candidates.push(up.join(format!("{}.rs", stem.to_str().unwrap())));
        }
        candidates
            .into_iter()
            .find(|f| self.files.contains_key(f) && Self::children_dir(f) == dir)
    }

    fn is_root(&self, file: &Path) -> bool {
        file == Path::new("lib.rs") || file == Path::new("bin/basins/main.rs")
    }

    /// The crate root of a file: the binary's files have their own crate.
    fn root(&self, file: &Path) -> PathBuf {
        if file.starts_with("bin/basins") {
            PathBuf::from("bin/basins/main.rs")
        } else {
            PathBuf::from("lib.rs")
        }
    }

    /// The file that defines the item a path names, seen from `module`.
    /// Re-exports (`use` in the module a path passes through) are followed.
    fn resolve(&self, module: &Path, path: &[String], depth: usize) -> Option<PathBuf> {
        if depth > 16 {
            return None;
        }
        let mut cur = module.to_path_buf();
        for (i, seg) in path.iter().enumerate() {
            match seg.as_str() {
                "crate" if i == 0 => cur = self.root(&cur),
                "super" => cur = self.parent(&cur)?,
                "self" => {}
                "*" => break,
                name => {
                    if let Some(child) = self.child(&cur, name) {
                        cur = child;
                    } else if let Some(via) = self.reexport(&cur, name) {
                        return self.resolve(&cur, &via, depth + 1);
                    } else if i == 0 {
                        // A first segment that is no child module: another crate.
                        return None;
                    } else {
                        break;
                    }
                }
            }
        }
        Some(cur)
    }

    /// The path a module's own `use` brings `name` in by, if any.
    fn reexport(&self, module: &Path, name: &str) -> Option<Vec<String>> {
        let (uses, _, _) = use_paths(&self.files[module]);
        uses.into_iter()
            .find(|u| u.binding == name && u.inline_depth == 0)
            .map(|u| u.path)
    }
}

/// One path a `use` tree or an expression names.
struct UsePath {
    path: Vec<String>,
    /// A `pub use`: a re-export, which makes no dependency of the file's
    /// own code unless that code names what it binds.
    public: bool,
    /// The name it binds (`as` renames); empty for expression paths and globs.
    binding: String,
    /// How many inline `mod x { ... }` blocks enclose it: their `super`
    /// stays in the file.
    inline_depth: usize,
}

/// Every path of a comment-free source: the `use` trees, then (second) the
/// paths elsewhere in the code (`a::b`, `crate::a::b`, ...: the resolver
/// drops those of other crates), then the code without its `use` items.
fn use_paths(text: &str) -> (Vec<UsePath>, Vec<UsePath>, String) {
    let mut uses = Vec::new();
    let mut exprs = Vec::new();
    let mut code = String::new();
    let chars: Vec<char> = text.chars().collect();
    let mut depth = 0usize;
    let mut inline: Vec<usize> = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c == '"' {
            // A string names no module, but for an attribute's path
            // (`#[serde(with = "crate::a::b")]`).
            let start = i + 1;
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                i += if chars[i] == '\\' { 2 } else { 1 };
            }
            let text: String = chars[start..i.min(chars.len())].iter().collect();
            if ["crate::", "super::", "self::"]
                .iter()
                .any(|p| text.starts_with(p))
                && text.chars().all(|c| is_ident(c) || c == ':')
            {
                exprs.push(UsePath {
                    path: text.split("::").map(String::from).collect(),
                    public: false,
                    binding: String::new(),
                    inline_depth: inline.len(),
                });
            }
            i += 1;
            continue;
        }
        if c == '{' {
            depth += 1;
        } else if c == '}' {
            depth = depth.saturating_sub(1);
            while inline.last().is_some_and(|d| *d > depth) {
                inline.pop();
            }
        }
        let starts_word = is_ident(c) && (i == 0 || !is_ident(chars[i - 1]) && chars[i - 1] != ':');
        if !starts_word {
            code.push(c);
            i += 1;
            continue;
        }
        // A path: `a::b::c` (one segment for a plain word).
        let mut path = Vec::new();
        let mut j = i;
        loop {
            let seg: String = chars[j..].iter().take_while(|c| is_ident(**c)).collect();
            if seg.is_empty() {
                break;
            }
            j += seg.chars().count();
            path.push(seg);
            if chars.get(j) == Some(&':') && chars.get(j + 1) == Some(&':') {
                j += 2;
            } else {
                break;
            }
        }
        if path == ["mod"] {
            // `mod name {`: an inline module opens at the next brace.
            let rest: String = chars[j..].iter().take(200).collect();
            let head = rest.split([';', '{']).next().unwrap_or("");
            if rest[head.len()..].starts_with('{') {
                inline.push(depth + 1);
            }
        } else if path == ["use"] {
            let end = (j..chars.len())
                .find(|&k| chars[k] == ';')
                .unwrap_or(chars.len());
            let tree: String = chars[j..end]
                .iter()
                .filter(|c| !c.is_whitespace())
                .collect();
            let before = code.trim_end();
            let public = before.ends_with("pub") || before.ends_with(')');
            for (path, binding) in expand_tree(&tree) {
                uses.push(UsePath {
                    path,
                    public,
                    binding,
                    inline_depth: inline.len(),
                });
            }
            i = end + 1;
            continue;
        } else if path.len() > 1 {
            exprs.push(UsePath {
                path,
                public: false,
                binding: String::new(),
                inline_depth: inline.len(),
            });
        }
        code.extend(&chars[i..j]);
        i = j;
    }
    (uses, exprs, code)
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths of a `use` tree without whitespace (`a::{b,c::{d,e as f}}`),
/// each with the name it binds.
fn expand_tree(tree: &str) -> Vec<(Vec<String>, String)> {
    fn walk(tree: &str, prefix: &[String], out: &mut Vec<(Vec<String>, String)>) {
        // Split at top-level commas.
        let mut level = 0;
        let mut start = 0;
        let mut items = Vec::new();
        for (k, c) in tree.char_indices() {
            match c {
                '{' => level += 1,
                '}' => level -= 1,
                ',' if level == 0 => {
                    items.push(&tree[start..k]);
                    start = k + 1;
                }
                _ => {}
            }
        }
        items.push(&tree[start..]);
        for item in items.into_iter().filter(|s| !s.is_empty()) {
            let item = item.trim_start_matches("::");
            if let Some(open) = item.find('{') {
                let mut path = prefix.to_vec();
                path.extend(
                    item[..open]
                        .split("::")
                        .filter(|s| !s.is_empty())
                        .map(String::from),
                );
                walk(&item[open + 1..item.len() - 1], &path, out);
            } else {
                let (p, alias) = match item.split_once("as") {
                    Some((p, a)) if p.ends_with(|c: char| !is_ident(c)) || !p.contains("::") => {
                        (p, Some(a))
                    }
                    _ => (item, None),
                };
                let mut path = prefix.to_vec();
                path.extend(p.split("::").filter(|s| !s.is_empty()).map(String::from));
                let last = path.last().cloned().unwrap_or_default();
                let binding = match (alias, last.as_str()) {
                    (Some(a), _) => a.to_string(),
                    (None, "*") => String::new(),
                    (None, "self") => path[path.len().saturating_sub(2)].clone(),
                    (None, _) => last,
                };
                out.push((path, binding));
            }
        }
    }
    let tree = tree
        .trim_start_matches("pub(crate)")
        .trim_start_matches("pub(super)")
        .trim_start_matches("pub");
    let mut out = Vec::new();
    walk(tree, &[], &mut out);
    out
}

/// The file-to-file import graph of the sources.
fn import_graph(files: &BTreeMap<PathBuf, String>) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
    let tree = Tree { files };
    let mut graph = BTreeMap::new();
    for (file, text) in files {
        let (uses, exprs, code) = use_paths(text);
        let words: BTreeSet<&str> = code.split(|c: char| !is_ident(c)).collect();
        let mut targets = BTreeSet::new();
        // A re-export the file's own code does not name is only a name for
        // others: their paths resolve through it to the defining file.
        let used = |u: &&UsePath| !u.public || words.contains(u.binding.as_str());
        for u in uses.iter().filter(used).chain(&exprs) {
            // Inside an inline `mod tests`, the first `super`s stay in the file.
            let mut path: &[String] = &u.path;
            let mut inline = u.inline_depth;
            while inline > 0 && path.first().is_some_and(|s| s == "super") {
                path = &path[1..];
                inline -= 1;
            }
            if path.is_empty() {
                continue;
            }
            if let Some(target) = tree.resolve(file, path, 0) {
                if &target != file {
                    targets.insert(target);
                }
            }
        }
        graph.insert(file.clone(), targets);
    }
    graph
}

/// A circle of the graph, as the files along it (first == last), if any.
fn find_circle(graph: &BTreeMap<PathBuf, BTreeSet<PathBuf>>) -> Option<Vec<PathBuf>> {
    fn visit(
        n: &Path,
        graph: &BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        path: &mut Vec<PathBuf>,
        done: &mut BTreeSet<PathBuf>,
    ) -> Option<Vec<PathBuf>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut circle = path[i..].to_vec();
            circle.push(n.to_path_buf());
            return Some(circle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_path_buf());
        for t in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(t, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_path_buf());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

fn show(circle: &[PathBuf]) -> String {
    circle
        .iter()
        .map(|p| format!("src/{}", p.display()))
        .collect::<Vec<_>>()
        .join(" -> ")
}

#[test]
fn no_file_imports_in_a_circle() {
    let files = sources();
    let graph = import_graph(&files);
    // Every circle, each found and then cut at its closing edge.
    let mut cut = graph.clone();
    let mut circles = Vec::new();
    while let Some(circle) = find_circle(&cut).filter(|_| circles.len() < 64) {
        let n = circle.len();
        cut.get_mut(&circle[n - 2]).unwrap().remove(&circle[n - 1]);
        circles.push(show(&circle));
    }
    assert!(
        circles.is_empty(),
        "source files import in a circle:\n{}",
        circles.join("\n")
    );
    // The graph sees each form of path: the scan is not blind.
    let has = |from: &str, to: &str| graph[Path::new(from)].contains(Path::new(to));
    assert!(
        has("study/map.rs", "study/budget.rs"),
        "crate::study::budget"
    );
    assert!(has("model/finder.rs", "model/fire.rs"), "use super::fire");
    assert!(
        has("model/nudge.rs", "model/system.rs"),
        "a re-export of model/mod.rs"
    );
    assert!(has("model/protocol/fields.rs", "model/effects.rs"));
    assert!(
        has("bin/basins/commands/map.rs", "bin/basins/args.rs"),
        "the binary's crate"
    );
    assert!(
        has("study/analysis/profile.rs", "study/records.rs"),
        "an attribute's path"
    );
}

#[test]
fn the_circle_finder_names_a_deliberate_circle() {
    let mut files = BTreeMap::new();
    files.insert(
        PathBuf::from("lib.rs"),
        "pub mod m;\npub use m::b::B;\n".to_string(),
    );
    files.insert(
        PathBuf::from("m/mod.rs"),
        "pub mod a;\npub mod b;\n".to_string(),
    );
    files.insert(
        PathBuf::from("m/a.rs"),
        "use super::b::{self, B};\n#[cfg(test)]\nmod tests {\n    use super::*;\n}\n".to_string(),
    );
    files.insert(
        PathBuf::from("m/b.rs"),
        "pub struct B;\nfn f() { crate::m::a::g(); }\n".to_string(),
    );
    let circle = find_circle(&import_graph(&files)).expect("a circle");
    assert_eq!(show(&circle), "src/m/a.rs -> src/m/b.rs -> src/m/a.rs");
    // Through a re-export at the crate root, and with the circle broken.
    files.insert(PathBuf::from("m/b.rs"), "pub struct B;\n".to_string());
    files.insert(PathBuf::from("m/a.rs"), "use crate::B;\n".to_string());
    let graph = import_graph(&files);
    assert!(graph[Path::new("m/a.rs")].contains(Path::new("m/b.rs")));
    assert_eq!(find_circle(&graph), None);
}

/// The longest a study function may be: past it, a study wants named steps.
const STUDY_FN_LINES: usize = 100;

/// Functions of a source text longer than `max` lines, as (name, lines):
/// from the `fn` line to the closing brace at the same indentation.
fn long_functions(text: &str, max: usize) -> Vec<(String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut long = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        let Some(at) = trimmed.find("fn ") else {
            continue;
        };
        let head = &trimmed[..at];
        let is_fn = head.split_whitespace().all(|w| {
            [
                "pub",
                "pub(crate)",
                "pub(super)",
                "const",
                "async",
                "unsafe",
            ]
            .contains(&w)
        });
        if !is_fn || trimmed.starts_with("//") {
            continue;
        }
        let name: String = trimmed[at + 3..]
            .chars()
            .take_while(|c| is_ident(*c))
            .collect();
        let close = format!("{indent}}}");
        // A declaration without a body (`fn f();`) ends before any brace.
        let body = lines[i..]
            .iter()
            .position(|l| l.ends_with('{') || l.ends_with(';'));
        if body.is_some_and(|k| lines[i + k].ends_with(';')) {
            continue;
        }
        if let Some(len) = lines[i..].iter().position(|l| *l == close) {
            if len + 1 > max {
                long.push((name, len + 1));
            }
        }
    }
    long
}

#[test]
fn no_study_function_is_longer_than_100_lines() {
    let files = sources();
    let mut long = Vec::new();
    for (file, _) in files.iter().filter(|(f, _)| f.starts_with("study")) {
        // The raw text: the count is of lines as a reader sees them.
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(file);
        let text = std::fs::read_to_string(src).unwrap();
        for (name, lines) in long_functions(&text, STUDY_FN_LINES) {
            long.push(format!(
                "src/{}: fn {name} is {lines} lines",
                file.display()
            ));
        }
    }
    assert!(
        long.is_empty(),
        "study functions over {STUDY_FN_LINES} lines (split them into named steps):\n{}",
        long.join("\n")
    );
}

#[test]
fn the_length_check_counts_from_fn_to_its_brace() {
    let body = "    x();\n".repeat(100);
    let text = format!("fn short() {{\n}}\n\npub(crate) fn long(\n    a: u8,\n) {{\n{body}}}\n");
    assert_eq!(long_functions(&text, 100), vec![("long".to_string(), 104)]);
    assert!(long_functions(&text, 104).is_empty());
}
