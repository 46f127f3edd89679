//! The wire contract's JSON Schemas: each `schemas/<name>.json` composed with
//! `schemas/envelope.json` into one schema of the whole message, as
//! `services/runtime/schemas.py` `_compose` does, and validated with JSON Schema 2020-12.

use crate::envelope::Message;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

pub struct Schema {
    pub name: String,
    pub version: i64,
    validator: jsonschema::Validator,
}

/// Why a message does not fit: "version" (another type or version) or "schema".
#[derive(Debug, PartialEq, Eq)]
pub struct Invalid {
    pub kind: &'static str,
    pub reason: String,
}

impl Schema {
    /// None if the message fits, else the kind and a one-line reason naming the first bad path.
    /// On success the message's JSON body is filled in.
    pub fn check(&self, message: &mut Message) -> Option<Invalid> {
        if message.schema != self.name || message.version != self.version {
            return Some(Invalid {
                kind: "version",
                reason: format!(
                    "schema {} v{}, expected {} v{}",
                    message.schema, message.version, self.name, self.version
                ),
            });
        }
        let wire = match message.wire_json() {
            Ok(w) => w,
            Err(e) => {
                let mut reason = format!("(root): cannot validate: {e}");
                reason.truncate(300);
                return Some(Invalid { kind: "schema", reason });
            }
        };
        if self.validator.is_valid(&wire) {
            if let Value::Object(mut m) = wire {
                if let Some(Value::Object(body)) = m.shift_remove("body") {
                    message.body = body;
                }
            }
            return None;
        }
        let reason = match self.validator.iter_errors(&wire).next() {
            Some(error) => {
                let path = error.instance_path().to_string();
                let parts: Vec<&str> = path.split('/').filter(|p| !p.is_empty()).collect();
                let where_ = if parts.is_empty() { "(root)".to_string() } else { parts.join("/") };
                let text = error.to_string();
                if error.instance().is_null() && text.contains("null is not of type") {
                    format!("{where_}: not a finite number")
                } else {
                    format!("{where_}: {text}")
                }
            }
            None => "(root): invalid".to_string(),
        };
        let mut reason = reason;
        if reason.len() > 300 {
            let mut cut = 300;
            while !reason.is_char_boundary(cut) {
                cut -= 1;
            }
            reason.truncate(cut);
        }
        Some(Invalid { kind: "schema", reason })
    }
}

/// Every message type of one folder.
pub struct Registry {
    schemas: BTreeMap<String, Schema>,
}

fn compose(name: &str, body: &Value, envelope: &Value) -> Result<(i64, Value), String> {
    let version = body
        .get("x-version")
        .and_then(|v| if v.is_i64() { v.as_i64() } else { None })
        .ok_or_else(|| format!("schemas/{name}.json: x-version must be an integer"))?;
    let mut document = envelope.clone();
    let obj = document.as_object_mut().ok_or("schemas/envelope.json: expected an object")?;
    obj.insert("$id".into(), json!(format!("lida:{name}/v{version}")));
    obj.insert("title".into(), json!(name));
    obj.insert("description".into(), body.get("description").cloned().unwrap_or(json!("")));
    let props = obj
        .get_mut("properties")
        .and_then(|p| p.as_object_mut())
        .ok_or("schemas/envelope.json: expected properties")?;
    props.insert("schema".into(), json!({"const": name}));
    props.insert("version".into(), json!({"const": version}));
    let mut inner = body.as_object().cloned().unwrap_or_default();
    for k in ["$schema", "x-version", "$id"] {
        inner.shift_remove(k);
    }
    props.insert("body".into(), Value::Object(inner));
    Ok((version, document))
}

impl Registry {
    pub fn load(folder: &Path) -> Result<Registry, String> {
        let read = |p: &Path| -> Result<Value, String> {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
            serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", p.display()))
        };
        let envelope = read(&folder.join("envelope.json"))?;
        let mut paths: Vec<_> = std::fs::read_dir(folder)
            .map_err(|e| format!("{}: cannot read: {e}", folder.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().and_then(|x| x.to_str()) == Some("json"))
            .collect();
        paths.sort();
        let mut schemas = BTreeMap::new();
        for path in paths {
            let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("").to_string();
            if name == "envelope" {
                continue;
            }
            let body = read(&path)?;
            let (version, document) = compose(&name, &body, &envelope)?;
            let validator = jsonschema::draft202012::new(&document)
                .map_err(|e| format!("schemas/{name}.json: not a valid JSON Schema: {e}"))?;
            schemas.insert(name.clone(), Schema { name, version, validator });
        }
        Ok(Registry { schemas })
    }

    pub fn get(&self, name: &str) -> Result<&Schema, String> {
        self.schemas.get(name).ok_or_else(|| {
            let known: Vec<&str> = self.schemas.keys().map(|s| s.as_str()).collect();
            format!("no schema named '{name}'; known: {}", known.join(", "))
        })
    }

    pub fn names(&self) -> Vec<String> {
        self.schemas.keys().cloned().collect()
    }
}
