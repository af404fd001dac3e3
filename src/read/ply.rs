//! ply reader.
