//! Why the recorder could not start, or stopped before it was asked to: each kind with its
//! cause kept as the source (iceoryx2's typed error beneath the client's message).

use cell_client::CliError;
use cell_shared::services::PortCreateError;

use crate::recording::RecordingError;

/// Why the recorder could not start.
#[derive(Debug)]
pub enum OpenError {
    /// The ports it follows the cell through (status, cycle events, requests).
    Client(CliError),
    /// One of the services it records.
    Recording(RecordingError),
    /// Its own status service.
    Status(PortCreateError),
}

/// Why the recorder stopped before it was asked to.
#[derive(Debug)]
pub enum RunError {
    /// The cell's status or cycle events could not be received.
    Client(CliError),
}

fn client_source(e: &CliError) -> Option<&(dyn std::error::Error + 'static)> {
    e.source.as_deref().map(|s| s as &(dyn std::error::Error + 'static))
}

impl std::fmt::Display for OpenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Client(e) => write!(f, "cannot follow the cell: {}", e.message),
            Self::Recording(e) => write!(f, "cannot subscribe to what it records: {e}"),
            Self::Status(e) => write!(f, "cannot publish its status: {e}"),
        }
    }
}

impl std::error::Error for OpenError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Client(e) => client_source(e),
            Self::Recording(e) => Some(e),
            Self::Status(e) => Some(e),
        }
    }
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Client(e) => write!(f, "lost the cell: {}", e.message),
        }
    }
}

impl std::error::Error for RunError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Client(e) => client_source(e),
        }
    }
}

/// How the recorder daemon ends when not asked to: it could not start, or lost the cell.
#[derive(Debug)]
pub enum RecorderError {
    Open(OpenError),
    Run(RunError),
}

impl From<OpenError> for RecorderError {
    fn from(e: OpenError) -> Self {
        Self::Open(e)
    }
}

impl From<RunError> for RecorderError {
    fn from(e: RunError) -> Self {
        Self::Run(e)
    }
}

impl std::fmt::Display for RecorderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Open(e) => e.fmt(f),
            Self::Run(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for RecorderError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Open(e) => Some(e),
            Self::Run(e) => Some(e),
        }
    }
}
