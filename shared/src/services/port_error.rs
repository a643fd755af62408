//! The error of creating one of the cell's ports: it names the port by its service's
//! suffix and keeps iceoryx2's error as its source, so a daemon that cannot start says
//! which port failed and what to do.

use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::NotifierCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;

use super::OpenError;

/// A port that would not be created (the service first, then the port on it).
#[derive(Debug)]
pub enum PortCreateError {
    /// The service itself (its remedy is in [`OpenError`]'s message).
    Service(OpenError),
    Publisher {
        port: &'static str,
        source: PublisherCreateError,
    },
    Subscriber {
        port: &'static str,
        source: SubscriberCreateError,
    },
    Listener {
        port: &'static str,
        source: ListenerCreateError,
    },
    Notifier {
        port: &'static str,
        source: NotifierCreateError,
    },
}

impl From<OpenError> for PortCreateError {
    fn from(e: OpenError) -> Self {
        Self::Service(e)
    }
}

impl core::fmt::Display for PortCreateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (what, port, source): (&str, &str, &dyn core::fmt::Debug) = match self {
            Self::Service(e) => return e.fmt(f),
            Self::Publisher { port, source } => ("publisher", port, source),
            Self::Subscriber { port, source } => ("subscriber", port, source),
            Self::Listener { port, source } => ("listener", port, source),
            Self::Notifier { port, source } => ("notifier", port, source),
        };
        write!(
            f,
            "cannot create a {what} on '{port}' ({source:?}): the service already has as many \
             ports as its QoS allows (a second daemon of this role on this prefix? see `supervisor \
             status`), or its shared memory is stale (`supervisor down`, then `supervisor up`)"
        )
    }
}

impl std::error::Error for PortCreateError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Service(e) => Some(e),
            Self::Publisher { source, .. } => Some(source),
            Self::Subscriber { source, .. } => Some(source),
            Self::Listener { source, .. } => Some(source),
            Self::Notifier { source, .. } => Some(source),
        }
    }
}
