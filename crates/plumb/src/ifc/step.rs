//! ISO 10303-21 (STEP physical file) reader: header, entity instances and every value kind.
//!
//! Byte-level, one pass, no regex. Strict: every error names the line and, inside the data
//! section, the entity id. Strings are decoded to UTF-8 (`''`, `\\`, `\S\`, `\P?\`, `\X\hh`,
//! `\X2\..\X0\`, `\X4\..\X0\`); raw UTF-8 bytes inside strings are accepted because common
//! exporters write them.

use crate::error::{Error, Result};
use crate::read::{Input, Stream};
use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

/// Deepest list nesting accepted. Real IFC nests a few levels (a point list of coordinate
/// triples, an indexed curve's segments); the parser recurses per level, so an unbounded
/// depth would let one line of `(` overflow the stack.
pub const MAX_DEPTH: usize = 64;

/// Longest statement (entity instance, header entity, section keyword) accepted, bytes. Big
/// triangulated face sets run to a few MiB; the bound only stops a file with no `;` from
/// being read into one buffer.
pub const MAX_STATEMENT: usize = 64 << 20;

/// One parameter value of an entity instance.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `$`: not given.
    Null,
    /// `*`: derived by the schema.
    Derived,
    /// An integer.
    Int(i64),
    /// A real.
    Real(f64),
    /// A string, escapes decoded.
    Str(String),
    /// An enumeration or boolean, without the dots (`T`, `ADDED`).
    Enum(String),
    /// A reference to another instance (`#12`).
    Ref(u32),
    /// A binary literal, hex digits as written (`"0FF"`).
    Binary(String),
    /// A list (`(..)`).
    List(Vec<Value>),
    /// A typed value such as `IFCLABEL('x')`, name upper case.
    Typed(String, Box<Value>),
}

impl Value {
    /// The number, for integers and reals (typed values unwrapped).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Real(x) => Some(*x),
            Value::Int(i) => Some(*i as f64),
            Value::Typed(_, v) => v.as_f64(),
            _ => None,
        }
    }

    /// The referenced id.
    pub fn as_ref_id(&self) -> Option<u32> {
        match self {
            Value::Ref(r) => Some(*r),
            _ => None,
        }
    }

    /// The string, for strings (typed values unwrapped).
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            Value::Typed(_, v) => v.as_str(),
            _ => None,
        }
    }

    /// The enumeration name, for enums (typed values unwrapped).
    pub fn as_enum(&self) -> Option<&str> {
        match self {
            Value::Enum(s) => Some(s),
            Value::Typed(_, v) => v.as_enum(),
            _ => None,
        }
    }

    /// The items, for lists.
    pub fn as_list(&self) -> Option<&[Value]> {
        match self {
            Value::List(l) => Some(l),
            _ => None,
        }
    }
}

/// One entity instance `#id = CLASS(args);`.
#[derive(Debug, Clone)]
pub struct Entity {
    /// Instance id.
    pub id: u32,
    /// Upper-case class name; a complex instance `(A(..)B(..))` gets its parts' names joined by `+`.
    pub class: String,
    /// Parameters; for a complex instance one [`Value::Typed`] per part.
    pub args: Vec<Value>,
    /// 1-based line where the instance starts.
    pub line: u32,
}

impl Entity {
    /// Parameter `i`, or `Null` when absent.
    pub fn arg(&self, i: usize) -> &Value {
        self.args.get(i).unwrap_or(&Value::Null)
    }
}

/// The three mandatory header entities' parameters.
#[derive(Debug, Clone, Default)]
pub struct Header {
    /// `FILE_DESCRIPTION` parameters.
    pub description: Vec<Value>,
    /// `FILE_NAME` parameters.
    pub name: Vec<Value>,
    /// Schema identifiers of `FILE_SCHEMA`, e.g. `IFC4`.
    pub schemas: Vec<String>,
}

/// A parsed STEP file: header and instances by id.
#[derive(Debug, Clone, Default)]
pub struct StepFile {
    /// The header.
    pub header: Header,
    /// All instances in file order.
    pub entities: Vec<Entity>,
    /// References to instances the file does not define: (referring id, missing id). Real
    /// exporters write them (Revit 2021 does); users of the reference see it as undefined.
    pub dangling: Vec<(u32, u32)>,
    index: HashMap<u32, usize>,
}

impl StepFile {
    /// The instance with id `id`.
    pub fn get(&self, id: u32) -> Option<&Entity> {
        self.index.get(&id).and_then(|&i| self.entities.get(i))
    }

    /// Instances of one class (upper case, e.g. `IFCWALL`).
    pub fn of_class<'a>(&'a self, class: &'a str) -> impl Iterator<Item = &'a Entity> + 'a {
        self.entities.iter().filter(move |e| e.class == class)
    }
}

/// Reads and parses a STEP file.
pub fn read_step(path: &Path) -> Result<StepFile> {
    read_step_from(path, Input::open(path)?.stream())
}

/// Parses STEP text from a stream, one statement at a time; `path` names it in errors.
pub fn read_step_from(path: &Path, reader: Stream) -> Result<StepFile> {
    Parser::new(reader, path).file()
}

/// Parses STEP text; `path` only names the file in errors.
pub fn parse_step(bytes: &[u8], path: &Path) -> Result<StepFile> {
    Parser::new(bytes, path).file()
}

/// Where the statement splitter is: it must know strings and comments, since a `;` inside
/// either does not end a statement.
#[derive(Debug, Clone, Copy)]
enum Lex {
    Normal,
    /// After a `/` outside a string: a comment starts if `*` follows.
    Slash,
    Comment,
    /// After a `*` in a comment: it ends if `/` follows.
    CommentStar,
    Str,
    /// After a `\` in a string.
    StrEsc,
    /// After `\S` in a string.
    StrEscS,
    /// After `\S\`: the next byte is a character, a quote included.
    StrEscS2,
}

impl Lex {
    /// Takes one byte; true when it is the `;` that ends a statement.
    fn step(&mut self, c: u8) -> bool {
        loop {
            *self = match (*self, c) {
                (Lex::Normal, b';') => return true,
                (Lex::Normal, b'\'') => Lex::Str,
                (Lex::Normal, b'/') => Lex::Slash,
                (Lex::Normal, _) => Lex::Normal,
                (Lex::Slash, b'*') => Lex::Comment,
                (Lex::Slash, _) => {
                    *self = Lex::Normal;
                    continue;
                }
                (Lex::Comment, b'*') | (Lex::CommentStar, b'*') => Lex::CommentStar,
                (Lex::Comment, _) => Lex::Comment,
                (Lex::CommentStar, b'/') => Lex::Normal,
                (Lex::CommentStar, _) => Lex::Comment,
                (Lex::Str, b'\'') => Lex::Normal,
                (Lex::Str, b'\\') => Lex::StrEsc,
                (Lex::Str, _) => Lex::Str,
                (Lex::StrEsc, b'\\') => Lex::Str,
                (Lex::StrEsc, b'S') => Lex::StrEscS,
                (Lex::StrEscS, b'\\') => Lex::StrEscS2,
                (Lex::StrEsc | Lex::StrEscS, _) => {
                    *self = Lex::Str;
                    continue;
                }
                (Lex::StrEscS2, _) => Lex::Str,
            };
            return false;
        }
    }
}

/// A recursive-descent parser over one statement at a time: `b` holds the current statement
/// (up to and including its `;`), read from `src` by [`Parser::next_statement`].
struct Parser<'a, R> {
    src: R,
    b: Vec<u8>,
    i: usize,
    line: u32,
    path: &'a Path,
    ent: Option<u32>,
    depth: usize,
    lex: Lex,
}

impl<'a, R: BufRead> Parser<'a, R> {
    fn new(src: R, path: &'a Path) -> Self {
        Parser {
            src,
            b: Vec::new(),
            i: 0,
            line: 1,
            path,
            ent: None,
            depth: 0,
            lex: Lex::Normal,
        }
    }

    /// Replaces `b` with the next statement: the bytes up to and including the next `;`
    /// outside strings and comments, or the rest of the file when none comes.
    fn next_statement(&mut self) -> Result<()> {
        self.b.clear();
        self.i = 0;
        let mut lead_lines = 0u32;
        let mut started = false;
        loop {
            let buf = match self.src.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(Error::io(self.path, e)),
            };
            if buf.is_empty() {
                return Ok(());
            }
            let mut end = None;
            for (k, &c) in buf.iter().enumerate() {
                if !started {
                    match c {
                        b'\n' => lead_lines += 1,
                        b' ' | b'\t' | b'\r' => {}
                        _ => started = true,
                    }
                }
                if self.lex.step(c) {
                    end = Some(k + 1);
                    break;
                }
            }
            let take = end.unwrap_or(buf.len());
            if self.b.len() + take > MAX_STATEMENT {
                let at = format!("line {}", self.line.saturating_add(lead_lines));
                return Err(Error::input(
                    self.path,
                    Some(at),
                    format!(
                        "an entity instance longer than {} MiB (no ';' ends it)",
                        MAX_STATEMENT >> 20
                    ),
                ));
            }
            self.b.extend_from_slice(&buf[..take]);
            self.src.consume(take);
            if end.is_some() {
                return Ok(());
            }
        }
    }

    fn newline(&mut self) {
        self.line = self.line.saturating_add(1);
    }

    fn err(&self, what: impl Into<String>) -> Error {
        let at = match self.ent {
            Some(id) => format!("line {}, #{id}", self.line),
            None => format!("line {}", self.line),
        };
        Error::input(self.path, Some(at), what)
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    /// Skips whitespace and comments.
    fn ws(&mut self) -> Result<()> {
        loop {
            match self.peek() {
                Some(b'\n') => {
                    self.newline();
                    self.i += 1;
                }
                Some(b' ' | b'\t' | b'\r') => self.i += 1,
                Some(b'/') if self.b.get(self.i + 1) == Some(&b'*') => {
                    self.i += 2;
                    loop {
                        match self.peek() {
                            None => return Err(self.err("unterminated comment")),
                            Some(b'*') if self.b.get(self.i + 1) == Some(&b'/') => {
                                self.i += 2;
                                break;
                            }
                            Some(b'\n') => {
                                self.newline();
                                self.i += 1;
                            }
                            Some(_) => self.i += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn expect(&mut self, c: u8) -> Result<()> {
        self.ws()?;
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err(format!("expected '{}', found {}", c as char, self.found())))
        }
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "end of file".into(),
            Some(c) if c.is_ascii_graphic() => format!("'{}'", c as char),
            Some(c) => format!("byte 0x{c:02X}"),
        }
    }

    /// A keyword: upper-case letters, digits, `_`, `-` (the end keyword has dashes).
    fn keyword(&mut self) -> Result<String> {
        self.ws()?;
        let s = self.i;
        while let Some(c) = self.peek() {
            if c.is_ascii_alphanumeric() || c == b'_' || c == b'-' {
                self.i += 1;
            } else {
                break;
            }
        }
        if s == self.i {
            return Err(self.err(format!("expected a keyword, found {}", self.found())));
        }
        Ok(String::from_utf8_lossy(&self.b[s..self.i]).to_ascii_uppercase())
    }

    fn file(&mut self) -> Result<StepFile> {
        self.next_statement()?;
        if self.b.starts_with(&[0xEF, 0xBB, 0xBF]) {
            return Err(self.err(
                "the file starts with a UTF-8 byte-order mark; STEP files must start with ISO-10303-21;",
            ));
        }
        let magic = self.keyword()?;
        if magic != "ISO-10303-21" {
            return Err(self.err(format!(
                "not a STEP file: expected ISO-10303-21;, found {magic}"
            )));
        }
        self.expect(b';')?;
        self.next_statement()?;
        let kw = self.keyword()?;
        if kw != "HEADER" {
            return Err(self.err(format!("expected HEADER; section, found {kw}")));
        }
        self.expect(b';')?;
        let header = self.header()?;
        let mut out = StepFile {
            header,
            ..Default::default()
        };
        loop {
            self.next_statement()?;
            let kw = self.keyword()?;
            match kw.as_str() {
                "DATA" => {
                    self.ws()?;
                    if self.peek() == Some(b'(') {
                        // Edition 3 named data sections: DATA('name', ('schema'));
                        self.i += 1;
                        self.list_tail()?;
                    }
                    self.expect(b';')?;
                    self.data(&mut out)?;
                }
                "END-ISO-10303-21" => {
                    self.expect(b';')?;
                    break;
                }
                _ => {
                    return Err(self.err(format!("expected DATA; or END-ISO-10303-21;, found {kw}")))
                }
            }
        }
        if out.entities.is_empty() {
            return Err(self.err("the file has no entity instances"));
        }
        out.dangling = dangling_refs(&out);
        Ok(out)
    }

    fn header(&mut self) -> Result<Header> {
        let mut h = Header::default();
        let mut seen = [false; 3];
        loop {
            self.next_statement()?;
            let kw = self.keyword()?;
            if kw == "ENDSEC" {
                self.expect(b';')?;
                break;
            }
            self.expect(b'(')?;
            let args = self.list_tail()?;
            self.expect(b';')?;
            let (slot, want) = match kw.as_str() {
                "FILE_DESCRIPTION" => (0, 2),
                "FILE_NAME" => (1, 7),
                "FILE_SCHEMA" => (2, 1),
                _ => {
                    return Err(self.err(format!(
                        "unknown header entity {kw} (only FILE_DESCRIPTION, FILE_NAME, FILE_SCHEMA)"
                    )))
                }
            };
            if args.len() != want {
                return Err(self.err(format!(
                    "header entity {kw} has {} parameters, expected {want}",
                    args.len()
                )));
            }
            if std::mem::replace(&mut seen[slot], true) {
                return Err(self.err(format!("header entity {kw} given twice")));
            }
            match slot {
                0 => h.description = args,
                1 => h.name = args,
                _ => {
                    h.schemas = args
                        .first()
                        .and_then(Value::as_list)
                        .unwrap_or(&[])
                        .iter()
                        .filter_map(|v| v.as_str().map(str::to_string))
                        .collect()
                }
            }
        }
        if let Some(k) = seen.iter().position(|s| !s) {
            let name = ["FILE_DESCRIPTION", "FILE_NAME", "FILE_SCHEMA"][k];
            return Err(self.err(format!("the header lacks {name}")));
        }
        Ok(h)
    }

    fn data(&mut self, out: &mut StepFile) -> Result<()> {
        loop {
            self.next_statement()?;
            self.ws()?;
            match self.peek() {
                Some(b'#') => {}
                Some(b'E' | b'e') => {
                    let kw = self.keyword()?;
                    if kw != "ENDSEC" {
                        return Err(self.err(format!("expected an instance or ENDSEC, found {kw}")));
                    }
                    self.expect(b';')?;
                    self.ent = None;
                    return Ok(());
                }
                _ => {
                    return Err(self.err(format!(
                        "expected an instance '#id=' or ENDSEC;, found {}",
                        self.found()
                    )))
                }
            }
            let line = self.line;
            self.i += 1;
            let id = self.integer_id()?;
            self.ent = Some(id);
            if id == 0 {
                return Err(self.err("instance id #0 is not allowed (ids start at 1)"));
            }
            self.expect(b'=')?;
            self.ws()?;
            let (class, args) = if self.peek() == Some(b'(') {
                self.i += 1;
                self.complex()?
            } else {
                let class = self.keyword()?;
                self.expect(b'(')?;
                (class, self.list_tail()?)
            };
            self.expect(b';')?;
            if out.index.insert(id, out.entities.len()).is_some() {
                return Err(self.err(format!("instance id #{id} is defined twice")));
            }
            out.entities.push(Entity {
                id,
                class,
                args,
                line,
            });
        }
    }

    /// `(A(..)B(..))` after the opening parenthesis.
    fn complex(&mut self) -> Result<(String, Vec<Value>)> {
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

    fn integer_id(&mut self) -> Result<u32> {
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
    fn list_tail(&mut self) -> Result<Vec<Value>> {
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

/// References to undefined instances, one per referring instance.
fn dangling_refs(f: &StepFile) -> Vec<(u32, u32)> {
    fn walk(v: &Value, f: &StepFile) -> Option<u32> {
        match v {
            Value::Ref(r) if f.get(*r).is_none() => Some(*r),
            Value::List(l) => l.iter().find_map(|x| walk(x, f)),
            Value::Typed(_, b) => walk(b, f),
            _ => None,
        }
    }
    f.entities
        .iter()
        .filter_map(|e| e.args.iter().find_map(|v| walk(v, f)).map(|r| (e.id, r)))
        .collect()
}

fn hex2(h: u8, l: u8) -> Option<u8> {
    let d = |c: u8| (c as char).to_digit(16).map(|x| x as u8);
    Some(d(h)? * 16 + d(l)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wrap(data: &str) -> String {
        format!(
            "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\nFILE_NAME('a','b',(''),(''),'c','d','e');\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n{data}\nENDSEC;\nEND-ISO-10303-21;\n"
        )
    }

    fn parse(data: &str) -> Result<StepFile> {
        parse_step(wrap(data).as_bytes(), Path::new("t.ifc"))
    }

    #[test]
    fn all_value_kinds() {
        let f = parse(
            "#1=IFCX($,*,-12,1.5E-3,'s',.T.,#2,\"0FF\",(1,(2.,#2)),IFCLABEL('l'));\n#2=IFCY();",
        )
        .unwrap();
        assert_eq!(f.header.schemas, vec!["IFC4".to_string()]);
        let e = f.get(1).unwrap();
        assert_eq!(e.class, "IFCX");
        assert_eq!(e.line, 8);
        assert_eq!(e.args[0], Value::Null);
        assert_eq!(e.args[1], Value::Derived);
        assert_eq!(e.args[2], Value::Int(-12));
        assert_eq!(e.args[3], Value::Real(0.0015));
        assert_eq!(e.args[4], Value::Str("s".into()));
        assert_eq!(e.args[5], Value::Enum("T".into()));
        assert_eq!(e.args[6], Value::Ref(2));
        assert_eq!(e.args[7], Value::Binary("0FF".into()));
        assert_eq!(
            e.args[8],
            Value::List(vec![
                Value::Int(1),
                Value::List(vec![Value::Real(2.0), Value::Ref(2)])
            ])
        );
        assert_eq!(e.args[9].as_str(), Some("l"));
        assert!(f.get(2).unwrap().args.is_empty());
    }

    #[test]
    fn forward_reference_resolves() {
        let f = parse("#1=IFCA(#5);\n#5=IFCB(1);").unwrap();
        assert_eq!(f.get(1).unwrap().arg(0).as_ref_id(), Some(5));
        assert_eq!(f.get(5).unwrap().class, "IFCB");
    }

    #[test]
    fn string_escapes() {
        let f = parse(
            r"#1=IFCA('it''s','a\\b','\S\D','\X\E4','\X2\00FC03A9\X0\','\X4\0001F600\X0\','W\X2\00E4\X0\nd');",
        )
        .unwrap();
        let s: Vec<&str> = f
            .get(1)
            .unwrap()
            .args
            .iter()
            .filter_map(Value::as_str)
            .collect();
        assert_eq!(s, vec!["it's", "a\\b", "Ä", "ä", "üΩ", "😀", "Wänd"]);
    }

    #[test]
    fn page_escape_with_quote_character() {
        let f = parse(r"#1=IFCA('abc\S\'def');").unwrap();
        assert_eq!(f.get(1).unwrap().arg(0).as_str(), Some("abc§def"));
    }

    #[test]
    fn errors_name_line_and_entity() {
        let e = parse("#1=IFCA(1);\n#2=IFCB(1,,2);")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 9, #2"), "{e}");
        assert!(e.contains("missing parameter"), "{e}");
        let e = parse("#1=IFCA(1);\n#1=IFCB(2);").unwrap_err().to_string();
        assert!(e.contains("line 9, #1") && e.contains("twice"), "{e}");
        let f = parse("#1=IFCA(#7);").unwrap();
        assert_eq!(f.dangling, vec![(1, 7)]);
        let e = parse("#1=IFCA('C:\\path');").unwrap_err().to_string();
        assert!(e.contains("backslash"), "{e}");
        let e = parse("#1=IFCA(1);;").unwrap_err().to_string();
        assert!(e.contains("line 8"), "{e}");
        let e = parse("#1=IFCA('x);").unwrap_err().to_string();
        assert!(e.contains("unterminated"), "{e}");
    }

    #[test]
    fn comments_are_skipped() {
        let f = parse("/* a \\ comment\n over lines */ #1=IFCA(/*x*/1);").unwrap();
        assert_eq!(f.get(1).unwrap().line, 9);
    }

    #[test]
    fn header_is_strict() {
        let bad = wrap("#1=IFCA(1);").replace("'2;1'", "'2;1','extra'");
        let e = parse_step(bad.as_bytes(), Path::new("t"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("FILE_DESCRIPTION has 3 parameters"), "{e}");
        let bom = format!("\u{feff}{}", wrap("#1=IFCA(1);"));
        assert!(parse_step(bom.as_bytes(), Path::new("t")).is_err());
    }

    #[test]
    fn complex_instance() {
        let f = parse("#1=(IFCA(1)IFCB(#1));").unwrap();
        assert_eq!(f.get(1).unwrap().class, "IFCA+IFCB");
        assert_eq!(f.get(1).unwrap().args.len(), 2);
    }
}
