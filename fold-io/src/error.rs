//! The one error type of fold-io. Every variant names the file; messages name the field or
//! element and the index at fault, and say how to fix the input where that is not obvious.

/// Why a file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The text is not valid JSON (line and column are 1-based).
    #[error("{file}:{line}:{column}: invalid JSON: {message}")]
    Json {
        /// The file.
        file: String,
        /// Line, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// What the JSON parser said.
        message: String,
    },
    /// The text is not well-formed XML, or has path data or attributes that cannot be parsed
    /// (line and column are 1-based).
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// Line, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The file parses but its content is not a valid crease pattern: a wrong type, an index
    /// out of range, arrays of different lengths, a non-finite number, an unknown letter.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong, naming the field and index.
        message: String,
    },
    /// The file name has an extension fold-io does not read or write.
    #[error("{file}: unknown format: expected a .fold or .svg file (or .obj/.stl/.fold/.svg for output)")]
    UnknownFormat {
        /// The file.
        file: String,
    },
}

impl Error {
    pub(crate) fn invalid(file: &str, message: impl Into<String>) -> Error {
        Error::Invalid {
            file: file.to_string(),
            message: message.into(),
        }
    }
}

/// fold-io's result type.
pub type Result<T> = std::result::Result<T, Error>;
