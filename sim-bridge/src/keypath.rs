//! Turning a byte offset of a TOML parse/deserialize error into a key path.
//!
//! `toml` reports *where* an error is (a byte span) but not the key path. We re-parse the
//! document into its spanned form and look for the innermost key or value covering the
//! offset, so that every error can say `setup[0].arm[1].capsule_radii` instead of
//! "line 40, column 3". This is only run on the error path.

use toml::de::{DeTable, DeValue};

/// The key path of the innermost key or value whose span covers `offset`, or of the entry
/// that starts closest before it (table headers of arrays of tables only span the header).
pub(crate) fn path_at(src: &str, offset: usize) -> String {
    let Ok(doc) = DeTable::parse(src) else {
        return String::new();
    };
    let mut best: Option<(String, usize)> = None;
    walk_table(doc.get_ref(), "", offset, &mut best);
    best.map(|(p, _)| p).unwrap_or_default()
}

/// Keep the candidate whose span starts latest at or before the offset and still covers it,
/// falling back to the latest start before the offset.
fn consider(
    path: String,
    span: core::ops::Range<usize>,
    offset: usize,
    best: &mut Option<(String, usize)>,
) {
    if span.start > offset {
        return;
    }
    // Prefer covering spans; a non-covering one only counts as "closest preceding".
    let covers = offset < span.end.max(span.start + 1);
    let score = if covers {
        span.start * 2 + 1
    } else {
        span.start * 2
    };
    if best.as_ref().is_none_or(|(_, s)| score >= *s) {
        *best = Some((path, score));
    }
}

fn walk_table(
    table: &DeTable<'_>,
    prefix: &str,
    offset: usize,
    best: &mut Option<(String, usize)>,
) {
    for (key, value) in table.iter() {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        consider(path.clone(), key.span(), offset, best);
        walk_value(value.get_ref(), value.span(), &path, offset, best);
    }
}

fn walk_value(
    value: &DeValue<'_>,
    span: core::ops::Range<usize>,
    path: &str,
    offset: usize,
    best: &mut Option<(String, usize)>,
) {
    match value {
        DeValue::Table(t) => {
            consider(path.to_string(), span, offset, best);
            walk_table(t, path, offset, best);
        }
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                consider(p.clone(), item.span(), offset, best);
                walk_value(item.get_ref(), item.span(), &p, offset, best);
            }
        }
        _ => consider(path.to_string(), span, offset, best),
    }
}
