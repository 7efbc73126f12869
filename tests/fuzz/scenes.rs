//! Scene text: extreme numbers in every numeric field.

use super::*;

/// A valid scene with every number on its own line, as `{name}` holes.
pub(crate) const SCENE_TEMPLATE: &str = "\
[system]
n = {n}
sizes = \"mono\"
[protocol]
preset = \"quick\"
b_tilde = {b_tilde}
dt_tilde = {dt_tilde}
dphi = {dphi}
k_tol = {k_tol}
v_tol = {v_tol}
max_relax_steps = {max_relax_steps}
escape = {escape}
confirm_k_tol = {confirm_k_tol}
saddle_retries = {saddle_retries}
[slice]
free = {free}
partners = [
  [{p0x}, {p0y}],
  [{p1x}, {p1y}],
]
window = [{w0}, {w1}, {w2}, {w3}]
width = {width}
height = {height}
nudges = {nudges}
";

/// Each hole: its value in the valid scene and the field an error must name.
pub(crate) const HOLES: &[(&str, &str, &str)] = &[
    ("n", "3", "system.n"),
    ("b_tilde", "1.0", "protocol.b_tilde"),
    ("dt_tilde", "0.2", "protocol.dt_tilde"),
    ("dphi", "0.001", "protocol.dphi"),
    ("k_tol", "1e-20", "protocol.k_tol"),
    ("v_tol", "1e-16", "protocol.v_tol"),
    ("max_relax_steps", "100000", "protocol.max_relax_steps"),
    ("escape", "0.0", "protocol.escape"),
    ("confirm_k_tol", "0.0", "protocol.confirm_k_tol"),
    ("saddle_retries", "0", "protocol.saddle_retries"),
    ("free", "0", "slice.free"),
    ("p0x", "0.2", "slice.partners[0]"),
    ("p0y", "0.6", "slice.partners[0]"),
    ("p1x", "0.45", "slice.partners[1]"),
    ("p1y", "0.85", "slice.partners[1]"),
    ("w0", "0.0", "slice.window"),
    ("w1", "1.0", "slice.window"),
    ("w2", "0.0", "slice.window"),
    ("w3", "1.0", "slice.window"),
    ("width", "8", "slice.width"),
    ("height", "8", "slice.height"),
    ("nudges", "4", "slice.nudges"),
];

pub(crate) const EXTREMES: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "-0.0",
    "0.0",
    "0",
    "-0",
    "-1",
    "-1.0",
    "1",
    "2",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "5e-324",
    "-5e-324",
    "2.2250738585072014e-308",
    "1e-310",
    "0.1",
    "0.5",
    "1.0000000000000002",
    "0.9999999999999999",
    "100",
    "101",
    "8192",
    "8193",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "18446744073709551615",
    "1e400",
    "0x7fffffff",
    "1_000_000",
];

pub(crate) fn scene_text(hole: usize, value: &str) -> (String, usize) {
    let mut text = SCENE_TEMPLATE.to_string();
    for (k, (name, valid, _)) in HOLES.iter().enumerate() {
        let v = if k == hole { value } else { valid };
        text = text.replace(&format!("{{{name}}}"), v);
    }
    let name = HOLES[hole].0;
    let line = SCENE_TEMPLATE
        .lines()
        .position(|l| l.contains(&format!("{{{name}}}")))
        .unwrap()
        + 1;
    (text, line)
}

#[test]
fn the_scene_template_is_valid() {
    let (text, _) = scene_text(0, "3");
    Scene::parse(&text, Path::new("fuzz.toml")).unwrap();
}

/// Any extreme number in any numeric field gives a checked scene (whose plan
/// can be asked for) or an error naming the file, the field's line and the
/// field; a change of N may instead be refused at the partners, whose count
/// no longer fits.
#[test]
fn extreme_numbers_in_scenes_are_named_or_valid() {
    let partners_line = SCENE_TEMPLATE
        .lines()
        .position(|l| l.starts_with("partners"))
        .unwrap()
        + 1;
    let (_, accepted) = counted(
        "scene: extreme numbers",
        1000,
        (0..HOLES.len(), prop::sample::select(EXTREMES)),
        |(hole, value)| {
            let (text, line) = scene_text(hole, value);
            let field = HOLES[hole].2;
            match Scene::parse(&text, Path::new("fuzz.toml")) {
                Ok(scene) => {
                    prop_assert!(scene.check().is_ok());
                    let again = Scene::parse(&scene.to_toml(), Path::new("again.toml")).unwrap();
                    prop_assert_eq!(&again, &scene);
                    // A huge grid is refused by its plan, never by a panic.
                    let _ = map_plan(&scene, Precision::F64, None);
                    let _ = map_plan(&scene, Precision::F32, Some(64));
                    Ok(true)
                }
                Err(e) => {
                    let message = e.to_string();
                    let here = format!("fuzz.toml: line {line}: field `{field}");
                    let at_partners =
                        format!("fuzz.toml: line {partners_line}: field `slice.partners`");
                    prop_assert!(
                        message.starts_with(&here)
                            || (field == "system.n" && message.starts_with(&at_partners)),
                        "{} = {}: {}",
                        field,
                        value,
                        message
                    );
                    Ok(false)
                }
            }
        },
    );
    assert!(accepted > 0);
}
