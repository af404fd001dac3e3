//! ISO 10303-21 (STEP physical file) reader: header, entity instances and every value kind.
//!
//! Byte-level, one pass, no regex. Strict: every error names the line and, inside the data
//! section, the entity id. Strings are decoded to UTF-8 (`''`, `\\`, `\S\`, `\P?\`, `\X\hh`,
//! `\X2\..\X0\`, `\X4\..\X0\`); raw UTF-8 bytes inside strings are accepted because common
//! exporters write them.

use crate::error::Result;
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

mod lexer;
mod sections;
mod values;

use lexer::Lex;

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
}

#[cfg(test)]
mod tests;
