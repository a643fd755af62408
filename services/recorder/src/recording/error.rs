//! What can go wrong with a recording, each kind with its cause kept as the source.

use std::path::PathBuf;

use cell_shared::services::{PortCreateError, PortError};

/// Why a recording could not be opened, written or finished.
#[derive(Debug)]
pub enum RecordingError {
    /// One of the cell's services could not be subscribed (at the recorder's start).
    Subscribe(PortCreateError),
    /// A subscriber could not receive.
    Receive(PortError),
    /// The recording's file could not be created.
    Create { path: PathBuf, source: std::io::Error },
    /// The MCAP writer failed: most often the disk is full.
    Write(mcap::McapError),
    /// A message or its schema could not be put into JSON.
    Encode(serde_json::Error),
    /// The recording stopped early on `cause` (and the partial file was `removed`, or not).
    Stopped { cause: Box<RecordingError>, removed: bool },
    /// There is no recording open to finish.
    NotOpen,
}

impl std::fmt::Display for RecordingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Subscribe(e) => write!(f, "{e}"),
            Self::Receive(e) => write!(f, "{e}"),
            Self::Create { path, source } => write!(f, "cannot create {}: {source}", path.display()),
            Self::Write(e) => write!(f, "{}", with_causes(e)),
            Self::Encode(e) => write!(f, "a message could not be encoded as JSON: {e}"),
            Self::Stopped { cause, removed } => write!(
                f,
                "recording stopped: {cause}{}",
                if *removed { " (the partial recording was removed)" } else { "" }
            ),
            Self::NotOpen => write!(f, "no recording open"),
        }
    }
}

impl std::error::Error for RecordingError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Subscribe(e) => Some(e),
            Self::Receive(e) => Some(e),
            Self::Create { source, .. } => Some(source),
            Self::Write(e) => Some(e),
            Self::Encode(e) => Some(e),
            Self::Stopped { cause, .. } => Some(cause.as_ref()),
            Self::NotOpen => None,
        }
    }
}

impl From<mcap::McapError> for RecordingError {
    fn from(e: mcap::McapError) -> Self {
        Self::Write(e)
    }
}

impl From<serde_json::Error> for RecordingError {
    fn from(e: serde_json::Error) -> Self {
        Self::Encode(e)
    }
}

/// An error and its causes ("I/O error …: No space left on device"): the MCAP writer's
/// own text leaves out the I/O error beneath it.
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error;

    /// "No space left on device" on Linux (no libc dependency for one number).
    const ENOSPC: i32 = 28;

    #[test]
    fn a_stopped_recording_says_why_down_to_the_disk_and_keeps_each_cause() {
        let full = std::io::Error::from_raw_os_error(ENOSPC);
        let e = RecordingError::Stopped {
            cause: Box::new(RecordingError::Write(mcap::McapError::Io(full))),
            removed: true,
        };
        let text = e.to_string();
        assert!(text.starts_with("recording stopped: I/O error"), "{text}");
        assert!(text.contains("No space left on device"), "{text}");
        assert!(text.ends_with("(the partial recording was removed)"), "{text}");
        let write = e.source().expect("the write that failed");
        let mcap = write.source().expect("the MCAP writer's error");
        let io = mcap.source().expect("the I/O error").downcast_ref::<std::io::Error>();
        assert_eq!(io.and_then(std::io::Error::raw_os_error), Some(ENOSPC));
    }

    #[test]
    fn a_file_that_cannot_be_created_is_named() {
        let path = PathBuf::from("/nonexistent/runs/7.incomplete/recording.mcap");
        let source = std::fs::File::create(&path).unwrap_err();
        let e = RecordingError::Create { path, source };
        assert!(
            e.to_string().starts_with("cannot create /nonexistent/runs/7.incomplete/recording.mcap: "),
            "{e}"
        );
        assert!(e.source().unwrap().downcast_ref::<std::io::Error>().is_some());
    }
}
