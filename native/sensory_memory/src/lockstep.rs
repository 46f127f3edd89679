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
    /// The first promise heard from each producer (since it last went away).
    first: BTreeMap<String, Promise>,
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
        Lockstep { ports, promises, received, buffers, first: BTreeMap::new() }
    }

    /// The producers, sorted.
    pub fn producers(&self) -> Vec<String> {
        self.promises.keys().cloned().collect()
    }

    /// A producer's watermark arrived; an older promise never takes back a newer one.
    pub fn promise(&mut self, module: &str, through: i64, seqs: Vec<(String, i64)>, final_: bool) {
        let Some(p) = self.promises.get_mut(module) else { return };
        self.first
            .entry(module.to_string())
            .or_insert_with(|| Promise { through, seqs: seqs.clone(), final_ });
        if through >= p.through {
            p.through = through;
            p.seqs = seqs;
        }
        p.final_ = p.final_ || final_;
    }

    /// The producers no promise has come from yet, sorted.
    pub fn unheard(&self) -> Vec<String> {
        self.promises.keys().filter(|m| !self.first.contains_key(*m)).cloned().collect()
    }

    /// True when a producer's first promise announced messages: this module joined a running mind.
    pub fn joined_late(&self) -> bool {
        self.first.values().any(|p| p.seqs.iter().any(|(_, seq)| *seq >= 0))
    }

    /// Take what every producer's promise announces as received: those messages were published
    /// before this module listened (it joined a running mind), and will never come.
    pub fn adopt(&mut self) {
        for (module, promise) in &self.promises {
            for (channel, seq) in &promise.seqs {
                if let Some(i) = self.ports.iter().position(|p| p.module == *module && p.channel == *channel) {
                    self.received[i] = self.received[i].max(*seq);
                }
            }
        }
    }

    /// The earliest tick every producer's first promise reaches: where a late joiner takes up the run.
    pub fn resume_tick(&self) -> i64 {
        self.first.values().filter(|p| !p.final_).map(|p| p.through + 1).min().unwrap_or(0)
    }

    /// `module`'s process went away (PROTOCOL.md rule 9): its next incarnation counts seqs from 0
    /// again. Its promise keeps `through` and `final` (what it promised stays promised) but
    /// announces no seqs, so this module waits for it at the next tick it has not promised, not
    /// for messages its past life will never send.
    pub fn forget(&mut self, module: &str) {
        let Some(promise) = self.promises.get_mut(module) else { return };
        promise.seqs.clear();
        for (i, port) in self.ports.iter().enumerate() {
            if port.module == module {
                self.received[i] = -1;
            }
        }
        self.first.remove(module);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn port(module: &str, port: &str) -> Port {
        Port { module: module.into(), channel: "out".into(), port: port.into() }
    }

    fn seqs(seq: i64) -> Vec<(String, i64)> {
        vec![("out".to_string(), seq)]
    }

    #[test]
    fn a_forgotten_producer_announces_no_seqs_but_keeps_its_promise() {
        let mut lockstep = Lockstep::new(vec![port("p", "in")]);
        lockstep.promise("p", 9, seqs(4), false);
        assert!(!lockstep.ready(10)); // out 0..4 not here
        lockstep.forget("p");
        assert!(lockstep.ready(10)); // they will never come: the promise through 9 stands
        assert!(!lockstep.ready(11));
    }

    #[test]
    fn a_late_joiner_adopts_what_its_producers_announced_and_resumes_where_they_are() {
        let mut lockstep = Lockstep::new(vec![port("p", "in"), port("q", "other")]);
        lockstep.promise("p", 1209, seqs(120), false);
        assert_eq!(lockstep.unheard(), ["q"]);
        lockstep.promise("q", 1199, seqs(40), false);
        assert!(lockstep.joined_late());
        assert_eq!(lockstep.resume_tick(), 1200);
        assert!(!lockstep.ready(1200));
        lockstep.adopt();
        assert!(lockstep.ready(1200));
    }

    #[test]
    fn a_mind_that_starts_is_not_a_late_joiner() {
        let mut lockstep = Lockstep::new(vec![port("p", "in")]);
        lockstep.promise("p", -1, seqs(-1), false);
        assert!(!lockstep.joined_late());
        assert!(lockstep.unheard().is_empty());
    }
}
