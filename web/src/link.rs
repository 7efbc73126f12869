//! Scenes by link: `#scene=` followed by the percent-encoded text of a
//! scene file (what `basins` reads from a `.toml`), and optionally
//! `&compare=B` (pin the finished map, then recompute at `b_tilde = B`) or
//! `&series=FIELD=V1,V2,...` (compute the protocol series and play it).

use std::path::Path;

use basins::scene::Scene;

/// What a page's fragment asks for.
#[derive(Debug, Default)]
pub struct Link {
    /// The scene text, decoded; `None` without `scene=`.
    pub scene_text: Option<String>,
    /// Pin the first map and recompute at this damping.
    pub compare_b_tilde: Option<f64>,
    /// Compute and play this protocol series (`FIELD=V1,V2,...`).
    pub series: Option<String>,
}

/// Read a fragment (`location.hash`, with or without its `#`).
pub fn parse_fragment(hash: &str) -> Result<Link, String> {
    let mut link = Link::default();
    let body = hash.strip_prefix('#').unwrap_or(hash);
    for part in body.split('&').filter(|p| !p.is_empty()) {
        let (key, value) = part.split_once('=').unwrap_or((part, ""));
        let value = js_sys::decode_uri_component(value)
            .ok()
            .and_then(|v| v.as_string())
            .ok_or_else(|| format!("the link's {key} is not percent-encoded text"))?;
        match key {
            "scene" => link.scene_text = Some(value),
            "compare" => {
                let b: f64 = value
                    .trim()
                    .parse()
                    .map_err(|_| format!("the link's compare = {value:?} is not a number"))?;
                link.compare_b_tilde = Some(b);
            }
            "series" => {
                basins::study::continuation::Vary::parse(&value)
                    .map_err(|e| format!("the link's series: {e}"))?;
                link.series = Some(value);
            }
            other => return Err(format!("the link has an unknown part {other:?}")),
        }
    }
    Ok(link)
}

/// The scene a link names: the scene parser's own message when it does not
/// parse (the path it names is "link").
pub fn scene_of(text: &str) -> Result<Scene, String> {
    Scene::parse(text, Path::new("link")).map_err(|e| e.to_string())
}

/// The fragment that restores `scene` exactly.
pub fn fragment_of(scene: &Scene) -> String {
    let text: String = js_sys::encode_uri_component(&scene.to_toml()).into();
    format!("#scene={text}")
}

/// The fragment of a lesson (the library's [`basins::scene::LESSONS`]).
pub fn lesson_fragment(lesson: &basins::scene::Lesson) -> String {
    let compare = lesson
        .compare_b_tilde
        .map(|b| format!("&compare={b}"))
        .unwrap_or_default();
    let series = lesson
        .series
        .map(|v| {
            let text: String = js_sys::encode_uri_component(v).into();
            format!("&series={text}")
        })
        .unwrap_or_default();
    format!("{}{compare}{series}", fragment_of(&lesson.scene()))
}
