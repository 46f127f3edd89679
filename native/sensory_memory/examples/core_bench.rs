//! The per-frame cost of the module's work outside Zenoh: decode a sensor frame's msgpack,
//! validate it against the composed schema, step the core, encode the features and dorsal
//! messages. Frames and declaration come from a vector file.
//!
//!     bin/native sensory_memory --example core_bench protocol/vectors/sensory_memory/grip.json [repeats]
//!
//! (from the checkout's root; the schemas are the checkout's, found from this crate's folder)

use lida_sensory_memory::core::{Frame, SensoryMemory};
use lida_sensory_memory::envelope::{decode, encode, map};
use lida_sensory_memory::schemas::Registry;
use lida_sensory_memory::{declaration, envelope};
use rmpv::Value as Mp;
use std::time::Instant;

fn to_mp(v: &serde_json::Value) -> Mp {
    match v {
        serde_json::Value::Null => Mp::Nil,
        serde_json::Value::Bool(b) => Mp::Boolean(*b),
        serde_json::Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Mp::from(i)
            } else {
                Mp::F64(n.as_f64().unwrap())
            }
        }
        serde_json::Value::String(s) => Mp::from(s.as_str()),
        serde_json::Value::Array(a) => Mp::Array(a.iter().map(to_mp).collect()),
        serde_json::Value::Object(m) => map(m.iter().map(|(k, v)| (k.clone(), to_mp(v)))),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("a vector file");
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let schemas = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas");
    let registry = Registry::load(&schemas).unwrap();
    let schema = registry.get("sensor_frame").unwrap();
    let mut payloads = Vec::new();
    for step in doc["steps"].as_array().unwrap() {
        for m in step["inputs"]["frame"].as_array().into_iter().flatten() {
            let body = to_mp(&m["body"]);
            payloads.push(encode("sensor_frame", 1, "sim", m["seq"].as_i64().unwrap(), m["tick"].as_i64().unwrap(), body));
        }
    }
    let mut out_bytes = 0usize;
    let mut split = [0f64; 4];
    let start = Instant::now();
    for _ in 0..repeats {
        let params = declaration::from_json(&doc["declaration"], "sensory_memory").unwrap();
        let mut core = SensoryMemory::new(params);
        for (i, p) in payloads.iter().enumerate() {
            let t0 = Instant::now();
            let mut m = decode(p, "lida/a1/sim/sensors").unwrap();
            let t1 = Instant::now();
            assert!(schema.check(&mut m).is_none());
            let t2 = Instant::now();
            let out = core.step(m.tick + 1, &[Frame { tick: m.tick, body: &m.body }]);
            let t3 = Instant::now();
            split[0] += (t1 - t0).as_secs_f64();
            split[1] += (t2 - t1).as_secs_f64();
            split[2] += (t3 - t2).as_secs_f64();
            for f in out.features {
                let b = map([("features", map(f.into_iter().map(|(k, v)| (k, Mp::F64(v)))))]);
                out_bytes += envelope::encode("features", 1, "sensory_memory", i as i64, m.tick + 1, b).len();
            }
            for d in out.dorsal {
                let values = map(d.values.into_iter().map(|(k, v)| (k, Mp::F64(v))));
                let b = map([("values", values), ("frame_tick", Mp::from(d.frame_tick))]);
                out_bytes += envelope::encode("dorsal", 1, "sensory_memory", i as i64, m.tick + 1, b).len();
            }
        }
    }
    let n = payloads.len() * repeats;
    let us = start.elapsed().as_secs_f64() * 1e6 / n as f64;
    let per = |x: f64| x * 1e6 / n as f64;
    println!("  decode {:.1} us, validate {:.1} us, core {:.1} us", per(split[0]), per(split[1]), per(split[2]));
    println!("{n} frames: {us:.1} us per frame (decode, validate, detectors and dorsal, encode; {out_bytes} bytes out)");
}
