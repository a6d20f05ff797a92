//! Reading values back from their `tostring` text (used by `udp`).

use crate::list::List;
use crate::value::Value;

/// Parses the compact value format: `1`, `-2`, `3.500000`, `"s"`, `true`, `.`, `{1,2}`,
/// `[a:=1,b:={}]`.
pub fn parse_value(text: &str) -> Result<Value, String> {
    let mut p = P { s: text.as_bytes(), i: 0 };
    let v = p.value(0)?;
    p.ws();
    if p.i != p.s.len() {
        return Err(format!("unexpected text at byte {}", p.i));
    }
    Ok(v)
}

struct P<'a> {
    s: &'a [u8],
    i: usize,
}

impl P<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        self.ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, String> {
        if depth > 200 {
            return Err("value nested too deeply".into());
        }
        self.ws();
        match self.s.get(self.i) {
            None => Err("unexpected end of value".into()),
            Some(b'{') => {
                self.i += 1;
                let mut items = Vec::new();
                if !self.eat(b'}') {
                    loop {
                        items.push(self.value(depth + 1)?);
                        if self.eat(b'}') {
                            break;
                        }
                        if !self.eat(b',') {
                            return Err(format!("expected , or }} at byte {}", self.i));
                        }
                    }
                }
                Ok(Value::List(List::from_vec(items)))
            }
            Some(b'[') => {
                self.i += 1;
                let mut pairs: Vec<(String, Value)> = Vec::new();
                if !self.eat(b']') {
                    loop {
                        self.ws();
                        let start = self.i;
                        while self.i < self.s.len()
                            && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_')
                        {
                            self.i += 1;
                        }
                        let name = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                        if name.is_empty() || !self.eat(b':') || !self.eat(b'=') {
                            return Err(format!("expected field := at byte {}", self.i));
                        }
                        pairs.push((name, self.value(depth + 1)?));
                        if self.eat(b']') {
                            break;
                        }
                        if !self.eat(b',') {
                            return Err(format!("expected , or ] at byte {}", self.i));
                        }
                    }
                }
                let refs: Vec<(&str, Value)> = pairs.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
                Ok(Value::record(&refs))
            }
            Some(b'"') => {
                self.i += 1;
                let mut out = Vec::new();
                loop {
                    match self.s.get(self.i) {
                        None => return Err("unterminated string".into()),
                        Some(b'"') => {
                            self.i += 1;
                            break;
                        }
                        Some(b'\\') => {
                            let c = self.s.get(self.i + 1).copied().unwrap_or(b'\\');
                            out.push(match c {
                                b'n' => b'\n',
                                b't' => b'\t',
                                other => other,
                            });
                            self.i += 2;
                        }
                        Some(c) => {
                            out.push(*c);
                            self.i += 1;
                        }
                    }
                }
                Ok(Value::str(String::from_utf8_lossy(&out).as_ref()))
            }
            Some(b'.') if !self.s.get(self.i + 1).is_some_and(u8::is_ascii_digit) => {
                self.i += 1;
                Ok(Value::Unit)
            }
            _ => {
                let start = self.i;
                while self.i < self.s.len()
                    && !matches!(self.s[self.i], b',' | b'}' | b']')
                    && !self.s[self.i].is_ascii_whitespace()
                {
                    self.i += 1;
                }
                let word = std::str::from_utf8(&self.s[start..self.i]).map_err(|e| e.to_string())?;
                match word {
                    "true" => Ok(Value::Bool(true)),
                    "false" => Ok(Value::Bool(false)),
                    w => {
                        if let Ok(i) = w.parse::<i64>() {
                            Ok(Value::Int(i))
                        } else if let Ok(r) = w.parse::<f64>() {
                            Ok(Value::Real(r))
                        } else {
                            Err(format!("cannot read {w:?} as a value"))
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::value::{show_compact, to_compact_string};

    #[test]
    fn compact_text_reads_back() {
        let v = Value::record(&[
            ("a", Value::Int(-1)),
            ("b", Value::list(vec![Value::Real(2.5), Value::Real(-0.25)])),
            ("c", Value::str("x \"y\"")),
            ("d", Value::Bool(true)),
            ("e", Value::list(vec![])),
        ]);
        let text = to_compact_string(&v);
        let back = parse_value(&text).unwrap();
        assert_eq!(to_compact_string(&back), text);
        assert_eq!(parse_value(&show_compact(&Value::str("hi"))).unwrap().as_str(), Some("hi"));
        assert!(parse_value("{1,").is_err());
    }
}
