//! The mind's wiring (mind.toml), read and checked as `services/runtime/wiring.py` does:
//! modules in file order, what each publishes (channel -> schema) and consumes, the clock
//! module, and the processes of the mind (its modules, then the recorder if it has one).

use std::path::Path;

/// "step" goes on the wire (protocol 2); "watermark" and "manifest" are its per-channel views in recordings.
pub const RUNTIME_CHANNELS: [&str; 4] = ["step", "watermark", "manifest", "health"];

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Input {
    pub port: String,
    pub module: String,
    pub channel: String,
    pub schema: String,
}

#[derive(Clone, Debug)]
pub struct Module {
    pub name: String,
    pub publishes: Vec<(String, String)>,
    pub inputs: Vec<Input>,
    pub clock: bool,
}

impl Module {
    /// Modules this one consumes from, sorted.
    pub fn producers(&self) -> Vec<String> {
        let mut p: Vec<String> = self.inputs.iter().map(|i| i.module.clone()).collect();
        p.sort();
        p.dedup();
        p
    }
}

#[derive(Clone, Debug)]
pub struct Wiring {
    pub modules: Vec<Module>,
    pub recorder: bool,
}

impl Wiring {
    pub fn processes(&self) -> Vec<String> {
        let mut p: Vec<String> = self.modules.iter().map(|m| m.name.clone()).collect();
        if self.recorder {
            p.push("recorder".into());
        }
        p
    }

    pub fn module(&self, name: &str) -> Option<&Module> {
        self.modules.iter().find(|m| m.name == name)
    }

    pub fn clock(&self) -> &str {
        &self.modules.iter().find(|m| m.clock).expect("checked at load").name
    }

    /// The schema of any channel, runtime channels included.
    pub fn schema_of(&self, module: &str, channel: &str) -> Option<String> {
        if RUNTIME_CHANNELS.contains(&channel) {
            return Some(channel.to_string());
        }
        if module == self.clock() && channel == "clock" {
            return Some("clock".into());
        }
        self.module(module)?.publishes.iter().find(|(c, _)| c == channel).map(|(_, s)| s.clone())
    }
}

fn table<'a>(raw: Option<&'a toml::Value>, path: &Path, where_: &str) -> Result<Option<&'a toml::Table>, String> {
    match raw {
        None => Ok(None),
        Some(toml::Value::Table(t)) => Ok(Some(t)),
        Some(_) => Err(format!("{}: {where_}: expected a table", path.display())),
    }
}

fn value_repr(v: &toml::Value) -> String {
    crate::pyrepr::Decl::from_toml(v).repr()
}

/// Read and check a wiring file; `schemas` are the known message types.
pub fn load(path: &Path, schemas: &[String]) -> Result<Wiring, String> {
    let text = std::fs::read_to_string(path).map_err(|_| format!("{}: no such wiring file", path.display()))?;
    let raw: toml::Table =
        text.parse().map_err(|e: toml::de::Error| format!("{}: not TOML: {}", path.display(), e.message()))?;
    let modules_raw = match raw.get("modules") {
        Some(toml::Value::Table(t)) => t,
        _ => return Err(format!("{}: [modules]: expected a table", path.display())),
    };
    let keys = ["clock", "consumes", "core", "publishes"];
    let mut published: Vec<(String, Vec<(String, String)>)> = Vec::new();
    let mut clocks = Vec::new();
    for (name, spec) in modules_raw {
        let spec = table(Some(spec), path, &format!("[modules.{name}]"))?.unwrap();
        let mut unknown: Vec<&String> = spec.keys().filter(|k| !keys.contains(&k.as_str())).collect();
        unknown.sort();
        if let Some(k) = unknown.first() {
            return Err(format!(
                "{}: modules.{name}.{k}: unknown key; expected one of {}",
                path.display(),
                keys.join(", ")
            ));
        }
        let clock = match spec.get("clock") {
            None => false,
            Some(toml::Value::Boolean(b)) => *b,
            Some(v) => {
                return Err(format!(
                    "{}: modules.{name}.clock: expected true or false, got {}",
                    path.display(),
                    value_repr(v)
                ))
            }
        };
        let mut pubs = Vec::new();
        if let Some(t) = table(spec.get("publishes"), path, &format!("modules.{name}.publishes"))? {
            for (channel, schema) in t {
                if RUNTIME_CHANNELS.contains(&channel.as_str()) || channel == "clock" {
                    return Err(format!(
                        "{}: modules.{name}.publishes.{channel}: '{channel}' is a runtime channel",
                        path.display()
                    ));
                }
                match schema {
                    toml::Value::String(s) if schemas.contains(s) => pubs.push((channel.clone(), s.clone())),
                    other => {
                        return Err(format!(
                            "{}: modules.{name}.publishes.{channel}: expected a schema name, got {}; known: {}",
                            path.display(),
                            value_repr(other),
                            schemas.join(", ")
                        ))
                    }
                }
            }
        }
        published.push((name.clone(), pubs));
        if clock {
            clocks.push(name.clone());
        }
    }
    if clocks.len() != 1 {
        let got = if clocks.is_empty() {
            "none".to_string()
        } else {
            format!("[{}]", clocks.iter().map(|c| crate::pyrepr::str_repr(c)).collect::<Vec<_>>().join(", "))
        };
        return Err(format!("{}: expected exactly one module with clock = true, got {got}", path.display()));
    }
    let mut modules = Vec::new();
    for (name, spec) in modules_raw {
        let spec = spec.as_table().unwrap();
        let mut inputs = Vec::new();
        if let Some(t) = table(spec.get("consumes"), path, &format!("modules.{name}.consumes"))? {
            for (port, source) in t {
                let text = match source {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                let (module, channel) = text.split_once('/').unwrap_or((text.as_str(), ""));
                let schema = published
                    .iter()
                    .find(|(m, _)| m == module)
                    .and_then(|(_, pubs)| pubs.iter().find(|(c, _)| c == channel))
                    .map(|(_, s)| s.clone());
                let Some(schema) = schema else {
                    return Err(format!(
                        "{}: modules.{name}.consumes.{port}: {} is not a published channel \
                         (expected \"module/channel\" of a module's publishes)",
                        path.display(),
                        crate::pyrepr::str_repr(&text)
                    ));
                };
                inputs.push(Input { port: port.clone(), module: module.into(), channel: channel.into(), schema });
            }
        }
        let pubs = published.iter().find(|(m, _)| m == name).unwrap().1.clone();
        modules.push(Module { name: name.clone(), publishes: pubs, inputs, clock: clocks.contains(name) });
    }
    let recorder = match raw.get("recorder") {
        None => false,
        Some(toml::Value::Table(t)) => {
            if let Some(k) = t.keys().min() {
                return Err(format!("{}: recorder.{k}: unknown key; [recorder] takes no keys", path.display()));
            }
            true
        }
        Some(_) => return Err(format!("{}: [recorder]: expected a table", path.display())),
    };
    Ok(Wiring { modules, recorder })
}
