//! The one error type of the analysis tools.
//!
//! Every message names what the user has to fix: the file, and where it applies
//! the line and the column (or the HDF5 object), so that the command-line front
//! end can print it as a single line and exit non-zero.

use std::fmt;

/// An analysis failure with a complete, human-readable, one-line message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AnalysisError {
    message: String,
}

impl AnalysisError {
    /// Builds an error from a finished message (it should name the file).
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }

    /// The message, without any prefix.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for AnalysisError {}

/// Shorthand used throughout `analysis`.
pub type Result<T> = std::result::Result<T, AnalysisError>;
