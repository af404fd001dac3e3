//! Parameter values: complex instances, lists, numbers, enumerations, references and
//! strings with their escapes decoded.

use super::{Parser, Value, MAX_DEPTH};
use crate::error::Result;
use std::io::BufRead;

impl<R: BufRead> Parser<'_, R> {
    /// `(A(..)B(..))` after the opening parenthesis.
    pub(super) fn complex(&mut self) -> Result<(String, Vec<Value>)> {
        let mut names = Vec::new();
        let mut parts = Vec::new();
        loop {
            self.ws()?;
            if self.peek() == Some(b')') {
                self.i += 1;
                break;
            }
            let name = self.keyword()?;
            self.expect(b'(')?;
            let args = self.list_tail()?;
            names.push(name.clone());
            parts.push(Value::Typed(name, Box::new(Value::List(args))));
        }
        if parts.is_empty() {
            return Err(self.err("empty complex instance"));
        }
        Ok((names.join("+"), parts))
    }

    pub(super) fn integer_id(&mut self) -> Result<u32> {
        let s = self.i;
        let mut v: u64 = 0;
        while let Some(c @ b'0'..=b'9') = self.peek() {
            v = v * 10 + u64::from(c - b'0');
            if v > u64::from(u32::MAX) {
                return Err(self.err("instance id too large"));
            }
            self.i += 1;
        }
        if s == self.i {
            return Err(self.err(format!("expected digits after '#', found {}", self.found())));
        }
        Ok(v as u32)
    }

    /// Values up to and including the closing parenthesis (the opening one is consumed).
    pub(super) fn list_tail(&mut self) -> Result<Vec<Value>> {
        if self.depth >= MAX_DEPTH {
            return Err(self.err(format!("lists nested deeper than {MAX_DEPTH}")));
        }
        self.depth += 1;
        let items = self.list_items();
        self.depth -= 1;
        items
    }

    fn list_items(&mut self) -> Result<Vec<Value>> {
        let mut items = Vec::new();
        self.ws()?;
        if self.peek() == Some(b')') {
            self.i += 1;
            return Ok(items);
        }
        loop {
            items.push(self.value()?);
            self.ws()?;
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b')') => {
                    self.i += 1;
                    return Ok(items);
                }
                _ => {
                    return Err(self.err(format!(
                        "expected ',' or ')' in a parameter list, found {}",
                        self.found()
                    )))
                }
            }
        }
    }

    fn value(&mut self) -> Result<Value> {
        self.ws()?;
        let Some(c) = self.peek() else {
            return Err(self.err("unexpected end of file in a parameter list"));
        };
        match c {
            b'$' => {
                self.i += 1;
                Ok(Value::Null)
            }
            b'*' => {
                self.i += 1;
                Ok(Value::Derived)
            }
            b'#' => {
                self.i += 1;
                Ok(Value::Ref(self.integer_id()?))
            }
            b'\'' => {
                self.i += 1;
                Ok(Value::Str(self.string()?))
            }
            b'"' => {
                self.i += 1;
                let s = self.i;
                while let Some(c) = self.peek() {
                    if c == b'"' {
                        break;
                    }
                    if !c.is_ascii_hexdigit() {
                        return Err(self.err("binary literal must hold hex digits"));
                    }
                    self.i += 1;
                }
                let hex = String::from_utf8_lossy(&self.b[s..self.i]).into_owned();
                self.expect(b'"')?;
                Ok(Value::Binary(hex))
            }
            b'.' => {
                self.i += 1;
                let s = self.i;
                while let Some(c) = self.peek() {
                    if c.is_ascii_alphanumeric() || c == b'_' {
                        self.i += 1;
                    } else {
                        break;
                    }
                }
                if s == self.i || self.peek() != Some(b'.') {
                    return Err(self.err("malformed enumeration (expected .NAME.)"));
                }
                let name = String::from_utf8_lossy(&self.b[s..self.i]).to_ascii_uppercase();
                self.i += 1;
                Ok(Value::Enum(name))
            }
            b'(' => {
                self.i += 1;
                Ok(Value::List(self.list_tail()?))
            }
            b'+' | b'-' | b'0'..=b'9' => self.number(),
            c if c.is_ascii_alphabetic() => {
                let name = self.keyword()?;
                self.expect(b'(')?;
                let mut args = self.list_tail()?;
                if args.len() != 1 {
                    return Err(self.err(format!(
                        "typed value {name}(..) must hold exactly one value, found {}",
                        args.len()
                    )));
                }
                let v = args.pop().unwrap_or(Value::Null);
                Ok(Value::Typed(name, Box::new(v)))
            }
            b',' | b')' => Err(self.err("missing parameter (use $ for an unset value)")),
            b';' => Err(self.err("unexpected ';' inside a parameter list")),
            _ => Err(self.err(format!("unexpected {} in a parameter list", self.found()))),
        }
    }

    fn number(&mut self) -> Result<Value> {
        let s = self.i;
        if matches!(self.peek(), Some(b'+' | b'-')) {
            self.i += 1;
        }
        let mut real = false;
        while let Some(c) = self.peek() {
            match c {
                b'0'..=b'9' => self.i += 1,
                b'.' => {
                    real = true;
                    self.i += 1;
                }
                b'E' | b'e' => {
                    real = true;
                    self.i += 1;
                    if matches!(self.peek(), Some(b'+' | b'-')) {
                        self.i += 1;
                    }
                }
                _ => break,
            }
        }
        let text = std::str::from_utf8(&self.b[s..self.i]).unwrap_or("");
        if real {
            // `1.` and `1.E-05` are valid STEP reals; Rust parses both.
            text.parse::<f64>()
                .map(Value::Real)
                .map_err(|_| self.err(format!("malformed real '{text}'")))
        } else {
            text.parse::<i64>()
                .map(Value::Int)
                .map_err(|_| self.err(format!("malformed integer '{text}'")))
        }
    }

    /// A string body after the opening quote, escapes decoded.
    fn string(&mut self) -> Result<String> {
        let mut out: Vec<u8> = Vec::new();
        // Code page for \S\: ISO 8859-1 (page A) unless \P?\ says otherwise; only A is mapped
        // exactly, other pages keep the Latin-1 reading, which is right for their ASCII half.
        loop {
            let Some(c) = self.peek() else {
                return Err(self.err("unterminated string"));
            };
            self.i += 1;
            match c {
                b'\'' => {
                    if self.peek() == Some(b'\'') {
                        self.i += 1;
                        out.push(b'\'');
                    } else {
                        break;
                    }
                }
                b'\\' => self.escape(&mut out)?,
                b'\n' => {
                    self.newline();
                    out.push(b'\n');
                }
                _ => out.push(c),
            }
        }
        String::from_utf8(out)
            .map_err(|_| self.err("string is neither ASCII with escapes nor UTF-8"))
    }

    fn escape(&mut self, out: &mut Vec<u8>) -> Result<()> {
        let rest = &self.b[self.i..];
        let push_char = |out: &mut Vec<u8>, ch: char| {
            let mut buf = [0u8; 4];
            out.extend_from_slice(ch.encode_utf8(&mut buf).as_bytes());
        };
        match rest {
            [b'\\', ..] => {
                self.i += 1;
                out.push(b'\\');
            }
            [b'S', b'\\', c, ..] => {
                self.i += 3;
                push_char(out, char::from(c.wrapping_add(128)));
            }
            [b'P', p, b'\\', ..] if p.is_ascii_uppercase() => self.i += 3,
            [b'X', b'\\', h, l, ..] => {
                let v = hex2(*h, *l).ok_or_else(|| self.err("\\X\\ must be followed by two hex digits"))?;
                self.i += 4;
                push_char(out, char::from(v));
            }
            [b'X', w @ (b'2' | b'4'), b'\\', ..] => {
                let digits = if *w == b'2' { 4 } else { 8 };
                self.i += 3;
                loop {
                    let rest = &self.b[self.i..];
                    if rest.starts_with(b"\\X0\\") {
                        self.i += 4;
                        break;
                    }
                    let Some(chunk) = rest.get(..digits) else {
                        return Err(self.err("unterminated \\X2\\/\\X4\\ escape (missing \\X0\\)"));
                    };
                    let code = std::str::from_utf8(chunk)
                        .ok()
                        .and_then(|s| u32::from_str_radix(s, 16).ok())
                        .ok_or_else(|| self.err("\\X2\\/\\X4\\ escape needs hex digits"))?;
                    let ch = char::from_u32(code).unwrap_or(char::REPLACEMENT_CHARACTER);
                    push_char(out, ch);
                    self.i += digits;
                }
            }
            [b'N', b'\\', ..] => self.i += 2,
            _ => {
                return Err(self.err(
                    "invalid backslash in a string (write \\\\ for a backslash, or a \\X\\, \\X2\\, \\S\\ escape)",
                ))
            }
        }
        Ok(())
    }
}

fn hex2(h: u8, l: u8) -> Option<u8> {
    let d = |c: u8| (c as char).to_digit(16).map(|x| x as u8);
    Some(d(h)? * 16 + d(l)?)
}
