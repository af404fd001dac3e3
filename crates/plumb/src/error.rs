//! One error type for the whole library; every input error names the file and where in it.

use std::path::{Path, PathBuf};

/// Result alias used across plumb.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in plumb.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input file is malformed; `at` says where (e.g. "line 12", "byte 4096", "#123").
    #[error("{}: {}{what}", path.display(), at.as_deref().map(|a| format!("{a}: ")).unwrap_or_default())]
    Input {
        /// The file that is wrong.
        path: PathBuf,
        /// Position in the file, when known.
        at: Option<String>,
        /// What is wrong, in words a user can act on.
        what: String,
    },
    /// Reading or writing a file failed at the OS level.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file's format is not one plumb reads (by extension and magic bytes).
    #[error("{}: unsupported format: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What was expected or found.
        what: String,
    },
    /// Arguments or options do not make sense together.
    #[error("{0}")]
    Usage(String),
    /// The data is valid but the check cannot proceed (e.g. the scan has no usable points).
    #[error("{}: {what}", path.display())]
    Unusable {
        /// The file the unusable data came from.
        path: PathBuf,
        /// Why it cannot be used.
        what: String,
    },
}

impl Error {
    /// A malformed-input error at a position in a file.
    pub fn input(path: &Path, at: impl Into<Option<String>>, what: impl Into<String>) -> Self {
        Error::Input {
            path: path.to_path_buf(),
            at: at.into(),
            what: what.into(),
        }
    }

    /// An I/O error on a file.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An unsupported-format error.
    pub fn format(path: &Path, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }

    /// Data that parsed but cannot be used.
    pub fn unusable(path: &Path, what: impl Into<String>) -> Self {
        Error::Unusable {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}
