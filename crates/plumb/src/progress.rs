//! Progress reporting: the library talks to this trait; only the CLI knows indicatif.

/// Receives progress from long-running stages. All methods have no-op defaults.
pub trait Progress: Sync {
    /// A stage starts; `total` is the expected work units (points, iterations), when known.
    fn start(&self, _stage: &str, _total: Option<u64>) {}
    /// `done` more units of a stage were completed.
    fn advance(&self, _stage: &str, _done: u64) {}
    /// A stage ended.
    fn finish(&self, _stage: &str) {}
    /// A short human message (a warning or a figure worth seeing).
    fn note(&self, _msg: &str) {}
}

/// Progress that shows nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {}
