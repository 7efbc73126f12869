//! Edits of a line-based records file: bit flips, cuts, swaps, repeats,
//! foreign lines, fields and coordinates set to odd JSON.

use super::*;

/// One edit of a records file.
#[derive(Clone, Debug)]
pub(crate) enum LineEdit {
    FlipBit(usize, u8),
    Truncate(usize),
    Swap(usize, usize),
    Duplicate(usize, usize),
    /// A line of another census, put at a line.
    Foreign(usize, usize),
    /// Field of a record line set to a token's raw JSON.
    Field(usize, &'static str, usize),
    /// Positions of a record line cut or grown to this many coordinates.
    Positions(usize, usize),
    /// One coordinate of a record line set to a token's raw JSON.
    Coordinate(usize, usize, usize),
    /// A field of the header set to a JSON value.
    Header(&'static str, usize),
}

pub(crate) const RECORD_FIELDS: &[&str] = &[
    "index",
    "status",
    "phi",
    "v_per_n",
    "compression_steps",
    "md_steps",
    "positions",
];
pub(crate) const HEADER_FIELDS: &[&str] = &[
    "format", "n", "sizes", "samples", "seed", "shard", "index", "count", "b_tilde", "dphi",
    "width", "free", "partners", "window", "protocol",
];

pub(crate) fn line_edit() -> impl Strategy<Value = LineEdit> {
    let token = 0usize..64;
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| LineEdit::FlipBit(at, bit)),
        any::<usize>().prop_map(LineEdit::Truncate),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Swap(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Duplicate(a, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Foreign(a, b)),
        (
            any::<usize>(),
            prop::sample::select(RECORD_FIELDS),
            token.clone()
        )
            .prop_map(|(l, f, t)| LineEdit::Field(l, f, t)),
        (any::<usize>(), 0usize..(2 * N + 4)).prop_map(|(l, k)| LineEdit::Positions(l, k)),
        (any::<usize>(), 0usize..(2 * N), token.clone())
            .prop_map(|(l, k, t)| LineEdit::Coordinate(l, k, t)),
        (prop::sample::select(HEADER_FIELDS), token).prop_map(|(f, t)| LineEdit::Header(f, t)),
    ]
}

/// `value` with every key `field` (at any depth) set to `raw` JSON text.
pub(crate) fn set_raw(line: &[u8], field: &str, raw: &str) -> Option<Vec<u8>> {
    let mut value: Value = serde_json::from_slice(line.trim_ascii_end()).ok()?;
    const MARK: &str = "@@fuzz@@";
    fn visit(v: &mut Value, field: &str) -> bool {
        match v {
            Value::Object(map) => {
                let mut hit = false;
                for (k, child) in map.iter_mut() {
                    if k == field {
                        *child = Value::String(MARK.into());
                        hit = true;
                    } else {
                        hit |= visit(child, field);
                    }
                }
                hit
            }
            _ => false,
        }
    }
    if !visit(&mut value, field) {
        return None;
    }
    let text = value.to_string().replace(&format!("\"{MARK}\""), raw);
    let mut out = text.into_bytes();
    out.push(b'\n');
    Some(out)
}

pub(crate) fn positions_of(line: &[u8]) -> Option<Vec<String>> {
    let value: Value = serde_json::from_slice(line.trim_ascii_end()).ok()?;
    let list = value.get("positions")?.as_array()?;
    Some(list.iter().map(Value::to_string).collect())
}

pub(crate) fn edited_records(text: &[u8], edits: &[LineEdit]) -> Vec<u8> {
    let f = fixtures();
    let mut lines = lines(text);
    for edit in edits {
        let count = lines.len().max(1);
        // Record lines are 1.. (line 0 is the header), when there are any.
        let record = |at: usize| {
            if lines.len() > 1 {
                1 + at % (lines.len() - 1)
            } else {
                0
            }
        };
        match *edit {
            LineEdit::FlipBit(at, bit) => {
                let mut bytes = lines.concat();
                if !bytes.is_empty() {
                    let at = at % bytes.len();
                    bytes[at] ^= 1 << bit;
                }
                lines = self::lines(&bytes);
            }
            LineEdit::Truncate(at) => {
                let mut bytes = lines.concat();
                bytes.truncate(at % (bytes.len() + 1));
                lines = self::lines(&bytes);
            }
            LineEdit::Swap(a, b) => {
                if !lines.is_empty() {
                    lines.swap(a % count, b % count);
                }
            }
            LineEdit::Duplicate(from, to) => {
                if !lines.is_empty() {
                    let line = lines[from % lines.len()].clone();
                    lines.insert(to % (lines.len() + 1), line);
                }
            }
            LineEdit::Foreign(from, to) => {
                let line = f.foreign_lines[from % f.foreign_lines.len()].clone();
                lines.insert(to % (lines.len() + 1), line);
            }
            LineEdit::Field(at, field, token) => {
                let k = record(at);
                if let Some(l) = lines.get(k)
                    && let Some(new) = set_raw(l, field, &f.tokens[token % f.tokens.len()])
                {
                    lines[k] = new;
                }
            }
            LineEdit::Positions(at, len) => {
                let k = record(at);
                if let Some(l) = lines.get(k)
                    && let Some(mut p) = positions_of(l)
                {
                    p.resize(len, "0.5".into());
                    if let Some(new) = set_raw(l, "positions", &format!("[{}]", p.join(","))) {
                        lines[k] = new;
                    }
                }
            }
            LineEdit::Coordinate(at, c, token) => {
                let k = record(at);
                if let Some(l) = lines.get(k)
                    && let Some(mut p) = positions_of(l)
                    && c < p.len()
                {
                    p[c] = f.tokens[token % f.tokens.len()].clone();
                    if let Some(new) = set_raw(l, "positions", &format!("[{}]", p.join(","))) {
                        lines[k] = new;
                    }
                }
            }
            LineEdit::Header(field, token) => {
                if let Some(l) = lines.first()
                    && let Some(new) = set_raw(l, field, &f.tokens[token % f.tokens.len()])
                {
                    lines[0] = new;
                }
            }
        }
    }
    lines.concat()
}
