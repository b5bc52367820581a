//! Field paths of a campaign file (`scenario.dt_s`, `controller[1].gamma`): setting a value at a
//! path (`--set` overrides, sweeps) and finding the line and column of a path for error messages.

/// Sets a dotted path (`a.b`, `controller[1].gamma`) in a TOML value, creating intermediate tables.
/// Fails when an index is out of range or a segment is not a table.
pub fn set_path(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = root;
    for (i, part) in parts.iter().enumerate() {
        let (key, index) = match part.split_once('[') {
            Some((k, rest)) => {
                let idx = rest
                    .trim_end_matches(']')
                    .parse::<usize>()
                    .map_err(|_| format!("bad index in `{part}`"))?;
                (k, Some(idx))
            }
            None => (*part, None),
        };
        let toml::Value::Table(table) = cur else {
            return Err(format!("`{key}` is not inside a table"));
        };
        let last = i + 1 == parts.len();
        if last && index.is_none() {
            table.insert(key.to_string(), value);
            return Ok(());
        }
        let entry = table
            .entry(key.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match index {
            Some(idx) => {
                let arr = entry.as_array_mut().ok_or_else(|| format!("`{key}` is not a list"))?;
                let len = arr.len();
                let item = arr
                    .get_mut(idx)
                    .ok_or_else(|| format!("`{key}` has {len} entries, no index {idx}"))?;
                if last {
                    *item = value;
                    return Ok(());
                }
                item
            }
            None => entry,
        };
    }
    Ok(())
}

/// Parses a command-line override `path=value`; the value is read as a TOML value (number, string,
/// list, inline table), and as a bare string when it is not one.
pub fn parse_override(s: &str) -> Result<(String, toml::Value), String> {
    let (path, raw) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: an override is KEY=VALUE, e.g. scenario.dt_s=0.0005"))?;
    let value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    Ok((path.trim().to_string(), value))
}

/// Line and column (1-based) of the value at a field path such as `controller[1].gamma` in TOML
/// text, falling back to the nearest enclosing item that exists.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut span = None;
    let mut table: Option<&DeTable> = Some(doc.get_ref());
    let mut value: Option<&DeValue> = None;
    for segment in path.split('.') {
        let (key, index) = match segment.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (segment, None),
        };
        let t = table.or_else(|| value.and_then(|v| v.as_table()))?;
        let Some((_, v)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        span = Some(v.span());
        value = Some(v.get_ref());
        table = None;
        if let Some(i) = index {
            let Some(item) = v.get_ref().as_array().and_then(|a| a.get(i)) else {
                break;
            };
            span = Some(item.span());
            value = Some(item.get_ref());
        }
    }
    let offset = span?.start;
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    Some((line, col))
}

/// One step of a field path: a table key or a list index.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn render(steps: &[Step]) -> String {
    let mut s = String::new();
    for step in steps {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn child<'a>(v: &'a toml::Value, step: &Step) -> Option<&'a toml::Value> {
    match (v, step) {
        (toml::Value::Table(t), Step::Key(k)) => t.get(k),
        (toml::Value::Array(a), Step::Index(i)) => a.get(*i),
        _ => None,
    }
}

fn children(v: &toml::Value) -> Vec<Step> {
    match v {
        toml::Value::Table(t) => t.keys().map(|k| Step::Key(k.clone())).collect(),
        toml::Value::Array(a) => (0..a.len()).map(Step::Index).collect(),
        _ => Vec::new(),
    }
}

/// `root` with `edit` applied to the item at `path`.
fn edited(root: &toml::Value, path: &[Step], edit: impl FnOnce(&mut toml::Value)) -> toml::Value {
    let mut out = root.clone();
    let mut cur = &mut out;
    for step in path {
        cur = match (cur, step) {
            (toml::Value::Table(t), Step::Key(k)) => t.get_mut(k).expect("path exists"),
            (toml::Value::Array(a), Step::Index(i)) => &mut a[*i],
            _ => unreachable!("path exists"),
        };
    }
    edit(cur);
    out
}

/// `root` without the item at `path` followed by `last`.
fn without(root: &toml::Value, path: &[Step], last: &Step) -> toml::Value {
    edited(root, path, |cur| match (cur, last) {
        (toml::Value::Table(t), Step::Key(k)) => {
            t.remove(k);
        }
        (toml::Value::Array(a), Step::Index(i)) => {
            a.remove(*i);
        }
        _ => unreachable!("child exists"),
    })
}

/// `root` with the list at `path` cut to its first `len` entries.
fn truncated(root: &toml::Value, path: &[Step], len: usize) -> toml::Value {
    edited(root, path, |cur| {
        if let toml::Value::Array(a) = cur {
            a.truncate(len);
        }
    })
}

/// Whether serde's description of an unexpected value (`string "8"`, `integer `-5``, `sequence`)
/// is this value.
fn describes(message: &str, v: &toml::Value) -> bool {
    match v {
        toml::Value::String(s) => {
            message.contains(&format!("string {s:?}")) || message.starts_with(&format!("unknown variant `{s}`"))
        }
        toml::Value::Integer(i) => message.contains(&format!("integer `{i}`")),
        toml::Value::Float(_) => message.contains("floating point `"),
        toml::Value::Boolean(b) => message.contains(&format!("boolean `{b}`")),
        toml::Value::Datetime(_) => message.contains("datetime"),
        toml::Value::Array(_) => message.contains("sequence"),
        toml::Value::Table(_) => message.contains("map"),
    }
}

/// The field path a deserialisation error is about, for errors whose own location cannot say:
/// serde's `flatten` and internally tagged enums (`type = "mrac"`, `dist = "uniform"`) buffer
/// their input, so toml can only point at the enclosing table header. `error_of` deserialises a
/// document and returns its error message.
///
/// Found by removal: a table or list holds the fault if removing it changes the error (removing
/// a valid sibling does not, since serde reports a bad entry as it meets it, before any missing
/// field); in a list, the bad entry is found by bisecting on the list's length, so a list of n
/// entries costs about log2 n deserialisations. Inside the innermost such item, the field is the one the message names (a missing or
/// unknown key) or whose value the message describes (an unknown variant, an invalid type or value).
pub fn culprit(root: &toml::Value, error_of: impl Fn(&toml::Value) -> Option<String>) -> Option<String> {
    let e0 = error_of(root)?;
    let named = |prefix: &str| {
        e0.strip_prefix(prefix)
            .and_then(|rest| rest.split('`').next())
            .map(str::to_string)
    };
    let missing = named("missing field `");
    let unknown = named("unknown field `");
    let changes = |path: &[Step], step: &Step| error_of(&without(root, path, step)).as_deref() != Some(e0.as_str());
    let is_container = |v: &toml::Value| matches!(v, toml::Value::Table(_) | toml::Value::Array(_));
    let mut path: Vec<Step> = Vec::new();
    let mut node = root;
    loop {
        if let toml::Value::Array(items) = node {
            // serde reports the first bad entry of a list, so the error stays e0 exactly when the
            // list keeps that entry: bisect on the list's length (log n deserialisations where
            // removing each entry in turn took n).
            let keeps = |len: usize| error_of(&truncated(root, &path, len)).as_deref() == Some(e0.as_str());
            if items.is_empty() || keeps(0) {
                break;
            }
            let (mut lo, mut hi) = (0, items.len());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if keeps(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let item = &items[hi - 1];
            if is_container(item) {
                node = item;
                path.push(Step::Index(hi - 1));
                continue;
            }
            if missing.is_none() && unknown.is_none() && describes(&e0, item) {
                path.push(Step::Index(hi - 1));
                return Some(render(&path));
            }
            break;
        }
        let container = children(node)
            .into_iter()
            .find(|step| is_container(child(node, step).expect("listed child")) && changes(&path, step));
        match container {
            Some(step) => {
                node = child(node, &step).expect("listed child");
                path.push(step);
            }
            None => break,
        }
    }
    if let Some(field) = missing {
        path.push(Step::Key(field));
    } else if let Some(field) = unknown.filter(|f| node.as_table().is_some_and(|t| t.contains_key(f))) {
        path.push(Step::Key(field));
    } else if let Some(step) = children(node).into_iter().find(|step| {
        let v = child(node, step).expect("listed child");
        node.is_table() && !is_container(v) && describes(&e0, v) && changes(&path, step)
    }) {
        path.push(step);
    }
    (!path.is_empty()).then(|| render(&path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::spec::CampaignSpec;

    const BASE: &str = r#"
[campaign]
name = "t"
samples = 4

[uncertainty]
mass = { dist = "uniform", low = 1.8, high = 2.0 }

[uncertainty.payload]
mass = { dist = "uniform", low = 0.1, high = 0.2 }

[[controller]]
name = "lqr"
type = "lqr"

[[controller]]
name = "mrac"
type = "mrac"
gamma = 0.1
"#;

    fn path_of(text: &str) -> Option<String> {
        let doc = toml::Value::Table(text.parse::<toml::Table>().unwrap());
        culprit(&doc, |v| {
            v.clone()
                .try_into::<CampaignSpec>()
                .err()
                .map(|e| e.message().to_string())
        })
    }

    #[test]
    fn names_the_field_inside_flattened_and_tagged_tables() {
        assert_eq!(path_of(BASE), None);
        let cases = [
            ("gamma = 0.1", "gamma = [0.1]", "controller[1].gamma"),
            ("gamma = 0.1", "gama = 0.1", "controller[1].gama"),
            ("type = \"mrac\"", "type = \"pid\"", "controller[1].type"),
            ("name = \"mrac\"\n", "", "controller[1].name"),
            ("type = \"mrac\"\n", "", "controller[1].type"),
            ("low = 1.8, high = 2.0", "low = 1.8", "uncertainty.mass.high"),
            (
                "low = 1.8, high = 2.0",
                "low = \"1.8\", high = 2.0",
                "uncertainty.mass.low",
            ),
            (
                "dist = \"uniform\", low = 1.8",
                "dist = \"unifrm\", low = 1.8",
                "uncertainty.mass.dist",
            ),
            ("low = 0.1, high = 0.2", "low = 0.1", "uncertainty.payload.mass.high"),
            ("samples = 4", "samples = -5", "campaign.samples"),
            ("samples = 4", "samples = 4\nsamplez = 4", "campaign.samplez"),
        ];
        for (from, to, want) in cases {
            let text = BASE.replacen(from, to, 1);
            assert_eq!(path_of(&text).as_deref(), Some(want), "{to}");
        }
    }

    /// A bad entry at the end of a long list is found in a few dozen deserialisations, not one
    /// per entry (5 000 command steps took 23 s when each was removed in turn).
    #[test]
    fn a_bad_entry_of_a_long_list_costs_logarithmically_many_deserialisations() {
        let n = 5_000;
        for bad in [0, 1, n / 2, n - 1] {
            let mut text = BASE.to_string();
            for i in 0..n {
                let t = if i == bad {
                    "\"late\"".to_string()
                } else {
                    format!("{}", i as f64 * 1e-3)
                };
                text.push_str(&format!("\n[[scenario.commands]]\nt_s = {t}\n"));
            }
            let doc = toml::Value::Table(text.parse::<toml::Table>().unwrap());
            let calls = std::cell::Cell::new(0);
            let path = culprit(&doc, |v| {
                calls.set(calls.get() + 1);
                v.clone()
                    .try_into::<CampaignSpec>()
                    .err()
                    .map(|e| e.message().to_string())
            });
            assert_eq!(path, Some(format!("scenario.commands[{bad}].t_s")));
            // Root and [scenario] keys scanned once each, then about log2(5 000) = 13 cuts.
            assert!(calls.get() <= 40, "{} deserialisations for entry {bad}", calls.get());
        }
    }
}
