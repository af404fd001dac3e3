//! `report.json` writer.

use super::Report;
use crate::error::{Error, Result};
use std::path::Path;

/// Writes the report as pretty JSON, atomically.
pub fn write_report(path: &Path, report: &Report) -> Result<()> {
    let text = serde_json::to_string_pretty(report)
        .map_err(|e| Error::Usage(format!("cannot serialise the report: {e}")))?;
    crate::write::atomic_write(path, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
}
