//! The shared test vectors (protocol/vectors/sensory_memory/*.json, written from the Python
//! core): each file's declaration builds the core, every scheduled tick up to the last step
//! listed is stepped with that step's inputs (none for a tick not listed), and the outputs
//! must equal the recorded ones exactly: the same maps, keys in the same order, every float
//! the same bits, frame_tick the same integer.

use lida_sensory_memory::core::{Frame, Outputs, SensoryMemory};
use lida_sensory_memory::declaration;
use serde_json::{Map, Value};
use std::path::PathBuf;

fn vectors_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../protocol/vectors/sensory_memory")
}

fn same_float(got: f64, want: &Value) -> bool {
    want.is_f64() && want.as_f64().map(|w| w.to_bits() == got.to_bits()).unwrap_or(false)
}

fn compare_map(got: &[(String, f64)], want: &Value, at: &str) -> Result<(), String> {
    let Some(want) = want.as_object() else { return Err(format!("{at}: recorded is not a map")) };
    let got_keys: Vec<&str> = got.iter().map(|(k, _)| k.as_str()).collect();
    let want_keys: Vec<&str> = want.keys().map(|k| k.as_str()).collect();
    if got_keys != want_keys {
        return Err(format!("{at}: keys {got_keys:?}, recorded {want_keys:?}"));
    }
    for (k, v) in got {
        if !same_float(*v, &want[k]) {
            return Err(format!("{at}.{k}: got {v:?} ({:#x}), recorded {}", v.to_bits(), want[k]));
        }
    }
    Ok(())
}

fn compare(outputs: &Outputs, want: &Map<String, Value>, at: &str) -> Result<(), String> {
    let empty = Vec::new();
    let features = want.get("features").and_then(|v| v.as_array()).unwrap_or(&empty);
    let dorsal = want.get("dorsal").and_then(|v| v.as_array()).unwrap_or(&empty);
    for channel in want.keys() {
        if channel != "features" && channel != "dorsal" {
            return Err(format!("{at}: recorded output on an unknown channel {channel}"));
        }
    }
    if outputs.features.len() != features.len() || outputs.dorsal.len() != dorsal.len() {
        return Err(format!(
            "{at}: {} features and {} dorsal messages, recorded {} and {}",
            outputs.features.len(),
            outputs.dorsal.len(),
            features.len(),
            dorsal.len()
        ));
    }
    for (i, (got, body)) in outputs.features.iter().zip(features).enumerate() {
        let keys: Vec<&String> = body.as_object().map(|m| m.keys().collect()).unwrap_or_default();
        if keys != ["features"] {
            return Err(format!("{at} features[{i}]: recorded body keys {keys:?}"));
        }
        compare_map(got, &body["features"], &format!("{at} features[{i}]"))?;
    }
    for (i, (got, body)) in outputs.dorsal.iter().zip(dorsal).enumerate() {
        let keys: Vec<&String> = body.as_object().map(|m| m.keys().collect()).unwrap_or_default();
        if keys != ["values", "frame_tick"] {
            return Err(format!("{at} dorsal[{i}]: recorded body keys {keys:?}"));
        }
        compare_map(&got.values, &body["values"], &format!("{at} dorsal[{i}].values"))?;
        let want_tick = &body["frame_tick"];
        if !(want_tick.is_i64() && want_tick.as_i64() == Some(got.frame_tick)) {
            return Err(format!("{at} dorsal[{i}].frame_tick: got {}, recorded {want_tick}", got.frame_tick));
        }
    }
    Ok(())
}

fn check_file(path: &PathBuf) -> Result<usize, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let params = declaration::from_json(&doc["declaration"], "sensory_memory")?;
    let mut core = SensoryMemory::new(params);
    let steps = doc["steps"].as_array().ok_or("no steps")?;
    let mut tick = core.first_tick();
    let mut compared = 0;
    for step in steps {
        let at_tick = step["tick"].as_i64().ok_or("a step without a tick")?;
        while tick < at_tick {
            let outputs = core.step(tick, &[]);
            if outputs != Outputs::default() {
                return Err(format!("tick {tick} (not listed): outputs without inputs"));
            }
            tick = core.next_step_tick(tick);
        }
        if tick != at_tick {
            return Err(format!("step at tick {at_tick} is off the schedule (next scheduled {tick})"));
        }
        let messages = step["inputs"].get("frame").and_then(|v| v.as_array()).cloned().unwrap_or_default();
        for port in step["inputs"].as_object().map(|m| m.keys().cloned().collect::<Vec<_>>()).unwrap_or_default() {
            if port != "frame" {
                return Err(format!("tick {at_tick}: input on an unknown port {port}"));
            }
        }
        let bodies: Vec<(i64, Map<String, Value>)> = messages
            .iter()
            .map(|m| (m["tick"].as_i64().unwrap(), m["body"].as_object().cloned().unwrap()))
            .collect();
        let frames: Vec<Frame> = bodies.iter().map(|(t, b)| Frame { tick: *t, body: b }).collect();
        let outputs = core.step(at_tick, &frames);
        let want = step["outputs"].as_object().cloned().unwrap_or_default();
        compare(&outputs, &want, &format!("tick {at_tick}"))?;
        compared += outputs.features.len() + outputs.dorsal.len();
        tick = core.next_step_tick(tick);
    }
    Ok(compared)
}

#[test]
fn the_shared_vectors_replay_exactly() {
    let dir = vectors_dir();
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(d) => d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "json")).collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    if files.is_empty() {
        eprintln!("note: no vector files in {}: nothing to compare (skipped)", dir.display());
        return;
    }
    let mut failures = Vec::new();
    for path in &files {
        match check_file(path) {
            Ok(n) => eprintln!("{}: {n} outputs equal", path.file_name().unwrap().to_string_lossy()),
            Err(e) => failures.push(format!("{}: {e}", path.display())),
        }
    }
    assert!(failures.is_empty(), "vector mismatches:\n{}", failures.join("\n"));
}
