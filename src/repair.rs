//! Mesh repair: weld duplicate vertices, drop degenerate and duplicate faces.
