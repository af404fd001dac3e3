//! OBJ reader: vertices, polygon faces and `o`/`g` groups (one group per design element).
//!
//! Own parser rather than tobj: tobj loses `o` names when `g` follows and keeps faces like `f 1 1 2`.

use std::collections::HashMap;
use std::path::Path;

use super::{clean_face, finite_point, line_too_long, read_line_bounded, Input, MeshRead, Stream};
use crate::cloud::PointChunk;
use crate::error::{Error, Result};
use crate::mesh::{Face, Mesh};

/// Longest line accepted. A face line lists its corners, and CAD exporters write polygons
/// with thousands of them, so the bound is generous; it only stops a file without line
/// breaks from being read into one buffer.
pub const MAX_LINE: usize = 1 << 20;

/// What an OBJ file holds: a mesh when it has faces, else a point cloud of its vertices.
#[derive(Debug, Clone)]
pub enum ObjContent {
    /// Vertices and at least one face.
    Mesh(MeshRead),
    /// Vertices only.
    Points(PointChunk),
}

/// Reads an OBJ mesh; a file with vertices but no faces is an error (see [`read_obj_points`]).
pub fn read_obj(path: &Path) -> Result<MeshRead> {
    match read_obj_any(path)? {
        ObjContent::Mesh(m) => Ok(m),
        ObjContent::Points(c) => Err(Error::unusable(
            path,
            format!(
                "no faces ({} vertices only; it can be read as a point cloud)",
                c.len()
            ),
        )),
    }
}

/// Reads the vertices of an OBJ file as points (faces, if any, are ignored).
pub fn read_obj_points(path: &Path) -> Result<PointChunk> {
    match read_obj_any(path)? {
        ObjContent::Mesh(m) => Ok(PointChunk {
            positions: m.mesh.positions,
            ..PointChunk::default()
        }),
        ObjContent::Points(c) => Ok(c),
    }
}

/// Reads an OBJ file as a mesh or, when it has no faces, as points.
pub fn read_obj_any(path: &Path) -> Result<ObjContent> {
    read_obj_from(path, Input::open(path)?.stream())
}

/// Reads OBJ text from `reader` as a mesh or points; `path` names it in errors.
pub fn read_obj_from(path: &Path, mut reader: Stream) -> Result<ObjContent> {
    let mut parser = ObjParser::new(path);
    let mut buf = Vec::new();
    let mut line_no = 0u64;
    loop {
        let n = read_line_bounded(reader.as_mut(), &mut buf, MAX_LINE)
            .map_err(|e| Error::io(path, e))?;
        let Some(n) = n else {
            return Err(line_too_long(path, line_no + 1, MAX_LINE));
        };
        if n == 0 {
            break;
        }
        line_no += 1;
        // Exporters still write Latin-1 element names; a replacement character beats rejecting the design.
        let line = String::from_utf8_lossy(&buf);
        parser.line(&line, line_no)?;
    }
    parser.finish()
}

/// Parser state between lines.
struct ObjParser<'a> {
    path: &'a Path,
    mesh: Mesh,
    group_ids: HashMap<String, u32>,
    current: String,
    /// An `o` or `g` line was seen: the file has element groups.
    declared_groups: bool,
    warnings: Vec<String>,
    face_buf: Vec<u32>,
}

impl<'a> ObjParser<'a> {
    fn new(path: &'a Path) -> Self {
        ObjParser {
            path,
            mesh: Mesh::default(),
            group_ids: HashMap::new(),
            current: "default".to_string(),
            declared_groups: false,
            warnings: Vec::new(),
            face_buf: Vec::new(),
        }
    }

    fn err(&self, line_no: u64, what: impl Into<String>) -> Error {
        Error::input(self.path, Some(format!("line {line_no}")), what)
    }

    fn line(&mut self, raw: &str, line_no: u64) -> Result<()> {
        let line = raw.split('#').next().unwrap_or("").trim();
        let (keyword, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        match keyword {
            "v" => self.vertex(rest, line_no),
            "f" => self.face(rest, line_no),
            "o" | "g" => {
                let name = rest.trim();
                self.declared_groups = true;
                self.current = if name.is_empty() {
                    "default".to_string()
                } else {
                    name.to_string()
                };
                Ok(())
            }
            // Texture coordinates, normals, materials, smoothing, lines, points and blank lines do
            // not matter for geometry checks.
            _ => Ok(()),
        }
    }

    fn vertex(&mut self, rest: &str, line_no: u64) -> Result<()> {
        let mut xyz = [0.0f64; 3];
        let mut tokens = rest.split_whitespace();
        for (k, slot) in xyz.iter_mut().enumerate() {
            let tok = tokens
                .next()
                .ok_or_else(|| self.err(line_no, format!("vertex has {k} coordinates, needs 3")))?;
            *slot = tok.parse().map_err(|_| {
                self.err(
                    line_no,
                    format!("vertex coordinate {tok:?} is not a number"),
                )
            })?;
        }
        let p = finite_point(self.path, xyz[0], xyz[1], xyz[2], || {
            format!("line {line_no}")
        })?;
        self.mesh.positions.push(p);
        Ok(())
    }

    fn face(&mut self, rest: &str, line_no: u64) -> Result<()> {
        let n = self.mesh.positions.len() as i64;
        let mut verts = std::mem::take(&mut self.face_buf);
        verts.clear();
        for tok in rest.split_whitespace() {
            let first = tok.split('/').next().unwrap_or("");
            let i: i64 = first.parse().map_err(|_| {
                self.err(
                    line_no,
                    format!("face corner {tok:?} is not a vertex index"),
                )
            })?;
            let idx = match i {
                0 => return Err(self.err(line_no, "vertex index 0 (OBJ indices start at 1)")),
                i if i > 0 => i - 1,
                i => n + i,
            };
            if idx < 0 || idx >= n || idx > u32::MAX as i64 {
                return Err(self.err(
                    line_no,
                    format!("vertex index {i} out of range ({n} vertices defined so far)"),
                ));
            }
            verts.push(idx as u32);
        }
        let distinct = clean_face(&mut verts);
        if distinct < 3 {
            self.warnings.push(format!(
                "line {line_no}: face with {distinct} distinct vertices skipped"
            ));
            self.face_buf = verts;
            return Ok(());
        }
        let group = self.group_id();
        self.mesh.faces.push(Face {
            vertices: verts,
            group,
        });
        Ok(())
    }

    /// The id of the group in force, created when its first face arrives (so empty groups never appear).
    fn group_id(&mut self) -> u32 {
        if let Some(&g) = self.group_ids.get(&self.current) {
            return g;
        }
        let g = self.mesh.groups.len() as u32;
        self.mesh.groups.push(self.current.clone());
        self.group_ids.insert(self.current.clone(), g);
        g
    }

    fn finish(self) -> Result<ObjContent> {
        if self.mesh.positions.is_empty() {
            return Err(Error::input(self.path, None, "no vertices"));
        }
        if self.mesh.faces.is_empty() {
            return Ok(ObjContent::Points(PointChunk {
                positions: self.mesh.positions,
                ..PointChunk::default()
            }));
        }
        Ok(ObjContent::Mesh(MeshRead {
            mesh: self.mesh,
            warnings: self.warnings,
            has_groups: self.declared_groups,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn obj(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.obj");
        std::fs::File::create(&p)
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        (dir, p)
    }

    #[test]
    fn groups_follow_last_o_or_g_name() {
        let (_d, p) = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\no wall\ng wall_a\nf 1 3 4\no empty\no slab\nf 1 2 3 4\n");
        let m = read_obj(&p).unwrap().mesh;
        assert_eq!(m.groups, vec!["default", "wall_a", "slab"]);
        assert_eq!(
            m.faces.iter().map(|f| f.group).collect::<Vec<_>>(),
            vec![0, 1, 2]
        );
        assert_eq!(m.faces[2].vertices, vec![0, 1, 2, 3]);
    }

    #[test]
    fn index_forms_and_negatives() {
        let (_d, p) =
            obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\nf 1/1 2/1/1 3//1\nf -3 -2 -1\n");
        let m = read_obj(&p).unwrap().mesh;
        assert_eq!(m.faces.len(), 2);
        assert_eq!(m.faces[0].vertices, m.faces[1].vertices);
    }

    #[test]
    fn degenerate_face_is_a_warning() {
        let (_d, p) = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 1 2\nf 1 2 3\n");
        let r = read_obj(&p).unwrap();
        assert_eq!(r.mesh.faces.len(), 1);
        assert_eq!(
            r.warnings,
            vec!["line 4: face with 2 distinct vertices skipped"]
        );
    }

    #[test]
    fn latin1_group_names_survive() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("l.obj");
        std::fs::write(&p, b"v 0 0 0\nv 1 0 0\nv 0 1 0\no Wand_S\xfcd\nf 1 2 3\n").unwrap();
        let m = read_obj(&p).unwrap().mesh;
        assert_eq!(m.groups, vec!["Wand_S\u{fffd}d"]);
    }

    #[test]
    fn bad_indices_and_coordinates_name_the_line() {
        for (text, needle) in [
            (
                "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 0\n",
                "line 4: vertex index 0",
            ),
            (
                "v 0 0 0\nv 1 0 0\nv 1 1 0\n\nf 1 2 4\n",
                "line 5: vertex index 4 out of range",
            ),
            ("v 0 0 0\nv 1 nan 0\n", "line 2: coordinate is not a finite"),
            ("v 0 0 0\nv 1 x 0\n", "line 2: vertex coordinate \"x\""),
        ] {
            let (_d, p) = obj(text);
            let e = read_obj(&p).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("t.obj"), "{e}");
        }
    }
}
