//! The data section read value by value, and errors that name the record they happened in.

use super::{read_header, Element, Encoding, Header, Property, Scalar, Stream, ValueErr, MAX_LINE};
use crate::error::{Error, Result};
use crate::read::{line_too_long, read_line_bounded, Input};
use std::io::Read;
use std::path::Path;

impl Stream {
    pub(super) fn value(&mut self, ty: Scalar) -> std::result::Result<f64, ValueErr> {
        if self.encoding == Encoding::Ascii {
            return self.ascii_value();
        }
        let mut b = [0u8; 8];
        let n = ty.size();
        self.reader
            .read_exact(&mut b[..n])
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::UnexpectedEof => ValueErr::Eof,
                _ => ValueErr::Bad(e.to_string()),
            })?;
        self.offset += n as u64;
        Ok(ty.decode(&b, self.encoding == Encoding::BinaryBe))
    }

    /// The next value of the current ascii line.
    fn ascii_value(&mut self) -> std::result::Result<f64, ValueErr> {
        let bytes = &self.line_buf;
        let mut i = self.cursor;
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= bytes.len() {
            return Err(ValueErr::Short);
        }
        let start = i;
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        self.cursor = i;
        self.taken += 1;
        let tok = String::from_utf8_lossy(&bytes[start..i]);
        tok.parse()
            .map_err(|_| ValueErr::Bad(format!("{tok:?} is not a number")))
    }

    /// Starts a record: in ascii, reads its line (blank lines hold no values and are passed over).
    fn begin_record(&mut self) -> std::result::Result<(), ValueErr> {
        if self.encoding != Encoding::Ascii {
            return Ok(());
        }
        loop {
            let n = read_line_bounded(self.reader.as_mut(), &mut self.line_buf, MAX_LINE)
                .map_err(|e| ValueErr::Bad(e.to_string()))?;
            let Some(n) = n else {
                self.line += 1;
                return Err(ValueErr::TooLong);
            };
            if n == 0 {
                return Err(ValueErr::Eof);
            }
            self.offset += n as u64;
            self.line += 1;
            self.cursor = 0;
            self.taken = 0;
            if !self.line_buf.iter().all(u8::is_ascii_whitespace) {
                return Ok(());
            }
        }
    }

    /// Ends a record: in ascii, its line must hold no further value.
    fn end_record(&mut self) -> std::result::Result<(), ValueErr> {
        if self.encoding != Encoding::Ascii {
            return Ok(());
        }
        let rest = self.line_buf.get(self.cursor..).unwrap_or_default();
        if rest.iter().all(u8::is_ascii_whitespace) {
            Ok(())
        } else {
            Err(ValueErr::Extra { used: self.taken })
        }
    }

    /// Values on the current ascii line.
    fn line_values(&self) -> usize {
        self.line_buf
            .split(u8::is_ascii_whitespace)
            .filter(|t| !t.is_empty())
            .count()
    }

    /// Where the stream is, for error messages.
    pub(super) fn position(&self) -> String {
        match self.encoding {
            Encoding::Ascii => format!("line {}", self.line),
            _ => format!("byte {}", self.offset),
        }
    }

    /// Reads a list length as a non-negative integer.
    pub(super) fn list_len(&mut self, ty: Scalar) -> std::result::Result<usize, ValueErr> {
        let n = self.value(ty)?;
        if n >= 0.0 && n.fract() == 0.0 && n <= u32::MAX as f64 {
            Ok(n as usize)
        } else {
            Err(ValueErr::Bad(format!("list length {n} is not a count")))
        }
    }

    /// Reads one property and drops it.
    pub(super) fn skip(&mut self, p: &Property) -> std::result::Result<(), ValueErr> {
        let n = match p.list_count {
            Some(ct) => self.list_len(ct)?,
            None => 1,
        };
        for _ in 0..n {
            self.value(p.ty)?;
        }
        Ok(())
    }

    /// Reads one whole record with `f` between its start and its end.
    pub(super) fn record<T>(
        &mut self,
        f: impl FnOnce(&mut Self) -> std::result::Result<T, ValueErr>,
    ) -> std::result::Result<T, ValueErr> {
        self.begin_record()?;
        let v = f(self)?;
        self.end_record()?;
        Ok(v)
    }
}

/// Opens a PLY file and reads its header.
pub(super) fn open(path: &Path) -> Result<(Header, Stream)> {
    let input = Input::open(path)?;
    let len = input.len;
    open_stream(path, input.stream(), len)
}

/// Reads the header from `reader`; `len` is the file's length when it has one.
pub(super) fn open_stream(
    path: &Path,
    mut reader: crate::read::Stream,
    len: Option<u64>,
) -> Result<(Header, Stream)> {
    let header = read_header(path, reader.as_mut(), len)?;
    let stream = Stream {
        reader,
        encoding: header.encoding,
        offset: header.len,
        line: header.lines,
        line_buf: Vec::new(),
        cursor: 0,
        taken: 0,
    };
    Ok((header, stream))
}

/// An error while reading record `index` of element `el`.
///
/// Ascii errors are at their line (`line N`, the record named in the message); binary ones at
/// the record and byte.
pub(super) fn record_error(
    path: &Path,
    s: &Stream,
    el: &Element,
    index: u64,
    e: ValueErr,
) -> Error {
    if let ValueErr::TooLong = e {
        return line_too_long(path, s.line, MAX_LINE);
    }
    let (at, record) = match s.encoding {
        Encoding::Ascii => (s.position(), format!("{} {index}: ", el.name)),
        _ => (
            format!("{} {index}, {}", el.name, s.position()),
            String::new(),
        ),
    };
    let props = el.props.len();
    let what = match e {
        ValueErr::Eof => format!(
            "truncated: file ended in {} {index} of {}",
            el.name, el.count
        ),
        ValueErr::Bad(what) => format!("{record}{what}"),
        ValueErr::Short => format!(
            "{} {index} has {} values, fewer than its {props} properties need",
            el.name,
            s.line_values()
        ),
        ValueErr::Extra { used } => format!(
            "{} {index} has {} values, but its {props} properties take {used} (one record per line)",
            el.name,
            s.line_values()
        ),
        ValueErr::TooLong => format!("longer than {MAX_LINE} bytes"),
    };
    Error::input(path, Some(at), what)
}
