//! The checkout's contract files as this program reads them: schemas/, mind.toml, scenarios/.

use lida_sensory_memory::core::Op;
use lida_sensory_memory::declaration;
use lida_sensory_memory::envelope::{decode, encode, map};
use lida_sensory_memory::lockstep::{Lockstep, Port};
use lida_sensory_memory::schemas::Registry;
use lida_sensory_memory::shell::Clock;
use lida_sensory_memory::wiring;
use rmpv::Value as Mp;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn frame(beam: Mp) -> Vec<u8> {
    let body = map([
        ("joints", map([("joint1", Mp::F64(0.1))])),
        ("aperture", Mp::F64(0.01)),
        ("wrist_force", Mp::Array(vec![Mp::F64(0.0), Mp::F64(0.0), Mp::F64(1.0)])),
        ("touch", map::<&str>([])),
        ("beam", beam),
        ("ir", map([("upper", Mp::from(-1))])),
    ]);
    encode("sensor_frame", 1, "sim", 0, 10, body)
}

#[test]
fn frames_are_validated_by_the_composed_schema() {
    let registry = Registry::load(&root().join("schemas")).unwrap();
    let schema = registry.get("sensor_frame").unwrap();
    let mut good = decode(&frame(Mp::F64(0.004)), "lida/a1/sim/sensors").unwrap();
    assert_eq!(schema.check(&mut good), None);
    assert_eq!(good.body["beam"].as_f64(), Some(0.004));
    let mut nan = decode(&frame(Mp::F64(f64::NAN)), "k").unwrap();
    let bad = schema.check(&mut nan).unwrap();
    assert_eq!((bad.kind, bad.reason.as_str()), ("schema", "body/beam: not a finite number"));
    let mut inf = decode(&frame(Mp::F64(f64::INFINITY)), "k").unwrap();
    assert_eq!(schema.check(&mut inf).unwrap().kind, "schema");
    let mut text = decode(&frame(Mp::from("x")), "k").unwrap();
    assert_eq!(schema.check(&mut text).unwrap().kind, "schema");
    let mut bytes = decode(&frame(Mp::Binary(vec![1])), "k").unwrap();
    assert!(schema.check(&mut bytes).unwrap().reason.contains("cannot validate"));
    let mut other = decode(&encode("sensor_frame", 2, "sim", 0, 0, map::<&str>([])), "k").unwrap();
    assert_eq!(schema.check(&mut other).unwrap().kind, "version");
    let mut negative = decode(&encode("sensor_frame", 1, "sim", 0, -1, map([("beam", Mp::F64(0.0))])), "k").unwrap();
    assert_eq!(schema.check(&mut negative).unwrap().kind, "schema");
    let features = registry.get("features").unwrap();
    assert_eq!((features.name.as_str(), features.version), ("features", 1));
}

#[test]
fn the_mind_and_its_processes() {
    let registry = Registry::load(&root().join("schemas")).unwrap();
    let mind = wiring::load(&root().join("mind.toml"), &registry.names()).unwrap();
    let processes = mind.processes();
    assert_eq!(processes.first().map(|s| s.as_str()), Some("sim"));
    assert_eq!(processes.last().map(|s| s.as_str()), Some("recorder"));
    assert_eq!(mind.clock(), "sim");
    let me = mind.module("sensory_memory").unwrap();
    assert_eq!(me.producers(), vec!["sim".to_string()]);
    assert_eq!(me.inputs[0].port, "frame");
    assert_eq!(me.inputs[0].schema, "sensor_frame");
    let publishes: Vec<&str> = me.publishes.iter().map(|(c, _)| c.as_str()).collect();
    assert_eq!(publishes, vec!["features", "dorsal"]);
    assert_eq!(mind.schema_of("sensory_memory", "watermark").as_deref(), Some("watermark"));
}

#[test]
fn the_scenarios_declare_sensory_memory() {
    let scenarios = root().join("scenarios");
    let grip = declaration::section(&scenarios.join("grip.toml"), &scenarios, "sensory_memory").unwrap();
    assert_eq!((grip.period, grip.phase, grip.detectors.len()), (10, 1, 12));
    assert_eq!(grip.detectors[9].op, Op::Initial);
    // stop extends grip and says nothing of sensory memory: the grip's table
    let stop = declaration::section(&scenarios.join("stop.toml"), &scenarios, "sensory_memory").unwrap();
    assert_eq!(stop, grip);
    let priming = declaration::section(&scenarios.join("priming.toml"), &scenarios, "sensory_memory").unwrap();
    assert_eq!((priming.period, priming.phase, priming.detectors.len()), (5, 1, 2));
}

#[test]
fn a_variant_lays_its_table_over_the_scenario_it_extends() {
    let dir = std::env::temp_dir().join(format!("lida-sm-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let variant = dir.join("variant.toml");
    std::fs::write(&variant, "[agent]\nextends = \"grip\"\n[sensory_memory]\nperiod = 20\n").unwrap();
    let scenarios = root().join("scenarios");
    let params = declaration::section(&variant, &scenarios, "sensory_memory").unwrap();
    assert_eq!((params.period, params.phase, params.detectors.len()), (20, 1, 12));
    std::fs::write(&variant, "[agent]\nextends = \"variant\"\n").unwrap();
    let err = declaration::section(&variant, &scenarios, "sensory_memory").unwrap_err();
    assert!(err.ends_with("agent.extends: 'variant' extends itself in a cycle"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn message(seq: i64, tick: i64) -> lida_sensory_memory::envelope::Message {
    decode(&encode("sensor_frame", 1, "sim", seq, tick, map::<&str>([])), "lida/a1/sim/sensors").unwrap()
}

#[test]
fn the_lockstep_rule() {
    let port = Port { module: "sim".into(), channel: "sensors".into(), port: "frame".into() };
    let mut rule = Lockstep::new(vec![port]);
    assert!(!rule.ready(1));
    rule.promise("sim", 0, vec![("sensors".into(), 0), ("truth".into(), 0)], false);
    assert!(!rule.ready(1)); // sensors seq 0 promised, not arrived (truth is not consumed)
    assert_eq!(rule.waiting(1), vec!["sim/sensors seq 0".to_string()]);
    rule.receive("sim", "sensors", message(1, 10));
    rule.receive("sim", "sensors", message(0, 0));
    assert!(rule.ready(1));
    assert!(!rule.ready(2));
    rule.promise("sim", 9, vec![("sensors".into(), 1)], false);
    rule.promise("sim", 5, vec![("sensors".into(), 7)], false); // an older promise takes nothing back
    assert!(rule.ready(10));
    let taken = rule.take(Some(10));
    assert_eq!(taken.len(), 1);
    assert_eq!(taken[0].1.iter().map(|m| m.seq).collect::<Vec<_>>(), vec![0]);
    let rest = rule.take(None);
    assert_eq!(rest[0].1.iter().map(|m| m.tick).collect::<Vec<_>>(), vec![10]);
    assert!(rule.take(None).is_empty());
    rule.promise("sim", 20, vec![("sensors".into(), 1)], true);
    assert!(rule.ready(1000)); // final
}

#[test]
fn the_realtime_clock() {
    let clock = Clock { tick: 100, rate: 2.0, every: 50, at: 10.0 };
    assert_eq!(clock.now(10.0), 100);
    assert_eq!(clock.now(10.0104), 120); // 10.4 ms at twice the pace
    assert_eq!(clock.now(11.0), 150); // never past the next clock message
    assert_eq!(clock.now(9.0), 100);
    assert!((clock.wall_of(120) - 10.01).abs() < 1e-12);
    assert_eq!(Clock::default().now(5.0), -1);
}
