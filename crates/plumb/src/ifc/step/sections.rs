//! The file's sections: the header entities and the data section's instances.

use super::{Entity, Header, Parser, StepFile, Value};
use crate::error::Result;
use std::io::BufRead;

impl<R: BufRead> Parser<'_, R> {
    pub(super) fn file(&mut self) -> Result<StepFile> {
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
