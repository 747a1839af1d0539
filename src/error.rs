//! The library's one error type.
//!
//! Every variant names what was wrong (a file, a key, an index) and what was expected, so the
//! CLI can print it as is. Algorithms never panic on user input; they return one of these.

use std::path::PathBuf;

/// Result alias used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in brume's library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system I/O failure on a named file.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file could be read but its content is not of the expected form.
    #[error("{path}: {what}")]
    Format { path: PathBuf, what: String },
    /// A scene or manifest key is missing or has the wrong form.
    #[error("{path}: key `{key}`: expected {expected}")]
    Key {
        path: PathBuf,
        key: String,
        expected: String,
    },
    /// A parameter (command-line option, function argument) is outside its domain.
    #[error("parameter `{name}`: expected {expected}, got {got}")]
    Parameter {
        name: String,
        expected: String,
        got: String,
    },
    /// A value that must be finite is NaN or infinite; `index` is its C-order multi-index.
    #[error("{what}: non-finite value {value} at index {index:?}")]
    NonFinite {
        what: String,
        index: Vec<usize>,
        value: f64,
    },
    /// Two arrays (or an array and a declaration) disagree in shape.
    #[error("{what}: shape {got:?} does not match expected {expected}")]
    Shape {
        what: String,
        got: Vec<usize>,
        expected: String,
    },
    /// A request that is well formed but not supported by the chosen method.
    #[error("{0}")]
    Unsupported(String),
}

impl Error {
    /// Shorthand for [`Error::Parameter`].
    pub fn param(name: impl Into<String>, expected: impl Into<String>, got: impl ToString) -> Self {
        Error::Parameter {
            name: name.into(),
            expected: expected.into(),
            got: got.to_string(),
        }
    }

    /// Shorthand for [`Error::Format`].
    pub fn format(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.into(),
            what: what.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
