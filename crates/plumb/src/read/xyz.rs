//! XYZ/TXT/PTS reader: one point per line, x y z first, separated by spaces, commas or semicolons.

use std::path::{Path, PathBuf};

use super::{finite_point, line_too_long, read_line_bounded, Input, PointSource, Stream};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};

/// Longest line accepted: an xyz line is a few numbers, so anything longer is not a point
/// file (or has no line breaks), and reading it whole would only exhaust memory.
pub const MAX_LINE: usize = 4096;

/// A chunked point stream over a text point file.
pub struct XyzPoints {
    path: PathBuf,
    reader: Stream,
    line_no: u64,
    points: u64,
    buf: Vec<u8>,
}

/// Opens a text point file; extra columns after x y z are ignored (never guessed as normals or colours).
pub fn open_xyz(path: &Path) -> Result<XyzPoints> {
    Ok(XyzPoints::from_stream(path, Input::open(path)?.stream()))
}

impl std::fmt::Debug for XyzPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("XyzPoints")
            .field("path", &self.path)
            .field("line_no", &self.line_no)
            .finish()
    }
}

/// What one line holds.
enum Line<'a> {
    Blank,
    Fields(Vec<&'a str>),
}

fn split_line(text: &str) -> Line<'_> {
    let text = text.trim();
    if text.is_empty() || text.starts_with('#') || text.starts_with("//") {
        return Line::Blank;
    }
    let text = text.split('#').next().unwrap_or("");
    let fields: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
        .filter(|t| !t.is_empty())
        .collect();
    if fields.is_empty() {
        Line::Blank
    } else {
        Line::Fields(fields)
    }
}

impl XyzPoints {
    /// A point stream over text read from `reader`; `path` names it in errors.
    pub fn from_stream(path: &Path, reader: Stream) -> XyzPoints {
        XyzPoints {
            path: path.to_path_buf(),
            reader,
            line_no: 0,
            points: 0,
            buf: Vec::new(),
        }
    }

    fn err(&self, what: impl Into<String>) -> Error {
        Error::input(&self.path, Some(format!("line {}", self.line_no)), what)
    }

    /// Parses the current line buffer; `None` for blank, comment and PTS count lines.
    fn parse_line(&self) -> Result<Option<crate::geom::Point3<f64>>> {
        let text = std::str::from_utf8(&self.buf).map_err(|_| self.err("not valid UTF-8 text"))?;
        let Line::Fields(fields) = split_line(text) else {
            return Ok(None);
        };
        // A PTS file starts with a lone point count.
        if self.points == 0 && fields.len() == 1 && fields[0].parse::<u64>().is_ok() {
            return Ok(None);
        }
        if fields.len() < 3 {
            return Err(self.err(format!("{} columns, need at least x y z", fields.len())));
        }
        let mut xyz = [0.0f64; 3];
        for (slot, tok) in xyz.iter_mut().zip(&fields) {
            *slot = tok
                .parse()
                .map_err(|_| self.err(format!("{tok:?} is not a number")))?;
        }
        let at = || format!("line {}", self.line_no);
        finite_point(&self.path, xyz[0], xyz[1], xyz[2], at).map(Some)
    }
}

impl PointSource for XyzPoints {
    fn total_hint(&self) -> Option<u64> {
        None
    }

    fn read_chunk(&mut self, max: usize, out: &mut PointChunk) -> Result<usize> {
        let mut got = 0;
        while got < max {
            let n = read_line_bounded(self.reader.as_mut(), &mut self.buf, MAX_LINE)
                .map_err(|e| Error::io(&self.path, e))?;
            let Some(n) = n else {
                return Err(line_too_long(&self.path, self.line_no + 1, MAX_LINE));
            };
            if n == 0 {
                if self.points == 0 {
                    return Err(Error::input(&self.path, None, "no points"));
                }
                break;
            }
            self.line_no += 1;
            if let Some(p) = self.parse_line()? {
                out.positions.push(p);
                self.points += 1;
                got += 1;
            }
        }
        Ok(got)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<PointChunk> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.xyz");
        std::fs::write(&p, text).unwrap();
        let mut src = open_xyz(&p)?;
        let mut out = PointChunk::default();
        while src.read_chunk(2, &mut out)? > 0 {}
        Ok(out)
    }

    #[test]
    fn separators_comments_and_extras() {
        let c = read("# header\r\n// also\r\n1 2 3 0.1 0.2 0.9\r\n\r\n4,5,6\n7;8;9;255\n1.5e3\t-2 0 # tail\n").unwrap();
        let xs: Vec<f64> = c.positions.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![1.0, 4.0, 7.0, 1500.0]);
        assert_eq!(c.positions[3].y, -2.0);
    }

    #[test]
    fn pts_count_line_is_skipped() {
        let c = read("2\n1 2 3 -500 10 20 30\n4 5 6 -400 1 2 3\n").unwrap();
        assert_eq!(c.len(), 2);
    }

    #[test]
    fn errors_name_the_line() {
        let e = read("1 2 3\nx 2 3\n").unwrap_err().to_string();
        assert!(e.contains("t.xyz: line 2: \"x\" is not a number"), "{e}");
        let e = read("1 2 3\n1 inf 3\n").unwrap_err().to_string();
        assert!(e.contains("line 2: coordinate is not a finite"), "{e}");
        let e = read("").unwrap_err().to_string();
        assert!(e.contains("no points"), "{e}");
        let e = read("1 2\n").unwrap_err().to_string();
        assert!(e.contains("line 1: 2 columns"), "{e}");
    }
}
