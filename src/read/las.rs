//! las reader.
