//! Deterministic generated buildings, as-built variants and scans, with their truth.
