//! The header: format line, elements with their properties, and the check that the claimed
//! counts fit the file before anything is allocated.

use super::{Element, Encoding, Header, Property, Scalar, MAX_HEADER};
use crate::error::{Error, Result};
use std::io::{BufRead, Read};
use std::path::Path;

/// Reads a header from the start of `reader`; leaves it at the first data byte.
pub(super) fn read_header(
    path: &Path,
    reader: &mut dyn BufRead,
    file_len: Option<u64>,
) -> Result<Header> {
    let mut buf = Vec::new();
    let mut len = 0u64;
    let mut line_no = 0u64;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        buf.clear();
        let n = reader
            .take(MAX_HEADER - len.min(MAX_HEADER))
            .read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(path, e))?;
        len += n as u64;
        line_no += 1;
        let at = || Some(format!("line {line_no}"));
        if n == 0 || !buf.ends_with(b"\n") && len >= MAX_HEADER {
            let why = if len >= MAX_HEADER {
                "no end_header in the first 1 MiB"
            } else {
                "file ended before end_header"
            };
            return Err(Error::input(path, at(), why));
        }
        let text = String::from_utf8_lossy(&buf);
        let words: Vec<&str> = text.split_whitespace().collect();
        if line_no == 1 {
            if words != ["ply"] {
                return Err(Error::format(
                    path,
                    "not a PLY file (first line is not \"ply\")",
                ));
            }
            continue;
        }
        match words.as_slice() {
            ["format", f, _version] => {
                let e = parse_encoding(f)
                    .ok_or_else(|| Error::input(path, at(), format!("unknown PLY format {f:?}")))?;
                encoding = Some(e);
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count.parse().map_err(|_| {
                    Error::input(
                        path,
                        at(),
                        format!("element count {count:?} is not a number"),
                    )
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", rest @ ..] => {
                let prop = parse_property(rest).ok_or_else(|| {
                    Error::input(path, at(), format!("bad property line {:?}", text.trim()))
                })?;
                elements
                    .last_mut()
                    .ok_or_else(|| Error::input(path, at(), "property before any element"))?
                    .props
                    .push(prop);
            }
            ["end_header"] => break,
            _ => {
                return Err(Error::input(
                    path,
                    at(),
                    format!("unexpected header line {:?}", text.trim()),
                ))
            }
        }
    }
    let encoding = encoding.ok_or_else(|| Error::input(path, None, "header has no format line"))?;
    let header = Header {
        encoding,
        elements,
        len,
        lines: line_no,
    };
    if let Some(file_len) = file_len {
        check_counts_fit(path, &header, file_len)?;
    }
    Ok(header)
}

/// The encoding a `format` line names.
fn parse_encoding(f: &str) -> Option<Encoding> {
    match f {
        "ascii" => Some(Encoding::Ascii),
        "binary_little_endian" => Some(Encoding::BinaryLe),
        "binary_big_endian" => Some(Encoding::BinaryBe),
        _ => None,
    }
}

fn parse_property(words: &[&str]) -> Option<Property> {
    match words {
        ["list", count, item, name] => Some(Property {
            name: name.to_string(),
            ty: Scalar::parse(item)?,
            list_count: Some(Scalar::parse(count)?),
        }),
        [ty, name] => Some(Property {
            name: name.to_string(),
            ty: Scalar::parse(ty)?,
            list_count: None,
        }),
        _ => None,
    }
}

/// Rejects headers whose counts the file cannot hold, before anything is allocated from them.
fn check_counts_fit(path: &Path, header: &Header, file_len: u64) -> Result<()> {
    let mut room = file_len.saturating_sub(header.len);
    if header.encoding == Encoding::Ascii {
        // The last ascii value in a file may lack its trailing newline.
        room += 1;
    }
    for el in &header.elements {
        let per = el.min_record_bytes(header.encoding);
        if per == 0 {
            continue;
        }
        let at_most = room / per;
        if el.count > at_most {
            return Err(Error::input(
                path,
                None,
                format!(
                    "header says {} {} but the file has room for at most {at_most}",
                    el.count,
                    el.plural()
                ),
            ));
        }
        room -= el.count * per;
    }
    Ok(())
}
