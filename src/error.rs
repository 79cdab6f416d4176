//! The one error type every fallible operation of the library returns.
//!
//! Most variants are something the user can fix (a scene file, a flag, an
//! input path): exit code 2. A failure that is not the user's doing (an
//! output file that could not be written, an encoder or thread pool that
//! failed) is exit code 1. The binary prints every error once.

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
    /// An input file that could not be read.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    /// An output file that could not be written (a full disk, a file size
    /// limit, a folder that went away).
    #[error("{}: {message}", path.display())]
    Write { path: PathBuf, message: String },
    /// A bad command line.
    #[error("{0}")]
    Usage(String),
    /// A scene or setting that parses but cannot be rendered.
    #[error("{0}")]
    Invalid(String),
    /// A failure inside the program (an encoder, the worker threads).
    #[error("{0}")]
    Internal(String),
    /// Stopped by SIGINT or SIGTERM; nothing was written.
    #[error("interrupted: stopped before writing anything")]
    Interrupted,
    /// `--time-limit` ran out; `partial` says whether the unfinished
    /// image was written (`--write-partial`).
    #[error("{}", if *partial { "the time limit ran out: wrote the unfinished image (unrendered tiles black)" } else { "the time limit ran out: stopped before writing anything (--write-partial writes the unfinished image)" })]
    TimeLimit { partial: bool },
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An input file that could not be read.
    pub fn file(path: impl Into<PathBuf>, err: impl fmt::Display) -> Self {
        Error::File {
            path: path.into(),
            message: err.to_string(),
        }
    }

    /// An output file that could not be written.
    pub fn write(path: impl Into<PathBuf>, err: impl fmt::Display) -> Self {
        Error::Write {
            path: path.into(),
            message: err.to_string(),
        }
    }

    /// The process exit code: 2 for the user's errors, 1 for the others.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Parse { .. } | Error::File { .. } | Error::Usage(_) | Error::Invalid(_) => 2,
            Error::Write { .. } | Error::Internal(_) => 1,
            Error::TimeLimit { .. } => 3,
            // The shell's code for a process ended by SIGINT.
            Error::Interrupted => 130,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_users_errors_exit_2_the_others_1() {
        assert_eq!(Error::Usage("x".into()).exit_code(), 2);
        assert_eq!(Error::file("in.txt", "missing").exit_code(), 2);
        assert_eq!(Error::write("out.png", "disk full").exit_code(), 1);
        assert_eq!(Error::Internal("x".into()).exit_code(), 1);
        assert_eq!(Error::TimeLimit { partial: true }.exit_code(), 3);
        assert_eq!(Error::Interrupted.exit_code(), 130);
    }
}
