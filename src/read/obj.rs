//! obj reader.
