//! The one error type every fallible operation of the library returns.
//!
//! Each variant is something the user can fix (a scene file, a flag, a path),
//! so the binary maps every one of them to exit code 2 and prints it once.

use std::fmt;
use std::path::PathBuf;

/// A place in an input file: 1-based line and column (in bytes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    pub file: PathBuf,
    pub line: u32,
    pub column: u32,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Malformed scene or OBJ text.
    #[error("{location}: {message}")]
    Parse { location: Location, message: String },
    /// A file that could not be read or written.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    /// A bad command line.
    #[error("{0}")]
    Usage(String),
    /// A scene or setting that parses but cannot be rendered.
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn file(path: impl Into<PathBuf>, err: impl fmt::Display) -> Self {
        Error::File {
            path: path.into(),
            message: err.to_string(),
        }
    }
}
