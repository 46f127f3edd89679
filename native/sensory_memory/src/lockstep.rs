//! The lockstep rule (`services/runtime/lockstep.py`): a module steps tick t once every
//! producer has promised through t - 1 and everything promised has arrived; it then consumes
//! the messages stamped before t, in (tick, src, seq) order.

use crate::envelope::Message;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Default)]
pub struct Promise {
    pub through: i64,
    pub seqs: Vec<(String, i64)>,
    pub final_: bool,
}

/// One consumed channel: producer module, its channel, the consumer's port.
#[derive(Clone, Debug)]
pub struct Port {
    pub module: String,
    pub channel: String,
    pub port: String,
}

/// What the core is given at one step: port -> messages, in port order.
pub type Inputs = Vec<(String, Vec<Message>)>;

pub struct Lockstep {
    ports: Vec<Port>,
    promises: BTreeMap<String, Promise>,
    received: Vec<i64>,
    buffers: Vec<(String, Vec<Message>)>,
}

impl Lockstep {
    pub fn new(ports: Vec<Port>) -> Self {
        let mut promises = BTreeMap::new();
        let mut buffers: Vec<(String, Vec<Message>)> = Vec::new();
        for p in &ports {
            promises.insert(p.module.clone(), Promise { through: -1, ..Default::default() });
            if !buffers.iter().any(|(name, _)| *name == p.port) {
                buffers.push((p.port.clone(), Vec::new()));
            }
        }
        let received = vec![-1; ports.len()];
        Lockstep { ports, promises, received, buffers }
    }

    /// A producer's watermark arrived; an older promise never takes back a newer one.
    pub fn promise(&mut self, module: &str, through: i64, seqs: Vec<(String, i64)>, final_: bool) {
        let Some(p) = self.promises.get_mut(module) else { return };
        if through >= p.through {
            p.through = through;
            p.seqs = seqs;
        }
        p.final_ = p.final_ || final_;
    }

    /// Buffer one message of a consumed channel; false if this module does not consume it.
    pub fn receive(&mut self, module: &str, channel: &str, message: Message) -> bool {
        let Some(i) = self.ports.iter().position(|p| p.module == module && p.channel == channel) else {
            return false;
        };
        self.received[i] = self.received[i].max(message.seq);
        let port = &self.ports[i].port;
        let buffer = self.buffers.iter_mut().find(|(name, _)| name == port).unwrap();
        buffer.1.push(message);
        true
    }

    /// The channels of `module` whose promised messages have not all arrived: (channel, seq awaited).
    pub fn missing(&self, module: &str) -> Vec<(String, i64)> {
        let Some(promise) = self.promises.get(module) else { return Vec::new() };
        promise
            .seqs
            .iter()
            .filter(|(channel, seq)| {
                let got = self
                    .ports
                    .iter()
                    .position(|p| p.module == module && p.channel == *channel)
                    .map(|i| self.received[i])
                    .unwrap_or(*seq);
                got < *seq
            })
            .cloned()
            .collect()
    }

    /// True when the module may step `tick`.
    pub fn ready(&self, tick: i64) -> bool {
        for (module, promise) in &self.promises {
            if promise.through < tick - 1 && !promise.final_ {
                return false;
            }
            if !self.missing(module).is_empty() {
                return false;
            }
        }
        true
    }

    /// What keeps `tick` from being ready, in words.
    pub fn waiting(&self, tick: i64) -> Vec<String> {
        let mut reasons = Vec::new();
        for (module, promise) in &self.promises {
            if promise.through < tick - 1 && !promise.final_ {
                reasons.push(format!("{module} (promised through {})", promise.through));
            }
            let mut missing = self.missing(module);
            missing.sort();
            for (channel, seq) in missing {
                reasons.push(format!("{module}/{channel} seq {seq}"));
            }
        }
        reasons
    }

    /// Remove and return the inputs stamped before `tick` (all of them when None), in order.
    pub fn take(&mut self, tick: Option<i64>) -> Inputs {
        let mut inputs = Vec::new();
        for (port, buffer) in self.buffers.iter_mut() {
            let all = std::mem::take(buffer);
            let (mut taken, kept): (Vec<Message>, Vec<Message>) = match tick {
                None => (all, Vec::new()),
                Some(t) => all.into_iter().partition(|m| m.tick < t),
            };
            if !taken.is_empty() {
                taken.sort_by(|a, b| (a.tick, &a.src, a.seq).cmp(&(b.tick, &b.src, b.seq)));
                inputs.push((port.clone(), taken));
            }
            *buffer = kept;
        }
        inputs
    }
}
