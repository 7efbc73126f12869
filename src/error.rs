//! The library's error type: every refusal names what was wrong.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum BasinsError {
    /// A value outside what the model or a command accepts.
    #[error("{0}")]
    Invalid(String),
    /// A scene file that does not parse or does not make sense.
    #[error("{path}: {message}")]
    Scene { path: PathBuf, message: String },
    /// The GPU path cannot run (no adapter, a missing feature, a device error).
    #[error("GPU: {0}")]
    Gpu(String),
    // The message holds the OS error; a `source` as well would make
    // anyhow's `{:#}` print it twice.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{0}")]
    Format(String),
    /// The user interrupted a long run; what was done is kept.
    #[error("interrupted")]
    Interrupted,
}

impl BasinsError {
    pub fn invalid(msg: impl Into<String>) -> Self {
        BasinsError::Invalid(msg.into())
    }
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        BasinsError::Io {
            path: path.into(),
            error: source,
        }
    }
}

pub type Result<T, E = BasinsError> = std::result::Result<T, E>;
