//! Statement framing and tokens: splitting the byte stream at the `;` that ends a statement
//! (strings and comments known), whitespace, punctuation and keywords.

use super::{Parser, MAX_STATEMENT};
use crate::error::{Error, Result};
use std::io::BufRead;

/// Where the statement splitter is: it must know strings and comments, since a `;` inside
/// either does not end a statement.
#[derive(Debug, Clone, Copy)]
pub(super) enum Lex {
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

impl<R: BufRead> Parser<'_, R> {
    /// Replaces `b` with the next statement: the bytes up to and including the next `;`
    /// outside strings and comments, or the rest of the file when none comes.
    pub(super) fn next_statement(&mut self) -> Result<()> {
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

    pub(super) fn newline(&mut self) {
        self.line = self.line.saturating_add(1);
    }

    pub(super) fn err(&self, what: impl Into<String>) -> Error {
        let at = match self.ent {
            Some(id) => format!("line {}, #{id}", self.line),
            None => format!("line {}", self.line),
        };
        Error::input(self.path, Some(at), what)
    }

    pub(super) fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    /// Skips whitespace and comments.
    pub(super) fn ws(&mut self) -> Result<()> {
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

    pub(super) fn expect(&mut self, c: u8) -> Result<()> {
        self.ws()?;
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err(format!("expected '{}', found {}", c as char, self.found())))
        }
    }

    pub(super) fn found(&self) -> String {
        match self.peek() {
            None => "end of file".into(),
            Some(c) if c.is_ascii_graphic() => format!("'{}'", c as char),
            Some(c) => format!("byte 0x{c:02X}"),
        }
    }

    /// A keyword: upper-case letters, digits, `_`, `-` (the end keyword has dashes).
    pub(super) fn keyword(&mut self) -> Result<String> {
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
}
