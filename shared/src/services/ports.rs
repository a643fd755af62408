//! The cell's ports: iceoryx2's, each knowing the service it is on, so an error in a loop
//! names the port and keeps iceoryx2's error as its source ([`PortError`]). They add
//! nothing to a call but that: no allocation, no lock.

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::update_connections::ConnectionFailure;
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

/// A subscriber of one of the cell's topics.
pub struct Subscriber<T: Debug + ZeroCopySend + 'static> {
    inner: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    port: &'static str,
}

impl<T: Debug + ZeroCopySend + 'static> Subscriber<T> {
    /// Wraps a port built elsewhere (a bench's own services), naming it `port` in errors.
    pub fn new(
        inner: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
        port: &'static str,
    ) -> Self {
        Self { inner, port }
    }

    /// The oldest sample not yet received, if any.
    pub fn receive(&self) -> Result<Option<Sample<ipc::Service, T, ()>>, PortError> {
        self.inner.receive().map_err(|source| PortError::Receive { port: self.port, source })
    }

    /// Whether a sample waits to be received.
    pub fn has_samples(&self) -> Result<bool, PortError> {
        self.inner.has_samples().map_err(|source| PortError::Connect { port: self.port, source })
    }
}

/// A publisher on one of the cell's topics.
pub struct Publisher<T: Debug + ZeroCopySend + 'static> {
    inner: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    port: &'static str,
}

impl<T: Debug + ZeroCopySend + 'static> Publisher<T> {
    /// Wraps a port built elsewhere (a bench's own services), naming it `port` in errors.
    pub fn new(inner: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>, port: &'static str) -> Self {
        Self { inner, port }
    }

    /// Sends a copy of `value`; the number of subscribers it reached.
    pub fn send_copy(&self, value: T) -> Result<usize, PortError> {
        self.inner.send_copy(value).map_err(|source| PortError::Send { port: self.port, source })
    }
}

/// A notifier of one of the cell's wake-ups.
pub struct Notifier {
    inner: iceoryx2::port::notifier::Notifier<ipc::Service>,
    port: &'static str,
}

impl Notifier {
    /// Wraps a port built elsewhere (a bench's own services), naming it `port` in errors.
    pub fn new(inner: iceoryx2::port::notifier::Notifier<ipc::Service>, port: &'static str) -> Self {
        Self { inner, port }
    }

    /// Wakes the wake-up's listeners; how many it reached.
    pub fn notify(&self) -> Result<usize, PortError> {
        self.inner.notify().map_err(|source| PortError::Notify { port: self.port, source })
    }
}

/// A listener for one of the cell's wake-ups.
pub struct Listener {
    inner: iceoryx2::port::listener::Listener<ipc::Service>,
    port: &'static str,
}

impl Listener {
    /// Wraps a port built elsewhere (a bench's own services), naming it `port` in errors.
    pub fn new(inner: iceoryx2::port::listener::Listener<ipc::Service>, port: &'static str) -> Self {
        Self { inner, port }
    }

    /// Blocks until woken or `timeout` has passed. A signal only cuts the wait short: it
    /// returns as a wake-up would.
    pub fn wait(&self, timeout: Duration) -> Result<(), PortError> {
        match self.inner.timed_wait(|_| {}, timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(source) => Err(PortError::Wait { port: self.port, source }),
        }
    }
}

/// A port that failed in a loop: which port (its service's suffix), which operation, and
/// iceoryx2's error as the source.
#[derive(Debug)]
pub enum PortError {
    Receive { port: &'static str, source: ReceiveError },
    Connect { port: &'static str, source: ConnectionFailure },
    Send { port: &'static str, source: SendError },
    Notify { port: &'static str, source: NotifierNotifyError },
    Wait { port: &'static str, source: ListenerWaitError },
}

impl core::fmt::Display for PortError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (what, port, source): (&str, &str, &dyn Debug) = match self {
            Self::Receive { port, source } => ("receiving on", port, source),
            Self::Connect { port, source } => ("connecting to the publishers of", port, source),
            Self::Send { port, source } => ("sending on", port, source),
            Self::Notify { port, source } => ("notifying", port, source),
            Self::Wait { port, source } => ("waiting on", port, source),
        };
        write!(
            f,
            "{what} '{port}' failed ({source:?}): the cell's shared memory was removed or is \
             stale under a running daemon (`supervisor down`, then `supervisor up`), or the \
             machine is out of memory"
        )
    }
}

impl std::error::Error for PortError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Receive { source, .. } => Some(source),
            Self::Connect { source, .. } => Some(source),
            Self::Send { source, .. } => Some(source),
            Self::Notify { source, .. } => Some(source),
            Self::Wait { source, .. } => Some(source),
        }
    }
}
