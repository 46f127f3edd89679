//! The cognition of sensory memory: declared feature detectors over each sensor frame, and
//! the dorsal stream (the frame's raw values flattened for the SMS).
//!
//! This is the same computation as `services/sensory_memory/core.py`, step for step: the
//! features are in detector order, a `value` detector with nothing to read is left out, a
//! bool reads as 1.0 / 0.0 and an integer as a float, `*` stands for every key or item and a
//! key ending in `*` for every key with that prefix, `vision.count` and `vision.nearest` are
//! derived from the objects vision sees, and `steady` / `initial` / `moved` remember what the
//! source read in the previous / first frame. A frame is a JSON value whose maps keep their
//! wire order (serde_json with `preserve_order`).

use indexmap::IndexMap;
use regex::Regex;
use serde_json::{Map, Value};
use std::sync::OnceLock;

/// What a detector does with the values its source reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Lt,
    Gt,
    Between,
    Outside,
    Steady,
    Initial,
    Moved,
    Present,
    Value,
}

/// The ops in the order the declaration's error messages list them.
pub const OPS: [(&str, Op); 9] = [
    ("lt", Op::Lt),
    ("gt", Op::Gt),
    ("between", Op::Between),
    ("outside", Op::Outside),
    ("steady", Op::Steady),
    ("initial", Op::Initial),
    ("moved", Op::Moved),
    ("present", Op::Present),
    ("value", Op::Value),
];

impl Op {
    pub fn name(self) -> &'static str {
        OPS.iter().find(|(_, op)| *op == self).map(|(n, _)| *n).unwrap_or("?")
    }

    /// How many thresholds the op takes.
    pub fn threshold_count(self) -> usize {
        match self {
            Op::Lt | Op::Gt | Op::Steady | Op::Initial | Op::Moved => 1,
            Op::Between | Op::Outside => 2,
            Op::Present | Op::Value => 0,
        }
    }

    /// Which earlier frame a comparing op reads.
    fn keeps(self) -> Option<Keeps> {
        match self {
            Op::Steady => Some(Keeps::Previous),
            Op::Initial | Op::Moved => Some(Keeps::First),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Keeps {
    Previous,
    First,
}

/// A threshold: a number, or a reference to another source with an optional offset.
#[derive(Clone, Debug, PartialEq)]
pub enum Threshold {
    Number(f64),
    Reference(String),
}

/// One low-level feature detector.
#[derive(Clone, Debug, PartialEq)]
pub struct Detector {
    pub name: String,
    pub source: String,
    pub op: Op,
    pub thresholds: Vec<Threshold>,
}

/// The parameters of the module: its schedule and its detectors.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub period: i64,
    pub phase: i64,
    pub detectors: Vec<Detector>,
}

impl Default for Params {
    fn default() -> Self {
        Params { period: 1, phase: 0, detectors: Vec::new() }
    }
}

/// `core.py`'s `_SOURCE`. Python's `$` also matches before one final newline.
pub fn source_pattern() -> &'static Regex {
    static RE: OnceLock<Regex> = OnceLock::new();
    RE.get_or_init(|| Regex::new(r"^(stimuli:[^\s]+|[A-Za-z0-9_*]+(\.[A-Za-z0-9_*]+)*)\n?$").unwrap())
}

/// `core.py`'s `_REFERENCE`: a path, then optionally a sign and an offset.
pub fn reference_pattern() -> &'static Regex {
    static RE: OnceLock<Regex> = OnceLock::new();
    RE.get_or_init(|| {
        Regex::new(r"^\s*([A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*)\s*(?:([+-])\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?))?\s*\n?$")
            .unwrap()
    })
}

/// A finite float from a number (a bool counts as 1 / 0), else None.
pub fn number(value: &Value) -> Option<f64> {
    match value {
        Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
        Value::Number(n) => {
            let f = if let Some(i) = n.as_i64() {
                i as f64
            } else if let Some(u) = n.as_u64() {
                u as f64
            } else {
                n.as_f64()?
            };
            if f.is_finite() {
                Some(f)
            } else {
                None
            }
        }
        _ => None,
    }
}

/// |v| as the square root of the squares summed left to right from 0.0; None if any item is
/// no number, the list is empty, or the result is not finite.
pub fn magnitude(values: &[Value]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut numbers = Vec::with_capacity(values.len());
    for v in values {
        numbers.push(number(v)?);
    }
    let mut total = 0.0f64;
    for n in numbers {
        total += n * n;
    }
    let m = total.sqrt();
    if m.is_finite() {
        Some(m)
    } else {
        None
    }
}

/// The object with the smallest finite distance (the first one if none has a distance).
fn nearest<'a>(objects: &[&'a Map<String, Value>]) -> Option<&'a Map<String, Value>> {
    if objects.is_empty() {
        return None;
    }
    let mut best: Option<(f64, usize)> = None;
    for (i, o) in objects.iter().enumerate() {
        if let Some(d) = o.get("distance").and_then(number) {
            // min over (d, i) tuples: the smallest distance, the first index on a tie
            match best {
                Some((bd, _)) if !(d < bd) => {}
                _ => best = Some((d, i)),
            }
        }
    }
    match best {
        None => Some(objects[0]),
        Some((_, i)) => Some(objects[i]),
    }
}

/// The frame's vision entry with its derived entries (count, nearest), if vision is a map.
fn derived_vision(frame: &Map<String, Value>) -> Option<Map<String, Value>> {
    let vision = frame.get("vision")?.as_object()?;
    let objects: Vec<&Map<String, Value>> = match vision.get("objects") {
        Some(Value::Array(items)) => items.iter().filter_map(|o| o.as_object()).collect(),
        _ => Vec::new(),
    };
    let mut derived = vision.clone();
    derived.insert("count".to_string(), Value::from(objects.len() as u64));
    if let Some(n) = nearest(&objects) {
        derived.insert("nearest".to_string(), Value::Object(n.clone()));
    }
    Some(derived)
}

/// A frame as the detectors read it: the frame with vision's derived entries.
pub struct View<'a> {
    frame: &'a Map<String, Value>,
    vision: Option<Value>,
}

impl<'a> View<'a> {
    pub fn new(frame: &'a Map<String, Value>) -> Self {
        View { frame, vision: derived_vision(frame).map(Value::Object) }
    }

    fn get(&self, key: &str) -> Option<&Value> {
        if key == "vision" {
            if let Some(v) = &self.vision {
                return Some(v);
            }
        }
        self.frame.get(key)
    }

    /// Every value of the top level, in order (the view replaces vision in place).
    fn values(&self) -> impl Iterator<Item = &Value> {
        self.frame.iter().map(move |(k, v)| if k == "vision" { self.vision.as_ref().unwrap_or(v) } else { v })
    }

    fn items(&self) -> impl Iterator<Item = (&String, &Value)> {
        self.frame.iter().map(move |(k, v)| (k, if k == "vision" { self.vision.as_ref().unwrap_or(v) } else { v }))
    }
}

enum Node<'v, 'a> {
    Root(&'v View<'a>),
    Value(&'v Value),
}

/// Python's `str.isdigit` on the ASCII keys a source allows, then `int(key) < len`.
fn list_index(key: &str, len: usize) -> Option<usize> {
    if key.is_empty() || !key.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let trimmed = key.trim_start_matches('0');
    if trimmed.len() > 19 {
        return None; // far past any list's length
    }
    let index: u64 = if trimmed.is_empty() { 0 } else { trimmed.parse().ok()? };
    if (index as u128) < len as u128 {
        Some(index as usize)
    } else {
        None
    }
}

/// Every value `source` reads in a frame view (empty when it has none).
pub fn resolve(view: &View, source: &str) -> Vec<f64> {
    if let Some(name) = source.strip_prefix("stimuli:") {
        let present = match view.get("stimuli") {
            Some(Value::Array(items)) => items.iter().any(|s| s.as_str() == Some(name)),
            _ => false,
        };
        return if present { vec![1.0] } else { Vec::new() };
    }
    let mut nodes: Vec<Node> = vec![Node::Root(view)];
    for key in source.split('.') {
        let mut reached: Vec<Node> = Vec::new();
        for node in &nodes {
            match node {
                Node::Root(v) => {
                    if key == "*" {
                        reached.extend(v.values().map(Node::Value));
                    } else if let Some(prefix) = key.strip_suffix('*') {
                        reached.extend(v.items().filter(|(k, _)| k.starts_with(prefix)).map(|(_, x)| Node::Value(x)));
                    } else if let Some(x) = v.get(key) {
                        reached.push(Node::Value(x));
                    }
                }
                Node::Value(Value::Object(map)) => {
                    if key == "*" {
                        reached.extend(map.values().map(Node::Value));
                    } else if let Some(prefix) = key.strip_suffix('*') {
                        reached.extend(map.iter().filter(|(k, _)| k.starts_with(prefix)).map(|(_, x)| Node::Value(x)));
                    } else if let Some(x) = map.get(key) {
                        reached.push(Node::Value(x));
                    }
                }
                Node::Value(Value::Array(items)) => {
                    if key == "*" {
                        reached.extend(items.iter().map(Node::Value));
                    } else if let Some(i) = list_index(key, items.len()) {
                        reached.push(Node::Value(&items[i]));
                    }
                }
                Node::Value(_) => {}
            }
        }
        nodes = reached;
    }
    let mut values = Vec::new();
    for node in nodes {
        let value = match node {
            Node::Root(_) => None, // a dict is no number
            Node::Value(Value::Array(items)) => magnitude(items),
            Node::Value(v) => number(v),
        };
        if let Some(v) = value {
            values.push(v);
        }
    }
    values
}

/// A threshold's value in this frame (None: a reference with no value).
fn threshold(view: &View, t: &Threshold) -> Option<f64> {
    match t {
        Threshold::Number(n) => Some(*n),
        Threshold::Reference(text) => {
            let caps = reference_pattern().captures(text)?;
            let path = caps.get(1)?.as_str();
            let values = resolve(view, path);
            let first = *values.first()?;
            let delta = match caps.get(3) {
                Some(offset) if !offset.as_str().is_empty() => parse_offset(offset.as_str())?,
                _ => 0.0,
            };
            if caps.get(2).map(|s| s.as_str()) == Some("-") {
                Some(first - delta)
            } else {
                Some(first + delta)
            }
        }
    }
}

/// Python's float() of an offset the reference pattern matched (ASCII digits; "3." is 3.0).
pub fn parse_offset(text: &str) -> Option<f64> {
    text.parse::<f64>().ok()
}

/// Python's max(): the first of the largest values.
fn py_max(values: &[f64]) -> f64 {
    let mut best = values[0];
    for &v in &values[1..] {
        if v > best {
            best = v;
        }
    }
    best
}

/// One detector's feature in a frame view (None: a value detector with nothing to read).
/// `before` is what the source read in the earlier frame a comparing op compares with.
pub fn detect(detector: &Detector, view: &View, before: Option<&[f64]>) -> Option<f64> {
    let values = resolve(view, &detector.source);
    match detector.op {
        Op::Value => return if values.is_empty() { None } else { Some(py_max(&values)) },
        Op::Present => return Some(if values.is_empty() { 0.0 } else { 1.0 }),
        _ => {}
    }
    let mut bounds = Vec::with_capacity(detector.thresholds.len());
    for t in &detector.thresholds {
        match threshold(view, t) {
            Some(b) => bounds.push(b),
            None => return Some(0.0),
        }
    }
    let hit = match detector.op {
        Op::Lt => values.iter().any(|&v| v < bounds[0]),
        Op::Gt => values.iter().any(|&v| v > bounds[0]),
        Op::Outside => values.iter().any(|&v| !(bounds[0] <= v && v < bounds[1])),
        Op::Steady | Op::Initial | Op::Moved => {
            let before = match before {
                Some(b) if b.len() == values.len() && !values.is_empty() => b,
                _ => return Some(0.0),
            };
            let off: Vec<f64> = values.iter().zip(before).map(|(v, w)| (v - w).abs()).collect();
            if detector.op == Op::Moved {
                off.iter().any(|&d| d > bounds[0])
            } else {
                off.iter().all(|&d| d <= bounds[0])
            }
        }
        _ => values.iter().any(|&v| bounds[0] <= v && v < bounds[1]), // between
    };
    Some(if hit { 1.0 } else { 0.0 })
}

/// One step's outputs: a features and a dorsal body per frame, in frame order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outputs {
    pub features: Vec<Vec<(String, f64)>>,
    pub dorsal: Vec<Dorsal>,
}

/// One dorsal body: the flattened values and the tick of their frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Dorsal {
    pub values: Vec<(String, f64)>,
    pub frame_tick: i64,
}

fn object_of<'a>(frame: &'a Map<String, Value>, key: &str) -> Option<&'a Map<String, Value>> {
    frame.get(key).and_then(|v| v.as_object())
}

/// The frame's raw values flattened for the SMS (non-finite readings are left out).
pub fn dorsal_values(frame: &Map<String, Value>) -> Vec<(String, f64)> {
    let mut out: IndexMap<String, Option<f64>> = IndexMap::new();
    if let Some(joints) = object_of(frame, "joints") {
        for (name, value) in joints {
            out.insert(name.clone(), number(value));
        }
    }
    out.insert("aperture".into(), frame.get("aperture").and_then(number));
    if let Some(Value::Array(force)) = frame.get("wrist_force") {
        out.insert("wrist_force".into(), magnitude(force));
        for (axis, value) in ["wrist_fx", "wrist_fy", "wrist_fz"].iter().zip(force) {
            out.insert((*axis).into(), number(value));
        }
    }
    for group in ["touch", "ir", "distance", "finger", "display", "places"] {
        if let Some(values) = object_of(frame, group) {
            for (name, value) in values {
                out.insert(format!("{group}_{name}"), number(value));
            }
        }
    }
    for name in ["bump", "stuck", "advance"] {
        if let Some(value) = frame.get(name) {
            out.insert(name.into(), number(value));
        }
    }
    out.insert("beam".into(), frame.get("beam").and_then(number));
    if let Some(vision) = derived_vision(frame) {
        if let Some(Value::Object(nearest)) = vision.get("nearest") {
            for name in ["width", "height", "distance"] {
                out.insert(format!("object_{name}"), nearest.get(name).and_then(number));
            }
        }
    }
    if let Some(feedback) = object_of(frame, "feedback") {
        for name in ["hand_x", "hand_z"] {
            out.insert(format!("feedback_{name}"), feedback.get(name).and_then(number));
        }
    }
    out.into_iter().filter_map(|(k, v)| v.map(|v| (k, v))).collect()
}

/// One frame as the core is given it: its tick and body.
pub struct Frame<'a> {
    pub tick: i64,
    pub body: &'a Map<String, Value>,
}

/// Sensory memory's core: the detectors and what the comparing ones read before.
pub struct SensoryMemory {
    pub params: Params,
    before: std::collections::HashMap<String, Vec<f64>>,
}

impl SensoryMemory {
    pub fn new(params: Params) -> Self {
        SensoryMemory { params, before: Default::default() }
    }

    pub fn first_tick(&self) -> i64 {
        self.params.phase
    }

    pub fn next_step_tick(&self, tick: i64) -> i64 {
        tick.saturating_add(self.params.period)
    }

    pub fn next_output_tick(&self, tick: i64) -> i64 {
        self.next_step_tick(tick)
    }

    /// Every detector's feature for one frame body.
    pub fn features(&mut self, frame: &Map<String, Value>) -> Vec<(String, f64)> {
        let view = View::new(frame);
        let mut out: IndexMap<String, f64> = IndexMap::new();
        for detector in &self.params.detectors {
            let keeps = detector.op.keeps();
            if keeps == Some(Keeps::First) && self.before.get(&detector.name).is_none_or(|b| b.is_empty()) {
                self.before.insert(detector.name.clone(), resolve(&view, &detector.source));
            }
            let value = detect(detector, &view, self.before.get(&detector.name).map(|b| b.as_slice()));
            if keeps == Some(Keeps::Previous) {
                self.before.insert(detector.name.clone(), resolve(&view, &detector.source));
            }
            if let Some(v) = value {
                out.insert(detector.name.clone(), v);
            }
        }
        out.into_iter().collect()
    }

    /// One features and one dorsal body per frame received, in frame order.
    pub fn step(&mut self, _tick: i64, frames: &[Frame]) -> Outputs {
        let mut outputs = Outputs::default();
        for f in frames {
            outputs.features.push(self.features(f.body));
        }
        for f in frames {
            outputs.dorsal.push(Dorsal { values: dorsal_values(f.body), frame_tick: f.tick.max(0) });
        }
        outputs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn frame(v: Value) -> Map<String, Value> {
        v.as_object().unwrap().clone()
    }

    fn det(name: &str, source: &str, op: Op, thresholds: Vec<Threshold>) -> Detector {
        Detector { name: name.into(), source: source.into(), op, thresholds }
    }

    fn n(x: f64) -> Threshold {
        Threshold::Number(x)
    }

    #[test]
    fn paths_stars_prefixes_indexes_and_magnitudes() {
        let f = frame(json!({
            "ir": {"upper": 0.1, "lower": -1},
            "distance": {"front_left": 0.2, "front_right": 0.3, "left_front": 0.4},
            "wrist_force": [3.0, 4.0, 0.0],
            "joints": {"a": true, "b": "text", "c": null},
            "nested": [[1.0, 2.0], [2.0]],
        }));
        let view = View::new(&f);
        assert_eq!(resolve(&view, "ir.*"), vec![0.1, -1.0]);
        assert_eq!(resolve(&view, "ir.upper"), vec![0.1]);
        assert_eq!(resolve(&view, "distance.front_*"), vec![0.2, 0.3]);
        assert_eq!(resolve(&view, "wrist_force"), vec![5.0]);
        assert_eq!(resolve(&view, "wrist_force.1"), vec![4.0]);
        assert_eq!(resolve(&view, "wrist_force.01"), vec![4.0]);
        assert_eq!(resolve(&view, "wrist_force.3"), Vec::<f64>::new());
        assert_eq!(resolve(&view, "wrist_force.*"), vec![3.0, 4.0, 0.0]);
        assert_eq!(resolve(&view, "joints.*"), vec![1.0]); // a bool is 1.0, text and null are absent
        assert_eq!(resolve(&view, "nested.*"), vec![5.0f64.sqrt(), 2.0]);
        assert_eq!(resolve(&view, "*"), vec![5.0]); // only the list at the top reads as a number
        assert_eq!(resolve(&view, "missing.x"), Vec::<f64>::new());
    }

    #[test]
    fn magnitude_sums_squares_left_to_right() {
        let xs = [0.1, 0.2, 0.3];
        let mut t = 0.0f64;
        for x in xs {
            t += x * x;
        }
        assert_eq!(magnitude(&[json!(0.1), json!(0.2), json!(0.3)]).unwrap().to_bits(), t.sqrt().to_bits());
        assert_eq!(magnitude(&[]), None);
        assert_eq!(magnitude(&[json!(1.0), json!("x")]), None);
        assert_eq!(magnitude(&[json!(1e200), json!(1e200)]), None); // not finite
    }

    #[test]
    fn vision_count_and_nearest() {
        let f = frame(json!({"vision": {"objects": [
            {"id": "a", "width": 0.02, "height": 0.1, "distance": 0.5},
            {"id": "b", "width": 0.04, "height": 0.1, "distance": 0.2},
            {"id": "c", "width": 0.06, "height": 0.1, "distance": 0.2},
        ]}}));
        let view = View::new(&f);
        assert_eq!(resolve(&view, "vision.count"), vec![3.0]);
        assert_eq!(resolve(&view, "vision.nearest.width"), vec![0.04]); // the first of the nearest
        let d = dorsal_values(&f);
        assert_eq!(d, vec![("object_width".to_string(), 0.04), ("object_height".into(), 0.1), ("object_distance".into(), 0.2)]);
        let empty = frame(json!({"vision": {"objects": []}}));
        assert_eq!(resolve(&View::new(&empty), "vision.count"), vec![0.0]);
        assert_eq!(resolve(&View::new(&empty), "vision.nearest.width"), Vec::<f64>::new());
    }

    #[test]
    fn ops_and_references() {
        let f = frame(json!({"beam": 0.004, "aperture": 0.01, "stimuli": ["stop"], "x": [-0.0, 0.0]}));
        let view = View::new(&f);
        let r = |s: &str| Threshold::Reference(s.into());
        assert_eq!(detect(&det("b", "beam", Op::Between, vec![n(0.0), r("aperture - 0.003")]), &view, None), Some(1.0));
        assert_eq!(detect(&det("b", "beam", Op::Between, vec![n(0.0), r("aperture-0.0065")]), &view, None), Some(0.0));
        assert_eq!(detect(&det("b", "beam", Op::Outside, vec![n(0.0), r("aperture + 1e-3")]), &view, None), Some(0.0));
        assert_eq!(detect(&det("b", "beam", Op::Lt, vec![r("nothing")]), &view, None), Some(0.0));
        assert_eq!(detect(&det("b", "beam", Op::Gt, vec![r(" aperture ")]), &view, None), Some(0.0));
        assert_eq!(detect(&det("s", "stimuli:stop", Op::Present, vec![]), &view, None), Some(1.0));
        assert_eq!(detect(&det("s", "stimuli:go", Op::Present, vec![]), &view, None), Some(0.0));
        assert_eq!(detect(&det("v", "missing", Op::Value, vec![]), &view, None), None);
        // the first of equal largest values, as Python's max()
        let v = detect(&det("v", "x.*", Op::Value, vec![]), &view, None).unwrap();
        assert!(v == 0.0 && v.is_sign_negative());
    }

    #[test]
    fn steady_initial_and_moved_remember() {
        let params = Params {
            period: 1,
            phase: 0,
            detectors: vec![
                det("home", "j.*", Op::Initial, vec![n(0.02)]),
                det("away", "j.*", Op::Moved, vec![n(0.2)]),
                det("still", "j.*", Op::Steady, vec![n(0.002)]),
            ],
        };
        let mut core = SensoryMemory::new(params);
        let f0 = frame(json!({"j": {"a": 0.0, "b": 1.0}}));
        let f1 = frame(json!({"j": {"a": 0.001, "b": 1.0}}));
        let f2 = frame(json!({"j": {"a": 0.5, "b": 1.0}}));
        let f3 = frame(json!({"j": {"a": 0.5}}));
        let v = |out: Vec<(String, f64)>| out.into_iter().map(|(_, v)| v).collect::<Vec<_>>();
        assert_eq!(v(core.features(&f0)), vec![1.0, 0.0, 0.0]); // no previous frame yet
        assert_eq!(v(core.features(&f1)), vec![1.0, 0.0, 1.0]);
        assert_eq!(v(core.features(&f2)), vec![0.0, 1.0, 0.0]);
        assert_eq!(v(core.features(&f2)), vec![0.0, 1.0, 1.0]);
        assert_eq!(v(core.features(&f3)), vec![0.0, 0.0, 0.0]); // the sources' lengths differ
    }

    #[test]
    fn first_frame_without_reading_is_not_the_initial_one() {
        let params = Params { period: 1, phase: 0, detectors: vec![det("home", "j.*", Op::Initial, vec![n(0.02)])] };
        let mut core = SensoryMemory::new(params);
        assert_eq!(core.features(&frame(json!({}))), vec![("home".to_string(), 0.0)]);
        assert_eq!(core.features(&frame(json!({"j": {"a": 3.0}}))), vec![("home".to_string(), 1.0)]);
        assert_eq!(core.features(&frame(json!({"j": {"a": 3.5}}))), vec![("home".to_string(), 0.0)]);
    }

    #[test]
    fn dorsal_order_overwrites_in_place_and_drops_absent() {
        let f = frame(json!({
            "joints": {"aperture": 0.5, "beam": 0.1, "j1": 1},
            "aperture": 0.02,
            "wrist_force": [1.0, 2.0],
            "touch": {"left": false},
            "bump": 1,
            "feedback": {"hand_x": 0.1, "hand_z": 0.2},
        }));
        let d = dorsal_values(&f);
        let keys: Vec<&str> = d.iter().map(|(k, _)| k.as_str()).collect();
        // beam is absent in the frame: its joint's value is replaced by None and left out
        assert_eq!(keys, vec!["aperture", "j1", "wrist_force", "wrist_fx", "wrist_fy", "touch_left", "bump", "feedback_hand_x", "feedback_hand_z"]);
        assert_eq!(d[0].1, 0.02);
        assert_eq!(d[1].1, 1.0);
        assert_eq!(d[5].1, 0.0);
    }

    #[test]
    fn the_declaration_patterns() {
        assert!(source_pattern().is_match("ir.*"));
        assert!(source_pattern().is_match("distance.front_*"));
        assert!(source_pattern().is_match("stimuli:stop"));
        assert!(source_pattern().is_match("beam\n"));
        assert!(!source_pattern().is_match("ir..x"));
        assert!(!source_pattern().is_match("ir x"));
        assert!(reference_pattern().is_match("aperture - 0.003"));
        assert!(reference_pattern().is_match("a.b+3."));
        assert!(!reference_pattern().is_match("a * 2"));
    }
}
