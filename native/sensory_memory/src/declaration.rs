//! The agent declaration (scenarios/<name>.toml): `[agent] extends` merged as
//! `services/runtime/declarations.py` does, and the `[sensory_memory]` table checked key by
//! key into the module's parameters, with the same messages for unknown keys and bad values.

use crate::core::{reference_pattern, source_pattern, Detector, Op, Params, Threshold, OPS};
use crate::pyrepr::{float_repr, str_repr, Decl};
use indexmap::IndexMap;
use std::path::{Path, PathBuf};

pub type Table = IndexMap<String, Decl>;

fn parse(path: &Path) -> Result<Table, String> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!("{}: no such declaration file", path.display()))
        }
        Err(e) => return Err(format!("{}: cannot read: {e}", path.display())),
    };
    let raw: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| format!("{}: not valid TOML: {}", path.display(), e.message()))?;
    Ok(raw.iter().map(|(k, v)| (k.clone(), Decl::from_toml(v))).collect())
}

/// Parse a declaration file, laying it over the scenario it extends (`scenarios` is the
/// folder of the shipped scenarios).
pub fn read(path: &Path, scenarios: &Path) -> Result<Table, String> {
    read_seen(path, scenarios, &[])
}

fn read_seen(path: &Path, scenarios: &Path, seen: &[PathBuf]) -> Result<Table, String> {
    let raw = parse(path)?;
    let base_name = match raw.get("agent") {
        Some(Decl::Table(agent)) => agent.get("extends").cloned(),
        _ => None,
    };
    let base_name = match base_name {
        None => return Ok(raw),
        Some(Decl::Str(s)) => s,
        Some(other) => {
            return Err(format!(
                "{}: agent.extends: expected a scenario name, got {}",
                path.display(),
                other.repr()
            ))
        }
    };
    let file = format!("{base_name}.toml");
    let mut base_path = path.with_file_name(&file);
    if !base_path.is_file() {
        base_path = scenarios.join(&file);
    }
    if seen.iter().any(|p| *p == base_path) || base_path == path {
        return Err(format!("{}: agent.extends: {} extends itself in a cycle", path.display(), str_repr(&base_name)));
    }
    let mut chain = seen.to_vec();
    chain.push(path.to_path_buf());
    let base = read_seen(&base_path, scenarios, &chain)?;
    Ok(overlay(base, raw))
}

/// `top` over `base`: tables merge recursively, anything else is replaced.
fn overlay(base: Table, top: Table) -> Table {
    let mut merged = base;
    for (key, value) in top {
        let replaced = match (value, merged.get_mut(&key)) {
            (Decl::Table(t), Some(Decl::Table(b))) => {
                let b = std::mem::take(b);
                Decl::Table(overlay(b, t))
            }
            (v, _) => v,
        };
        merged.insert(key, replaced);
    }
    merged
}

/// The module's parameters from a declaration file (a missing section means defaults).
pub fn section(path: &Path, scenarios: &Path, name: &str) -> Result<Params, String> {
    let raw = read(path, scenarios)?;
    let shown = path.display().to_string();
    match raw.get(name) {
        None => build(&Table::new(), &shown, name),
        Some(Decl::Table(t)) => build(t, &shown, name),
        Some(_) => Err(format!("{shown}: [{name}]: expected a table")),
    }
}

fn expected(path: &str, where_: &str, what: &str, value: &Decl) -> String {
    format!("{path}: {where_}: expected {what}, got {}", value.repr())
}

fn unknown(path: &str, where_: &str, table: &Table, fields: &[&str]) -> Result<(), String> {
    let mut extra: Vec<&String> = table.keys().filter(|k| !fields.contains(&k.as_str())).collect();
    extra.sort();
    if let Some(key) = extra.first() {
        let mut sorted = fields.to_vec();
        sorted.sort();
        return Err(format!("{path}: {where_}.{key}: unknown key; expected one of {}", sorted.join(", ")));
    }
    Ok(())
}

fn integer(path: &str, where_: &str, value: &Decl) -> Result<i64, String> {
    match value {
        Decl::Int(i) => Ok(*i),
        _ => Err(expected(path, where_, "an integer", value)),
    }
}

/// Build the parameters from the module's table (`path` names the file in messages).
pub fn build(table: &Table, path: &str, where_: &str) -> Result<Params, String> {
    unknown(path, where_, table, &["period", "phase", "detectors"])?;
    let mut params = Params::default();
    for (key, value) in table {
        let at = format!("{where_}.{key}");
        match key.as_str() {
            "period" => params.period = integer(path, &at, value)?,
            "phase" => params.phase = integer(path, &at, value)?,
            _ => {
                let Decl::List(items) = value else { return Err(expected(path, &at, "an array", value)) };
                let mut detectors = Vec::new();
                for (i, item) in items.iter().enumerate() {
                    let at = format!("{at}[{i}]");
                    let Decl::Table(t) = item else { return Err(expected(path, &at, "a table", item)) };
                    detectors.push(detector(t, path, &at)?);
                }
                params.detectors = detectors;
            }
        }
    }
    if params.period < 1 {
        return Err(format!("{path}: {where_}.period: expected an integer >= 1, got {}", params.period));
    }
    if !(0 <= params.phase && params.phase < params.period) {
        return Err(format!("{path}: {where_}.phase: expected an integer in [0, period), got {}", params.phase));
    }
    let mut seen = std::collections::HashSet::new();
    for (i, d) in params.detectors.iter().enumerate() {
        if !seen.insert(d.name.clone()) {
            return Err(format!(
                "{path}: {where_}.detectors[{i}].name: expected a unique name, got {} again",
                str_repr(&d.name)
            ));
        }
    }
    Ok(params)
}

fn thresholds_repr(thresholds: &[Threshold]) -> String {
    let items: Vec<String> = thresholds
        .iter()
        .map(|t| match t {
            Threshold::Number(n) => float_repr(*n),
            Threshold::Reference(s) => str_repr(s),
        })
        .collect();
    format!("[{}]", items.join(", "))
}

fn detector(table: &Table, path: &str, where_: &str) -> Result<Detector, String> {
    unknown(path, where_, table, &["name", "source", "op", "thresholds"])?;
    let (mut name, mut source) = (None, None);
    let mut op = Op::Gt;
    let mut thresholds = Vec::new();
    for (key, value) in table {
        let at = format!("{where_}.{key}");
        match key.as_str() {
            "name" | "source" => {
                let Decl::Str(s) = value else { return Err(expected(path, &at, "a string", value)) };
                if key == "name" {
                    name = Some(s.clone());
                } else {
                    source = Some(s.clone());
                }
            }
            "op" => {
                op = match value {
                    Decl::Str(s) => OPS.iter().find(|(n, _)| n == s).map(|(_, op)| *op),
                    _ => None,
                }
                .ok_or_else(|| {
                    let names: Vec<String> = OPS.iter().map(|(n, _)| str_repr(n)).collect();
                    expected(path, &at, &format!("one of {}", names.join(", ")), value)
                })?;
            }
            _ => {
                let Decl::List(items) = value else { return Err(expected(path, &at, "an array", value)) };
                thresholds.clear();
                for (i, item) in items.iter().enumerate() {
                    thresholds.push(match item {
                        Decl::Int(n) => Threshold::Number(*n as f64),
                        Decl::Float(f) => Threshold::Number(*f),
                        Decl::Str(s) => Threshold::Reference(s.clone()),
                        _ => return Err(expected(path, &format!("{at}[{i}]"), "a number or a string", item)),
                    });
                }
            }
        }
    }
    let missing: Vec<String> = [("name", &name), ("source", &source)]
        .iter()
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| format!("'{n}'"))
        .collect();
    if !missing.is_empty() {
        let what = if missing.len() == 1 {
            format!("missing 1 required positional argument: {}", missing[0])
        } else {
            format!("missing 2 required positional arguments: {} and {}", missing[0], missing[1])
        };
        return Err(format!("{path}: [{where_}]: Detector.__init__() {what}"));
    }
    let d = Detector { name: name.unwrap(), source: source.unwrap(), op, thresholds };
    check(&d).map_err(|e| format!("{path}: {where_}.{e}"))?;
    Ok(d)
}

/// Reject a detector whose op, thresholds or source cannot work.
fn check(d: &Detector) -> Result<(), String> {
    if d.name.is_empty() {
        return Err("name: expected a non-empty string, got ''".into());
    }
    if !source_pattern().is_match(&d.source) {
        return Err(format!("source: expected a dotted path or stimuli:<name>, got {}", str_repr(&d.source)));
    }
    let wanted = d.op.threshold_count();
    if d.thresholds.len() != wanted {
        return Err(format!(
            "thresholds: expected {wanted} for op {}, got {}",
            str_repr(d.op.name()),
            thresholds_repr(&d.thresholds)
        ));
    }
    for t in &d.thresholds {
        match t {
            Threshold::Reference(s) if !reference_pattern().is_match(s) => {
                return Err(format!("thresholds: expected a number or \"path - 0.003\", got {}", str_repr(s)))
            }
            Threshold::Number(n) if !n.is_finite() => {
                return Err(format!("thresholds: expected finite numbers, got {}", float_repr(*n)))
            }
            _ => {}
        }
    }
    Ok(())
}

/// Build the parameters from a JSON table (the test vectors' `declaration`).
pub fn from_json(value: &serde_json::Value, where_: &str) -> Result<Params, String> {
    match Decl::from_json(value) {
        Decl::Table(t) => build(&t, "(json)", where_),
        other => Err(format!("(json): [{where_}]: expected a table, got {}", other.repr())),
    }
}
