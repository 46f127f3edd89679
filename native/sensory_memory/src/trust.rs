//! Trusting the wire (`services/runtime/trust.py`, PROTOCOL.md section 2.3, rules 5-9): what a
//! schema-valid message must also be before it may change anything.
//!
//! A schema says what a message looks like; it cannot say whether its sender could have sent it
//! now. These rules judge the sender's story: the key's own module, a tick within reach of the
//! receiver's own time, a seq that moves forward, and a clock that advances at its own pace.
//! One message alone can move no clock, no promise and no seq.
//!
//! Pure: the shell gives the receiver's reference tick and the wall time it took the message.

use crate::envelope::Message;
use serde_json::Value;
use std::collections::HashMap;

/// Ticks a message may be stamped past the receiver's own time (rule 6).
pub const HORIZON: i64 = 10_000;
/// Seqs a key may skip at once before the jump must be confirmed (rule 7).
pub const SEQ_JUMP: i64 = 1_000;

/// (kind, reason) of an untrusted message; None: trust it.
pub type Verdict = Option<(&'static str, String)>;

/// A realtime clock message heard: its tick, pace, and when (monotonic s) it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub tick: i64,
    pub rate: f64,
    pub every: i64,
    pub at: f64,
}

impl Default for Clock {
    fn default() -> Self {
        Clock { tick: -1, rate: 1.0, every: 1, at: 0.0 }
    }
}

impl Clock {
    /// The tick the clock's pace has reached by `wall`, never past its next message.
    pub fn now(&self, wall: f64) -> i64 {
        if self.tick < 0 {
            return -1;
        }
        // min first, then int() toward zero: a huge rate is no overflow
        let ahead = ((wall - self.at) * 1000.0 * self.rate).min(self.every as f64);
        self.tick.saturating_add(0.max(ahead as i64))
    }

    /// When the clock's pace reaches `tick`.
    pub fn wall_of(&self, tick: i64) -> f64 {
        self.at + (tick - self.tick) as f64 / (1000.0 * self.rate)
    }

    /// Rule 8: could a clock that said this at `at` say `tick` by `wall`? (twice its pace, two messages' slack)
    pub fn reaches(&self, tick: i64, wall: f64) -> bool {
        let elapsed = (wall - self.at).max(0.0);
        let paced = (2.0 * elapsed * 1000.0 * self.rate).min(2f64.powi(62)).ceil() as i64;
        let reach = self.every.saturating_mul(2).saturating_add(paced);
        self.tick < tick && tick <= self.tick.saturating_add(reach)
    }
}

fn integer(v: &Value) -> i64 {
    v.as_i64().or_else(|| v.as_u64().map(|_| i64::MAX)).or_else(|| v.as_f64().map(|f| f as i64)).unwrap_or(0)
}

/// The Clock a (schema-valid) clock message states.
pub fn clock_of(message: &Message, wall: f64) -> Clock {
    let rate = message.body.get("rate").and_then(|v| v.as_f64()).unwrap_or(1.0);
    let every = message.body.get("every").map(integer).unwrap_or(1);
    Clock { tick: message.tick, rate, every, at: wall }
}

/// Rule 8: which realtime clock a module follows, and the pending one a newcomer waits to confirm.
#[derive(Clone, Debug, Default)]
pub struct ClockWatch {
    pub trusted: Clock,
    pub pending: Option<Clock>,
}

impl ClockWatch {
    pub fn new() -> ClockWatch {
        ClockWatch::default()
    }

    /// ("trusted" | "pending", "") when taken, ("clock", reason) when invalid.
    pub fn hear(&mut self, message: &Message, wall: f64) -> (&'static str, String) {
        let heard = clock_of(message, wall);
        if self.trusted.tick >= 0 {
            if self.trusted.reaches(heard.tick, wall) {
                self.trusted = heard;
                return ("trusted", String::new());
            }
            return ("clock", format!("tick {} is out of reach of the clock at {}", heard.tick, self.trusted.tick));
        }
        let Some(pending) = self.pending else {
            if heard.tick <= HORIZON {
                // a run that is starting
                self.trusted = heard;
                return ("trusted", String::new());
            }
            self.pending = Some(heard);
            return ("pending", String::new());
        };
        if pending.reaches(heard.tick, wall) {
            self.trusted = heard;
            self.pending = None;
            return ("trusted", String::new());
        }
        self.pending = Some(heard);
        ("clock", format!("tick {} was not confirmed by the next clock (tick {})", pending.tick, heard.tick))
    }

    /// The receiver's time by the clock: the trusted one's pace, else the pending one's tick, else -1.
    pub fn reference(&self, wall: f64) -> i64 {
        if self.trusted.tick >= 0 {
            return self.trusted.now(wall);
        }
        self.pending.map(|p| p.tick).unwrap_or(-1)
    }

    /// The clock module's process went away (rule 9): its next incarnation is heard afresh.
    pub fn forget(&mut self) {
        self.trusted = Clock::default();
        self.pending = None;
    }
}

/// Rules 5-7 and 9 for one receiver: per key, the last seq it took, and who owns the key.
#[derive(Clone, Debug, Default)]
pub struct Trust {
    owners: HashMap<String, String>,
    last: HashMap<String, i64>,
    jumped: HashMap<String, i64>,
}

impl Trust {
    /// `owners`: every key the receiver takes and the module that publishes on it.
    pub fn new(owners: impl IntoIterator<Item = (String, String)>) -> Trust {
        Trust { owners: owners.into_iter().collect(), ..Default::default() }
    }

    /// Why `message` on `key` cannot be trusted, or None; `reference` None skips rule 6 (clocks).
    pub fn check(&mut self, key: &str, message: &Message, reference: Option<i64>) -> Verdict {
        if let Some(owner) = self.owners.get(key) {
            if message.src != *owner {
                return Some(("src", format!("src '{}' on a key of {owner}", message.src)));
            }
        }
        if let Some(reference) = reference {
            if message.tick > reference.saturating_add(HORIZON) {
                return Some((
                    "tick",
                    format!(
                        "tick {} is more than {HORIZON} ticks past this module's time ({reference})",
                        message.tick
                    ),
                ));
            }
        }
        self.check_seq(key, message.seq)
    }

    fn check_seq(&mut self, key: &str, seq: i64) -> Verdict {
        let last = self.last.get(key).copied();
        if let Some(last) = last {
            if seq <= last {
                return Some(("seq", format!("seq {seq} does not follow {last}")));
            }
        }
        let jumped = self.jumped.remove(key);
        let confirms = jumped.is_some_and(|j| j < seq && seq <= j.saturating_add(SEQ_JUMP));
        if let Some(last) = last {
            if seq > last.saturating_add(SEQ_JUMP) && !confirms {
                self.jumped.insert(key.to_string(), seq);
                return Some((
                    "seq",
                    format!("seq {seq} jumps more than {SEQ_JUMP} past {last} (taken if the next one follows it)"),
                ));
            }
        }
        None
    }

    /// Remember a message that was taken (clocks only once trusted).
    pub fn accept(&mut self, key: &str, message: &Message) {
        self.last.insert(key.to_string(), message.seq);
    }

    /// Rule 9: `module`'s process went away; its next incarnation starts its seqs afresh.
    pub fn forget(&mut self, module: &str) {
        for (key, owner) in &self.owners {
            if owner == module {
                self.last.remove(key);
                self.jumped.remove(key);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmpv::Value as Mp;
    use serde_json::{json, Map};

    const KEY: &str = "lida/a1/sim/sensor_frame";

    fn message(schema: &str, src: &str, seq: i64, tick: i64, body: Map<String, Value>) -> Message {
        Message {
            schema: schema.into(),
            version: 1,
            src: src.into(),
            seq,
            tick,
            raw_body: Mp::Nil,
            body,
            key: String::new(),
        }
    }

    fn msg(seq: i64, tick: i64) -> Message {
        message("sensor_frame", "sim", seq, tick, Map::new())
    }

    fn msg_from(src: &str, seq: i64, tick: i64) -> Message {
        message("sensor_frame", src, seq, tick, Map::new())
    }

    fn clock(seq: i64, tick: i64) -> Message {
        let body = json!({"rate": 1.0, "every": 50}).as_object().unwrap().clone();
        message("clock", "sim", seq, tick, body)
    }

    fn sim_trust() -> Trust {
        Trust::new([(KEY.to_string(), "sim".to_string())])
    }

    fn take(trust: &mut Trust, message: &Message, reference: Option<i64>) -> Option<&'static str> {
        match trust.check(KEY, message, reference) {
            None => {
                trust.accept(KEY, message);
                None
            }
            Some((kind, _)) => Some(kind),
        }
    }

    #[test]
    fn src_must_be_the_module_of_the_key() {
        let mut trust = sim_trust();
        assert_eq!(take(&mut trust, &msg_from("sms", 0, 0), Some(0)), Some("src"));
        assert_eq!(take(&mut trust, &msg(0, 0), Some(0)), None);
    }

    #[test]
    fn seq_must_move_forward_and_a_repeat_is_dropped() {
        let mut trust = sim_trust();
        let kinds: Vec<_> = [0, 1, 1, 0, 3].iter().map(|s| take(&mut trust, &msg(*s, 0), Some(0))).collect();
        assert_eq!(kinds, [None, None, Some("seq"), Some("seq"), None]);
    }

    #[test]
    fn a_big_seq_jump_is_taken_only_when_the_next_message_follows_it() {
        let mut trust = sim_trust();
        take(&mut trust, &msg(0, 0), Some(0));
        let far = SEQ_JUMP + 5;
        assert_eq!(take(&mut trust, &msg(1_000_000_000_000, 0), Some(0)), Some("seq")); // one forged message...
        assert_eq!(take(&mut trust, &msg(1, 0), Some(0)), None); // ...does not stop the real stream
        assert_eq!(take(&mut trust, &msg(far, 0), Some(0)), Some("seq")); // a real loss of many messages:
        assert_eq!(take(&mut trust, &msg(far + 1, 0), Some(0)), None); // confirmed by the next one
        assert_eq!(take(&mut trust, &msg(far + 2, 0), Some(0)), None);
    }

    #[test]
    fn ticks_far_past_the_receivers_time_are_dropped() {
        let mut trust = sim_trust();
        assert_eq!(take(&mut trust, &msg(0, 1 << 40), Some(500)), Some("tick"));
        assert_eq!(take(&mut trust, &msg(1, 500 + HORIZON + 1), Some(500)), Some("tick"));
        assert_eq!(take(&mut trust, &msg(2, 500 + HORIZON), Some(500)), None);
        // late is not forged: a lagging module stamps late
        assert_eq!(take(&mut trust, &msg(3, 0), Some(500)), None);
        // no reference (a clock): rule 6 does not apply
        assert_eq!(take(&mut trust, &msg(4, i64::MAX), None), None);
    }

    #[test]
    fn a_dropped_message_moves_no_seq() {
        let mut trust = sim_trust();
        take(&mut trust, &msg(0, 0), Some(0));
        assert_eq!(take(&mut trust, &msg(5, 1 << 40), Some(0)), Some("tick"));
        assert_eq!(take(&mut trust, &msg(1, 1), Some(0)), None);
    }

    #[test]
    fn the_rules_come_in_order_src_tick_seq() {
        let mut trust = sim_trust();
        take(&mut trust, &msg(3, 0), Some(0));
        assert_eq!(take(&mut trust, &msg_from("sms", 3, 1 << 40), Some(0)), Some("src"));
        assert_eq!(take(&mut trust, &msg(3 + 1_000_000_000, 1 << 40), Some(0)), Some("tick"));
        assert_eq!(take(&mut trust, &msg(3, 0), Some(0)), Some("seq"));
        assert_eq!(take(&mut trust, &msg(4, 0), Some(0)), None);
    }

    #[test]
    fn forgetting_a_module_lets_its_next_incarnation_start_at_seq_0() {
        let mut trust =
            Trust::new([(KEY.to_string(), "sim".to_string()), ("lida/a1/sms/motor".to_string(), "sms".to_string())]);
        take(&mut trust, &msg(7, 0), Some(0));
        trust.forget("sms");
        assert_eq!(take(&mut trust, &msg(0, 0), Some(0)), Some("seq")); // another module's key keeps its seqs
        trust.forget("sim");
        assert_eq!(take(&mut trust, &msg(0, 0), Some(0)), None);
    }

    #[test]
    fn a_starting_run_trusts_its_first_clock_and_then_only_a_clock_at_its_pace() {
        let mut watch = ClockWatch::new();
        assert_eq!(watch.hear(&clock(0, 0), 10.0).0, "trusted");
        assert_eq!(watch.hear(&clock(1, 1 << 40), 10.05).0, "clock");
        assert_eq!(watch.trusted.tick, 0);
        assert_eq!(watch.hear(&clock(2, 50), 10.05).0, "trusted");
        assert_eq!(watch.hear(&clock(3, 50), 10.1).0, "clock"); // no going back or standing still
        // 50 ms after the clock at 50: twice its pace (100 ticks) and two messages (100) is the reach
        assert_eq!(watch.hear(&clock(4, 251), 10.1).0, "clock");
        assert_eq!(watch.hear(&clock(5, 250), 10.1).0, "trusted");
        assert_eq!(watch.trusted.now(10.1), 250);
    }

    #[test]
    fn a_module_that_joins_late_waits_for_a_second_agreeing_clock() {
        let mut watch = ClockWatch::new();
        assert_eq!(watch.hear(&clock(0, 1 << 40), 5.0).0, "pending"); // a forged first clock...
        assert_eq!(watch.reference(5.0), 1 << 40);
        assert_eq!(watch.hear(&clock(900, 60_000), 5.01).0, "clock"); // ...is not confirmed and is dropped
        assert_eq!(watch.trusted.tick, -1);
        assert_eq!(watch.hear(&clock(901, 60_050), 5.06).0, "trusted");
        assert_eq!(watch.trusted.tick, 60_050);
        assert!(watch.pending.is_none());
    }

    #[test]
    fn the_clocks_pace_bounds_how_far_the_next_may_be() {
        let mut watch = ClockWatch::new();
        watch.hear(&clock(0, 1000), 0.0);
        // after 2 s at rate 1 the clock may have moved 2000 ticks; twice that plus two messages is the reach
        assert!(watch.trusted.reaches(1000 + 4100, 2.0));
        assert!(!watch.trusted.reaches(1000 + 4101, 2.0));
        // a huge rate or a long wait is no overflow
        let fast = Clock { tick: 0, rate: 1e300, every: i64::MAX, at: 0.0 };
        assert!(fast.reaches(i64::MAX, 1e9));
    }

    #[test]
    fn forgetting_the_clock_hears_the_next_incarnation_afresh() {
        let mut watch = ClockWatch::new();
        watch.hear(&clock(0, 500), 1.0);
        watch.forget();
        assert_eq!(watch.reference(1.0), -1);
        assert_eq!(watch.hear(&clock(0, 0), 2.0).0, "trusted");
    }
}
