//! The runtime shell of `services/runtime/shell.py`, for this one module: the Zenoh session,
//! the start-up barrier, lockstep and realtime pacing, one step message per step (outputs, what
//! was consumed, the lockstep promise; protocol 2), health, signals.
//!
//! Zenoh callbacks only queue (key, payload) in the inbox; decoding, validation and the core
//! run on the main thread. Invalid input is counted, logged once per key and kind, dropped.

use crate::core::{Frame, Outputs, SensoryMemory};
use crate::envelope::{self, decode, map, Message};
use crate::lockstep::{Inputs, Lockstep, Port};
use crate::schemas::Registry;
use crate::settings::{Pacing, Settings};
pub use crate::trust::Clock;
use crate::trust::{ClockWatch, Trust};
use crate::wiring::{Module, Wiring};
use rmpv::Value as Mp;
use serde_json::Value;
use std::collections::{HashMap, HashSet, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait;

pub const NAME: &str = "sensory_memory";
const HEALTH_PERIOD_S: f64 = 1.0;
const STALL_WARN_S: f64 = 5.0;
const INBOX_CAPACITY: usize = 100_000;

// ----- logging ---------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq, PartialOrd)]
pub enum Level {
    Debug,
    Info,
    Warning,
    Error,
}

#[derive(Clone, Copy)]
pub struct Log {
    pub level: Level,
}

impl Log {
    pub fn new(name: &str) -> Log {
        let level = match name {
            "DEBUG" => Level::Debug,
            "WARNING" => Level::Warning,
            "ERROR" => Level::Error,
            _ => Level::Info,
        };
        Log { level }
    }

    fn say(&self, level: Level, label: &str, text: &str) {
        if level >= self.level {
            eprintln!("{label} {NAME}: {text}");
        }
    }

    pub fn info(&self, text: &str) {
        self.say(Level::Info, "INFO", text)
    }

    pub fn warning(&self, text: &str) {
        self.say(Level::Warning, "WARNING", text)
    }
}

// ----- the inbox -------------------------------------------------------------------------

#[derive(Default)]
struct InboxState {
    items: VecDeque<(String, Vec<u8>)>,
    dropped: u64,
}

/// FIFO of (key, payload) with a capacity, a drop count and a wake-up.
#[derive(Default)]
pub struct Inbox {
    state: Mutex<InboxState>,
    cond: Condvar,
}

impl Inbox {
    pub fn put(&self, key: String, payload: Vec<u8>) {
        let mut s = self.state.lock().unwrap();
        if s.items.len() >= INBOX_CAPACITY {
            s.dropped += 1;
            return;
        }
        s.items.push_back((key, payload));
        self.cond.notify_one();
    }

    pub fn wake(&self) {
        let _s = self.state.lock().unwrap();
        self.cond.notify_all();
    }

    /// Everything queued; waits up to `timeout` seconds if nothing is.
    pub fn drain(&self, timeout: f64) -> Vec<(String, Vec<u8>)> {
        let mut s = self.state.lock().unwrap();
        if s.items.is_empty() && timeout > 0.0 {
            s = self.cond.wait_timeout(s, Duration::from_secs_f64(timeout)).unwrap().0;
        }
        s.items.drain(..).collect()
    }

    pub fn dropped(&self) -> u64 {
        self.state.lock().unwrap().dropped
    }
}

// ----- time ------------------------------------------------------------------------------

fn epoch() -> Instant {
    static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    *EPOCH.get_or_init(Instant::now)
}

/// Monotonic seconds (Python's time.monotonic, from an arbitrary start).
pub fn monotonic() -> f64 {
    epoch().elapsed().as_secs_f64()
}

#[derive(Default)]
struct Counters {
    msgs_in: u64,
    msgs_out: u64,
    invalid: u64,
    steps: u64,
    skipped: i64,
    wait_s: f64,
}

fn integer(v: &Value) -> i64 {
    v.as_i64()
        .or_else(|| v.as_u64().map(|_| i64::MAX))
        .or_else(|| v.as_f64().map(|f| f as i64))
        .unwrap_or(0)
}

/// The msgpack body of the `index`th output of a step message's body (as it came, for its own schema).
fn out_body(step_body: &Mp, index: usize) -> Mp {
    let field = |m: &Mp, name: &str| match m {
        Mp::Map(pairs) => pairs.iter().find(|(k, _)| k.as_str() == Some(name)).map(|(_, v)| v.clone()),
        _ => None,
    };
    match field(step_body, "out") {
        Some(Mp::Array(items)) => items.get(index).and_then(|item| field(item, "body")).unwrap_or(Mp::Nil),
        _ => Mp::Nil,
    }
}

enum Route {
    Step { module: String },
    Clock,
}

const STEP: &str = "step";

/// Start-up failures that are the user's to fix (exit 2), and other session failures.
pub enum SessionFailure {
    Startup(String),
    Other(String),
}

pub struct Shell {
    settings: Settings,
    log: Log,
    core: SensoryMemory,
    schemas: Registry,
    mind: Wiring,
    wiring: Module,
    required: Vec<String>,
    inbox: Arc<Inbox>,
    alive: Arc<Mutex<HashSet<String>>>,
    stopping: Arc<AtomicBool>,
    counters: Counters,
    lockstep: Lockstep,
    logged: HashSet<(String, String)>,
    /// The last seq of each channel: the runtime ones (step, health) and the data channels.
    seq: HashMap<String, i64>,
    /// What the next step message carries: outputs (channel, schema, version, seq, body) and consumed lists.
    out: Vec<Mp>,
    consumed: Vec<Mp>,
    /// (producer, channel) of every consumed channel.
    inputs: HashSet<(String, String)>,
    routes: HashMap<String, Route>,
    /// The trusted clock (realtime).
    clock: Clock,
    clocks: ClockWatch,
    trust: Trust,
    alive_prefix: String,
    /// The modules that consume from this one.
    consumers: HashSet<String>,
    /// Processes whose token went away after the barrier.
    left: HashSet<String>,
    /// The tick this module steps next (lockstep).
    at: i64,
    /// The largest promise accepted from any producer (lockstep).
    max_through: i64,
    newest: i64,
    promised: i64,
    promised_final: bool,
    last_tick: i64,
    next_health: f64,
    /// The start-up barrier has passed: nothing, health included, is published before.
    started: bool,
    session: Option<zenoh::Session>,
    subscribers: Vec<Subscriber<()>>,
    publishers: HashMap<String, Publisher<'static>>,
    alive_sub: Option<Subscriber<()>>,
    token: Option<LivelinessToken>,
    done_token: Option<LivelinessToken>,
}

impl Shell {
    pub fn new(
        settings: Settings,
        log: Log,
        core: SensoryMemory,
        schemas: Registry,
        mind: Wiring,
        stopping: Arc<AtomicBool>,
        inbox: Arc<Inbox>,
    ) -> Shell {
        let wiring = mind.module(NAME).expect("checked at start-up").clone();
        let ports: Vec<Port> = wiring
            .inputs
            .iter()
            .map(|i| Port { module: i.module.clone(), channel: i.channel.clone(), port: i.port.clone() })
            .collect();
        let mut routes = HashMap::new();
        for m in wiring.producers() {
            routes.insert(settings.key(&m, STEP), Route::Step { module: m.clone() });
        }
        let inputs = wiring.inputs.iter().map(|i| (i.module.clone(), i.channel.clone())).collect();
        let clock_key = settings.key(mind.clock(), "clock");
        // rule 5: every key this module takes and the module that publishes on it
        let mut owners: Vec<(String, String)> =
            wiring.producers().into_iter().map(|m| (settings.key(&m, STEP), m)).collect();
        owners.push((clock_key.clone(), mind.clock().to_string()));
        let consumers: HashSet<String> = mind
            .modules
            .iter()
            .filter(|m| m.inputs.iter().any(|i| i.module == NAME))
            .map(|m| m.name.clone())
            .collect();
        let alive_prefix = format!("{}/alive/", settings.prefix());
        if settings.pacing == Pacing::Realtime {
            routes.entry(clock_key).or_insert(Route::Clock);
        }
        Shell {
            required: mind.processes(),
            lockstep: Lockstep::new(ports),
            settings,
            log,
            core,
            schemas,
            mind,
            wiring,
            inbox,
            alive: Default::default(),
            stopping,
            counters: Counters::default(),
            logged: HashSet::new(),
            seq: HashMap::new(),
            out: Vec::new(),
            consumed: Vec::new(),
            inputs,
            routes,
            clock: Clock::default(),
            clocks: ClockWatch::new(),
            trust: Trust::new(owners),
            alive_prefix,
            consumers,
            left: HashSet::new(),
            at: -1,
            max_through: -1,
            newest: -1,
            promised: -2,
            promised_final: false,
            last_tick: -1,
            next_health: 0.0,
            started: false,
            session: None,
            subscribers: Vec::new(),
            publishers: HashMap::new(),
            alive_sub: None,
            token: None,
            done_token: None,
        }
    }

    fn stopping(&self) -> bool {
        self.stopping.load(Ordering::SeqCst)
    }

    // ----- lifecycle ---------------------------------------------------------------------

    /// Open the session, run until the end tick or a signal, close. Returns an exit code.
    pub fn run(&mut self) -> Result<i32, SessionFailure> {
        self.session = Some(open_session(&self.settings, &self.mind.processes(), self.stopping.clone(), self.log)?);
        let result = self.declare();
        if let Err(e) = result {
            self.log.warning(&format!("{NAME}: cannot declare on the session: {e}"));
            self.close();
            return Ok(1);
        }
        self.wait_for_mind();
        if !self.stopping() {
            match self.settings.pacing {
                Pacing::Lockstep => self.run_lockstep(),
                Pacing::Realtime => self.run_realtime(),
            }
        }
        while !self.stopping() {
            self.pump(0.1);
        }
        if self.started {
            self.publish_health();
        }
        self.close();
        Ok(0)
    }

    fn declare(&mut self) -> zenoh::Result<()> {
        let session = self.session.as_ref().unwrap().clone();
        let mut keys: Vec<&String> = self.routes.keys().collect();
        keys.sort();
        for key in keys {
            let inbox = self.inbox.clone();
            let sub = session
                .declare_subscriber(key.clone())
                .callback(move |sample| {
                    inbox.put(sample.key_expr().as_str().to_string(), sample.payload().to_bytes().into_owned())
                })
                .wait()?;
            self.subscribers.push(sub);
        }
        for c in [STEP, "health"].map(String::from) {
            let congestion = if c == "health" { CongestionControl::Drop } else { CongestionControl::Block };
            let publisher = session.declare_publisher(self.settings.key(NAME, &c)).congestion_control(congestion).wait()?;
            self.publishers.insert(c, publisher);
        }
        let (alive, inbox) = (self.alive.clone(), self.inbox.clone());
        let alive_sub = session
            .liveliness()
            .declare_subscriber(format!("{}/alive/*", self.settings.prefix()))
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let module = key.rsplit('/').next().unwrap_or(key).to_string();
                let mut set = alive.lock().unwrap();
                // queued behind the data that came before it (rule 9 acts on it in order)
                let sign = if sample.kind() == SampleKind::Put {
                    set.insert(module);
                    b"+"
                } else {
                    set.remove(&module);
                    b"-"
                };
                drop(set);
                inbox.put(key.to_string(), sign.to_vec());
            })
            .wait()?;
        self.alive_sub = Some(alive_sub);
        let token = session.liveliness().declare_token(format!("{}/alive/{NAME}", self.settings.prefix())).wait()?;
        self.token = Some(token);
        self.next_health = monotonic() + HEALTH_PERIOD_S;
        Ok(())
    }

    fn close(&mut self) {
        if let Some(t) = self.done_token.take() {
            let _ = t.undeclare().wait();
        }
        if let Some(t) = self.token.take() {
            let _ = t.undeclare().wait();
        }
        if let Some(s) = self.alive_sub.take() {
            let _ = s.undeclare().wait();
        }
        for s in self.subscribers.drain(..) {
            let _ = s.undeclare().wait();
        }
        for (_, p) in self.publishers.drain() {
            let _ = p.undeclare().wait();
        }
        if let Some(s) = self.session.take() {
            let _ = s.close().wait();
        }
    }

    // ----- receiving ---------------------------------------------------------------------

    fn invalid(&mut self, key: &str, kind: &str, reason: &str) {
        self.counters.invalid += 1;
        if self.logged.insert((key.to_string(), kind.to_string())) {
            self.log.warning(&format!("{NAME}: dropped invalid message on {key} ({kind}): {reason}"));
        }
    }

    /// Take everything the callbacks queued, decode, validate, route; how many there were.
    fn pump(&mut self, timeout: f64) -> usize {
        let start = monotonic();
        let items = self.inbox.drain(timeout.max(0.0));
        self.counters.wait_s += monotonic() - start;
        let n = items.len();
        for (key, payload) in items {
            if let Some(module) = key.strip_prefix(self.alive_prefix.as_str()) {
                self.on_token(module, payload == b"+");
                continue;
            }
            self.counters.msgs_in += 1;
            self.accept(&key, &payload);
        }
        if self.started && monotonic() >= self.next_health {
            self.publish_health();
        }
        n
    }

    /// A process went or came back (rule 9); in lockstep this module greets a returning
    /// consumer with its promise again.
    fn on_token(&mut self, module: &str, joined: bool) {
        if !self.started || module == NAME {
            return;
        }
        if !joined {
            self.log.warning(&format!("{NAME}: {module} left the mind"));
            self.left.insert(module.to_string());
            self.trust.forget(module);
            self.lockstep.forget(module);
            if module == self.mind.clock() {
                self.clocks.forget();
                self.clock = Clock::default();
            }
            return;
        }
        if !self.left.remove(module) {
            return; // present since the barrier: not a comeback
        }
        self.log.info(&format!("{NAME}: {module} is back"));
        if self.settings.pacing == Pacing::Lockstep && self.consumers.contains(module) && self.promised >= -1 {
            let body = self.promise_body(self.promised_final);
            self.send(self.promised.max(0), Some(body));
        }
    }

    fn valid(&mut self, key: &str, payload: &[u8], schema: &str) -> Option<Message> {
        let mut message = match decode(payload, key) {
            Ok(m) => m,
            Err(reason) => {
                self.invalid(key, "decode", &reason);
                return None;
            }
        };
        let expected = match self.schemas.get(schema) {
            Ok(s) => s,
            Err(reason) => {
                self.invalid(key, "schema", &reason);
                return None;
            }
        };
        if let Some(bad) = expected.check(&mut message) {
            self.invalid(key, bad.kind, &bad.reason);
            return None;
        }
        Some(message)
    }

    /// This module's own time, which no message may be stamped far past (rule 6); None before it has one
    /// (a process joining a running mind hears data before the time: it takes them).
    fn reference(&self) -> Option<i64> {
        let now = match self.settings.pacing {
            Pacing::Lockstep => self.at.max(self.max_through),
            Pacing::Realtime => self.clocks.reference(monotonic()),
        };
        (now >= 0).then_some(now)
    }

    /// Rule 8: follow a clock message only if the clock could have sent it (a newcomer: once confirmed).
    fn hear_clock(&mut self, key: &str, message: Message) {
        let mut verdict = self.trust.check(key, &message, None);
        if verdict.is_none() {
            let (kind, reason) = self.clocks.hear(&message, monotonic());
            if kind == "pending" {
                return;
            }
            if kind == "clock" {
                verdict = Some((kind, reason));
            }
        }
        if let Some((kind, reason)) = verdict {
            return self.invalid(key, kind, &reason);
        }
        self.trust.accept(key, &message);
        self.clock = self.clocks.trusted;
        self.newest = self.newest.max(message.tick);
    }

    fn accept(&mut self, key: &str, payload: &[u8]) {
        let module = match self.routes.get(key) {
            None => return self.invalid(key, "key", "not a key this module consumes"),
            Some(Route::Clock) => {
                if let Some(message) = self.valid(key, payload, "clock") {
                    self.hear_clock(key, message);
                }
                return;
            }
            Some(Route::Step { module }) => module.clone(),
        };
        if let Some(message) = self.valid(key, payload, STEP) {
            self.take_step(key, &module, message);
        }
    }

    /// A producer's step message: buffer the channels this module consumes, then take its promise.
    /// A consumed output that fails its channel's schema makes the whole message invalid.
    fn take_step(&mut self, key: &str, module: &str, message: Message) {
        let mut carried = Vec::new();
        for (index, out) in message.body.get("out").and_then(|v| v.as_array()).into_iter().flatten().enumerate() {
            let channel = out.get("channel").and_then(|v| v.as_str()).unwrap_or("").to_string();
            // every output is checked (one message, one verdict for every receiver); the consumed ones are kept
            let Some(schema) = self.mind.module(module).and_then(|m| {
                m.publishes.iter().find(|(c, _)| *c == channel).map(|(_, s)| s.clone())
            }) else {
                return self.invalid(key, "schema", &format!("body/out: '{channel}' is not a channel of {module}"));
            };
            let raw = out_body(&message.raw_body, index);
            let mut data = Message {
                schema: out.get("schema").and_then(|v| v.as_str()).unwrap_or("").to_string(),
                version: out.get("version").map(integer).unwrap_or(0),
                src: message.src.clone(),
                seq: out.get("seq").map(integer).unwrap_or(0),
                tick: message.tick,
                raw_body: raw,
                body: Default::default(),
                key: self.settings.key(module, &channel),
            };
            let expected = match self.schemas.get(&schema) {
                Ok(s) => s,
                Err(reason) => return self.invalid(key, "schema", &reason),
            };
            if let Some(bad) = expected.check(&mut data) {
                return self.invalid(key, bad.kind, &format!("{channel}: {}", bad.reason));
            }
            if self.inputs.contains(&(module.to_string(), channel.clone())) {
                carried.push((channel, data));
            }
        }
        let reference = self.reference();
        if let Some((kind, reason)) = self.trust.check(key, &message, reference) {
            return self.invalid(key, kind, &reason);
        }
        self.trust.accept(key, &message);
        for (channel, data) in carried {
            self.newest = self.newest.max(data.tick);
            self.lockstep.receive(module, &channel, data);
        }
        if let Some(promise) = message.body.get("promise") {
            let through = promise.get("through").map(integer).unwrap_or(-1);
            let seqs = match promise.get("seqs") {
                Some(Value::Object(m)) => m.iter().map(|(k, v)| (k.clone(), integer(v))).collect(),
                _ => Vec::new(),
            };
            let final_ = promise.get("final").and_then(|v| v.as_bool()).unwrap_or(false);
            self.max_through = self.max_through.max(through);
            self.lockstep.promise(module, through, seqs, final_);
        }
    }

    fn missing_processes(&self) -> Vec<String> {
        let alive = self.alive.lock().unwrap();
        self.required.iter().filter(|m| !alive.contains(*m)).cloned().collect()
    }

    /// Start only when every process of the mind (and the recorder) is there.
    fn wait_for_mind(&mut self) {
        let mut warn_at = monotonic() + STALL_WARN_S;
        loop {
            let missing = self.missing_processes();
            if missing.is_empty() {
                break;
            }
            if self.stopping() {
                return;
            }
            self.pump(0.1);
            if monotonic() > warn_at {
                let missing = self.missing_processes();
                self.log.info(&format!("{NAME}: waiting for {}", missing.join(", ")));
                warn_at = monotonic() + STALL_WARN_S;
            }
        }
        if !self.stopping() {
            self.log.info(&format!("{NAME}: all of the mind is up ({} pacing)", self.settings.pacing.name()));
            self.started = true;
            self.next_health = monotonic() + HEALTH_PERIOD_S;
        }
    }

    // ----- stepping ----------------------------------------------------------------------

    /// Step the core; `after` is the previous step's tick when scheduled ticks were skipped to get here
    /// (realtime, behind): the consumed entry then says so, so that a replay steps where this did.
    fn step(&mut self, tick: i64, inputs: Inputs, after: Option<i64>) {
        let frames: Vec<Frame> = inputs
            .iter()
            .filter(|(port, _)| port == "frame")
            .flat_map(|(_, ms)| ms.iter().map(|m| Frame { tick: m.tick, body: &m.body }))
            .collect();
        let outputs: Outputs = if frames.is_empty() { Outputs::default() } else { self.core.step(tick, &frames) };
        drop(frames);
        self.counters.steps += 1;
        self.last_tick = tick;
        for features in outputs.features {
            let body = map([("features", map(features.into_iter().map(|(k, v)| (k, Mp::F64(v)))))]);
            self.add_output("features", body);
        }
        for dorsal in outputs.dorsal {
            let values = map(dorsal.values.into_iter().map(|(k, v)| (k, Mp::F64(v))));
            let body = map([("values", values), ("frame_tick", Mp::from(dorsal.frame_tick))]);
            self.add_output("dorsal", body);
        }
        if !inputs.is_empty() || after.is_some() {
            let consumed: Vec<Mp> = inputs
                .iter()
                .flat_map(|(port, ms)| {
                    ms.iter().map(move |m| {
                        map([
                            ("port", Mp::from(port.as_str())),
                            ("key", Mp::from(m.key.as_str())),
                            ("seq", Mp::from(m.seq)),
                            ("tick", Mp::from(m.tick)),
                        ])
                    })
                })
                .collect();
            let mut entry = vec![("tick", Mp::from(tick)), ("inputs", Mp::Array(consumed))];
            if let Some(previous) = after {
                entry.push(("after", Mp::from(previous)));
            }
            self.consumed.push(map(entry));
        }
    }

    /// One data output into the next step message; its channel's seq moves on now.
    fn add_output(&mut self, channel: &str, body: Mp) {
        let seq = self.seq.get(channel).copied().unwrap_or(-1) + 1;
        self.seq.insert(channel.to_string(), seq);
        let schema_name = self.mind.schema_of(NAME, channel).unwrap_or_else(|| channel.to_string());
        let version = self.schemas.get(&schema_name).map(|s| s.version).unwrap_or(1);
        self.out.push(map([
            ("channel", Mp::from(channel)),
            ("schema", Mp::from(schema_name.as_str())),
            ("version", Mp::from(version)),
            ("seq", Mp::from(seq)),
            ("body", body),
        ]));
    }

    /// Publish the step message if it has outputs or a promise (what was consumed alone waits,
    /// at most until the next health: only the recorder needs it).
    fn send(&mut self, tick: i64, promise: Option<Mp>) {
        if self.out.is_empty() && promise.is_none() {
            return;
        }
        self.publish_step(tick, promise);
    }

    fn publish_step(&mut self, tick: i64, promise: Option<Mp>) {
        let mut body = vec![
            ("out", Mp::Array(std::mem::take(&mut self.out))),
            ("consumed", Mp::Array(std::mem::take(&mut self.consumed))),
        ];
        if let Some(p) = promise {
            body.push(("promise", p));
        }
        self.publish(STEP, tick, map(body));
    }

    fn publish(&mut self, channel: &str, tick: i64, body: Mp) {
        let seq = self.seq.get(channel).copied().unwrap_or(-1) + 1;
        self.seq.insert(channel.to_string(), seq);
        let schema_name = self.mind.schema_of(NAME, channel).unwrap_or_else(|| channel.to_string());
        let (name, version) = match self.schemas.get(&schema_name) {
            Ok(s) => (s.name.clone(), s.version),
            Err(_) => (schema_name, 1),
        };
        let payload = envelope::encode(&name, version, NAME, seq, tick, body);
        if let Some(p) = self.publishers.get(channel) {
            if let Err(e) = p.put(payload).wait() {
                if channel != "health" {
                    self.log.warning(&format!("{NAME}: cannot publish on {channel}: {e}"));
                }
            }
        }
        self.counters.msgs_out += 1;
    }

    /// Send the step message, with a promise if it moved (or the final one). `tick` is the step's
    /// tick; a promise made outside a step is stamped max(through, 0).
    fn promise(&mut self, through: i64, final_: bool, tick: Option<i64>) {
        if through <= self.promised && !final_ {
            if let Some(t) = tick {
                self.send(t, None);
            }
            return;
        }
        self.promised = through.max(self.promised);
        self.promised_final = self.promised_final || final_;
        let body = self.promise_body(final_);
        self.send(tick.unwrap_or(self.promised.max(0)), Some(body));
    }

    /// The promise held (`promised`), with the seqs published so far.
    fn promise_body(&self, final_: bool) -> Mp {
        let seqs: Vec<(String, Mp)> = self
            .wiring
            .publishes
            .iter()
            .map(|(c, _)| (c.clone(), Mp::from(self.seq.get(c).copied().unwrap_or(-1))))
            .collect();
        map([
            ("through", Mp::from(self.promised)),
            ("seqs", map(seqs)),
            ("final", Mp::Boolean(final_)),
        ])
    }

    fn run_lockstep(&mut self) {
        let mut tick = self.core.first_tick();
        self.promise(tick - 1, false, None);
        tick = self.join_at(tick);
        while !self.stopping() {
            self.at = tick;
            if self.settings.past_end(tick) {
                self.promise(self.settings.ticks, true, None);
                let done = format!("{}/done/{NAME}", self.settings.prefix());
                match self.session.as_ref().unwrap().liveliness().declare_token(done).wait() {
                    Ok(t) => self.done_token = Some(t),
                    Err(e) => self.log.warning(&format!("{NAME}: cannot declare the done token: {e}")),
                }
                return;
            }
            if !self.lockstep.ready(tick) && !self.wait_ready(tick) {
                return;
            }
            let inputs = self.lockstep.take(Some(tick));
            self.step(tick, inputs, None);
            self.promise(self.core.next_output_tick(tick) - 1, false, Some(tick));
            tick = self.core.next_step_tick(tick);
        }
    }

    /// The tick to start at: `tick`, or (a process started again in a running mind) where its
    /// producers are. Every producer's first watermark comes at once: at a mind's start it is the
    /// producer's first promise, announcing nothing; to a process that joins late it is the
    /// producer's latest promise, published again because this consumer's token came back.
    fn join_at(&mut self, tick: i64) -> i64 {
        let mut warn_at = monotonic() + STALL_WARN_S;
        while !self.lockstep.unheard().is_empty() {
            if self.stopping() {
                return tick;
            }
            self.pump(0.1);
            if monotonic() > warn_at {
                let unheard = self.lockstep.unheard().join(", ");
                self.log.info(&format!("{NAME}: waiting for the first promise of {unheard}"));
                warn_at = monotonic() + STALL_WARN_S;
            }
        }
        if self.stopping() || !self.lockstep.joined_late() {
            return tick;
        }
        self.lockstep.adopt();
        let mut start = tick.max(self.lockstep.resume_tick());
        start += (self.core.params.phase - start).rem_euclid(self.core.params.period);
        self.log.info(&format!("{NAME}: joining a running mind at tick {start}"));
        self.at = start;
        self.promise(start - 1, false, None);
        start
    }

    /// Pump until `tick` is ready; false if stopping first.
    fn wait_ready(&mut self, tick: i64) -> bool {
        let mut warn_at = monotonic() + STALL_WARN_S;
        while !self.lockstep.ready(tick) {
            if self.stopping() {
                return false;
            }
            self.pump(0.1);
            if monotonic() > warn_at {
                let waiting = self.lockstep.waiting(tick);
                let mut waiting = if waiting.is_empty() { "nothing".to_string() } else { waiting.join(", ") };
                let gone: Vec<String> = {
                    let alive = self.alive.lock().unwrap();
                    self.lockstep.producers().into_iter().filter(|m| !alive.contains(m)).collect()
                };
                if !gone.is_empty() {
                    waiting += &format!("; {} not running: start it again to go on, or stop the mind", gone.join(", "));
                }
                self.log.warning(&format!("{NAME}: tick {tick} still waiting for {waiting}"));
                warn_at = monotonic() + STALL_WARN_S;
            }
        }
        !self.stopping()
    }

    fn latest_due(&self, tick: i64) -> i64 {
        let (period, phase) = (self.core.params.period, self.core.params.phase);
        tick - (tick - phase).rem_euclid(period)
    }

    fn run_realtime(&mut self) {
        let mut tick = self.core.first_tick();
        let mut warmed = false;
        while !self.stopping() && !self.settings.past_end(tick) {
            if !warmed {
                // a first step message, empty, as soon as it has a time: a publisher's first put is slow
                if let Some(reference) = self.reference() {
                    self.publish_step(reference, None);
                    warmed = true;
                }
            }
            let now = self.clock.now(monotonic());
            if tick > now {
                let heard = self.clock.tick >= 0 && tick <= self.clock.tick.saturating_add(self.clock.every);
                let wait = if heard { self.clock.wall_of(tick) - monotonic() } else { 0.05 };
                self.pump(wait.max(0.0).min(0.05));
                continue;
            }
            let reached = if self.settings.ticks > 0 { now.min(self.settings.ticks) } else { now };
            let due = tick.max(self.latest_due(reached));
            self.counters.skipped += (due - tick).div_euclid(self.core.params.period);

            self.pump(0.0);
            let inputs = self.lockstep.take(None);
            let after = if due > tick { Some(self.last_tick) } else { None };
            self.step(due, inputs, after);
            self.send(due, None);
            tick = self.core.next_step_tick(due);
        }
    }

    // ----- health ------------------------------------------------------------------------

    fn publish_health(&mut self) {
        self.next_health = monotonic() + HEALTH_PERIOD_S;
        if !self.consumed.is_empty() && self.publishers.contains_key(STEP) {
            // what was consumed since the last step message goes out now
            self.publish_step(self.last_tick.max(0), None);
        }
        let mut newest = self.newest.max(self.clock.now(monotonic()));
        if self.settings.ticks > 0 {
            newest = newest.min(self.settings.ticks + 1);
        }
        let lag = if newest < 1 || self.last_tick < 0 { 0 } else { 0.max(self.latest_due(newest - 1) - self.last_tick) };
        let c = &self.counters;
        let wait_ms = (c.wait_s * 1000.0 * 1000.0).round() / 1000.0;
        let body = map([
            ("pacing", Mp::from(self.settings.pacing.name())),
            ("tick", Mp::from(self.last_tick)),
            ("steps", Mp::from(c.steps)),
            ("msgs_in", Mp::from(c.msgs_in)),
            ("msgs_out", Mp::from(c.msgs_out)),
            ("invalid", Mp::from(c.invalid)),
            ("dropped", Mp::from(self.inbox.dropped())),
            ("tick_lag", Mp::from(lag)),
            ("skipped", Mp::from(c.skipped)),
            ("wait_ms", Mp::F64(wait_ms)),
        ]);
        self.counters.wait_s = 0.0;
        let tick = self.last_tick.max(0);
        if self.publishers.contains_key("health") {
            self.publish("health", tick, body);
        }
    }
}

// ----- the session -----------------------------------------------------------------------

/// The session config of this process: ZENOH_CONFIG's file, else the default loopback mesh.
fn config(settings: &Settings, names: &[String]) -> Result<zenoh::Config, String> {
    if !settings.zenoh_config.is_empty() {
        // `{process}` in the file is this process's name, as the Python shell reads it
        // (services/runtime/zenoh_session.py:from_file): one file, a certificate per process.
        let path = &settings.zenoh_config;
        let text = std::fs::read_to_string(path).map_err(|e| format!("ZENOH_CONFIG={path}: cannot read it ({e})"))?;
        return zenoh::Config::from_json5(&text.replace("{process}", NAME))
            .map_err(|e| format!("{path}: not a Zenoh config: {e}"));
    }
    let port_of = |i: usize| settings.zenoh_port as usize + i;
    let mut conf = zenoh::Config::default();
    let mut listen = Vec::new();
    let mut connect = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let endpoint = format!("tcp/127.0.0.1:{}", port_of(i));
        if name == NAME {
            listen.push(endpoint);
        } else {
            connect.push(endpoint);
        }
    }
    let set = |conf: &mut zenoh::Config, key: &str, value: &str| {
        conf.insert_json5(key, value).map_err(|e| format!("zenoh config {key}: {e}"))
    };
    set(&mut conf, "mode", "\"peer\"")?;
    set(&mut conf, "scouting/multicast/enabled", "false")?;
    // no half second of scouting in zenoh::open: as services/runtime/zenoh_session.py:config
    set(&mut conf, "scouting/delay", "0")?;
    set(&mut conf, "listen/endpoints", &serde_json::to_string(&listen).unwrap())?;
    set(&mut conf, "connect/endpoints", &serde_json::to_string(&connect).unwrap())?;
    set(&mut conf, "connect/retry", r#"{"period_init_ms": 50, "period_max_ms": 500, "period_increase_factor": 2}"#)?;
    Ok(conf)
}

/// Zenoh's tasks on its one `app` runtime unless ZENOH_RUNTIME says otherwise, as the Python
/// shell runs them (services/runtime/zenoh_session.py:ONE_RUNTIME; PROTOCOL.md 5.1).
const ONE_RUNTIME: &str = "(rx: (handover: app), tx: (handover: app), acc: (handover: app), net: (handover: app))";

/// How often a process still opening its session looks for a stop, and says what it waits for
/// (as services/runtime/zenoh_session.py:OPEN_POLL_S and OPEN_SAY_S).
const OPEN_POLL: Duration = Duration::from_millis(100);
const OPEN_SAY: Duration = Duration::from_secs(3);

/// While Zenoh opens (a client whose router is down waits in zenoh::open without end), a watcher
/// says every few seconds what the session waits for, and ends the process at once on a stop:
/// nothing is declared yet, so nothing is lost.
fn watch_opening(conf: &zenoh::Config, opened: Arc<AtomicBool>, stopping: Arc<AtomicBool>, log: Log) {
    let mode = conf.get_json("mode").unwrap_or_else(|_| "\"?\"".into()).replace('"', "");
    let endpoints = conf
        .get_json("connect/endpoints")
        .ok()
        .and_then(|text| serde_json::from_str::<Vec<String>>(&text).ok())
        .map(|list| if list.is_empty() { "no endpoint".to_string() } else { list.join(", ") })
        .unwrap_or_else(|| "its configured endpoints".into());
    std::thread::spawn(move || {
        let mut say_at = Instant::now() + OPEN_SAY;
        while !opened.load(Ordering::SeqCst) {
            if stopping.load(Ordering::SeqCst) {
                log.info(&format!("{NAME}: stopped while opening its session"));
                std::process::exit(0);
            }
            if Instant::now() >= say_at {
                log.info(&format!("{NAME}: waiting for Zenoh to connect ({mode} of {endpoints})"));
                say_at = Instant::now() + OPEN_SAY;
            }
            std::thread::sleep(OPEN_POLL);
        }
    });
}

fn open_session(
    settings: &Settings,
    names: &[String],
    stopping: Arc<AtomicBool>,
    log: Log,
) -> Result<zenoh::Session, SessionFailure> {
    let conf = config(settings, names).map_err(SessionFailure::Startup)?;
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        // Before the first session: Zenoh reads it once, when its runtimes first start.
        std::env::set_var("ZENOH_RUNTIME", ONE_RUNTIME);
    }
    let opened = Arc::new(AtomicBool::new(false));
    watch_opening(&conf, opened.clone(), stopping, log);
    let session = zenoh::open(conf).wait();
    opened.store(true, Ordering::SeqCst);
    session.map_err(|e| {
        let text = e.to_string();
        if text.contains("Address already in use") || text.contains("address in use") {
            let index = names.iter().position(|n| n == NAME);
            let where_ = if !settings.zenoh_config.is_empty() {
                settings.zenoh_config.clone()
            } else {
                match index {
                    Some(i) => format!("port {} of the loopback mesh", settings.zenoh_port as usize + i),
                    None => "the loopback mesh".into(),
                }
            };
            SessionFailure::Startup(format!(
                "{NAME}: cannot listen on {where_}: the address is in use (another mind on this machine?); \
                 give this mind its own ports with LIDA_ZENOH_PORT (the mesh takes {} from it) or its own ZENOH_CONFIG",
                names.len()
            ))
        } else {
            SessionFailure::Other(format!("{NAME}: cannot open the Zenoh session: {text}"))
        }
    })
}
