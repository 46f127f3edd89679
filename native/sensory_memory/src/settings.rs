//! Process settings from the environment, read and checked as `services/runtime/settings.py`
//! reads them (the same defaults, the same messages for a bad value).

use regex::Regex;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub const DEFAULT_TICKS: i64 = 20_000;

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pacing {
    Realtime,
    Lockstep,
}

impl Pacing {
    pub fn name(&self) -> &'static str {
        match self {
            Pacing::Realtime => "realtime",
            Pacing::Lockstep => "lockstep",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Settings {
    /// The checkout: mind.toml, scenarios/ and schemas/ are found here (LIDA_ROOT, else the
    /// current directory).
    pub root: PathBuf,
    pub agent: String,
    pub scenario: String,
    pub pacing: Pacing,
    pub seed: i64,
    pub ticks: i64,
    pub zenoh_config: String,
    pub zenoh_port: u16,
    pub cpus: Vec<usize>,
    pub rate: f64,
    pub log_level: String,
    pub mind: String,
}

impl Settings {
    pub fn scenarios_dir(&self) -> PathBuf {
        self.root.join("scenarios")
    }

    pub fn schemas_dir(&self) -> PathBuf {
        self.root.join("schemas")
    }

    pub fn mind_path(&self) -> PathBuf {
        if self.mind.is_empty() {
            self.root.join("mind.toml")
        } else {
            PathBuf::from(&self.mind)
        }
    }

    pub fn prefix(&self) -> String {
        format!("lida/{}", self.agent)
    }

    pub fn key(&self, module: &str, channel: &str) -> String {
        format!("{}/{}/{}", self.prefix(), module, channel)
    }

    pub fn scenario_file(&self) -> PathBuf {
        if self.scenario.ends_with(".toml") {
            absolute(Path::new(&self.scenario))
        } else {
            self.scenarios_dir().join(format!("{}.toml", self.scenario))
        }
    }

    pub fn past_end(&self, tick: i64) -> bool {
        self.ticks > 0 && tick > self.ticks
    }
}

fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| {
        std::env::current_dir().map(|d| d.join(path)).unwrap_or_else(|_| path.to_path_buf())
    })
}

fn py_repr(s: &str) -> String {
    crate::pyrepr::str_repr(s)
}

fn int(env: &HashMap<String, String>, name: &str, default: i64, minimum: i64) -> Result<i64, String> {
    let raw = env.get(name).map(|s| s.trim()).unwrap_or("");
    if raw.is_empty() {
        return Ok(default);
    }
    let bad = || format!("{name}={}: expected an integer >= {minimum}", py_repr(raw));
    // Python's int() takes an optional sign and underscores between digits
    let cleaned: String = raw.chars().filter(|c| *c != '_').collect();
    let value: i64 = cleaned.parse().map_err(|_| bad())?;
    if raw.starts_with('_') || raw.ends_with('_') || raw.contains("__") {
        return Err(bad());
    }
    if value < minimum {
        return Err(bad());
    }
    Ok(value)
}

fn cpus(env: &HashMap<String, String>) -> Result<Vec<usize>, String> {
    let raw = env.get("LIDA_CPUS").map(|s| s.trim()).unwrap_or("");
    let raw = if raw.is_empty() { "0,1" } else { raw };
    let bad = || format!("LIDA_CPUS={}: expected CPU numbers separated by commas, e.g. 0,1", py_repr(raw));
    let mut out = Vec::new();
    for part in raw.split(',') {
        let n: i64 = part.trim().parse().map_err(|_| bad())?;
        if n < 0 {
            return Err(bad());
        }
        out.push(n as usize);
    }
    Ok(out)
}

/// Read and check every LIDA_* variable (and ZENOH_CONFIG) of `env`.
pub fn from_env(env: &HashMap<String, String>) -> Result<Settings, String> {
    let get = |name: &str| env.get(name).map(|s| s.trim().to_string()).unwrap_or_default();
    let root = match get("LIDA_ROOT") {
        r if r.is_empty() => std::env::current_dir().map_err(|e| format!("cannot read the current directory: {e}"))?,
        r => absolute(Path::new(&r)),
    };
    let agent = match get("LIDA_AGENT") {
        a if a.is_empty() => "a1".to_string(),
        a => a,
    };
    if !Regex::new(r"^[A-Za-z0-9_-]+$").unwrap().is_match(&agent) {
        return Err(format!(
            "LIDA_AGENT={}: expected letters, digits, '_' or '-' (one key segment)",
            py_repr(&agent)
        ));
    }
    let scenario = match get("LIDA_SCENARIO") {
        s if s.is_empty() => "grip".to_string(),
        s => s,
    };
    let scenarios = root.join("scenarios");
    if scenario.ends_with(".toml") {
        if !Path::new(&scenario).is_file() {
            return Err(format!("LIDA_SCENARIO={}: no such declaration file", py_repr(&scenario)));
        }
    } else if !scenarios.join(format!("{scenario}.toml")).is_file() {
        let mut known: Vec<String> = std::fs::read_dir(&scenarios)
            .map(|dir| {
                dir.filter_map(|e| e.ok())
                    .filter_map(|e| {
                        let p = e.path();
                        (p.extension().and_then(|x| x.to_str()) == Some("toml"))
                            .then(|| p.file_stem().map(|s| s.to_string_lossy().to_string()))
                            .flatten()
                    })
                    .collect()
            })
            .unwrap_or_default();
        known.sort();
        return Err(format!(
            "LIDA_SCENARIO={}: expected one of {} (files in {})",
            py_repr(&scenario),
            known.join(", "),
            scenarios.display()
        ));
    }
    let pacing = match get("LIDA_PACING").as_str() {
        "" | "realtime" => Pacing::Realtime,
        "lockstep" => Pacing::Lockstep,
        other => return Err(format!("LIDA_PACING={}: expected one of realtime, lockstep", py_repr(other))),
    };
    let zenoh_config = get("ZENOH_CONFIG");
    if !zenoh_config.is_empty() && !Path::new(&zenoh_config).is_file() {
        return Err(format!(
            "ZENOH_CONFIG={}: expected the path of a json5 Zenoh config file",
            py_repr(&zenoh_config)
        ));
    }
    let raw_rate = match get("LIDA_RATE") {
        r if r.is_empty() => "1.0".to_string(),
        r => r,
    };
    let rate: f64 = raw_rate.parse().unwrap_or(-1.0);
    if !(rate > 0.0 && rate.is_finite()) {
        return Err(format!(
            "LIDA_RATE={}: expected a number > 0 (simulated seconds per wall second)",
            py_repr(&raw_rate)
        ));
    }
    let level = match get("LIDA_LOG_LEVEL").to_uppercase() {
        l if l.is_empty() => "INFO".to_string(),
        l => l,
    };
    if !["DEBUG", "INFO", "WARNING", "ERROR"].contains(&level.as_str()) {
        return Err(format!("LIDA_LOG_LEVEL={}: expected DEBUG, INFO, WARNING or ERROR", py_repr(&level)));
    }
    let mind = get("LIDA_MIND");
    if !mind.is_empty() && !Path::new(&mind).is_file() {
        return Err(format!("LIDA_MIND={}: expected the path of a wiring file like mind.toml", py_repr(&mind)));
    }
    let seed = int(env, "LIDA_SEED", 0, 0)?;
    let ticks = int(env, "LIDA_TICKS", DEFAULT_TICKS, 0)?;
    let port = int(env, "LIDA_ZENOH_PORT", 7447, 1024)?;
    if port > 65535 - 64 {
        return Err(format!("LIDA_ZENOH_PORT={port}: expected a port from 1024 to {}", 65535 - 64));
    }
    Ok(Settings {
        root,
        agent,
        scenario,
        pacing,
        seed,
        ticks,
        zenoh_config,
        zenoh_port: port as u16,
        cpus: cpus(env)?,
        rate,
        log_level: level,
        mind,
    })
}
