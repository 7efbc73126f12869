//! Packing catalogues: random bytes and edited JSON.

use super::*;

/// One edit of a catalogue's JSON.
#[derive(Clone, Debug)]
pub(crate) enum JsonEdit {
    /// The `k`-th value (depth first) set to a token.
    Set(usize, usize),
    /// The `k`-th list loses an element.
    Drop(usize, usize),
    /// The `k`-th list repeats an element.
    Repeat(usize, usize),
    /// The `k`-th list emptied.
    Empty(usize),
    /// Bytes of the text cut.
    Cut(usize, usize),
}

pub(crate) fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        3 => (any::<usize>(), 0usize..64).prop_map(|(k, t)| JsonEdit::Set(k, t)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(k, e)| JsonEdit::Drop(k, e)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(k, e)| JsonEdit::Repeat(k, e)),
        1 => any::<usize>().prop_map(JsonEdit::Empty),
        1 => (any::<usize>(), 1usize..16).prop_map(|(at, n)| JsonEdit::Cut(at, n)),
    ]
}

pub(crate) fn count_values(v: &Value, lists_only: bool) -> usize {
    let here = usize::from(!lists_only || v.is_array());
    here + match v {
        Value::Array(a) => a.iter().map(|c| count_values(c, lists_only)).sum(),
        Value::Object(m) => m.values().map(|c| count_values(c, lists_only)).sum(),
        _ => 0,
    }
}

/// Apply `edit` to the `k`-th value (depth first, lists only if asked).
pub(crate) fn edit_nth(
    v: &mut Value,
    k: &mut usize,
    lists_only: bool,
    edit: &mut dyn FnMut(&mut Value),
) -> bool {
    if !lists_only || v.is_array() {
        if *k == 0 {
            edit(v);
            return true;
        }
        *k -= 1;
    }
    match v {
        Value::Array(a) => a.iter_mut().any(|c| edit_nth(c, k, lists_only, edit)),
        Value::Object(m) => m.values_mut().any(|c| edit_nth(c, k, lists_only, edit)),
        _ => false,
    }
}

pub(crate) fn edited_catalogue(text: &str, edits: &[JsonEdit]) -> Vec<u8> {
    let tokens = &fixtures().tokens;
    let mut text = text.as_bytes().to_vec();
    for edit in edits {
        if let JsonEdit::Cut(at, n) = *edit {
            let at = at % (text.len() + 1);
            text.drain(at..(at + n).min(text.len()));
            continue;
        }
        let Ok(mut value) = serde_json::from_slice::<Value>(&text) else {
            continue;
        };
        const MARK: &str = "@@fuzz@@";
        let mut raw = None;
        let lists_only = !matches!(edit, JsonEdit::Set(..));
        let total = count_values(&value, lists_only);
        if total == 0 {
            continue;
        }
        let k = match *edit {
            JsonEdit::Set(k, _)
            | JsonEdit::Drop(k, _)
            | JsonEdit::Repeat(k, _)
            | JsonEdit::Empty(k) => k % total,
            JsonEdit::Cut(..) => unreachable!(),
        };
        edit_nth(
            &mut value,
            &mut { k },
            lists_only,
            &mut |target| match *edit {
                JsonEdit::Set(_, t) => {
                    raw = Some(tokens[t % tokens.len()].clone());
                    *target = Value::String(MARK.into());
                }
                JsonEdit::Drop(_, e) => {
                    if let Value::Array(a) = target
                        && !a.is_empty()
                    {
                        let e = e % a.len();
                        a.remove(e);
                    }
                }
                JsonEdit::Repeat(_, e) => {
                    if let Value::Array(a) = target
                        && !a.is_empty()
                    {
                        let e = e % a.len();
                        a.insert(e, a[e].clone());
                    }
                }
                JsonEdit::Empty(_) => *target = json!([]),
                JsonEdit::Cut(..) => {}
            },
        );
        let mut out = serde_json::to_string_pretty(&value).unwrap();
        if let Some(raw) = raw {
            out = out.replace(&format!("\"{MARK}\""), &raw);
        }
        text = out.into_bytes();
    }
    text
}

/// A loaded catalogue classifies the census and paints the map (from the
/// map's records, so nothing runs) without a panic or a NaN.
pub(crate) fn check_catalogue_file(bytes: &[u8]) -> Result<bool, TestCaseError> {
    let path = fresh("catalogue.json");
    std::fs::write(&path, bytes).unwrap();
    let loaded = Catalogue::load(&path);
    let _ = std::fs::remove_file(&path);
    let catalogue = match loaded {
        Err(e) => {
            let message = e.to_string();
            prop_assert!(
                message.starts_with(&format!("{}: ", path.display())),
                "{}",
                message
            );
            return Ok(false);
        }
        Ok(c) => c,
    };
    prop_assert!(catalogue.check().is_ok());
    let f = fixtures();
    let spec = census_spec(5);
    let fits = catalogue.n == N && catalogue.sizes == Sizes::Mono;
    for exclude_rattlers in [false, true] {
        let options = ProfileOptions {
            exclude_rattlers,
            ..ProfileOptions::default()
        };
        let mut c = catalogue.clone();
        match report(&spec, &f.census_records, &mut c, &options) {
            Ok(r) => {
                prop_assert!(fits);
                assert_finite_report(&r)?;
            }
            Err(e) => prop_assert!(!fits, "{}", e),
        }
    }
    let map_path = fresh("map.jsonl");
    std::fs::write(&map_path, &f.map_text).unwrap();
    let (cancel, progress) = control();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let map = compute_map_resumable(
        &map_scene(),
        &CpuEngine::default(),
        catalogue,
        &control,
        &MapRun {
            records: Some(&map_path),
            batch: 0,
            resumed: None,
            ..Default::default()
        },
    );
    let _ = std::fs::remove_file(&map_path);
    match map {
        Ok(map) => {
            prop_assert!(fits);
            assert_paintable(&map)?;
        }
        Err(e) => prop_assert!(!fits, "{}", e),
    }
    Ok(true)
}

#[test]
fn catalogues_of_random_bytes_are_refused() {
    let (_, accepted) = counted(
        "catalogue: random bytes",
        300,
        prop::collection::vec(any::<u8>(), 0..400),
        |bytes| check_catalogue_file(&bytes),
    );
    assert_eq!(accepted, 0);
}

#[test]
fn edited_catalogues_never_panic() {
    let text = fixtures().catalogue_text.clone();
    // The catalogue as saved is accepted.
    assert!(check_catalogue_file(text.as_bytes()).unwrap());
    let (_, accepted) = counted(
        "catalogue: edited JSON",
        800,
        prop::collection::vec(json_edit(), 1..4),
        |edits| check_catalogue_file(&edited_catalogue(&text, &edits)),
    );
    assert!(accepted > 0, "no edited catalogue was accepted");
}
