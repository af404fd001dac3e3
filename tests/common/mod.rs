//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// A real sample file from `shared/data` (beside the repository, as CI lays it out, or
/// `$PLUMB_SHARED_DATA`), or None — the test prints "skipped" — when it is missing.
pub fn shared_data(rel: &str) -> Option<PathBuf> {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let roots = [
        std::env::var_os("PLUMB_SHARED_DATA").map(PathBuf::from),
        Some(manifest.join("../shared/data")),
        Some(PathBuf::from("/work/shared/data")),
    ];
    let found = roots
        .into_iter()
        .flatten()
        .map(|r| r.join(rel))
        .find(|p| p.exists());
    if found.is_none() {
        println!("skipped: shared/data/{rel} missing");
    }
    found
}
