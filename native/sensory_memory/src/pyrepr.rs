//! Declaration values (from TOML or JSON) and their Python repr, so that start-up errors read
//! as the Python loader's do (`got 'x'`, `got [0.0, 'aperture - 0.003']`, `got True`).

use indexmap::IndexMap;

/// A value of a declaration table.
#[derive(Clone, Debug, PartialEq)]
pub enum Decl {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
    List(Vec<Decl>),
    Table(IndexMap<String, Decl>),
    /// Anything else (a TOML date): its text.
    Other(String),
}

impl Decl {
    pub fn from_toml(value: &toml::Value) -> Decl {
        match value {
            toml::Value::Integer(i) => Decl::Int(*i),
            toml::Value::Float(f) => Decl::Float(*f),
            toml::Value::String(s) => Decl::Str(s.clone()),
            toml::Value::Boolean(b) => Decl::Bool(*b),
            toml::Value::Array(items) => Decl::List(items.iter().map(Decl::from_toml).collect()),
            toml::Value::Table(t) => Decl::Table(t.iter().map(|(k, v)| (k.clone(), Decl::from_toml(v))).collect()),
            toml::Value::Datetime(d) => Decl::Other(d.to_string()),
        }
    }

    pub fn from_json(value: &serde_json::Value) -> Decl {
        use serde_json::Value;
        match value {
            Value::Null => Decl::Other("None".into()),
            Value::Bool(b) => Decl::Bool(*b),
            Value::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Decl::Int(i)
                } else if n.is_u64() {
                    Decl::Other(n.to_string())
                } else {
                    Decl::Float(n.as_f64().unwrap_or(f64::NAN))
                }
            }
            Value::String(s) => Decl::Str(s.clone()),
            Value::Array(items) => Decl::List(items.iter().map(Decl::from_json).collect()),
            Value::Object(m) => Decl::Table(m.iter().map(|(k, v)| (k.clone(), Decl::from_json(v))).collect()),
        }
    }

    /// Python's repr of the value.
    pub fn repr(&self) -> String {
        match self {
            Decl::Int(i) => i.to_string(),
            Decl::Float(f) => float_repr(*f),
            Decl::Str(s) => str_repr(s),
            Decl::Bool(b) => (if *b { "True" } else { "False" }).to_string(),
            Decl::List(items) => format!("[{}]", items.iter().map(Decl::repr).collect::<Vec<_>>().join(", ")),
            Decl::Table(t) => format!(
                "{{{}}}",
                t.iter().map(|(k, v)| format!("{}: {}", str_repr(k), v.repr())).collect::<Vec<_>>().join(", ")
            ),
            Decl::Other(s) => s.clone(),
        }
    }
}

/// Python's repr of a float: the shortest digits that round-trip, exponent form below 1e-4
/// and from 1e16 on.
pub fn float_repr(f: f64) -> String {
    if f.is_nan() {
        return "nan".into();
    }
    if f.is_infinite() {
        return if f > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if f == 0.0 {
        return if f.is_sign_negative() { "-0.0".into() } else { "0.0".into() };
    }
    let sci = format!("{:e}", f); // e.g. "-1.2345e-5", shortest round-trip digits
    let (mantissa, exp) = sci.split_once('e').unwrap();
    let exp: i32 = exp.parse().unwrap();
    let negative = mantissa.starts_with('-');
    let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
    let sign = if negative { "-" } else { "" };
    if !(-4..16).contains(&exp) {
        let rest = &digits[1..];
        let m = if rest.is_empty() { digits[..1].to_string() } else { format!("{}.{}", &digits[..1], rest) };
        let e = if exp < 0 { format!("-{:02}", -exp) } else { format!("+{:02}", exp) };
        return format!("{sign}{m}e{e}");
    }
    let n = digits.len() as i32;
    let body = if exp < 0 {
        format!("0.{}{}", "0".repeat((-exp - 1) as usize), digits)
    } else if exp + 1 >= n {
        format!("{}{}.0", digits, "0".repeat((exp + 1 - n) as usize))
    } else {
        let point = (exp + 1) as usize;
        format!("{}.{}", &digits[..point], &digits[point..])
    };
    format!("{sign}{body}")
}

/// Python's repr of a str (single quotes unless the text has one and no double quote).
pub fn str_repr(s: &str) -> String {
    let quote = if s.contains('\'') && !s.contains('"') { '"' } else { '\'' };
    let mut out = String::new();
    out.push(quote);
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c == quote => {
                out.push('\\');
                out.push(c);
            }
            c if (c as u32) < 0x20 || c as u32 == 0x7f => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push(quote);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_print_as_python_does() {
        assert_eq!(float_repr(0.1), "0.1");
        assert_eq!(float_repr(1.0), "1.0");
        assert_eq!(float_repr(30.0), "30.0");
        assert_eq!(float_repr(0.0001), "0.0001");
        assert_eq!(float_repr(0.00001), "1e-05");
        assert_eq!(float_repr(1e16), "1e+16");
        assert_eq!(float_repr(1234567890123456.0), "1234567890123456.0");
        assert_eq!(float_repr(-2.5e-7), "-2.5e-07");
        assert_eq!(float_repr(1.5e300), "1.5e+300");
        assert_eq!(float_repr(f64::INFINITY), "inf");
    }

    #[test]
    fn strings_print_as_python_does() {
        assert_eq!(str_repr("ab"), "'ab'");
        assert_eq!(str_repr("a'b"), "\"a'b\"");
        assert_eq!(str_repr("a'b\""), "'a\\'b\"'");
        assert_eq!(str_repr("a\nb"), "'a\\nb'");
    }
}
