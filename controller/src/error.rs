//! The controller library's error type.

use shm_types::ShmError;

/// Everything the controller library can fail with outside the real-time tick (which
/// reports through events and never fails).
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// A wire-contract or transport error.
    #[error("transport: {0}")]
    Transport(#[from] ShmError),
    /// An OS call failed.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The world model could not be loaded.
    #[error("world model: {0}")]
    World(String),
    /// A configuration value is invalid.
    #[error("config {key}: {reason}")]
    Config {
        /// The key.
        key: &'static str,
        /// Why.
        reason: String,
    },
    /// Nothing answered in time.
    #[error("no {what} within {after:?}")]
    Timeout {
        /// What was awaited.
        what: &'static str,
        /// The timeout.
        after: std::time::Duration,
    },
    /// A helper thread panicked or ended early.
    #[error("thread {0} ended unexpectedly")]
    Thread(&'static str),
}

/// This crate's result type.
pub type Result<T, E = ControllerError> = core::result::Result<T, E>;
