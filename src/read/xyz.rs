//! xyz reader.
