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
