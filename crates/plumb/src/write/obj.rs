//! OBJ writer: one `o` block per group, full f64 precision.

use std::io::Write;
use std::path::Path;

use super::atomic_write;
use crate::error::Result;
use crate::mesh::Mesh;

/// Writes a mesh as OBJ: all vertices, then each group's faces under `o name`.
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<()> {
    atomic_write(path, |w| {
        writeln!(w, "# written by plumb")?;
        // `{}` of f64 is the shortest text that parses back to the same bits: georeferenced
        // coordinates keep their millimetres (and more).
        for p in &mesh.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        let mut order: Vec<usize> = (0..mesh.faces.len()).collect();
        order.sort_by_key(|&i| mesh.faces[i].group);
        let mut current = None;
        for i in order {
            let f = &mesh.faces[i];
            if current != Some(f.group) {
                current = Some(f.group);
                writeln!(w, "o {}", group_name(mesh, f.group))?;
            }
            write!(w, "f")?;
            for &v in &f.vertices {
                write!(w, " {}", v as u64 + 1)?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

/// A group name safe for one OBJ line; unnamed groups read back as "default".
fn group_name(mesh: &Mesh, g: u32) -> String {
    let name = mesh.groups.get(g as usize).map(|s| s.trim()).unwrap_or("");
    let name: String = name
        .chars()
        .map(|c| if c.is_control() || c == '#' { '_' } else { c })
        .collect();
    if name.is_empty() {
        "default".into()
    } else {
        name
    }
}
