//! The message envelope and its msgpack codec, as `services/runtime/envelope.py` has them:
//! one map of schema, version, src, seq, tick and body, in that order; floats as float64.
//!
//! Decoding accepts what Python's `msgpack.unpackb(raw=False, strict_map_key=True)` accepts
//! (one object, no trailing bytes, UTF-8 strings, only str or bin map keys) and then checks the
//! envelope's fields; the body is converted to JSON for its schema (a bin or ext value cannot
//! be, which makes the message invalid, as in the Python shell).

use rmpv::Value as Mp;
use serde_json::{Map, Number, Value};

pub const ENVELOPE_FIELDS: [&str; 6] = ["schema", "version", "src", "seq", "tick", "body"];

/// A decoded envelope; `key` is the key it arrived on.
#[derive(Clone, Debug)]
pub struct Message {
    pub schema: String,
    pub version: i64,
    pub src: String,
    pub seq: i64,
    pub tick: i64,
    /// The body as msgpack, as it came (converted to JSON when validated).
    pub raw_body: Mp,
    pub body: Map<String, Value>,
    pub key: String,
}

fn type_name(v: &Mp) -> &'static str {
    match v {
        Mp::Nil => "NoneType",
        Mp::Boolean(_) => "bool",
        Mp::Integer(_) => "int",
        Mp::F32(_) | Mp::F64(_) => "float",
        Mp::String(_) => "str",
        Mp::Binary(_) => "bytes",
        Mp::Array(_) => "list",
        Mp::Map(_) => "dict",
        Mp::Ext(_, _) => "ExtType",
    }
}

fn int_of(v: &Mp) -> Option<i64> {
    match v {
        Mp::Integer(i) => i.as_i64().or_else(|| i.as_u64().map(|_| i64::MAX)),
        _ => None,
    }
}

const MAX_DEPTH: usize = 1024;

/// A msgpack reader that refuses what msgpack-python refuses: the reserved marker 0xc1,
/// truncated input, a timestamp (ext -1) of the wrong length, nesting past its stack.
struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.data.len() - self.at < n {
            return Err("Unpack failed: incomplete input".into());
        }
        let out = &self.data[self.at..self.at + n];
        self.at += n;
        Ok(out)
    }

    fn uint(&mut self, n: usize) -> Result<u64, String> {
        Ok(self.take(n)?.iter().fold(0u64, |acc, b| (acc << 8) | *b as u64))
    }

    fn string(&mut self, n: usize) -> Result<Mp, String> {
        let bytes = self.take(n)?;
        match std::str::from_utf8(bytes) {
            Ok(s) => Ok(Mp::from(s)),
            Err(_) => Err("UnicodeDecodeError: 'utf-8' codec can't decode a string".into()),
        }
    }

    fn array(&mut self, n: usize, depth: usize) -> Result<Mp, String> {
        let mut items = Vec::with_capacity(n.min(1024));
        for _ in 0..n {
            items.push(self.value(depth + 1)?);
        }
        Ok(Mp::Array(items))
    }

    fn map(&mut self, n: usize, depth: usize) -> Result<Mp, String> {
        let mut pairs = Vec::with_capacity(n.min(1024));
        for _ in 0..n {
            let k = self.value(depth + 1)?;
            if !matches!(k, Mp::String(_) | Mp::Binary(_)) {
                return Err(format!("ValueError: {} is not allowed for map key", type_name(&k)));
            }
            pairs.push((k, self.value(depth + 1)?));
        }
        Ok(Mp::Map(pairs))
    }

    fn ext(&mut self, n: usize) -> Result<Mp, String> {
        let code = self.take(1)?[0] as i8;
        let data = self.take(n)?.to_vec();
        if code == -1 && ![4, 8, 12].contains(&n) {
            return Err(format!("ValueError: Timestamp type can only be created from 32, 64, or 96-bit byte objects, got {n}"));
        }
        Ok(Mp::Ext(code, data))
    }

    fn value(&mut self, depth: usize) -> Result<Mp, String> {
        if depth > MAX_DEPTH {
            return Err("Unpack failed: nested too deeply".into());
        }
        let m = self.take(1)?[0];
        Ok(match m {
            0x00..=0x7f => Mp::from(m as u64),
            0x80..=0x8f => return self.map((m & 0x0f) as usize, depth),
            0x90..=0x9f => return self.array((m & 0x0f) as usize, depth),
            0xa0..=0xbf => return self.string((m & 0x1f) as usize),
            0xc0 => Mp::Nil,
            0xc1 => return Err("Unpack failed: error = -2 (0xc1 is reserved)".into()),
            0xc2 => Mp::Boolean(false),
            0xc3 => Mp::Boolean(true),
            0xc4..=0xc6 => {
                let n = self.uint(1 << (m - 0xc4))? as usize;
                Mp::Binary(self.take(n)?.to_vec())
            }
            0xc7..=0xc9 => {
                let n = self.uint(1 << (m - 0xc7))? as usize;
                return self.ext(n);
            }
            0xca => Mp::F32(f32::from_bits(self.uint(4)? as u32)),
            0xcb => Mp::F64(f64::from_bits(self.uint(8)?)),
            0xcc..=0xcf => Mp::from(self.uint(1 << (m - 0xcc))?),
            0xd0 => Mp::from(self.uint(1)? as u8 as i8 as i64),
            0xd1 => Mp::from(self.uint(2)? as u16 as i16 as i64),
            0xd2 => Mp::from(self.uint(4)? as u32 as i32 as i64),
            0xd3 => Mp::from(self.uint(8)? as i64),
            0xd4..=0xd8 => return self.ext(1 << (m - 0xd4)),
            0xd9..=0xdb => {
                let n = self.uint(1 << (m - 0xd9))? as usize;
                return self.string(n);
            }
            0xdc | 0xdd => {
                let n = self.uint(if m == 0xdc { 2 } else { 4 })? as usize;
                return self.array(n, depth);
            }
            0xde | 0xdf => {
                let n = self.uint(if m == 0xde { 2 } else { 4 })? as usize;
                return self.map(n, depth);
            }
            0xe0..=0xff => Mp::from(m as i8 as i64),
        })
    }
}

/// Unpack one msgpack object as msgpack-python does (no trailing bytes).
pub fn unpack(payload: &[u8]) -> Result<Mp, String> {
    let mut reader = Reader { data: payload, at: 0 };
    let value = reader.value(0).map_err(|e| format!("not msgpack: {e}"))?;
    if reader.at != payload.len() {
        return Err("not msgpack: ExtraData: unpack(b) received extra data.".into());
    }
    Ok(value)
}

/// Unpack and check the envelope's shape; the body is checked by its schema.
pub fn decode(payload: &[u8], key: &str) -> Result<Message, String> {
    let raw = unpack(payload)?;
    let Mp::Map(pairs) = raw else {
        return Err(format!("envelope is a {}, expected a map", type_name(&raw)));
    };
    // a dict: the last of repeated keys wins
    let mut fields: Vec<(String, Mp)> = Vec::new();
    let mut extra = Vec::new();
    for (k, v) in pairs {
        let name = match &k {
            Mp::String(s) => s.as_str().unwrap_or("").to_string(),
            Mp::Binary(b) => {
                extra.push(format!("b'{}'", String::from_utf8_lossy(b)));
                continue;
            }
            _ => unreachable!("checked while unpacking"),
        };
        if !ENVELOPE_FIELDS.contains(&name.as_str()) {
            extra.push(name);
            continue;
        }
        match fields.iter_mut().find(|(n, _)| *n == name) {
            Some(slot) => slot.1 = v,
            None => fields.push((name, v)),
        }
    }
    if !extra.is_empty() {
        extra.sort();
        extra.dedup();
        return Err(format!("envelope has unknown fields {}", extra.join(", ")));
    }
    let missing: Vec<&str> = ENVELOPE_FIELDS.iter().copied().filter(|f| !fields.iter().any(|(n, _)| n == f)).collect();
    if !missing.is_empty() {
        return Err(format!("envelope lacks {}", missing.join(", ")));
    }
    let get = |name: &str| &fields.iter().find(|(n, _)| n == name).unwrap().1;
    for (name, kind) in [("schema", "str"), ("version", "int"), ("src", "str"), ("seq", "int"), ("tick", "int"), ("body", "dict")] {
        let v = get(name);
        let ok = match kind {
            "str" => matches!(v, Mp::String(_)),
            "int" => matches!(v, Mp::Integer(_)),
            _ => matches!(v, Mp::Map(_)),
        };
        if !ok {
            return Err(format!("envelope field {name} is {}, expected {kind}", type_name(v)));
        }
    }
    let text = |name: &str| get(name).as_str().unwrap_or("").to_string();
    Ok(Message {
        schema: text("schema"),
        version: int_of(get("version")).unwrap(),
        src: text("src"),
        seq: int_of(get("seq")).unwrap(),
        tick: int_of(get("tick")).unwrap(),
        raw_body: get("body").clone(),
        body: Map::new(),
        key: key.to_string(),
    })
}

/// msgpack to JSON for validation: NaN and infinities become null (as jsonschema-rs sees
/// them from Python), bin and ext values and bin map keys cannot be converted.
pub fn to_json(v: &Mp) -> Result<Value, String> {
    Ok(match v {
        Mp::Nil => Value::Null,
        Mp::Boolean(b) => Value::Bool(*b),
        Mp::Integer(i) => {
            if let Some(n) = i.as_i64() {
                Value::Number(n.into())
            } else {
                Value::Number(i.as_u64().unwrap_or(u64::MAX).into())
            }
        }
        Mp::F32(f) => Number::from_f64(*f as f64).map(Value::Number).unwrap_or(Value::Null),
        Mp::F64(f) => Number::from_f64(*f).map(Value::Number).unwrap_or(Value::Null),
        Mp::String(s) => Value::String(s.as_str().ok_or("a string is not UTF-8")?.to_string()),
        Mp::Binary(_) => return Err("Unsupported type: 'bytes'".into()),
        Mp::Ext(_, _) => return Err("Unsupported type: 'ExtType'".into()),
        Mp::Array(items) => Value::Array(items.iter().map(to_json).collect::<Result<_, _>>()?),
        Mp::Map(pairs) => {
            let mut m = Map::new();
            for (k, val) in pairs {
                let Some(k) = k.as_str() else { return Err("Dict key must be str".into()) };
                m.insert(k.to_string(), to_json(val)?);
            }
            Value::Object(m)
        }
    })
}

impl Message {
    /// The map that went on the wire, as JSON (for the schema).
    pub fn wire_json(&self) -> Result<Value, String> {
        let mut m = Map::new();
        m.insert("schema".into(), Value::String(self.schema.clone()));
        m.insert("version".into(), Value::Number(self.version.into()));
        m.insert("src".into(), Value::String(self.src.clone()));
        m.insert("seq".into(), Value::Number(self.seq.into()));
        m.insert("tick".into(), Value::Number(self.tick.into()));
        m.insert("body".into(), to_json(&self.raw_body)?);
        Ok(Value::Object(m))
    }
}

/// A body to publish, built with msgpack values (floats are F64, integers compact).
pub type Body = Vec<(&'static str, Mp)>;

/// Pack one envelope.
pub fn encode(schema: &str, version: i64, src: &str, seq: i64, tick: i64, body: Mp) -> Vec<u8> {
    let envelope = Mp::Map(vec![
        (Mp::from("schema"), Mp::from(schema)),
        (Mp::from("version"), Mp::from(version)),
        (Mp::from("src"), Mp::from(src)),
        (Mp::from("seq"), Mp::from(seq)),
        (Mp::from("tick"), Mp::from(tick)),
        (Mp::from("body"), body),
    ]);
    let mut out = Vec::with_capacity(256);
    rmpv::encode::write_value(&mut out, &envelope).expect("writing to a Vec");
    out
}

/// A map of string keys.
pub fn map<K: Into<String>>(pairs: impl IntoIterator<Item = (K, Mp)>) -> Mp {
    Mp::Map(pairs.into_iter().map(|(k, v)| (Mp::String(k.into().into()), v)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let bytes = encode("features", 1, "sensory_memory", 3, 11, map([("features", map([("a", Mp::F64(1.0))]))]));
        let m = decode(&bytes, "k").unwrap();
        assert_eq!((m.schema.as_str(), m.version, m.src.as_str(), m.seq, m.tick), ("features", 1, "sensory_memory", 3, 11));
        let json = m.wire_json().unwrap();
        assert_eq!(json["body"]["features"]["a"].as_f64(), Some(1.0));
        assert!(json["body"]["features"]["a"].is_f64());
    }

    #[test]
    fn packs_like_python_msgpack() {
        // msgpack.packb({"schema": "x", "version": 1, "src": "s", "seq": 0, "tick": 300, "body": {"v": 0.5, "n": -1}})
        let bytes = encode("x", 1, "s", 0, 300, map([("v", Mp::F64(0.5)), ("n", Mp::from(-1))]));
        let want: Vec<u8> = [
            &[0x86, 0xa6][..], b"schema", &[0xa1, b'x', 0xa7], b"version", &[0x01, 0xa3], b"src", &[0xa1, b's', 0xa3],
            b"seq", &[0x00, 0xa4], b"tick", &[0xcd, 0x01, 0x2c, 0xa4], b"body", &[0x82, 0xa1, b'v', 0xcb, 0x3f, 0xe0, 0, 0, 0, 0, 0, 0, 0xa1, b'n', 0xff],
        ]
        .concat();
        assert_eq!(bytes, want);
    }

    #[test]
    fn refuses_what_python_refuses() {
        assert!(decode(b"\xc1", "k").unwrap_err().starts_with("not msgpack"));
        assert!(decode(&[0x90], "k").unwrap_err().contains("expected a map"));
        let good = encode("x", 1, "s", 0, 0, map::<&str>([]));
        let mut trailing = good.clone();
        trailing.push(0);
        assert!(decode(&trailing, "k").unwrap_err().starts_with("not msgpack"));
        // an int map key in the body
        let bad = encode("x", 1, "s", 0, 0, Mp::Map(vec![(Mp::from(1), Mp::from(2))]));
        assert!(decode(&bad, "k").unwrap_err().contains("map key"));
        // a bool version
        let mut v = rmpv::Value::Map(vec![
            (Mp::from("schema"), Mp::from("x")),
            (Mp::from("version"), Mp::from(true)),
            (Mp::from("src"), Mp::from("s")),
            (Mp::from("seq"), Mp::from(0)),
            (Mp::from("tick"), Mp::from(0)),
            (Mp::from("body"), map::<&str>([])),
        ]);
        let mut out = Vec::new();
        rmpv::encode::write_value(&mut out, &v).unwrap();
        assert!(decode(&out, "k").unwrap_err().contains("version is bool"));
        if let Mp::Map(p) = &mut v {
            p.push((Mp::from("extra"), Mp::from(1)));
            p[1].1 = Mp::from(1);
        }
        out.clear();
        rmpv::encode::write_value(&mut out, &v).unwrap();
        assert!(decode(&out, "k").unwrap_err().contains("unknown fields extra"));
    }
}
