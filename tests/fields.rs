//! The protocol is declared once (`basins::model::protocol::FIELDS`): every
//! front end must have every row, and a protocol must survive each of them
//! unchanged. Here: the CLI's flags (a real `basins census` run with every
//! flag set), the scene keys (parse, save, parse again), the Python stubs
//! (generated from the table; `BASINS_BLESS=1 cargo test --test fields`
//! rewrites them) and `describe`. The Python keywords, properties and
//! pickling are checked against the same table by
//! `python/tests/test_fields.py`; the explorer's controls by
//! `tests/explore.rs`.

use std::path::Path;
use std::process::Command;

use basins::model::protocol::{FIELDS, Field, Kind, Value};
use basins::model::{Preset, Protocol, ProtocolEdit};
use basins::scene::Scene;

/// A value of `field` that differs from both its standard and its reference
/// value and is valid with every other field at its probe: a protocol made
/// of probes shows whether a front end dropped or reset any field.
fn probe(field: &Field) -> Value {
    match (field.kind(), field.standard()) {
        (Kind::Real, Value::Real(0.0)) => {
            let (_, max) = field.range.bounds().unwrap();
            Value::Real(if max.is_finite() { max / 10.0 } else { 1e-26 })
        }
        (Kind::Real, Value::Real(v)) => Value::Real(v * 0.75),
        (Kind::Count, Value::Count(v)) => Value::Count(v + 1),
        // The reference has every switch off; on, they are all valid together.
        (Kind::Switch, _) => Value::Switch(true),
        (kind, value) => panic!("{}: {kind:?} field holds {value:?}", field.name),
    }
}

fn probe_protocol() -> Protocol {
    let mut edit = ProtocolEdit::preset(Preset::Reference);
    for field in FIELDS {
        edit.set(field.name, probe(field)).unwrap();
    }
    let p = edit
        .apply(Protocol::reference())
        .expect("the probes are valid together");
    for field in FIELDS {
        // A switch has two values: its probe differs from the preset the
        // probes are applied to (the reference); every other probe differs
        // from both defaults.
        let v = (field.get)(&p);
        assert!(
            !v.same_as(field.reference())
                && (field.kind() == Kind::Switch || !v.same_as(field.standard())),
            "{}: the probe {v} is a default",
            field.name
        );
    }
    p
}

#[test]
fn every_field_survives_a_cli_flag_override() {
    let dir = std::env::temp_dir().join(format!("basins-fields-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("census.json");
    let expected = probe_protocol();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_basins"));
    cmd.args(["census", "--n", "2", "--sizes", "bi", "--samples", "1"])
        .args([
            "--backend",
            "cpu",
            "--threads",
            "1",
            "--preset",
            "reference",
        ])
        .arg("--json")
        .arg(&json);
    for field in FIELDS {
        cmd.arg(format!("--{}", field.flag()))
            .arg((field.get)(&expected).to_string());
    }
    let out = cmd.output().expect("basins runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let protocol: Protocol = serde_json::from_value(report["protocol"].clone()).unwrap();
    assert_eq!(protocol, expected);
    // The description names every field by the name a flag and a scene use.
    let described = report["protocol_description"].as_str().unwrap();
    for field in FIELDS {
        assert!(
            described.contains(&format!("{}={}", field.name, (field.get)(&expected))),
            "{} not in {described}",
            field.name
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_flag_has_the_tables_help_range_and_defaults() {
    let out = Command::new(env!("CARGO_BIN_EXE_basins"))
        .args(["map", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for field in FIELDS {
        let flag = format!("--{}", field.flag());
        let at = help
            .find(&flag)
            .unwrap_or_else(|| panic!("{flag} not in basins map --help"));
        let entry: String = help[at..].chars().take(600).collect();
        assert!(
            entry.contains(&format!("standard {}", field.standard())),
            "{flag}: {entry}"
        );
        assert!(entry.contains(&field.range.to_string()), "{flag}: {entry}");
    }
}

#[test]
fn every_field_survives_a_scene_file() {
    let expected = probe_protocol();
    let mut text = String::from(
        "[system]\nn = 3\nsizes = \"mono\"\n[slice]\nfree = 0\npartners = [[0.2, 0.6], [0.45, 0.85]]\nwidth = 4\nheight = 4\n[protocol]\npreset = \"reference\"\n",
    );
    for field in FIELDS {
        let value = match (field.get)(&expected) {
            // TOML floats need a point or an exponent.
            Value::Real(v) => format!("{v:e}"),
            Value::Count(v) => v.to_string(),
            Value::Switch(v) => v.to_string(),
        };
        text.push_str(&format!("{} = {value}\n", field.name));
    }
    let scene = Scene::parse(&text, Path::new("probe.toml")).unwrap();
    assert_eq!(scene.protocol, expected);
    let saved = Scene::parse(&scene.to_toml(), Path::new("saved.toml")).unwrap();
    assert_eq!(saved.protocol, expected);
    // An unknown key is refused with its line and the table's fields.
    let bad = text.replace("settle = true", "settel = true");
    let e = Scene::parse(&bad, Path::new("bad.toml"))
        .unwrap_err()
        .to_string();
    let line = text.lines().position(|l| l.starts_with("settle")).unwrap() + 1;
    assert!(
        e.contains(&format!("line {line}:"))
            && e.contains("protocol.settel")
            && e.contains("settle"),
        "{e}"
    );
    // A value of the wrong kind names what the field takes.
    let bad = text.replace("settle = true", "settle = 1");
    let e = Scene::parse(&bad, Path::new("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("protocol.settle") && e.contains("true or false"),
        "{e}"
    );
}

#[test]
fn a_scene_without_a_preset_runs_the_default_protocol() {
    let text = "[system]\nn = 3\nsizes = \"mono\"\n[slice]\nfree = 0\npartners = [[0.2, 0.6], [0.45, 0.85]]\nwidth = 4\nheight = 4\n";
    let scene = Scene::parse(text, Path::new("plain.toml")).unwrap();
    assert_eq!(scene.protocol, Protocol::standard());
    assert_eq!(scene.protocol.preset_name(), Some("standard"));
    // Every shipped scene names no preset, so it runs the default too.
    for entry in std::fs::read_dir("assets/scenes").unwrap() {
        let path = entry.unwrap().path();
        let scene = Scene::load(&path).unwrap();
        assert_eq!(
            scene.protocol,
            Protocol {
                b_tilde: scene.protocol.b_tilde,
                ..Protocol::standard()
            },
            "{}",
            path.display()
        );
        assert!(
            !std::fs::read_to_string(&path)
                .unwrap()
                .lines()
                .any(|l| l.trim_start().starts_with("preset")),
            "{} names a preset",
            path.display()
        );
    }
    assert_eq!(Scene::paper().protocol, Protocol::standard());
}

/// The keyword lines of a signature's generated block.
fn keyword_block(indent: &str) -> String {
    FIELDS
        .iter()
        .map(|f| {
            let ty = match f.kind() {
                Kind::Real => "float",
                Kind::Count => "int",
                Kind::Switch => "bool",
            };
            format!("{indent}{}: Optional[{ty}] = None,\n", f.name)
        })
        .collect()
}

/// The properties of `class Protocol`, each with its help and range.
fn property_block() -> String {
    FIELDS
        .iter()
        .map(|f| {
            let ty = match f.kind() {
                Kind::Real => "float",
                Kind::Count => "int",
                Kind::Switch => "bool",
            };
            format!(
                "    @property\n    def {}(self) -> {ty}:\n        \"\"\"{}\"\"\"\n",
                f.name,
                f.long_help()
            )
        })
        .collect()
}

/// `text` with the body of every `<tag>` block replaced by `body(indent)`.
fn regenerate(text: &str, tag: &str, body: impl Fn(&str) -> String) -> String {
    let (open, close) = (format!("# <{tag}>"), format!("# </{tag}>"));
    let mut out = String::new();
    let mut lines = text.split_inclusive('\n');
    while let Some(line) = lines.next() {
        out.push_str(line);
        if line.trim_start().starts_with(&open) {
            let indent = &line[..line.len() - line.trim_start().len()];
            out.push_str(&body(indent));
            for rest in lines.by_ref() {
                if rest.trim_start().starts_with(&close) {
                    out.push_str(rest);
                    break;
                }
            }
        }
    }
    out
}

#[test]
fn the_python_stubs_are_generated_from_the_table() {
    let path = Path::new("python/basins/_basins.pyi");
    let text = std::fs::read_to_string(path).unwrap();
    let fresh = regenerate(&text, "protocol-keywords", keyword_block);
    let fresh = regenerate(&fresh, "protocol-properties", |_| property_block());
    assert_eq!(
        text.matches("# <protocol-keywords>").count(),
        3,
        "Protocol(), Scene() and census() take the protocol's keywords"
    );
    assert_eq!(text.matches("# <protocol-properties>").count(), 1);
    if std::env::var_os("BASINS_BLESS").is_some() {
        std::fs::write(path, &fresh).unwrap();
        return;
    }
    assert!(
        fresh == text,
        "python/basins/_basins.pyi is not what the protocol's table makes: run BASINS_BLESS=1 cargo test --test fields"
    );
}
