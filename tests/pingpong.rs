//! Ping-pong plumbing shared by the `cell` bench and its peer process `ipc-echo`: one side
//! of an event-driven iceoryx2 exchange ([`Endpoint`]), the minimal answering peers
//! (iceoryx2 and Unix-domain socket) and subscribers that only drain the sensor stream.
//!
//! Both processes open every service through the same function here, so their settings and
//! payload types always match.

use std::fmt::Debug;
use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::time::{Duration, Instant};

use cell_shared::messages::{DriveCommand, SensorSample};
use cell_shared::services::{self, Listener, Notifier, Payload, Publisher, Subscriber, Topic, Wakeup};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

pub type Error = Box<dyn std::error::Error>;

/// Payload sizes of the scaling sweep, in bytes (`[u8; N]` both ways).
pub const PAYLOAD_SIZES: [usize; 4] = [64, 256, 1024, 4096];

/// One side of a ping-pong: publishes `Out` and wakes the peer; is woken and receives `In`.
/// Ports are `!Send`: create an endpoint in the thread that uses it.
pub struct Endpoint<Out: Debug + ZeroCopySend + 'static, In: Debug + ZeroCopySend + 'static> {
    tx: Publisher<Out>,
    wake_peer: Notifier,
    rx: Subscriber<In>,
    woken: Listener,
    /// Busy-poll the subscriber instead of notifying and waiting on the event.
    spin: bool,
}

impl<Out: Payload, In: Payload> Endpoint<Out, In> {
    /// One side of a pair of the cell's services, opened through their shared definitions.
    fn cell(
        node: &Node<ipc::Service>,
        prefix: &str,
        (out, wake_peer): (&Topic<Out>, &Wakeup),
        (inn, woken): (&Topic<In>, &Wakeup),
    ) -> Result<Self, Error> {
        Ok(Self {
            tx: out.publisher(node, prefix)?,
            wake_peer: wake_peer.notifier(node, prefix)?,
            rx: inn.subscriber(node, prefix)?,
            woken: woken.listener(node, prefix)?,
            spin: false,
        })
    }
}

impl Endpoint<SensorSample, DriveCommand> {
    /// The plant's side of the cell's servo services, opened exactly as plant-sim opens them.
    pub fn plant(node: &Node<ipc::Service>, prefix: &str) -> Result<Self, Error> {
        use services::*;
        Self::cell(node, prefix, (&SENSOR, &SENSOR_WAKEUP), (&DRIVE, &DRIVE_WAKEUP))
    }
}

impl Endpoint<DriveCommand, SensorSample> {
    /// Motion's side of the same services, for a peer that answers without any servo logic.
    pub fn motion(node: &Node<ipc::Service>, prefix: &str) -> Result<Self, Error> {
        use services::*;
        Self::cell(node, prefix, (&DRIVE, &DRIVE_WAKEUP), (&SENSOR, &SENSOR_WAKEUP))
    }
}

fn bytes_topic<const N: usize>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<PubSubFactory<ipc::Service, [u8; N], ()>, Error> {
    let name: ServiceName = name.try_into()?;
    Ok(node
        .service_builder(&name)
        .publish_subscribe::<[u8; N]>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(16)
        .max_publishers(1)
        .max_subscribers(1)
        .open_or_create()?)
}

fn bytes_wakeup(node: &Node<ipc::Service>, name: &str) -> Result<EventFactory<ipc::Service>, Error> {
    let name: ServiceName = name.try_into()?;
    Ok(node.service_builder(&name).event().open_or_create()?)
}

impl<const N: usize> Endpoint<[u8; N], [u8; N]> {
    /// A bare ping-pong of `N` bytes each way on services of its own under `prefix`.
    pub fn bytes(node: &Node<ipc::Service>, prefix: &str, pinger: bool) -> Result<Self, Error> {
        let (out, inn) = if pinger { ("ping", "pong") } else { ("pong", "ping") };
        let name = |what: &str| format!("{prefix}/bytes{N}/{what}");
        Ok(Self {
            tx: Publisher::new(
                bytes_topic::<N>(node, &name(out))?.publisher_builder().create()?,
                "bytes out",
            ),
            wake_peer: Notifier::new(
                bytes_wakeup(node, &name(&format!("{out}-wakeup")))?.notifier_builder().create()?,
                "bytes out wake-up",
            ),
            rx: Subscriber::new(
                bytes_topic::<N>(node, &name(inn))?.subscriber_builder().create()?,
                "bytes in",
            ),
            woken: Listener::new(
                bytes_wakeup(node, &name(&format!("{inn}-wakeup")))?.listener_builder().create()?,
                "bytes in wake-up",
            ),
            spin: false,
        })
    }
}

impl<Out: Debug + ZeroCopySend + Copy + 'static, In: Debug + ZeroCopySend + Copy + 'static>
    Endpoint<Out, In>
{
    /// Busy-polling instead of event wake-ups (no notification is sent or waited for): the
    /// transport's own cost, without the scheduler's wake-up. Both sides must agree.
    pub fn spinning(mut self, spin: bool) -> Self {
        self.spin = spin;
        self
    }

    /// Publishes one sample and wakes the peer (unless spinning).
    pub fn send(&self, value: Out) -> Result<(), Error> {
        self.tx.send_copy(value)?;
        if !self.spin {
            self.wake_peer.notify()?;
        }
        Ok(())
    }

    /// Waits (on the wake-up event, or spinning) until a sample arrives or `deadline` passes.
    fn wait(&self, deadline: Instant) -> Result<(), Error> {
        if self.spin {
            while !self.rx.has_samples()? && Instant::now() < deadline {
                std::hint::spin_loop();
            }
            return Ok(());
        }
        Ok(self.woken.wait(deadline.saturating_duration_since(Instant::now()))?)
    }

    /// The first received sample for which `wanted` holds (others are dropped), waiting for
    /// at most `timeout`.
    pub fn receive(&self, timeout: Duration, wanted: impl Fn(&In) -> bool) -> Result<Option<In>, Error> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(sample) = self.rx.receive()? {
                if wanted(&sample) {
                    return Ok(Some(*sample));
                }
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            self.wait(deadline)?;
        }
    }

    /// Answers the newest sample of every wake-up with `answer`, forever (until killed).
    pub fn echo(&self, answer: impl Fn(&In) -> Out) -> Result<(), Error> {
        loop {
            self.wait(Instant::now() + Duration::from_secs(3600))?;
            let mut newest = None;
            while let Some(sample) = self.rx.receive()? {
                newest = Some(answer(&sample));
            }
            if let Some(reply) = newest {
                self.send(reply)?;
            }
        }
    }
}

/// A ping of `N` bytes carrying `sequence` in its first eight bytes.
pub fn bytes_ping<const N: usize>(sequence: u64) -> [u8; N] {
    let mut b = [0u8; N];
    b[..8].copy_from_slice(&sequence.to_le_bytes());
    b
}

/// The sequence number in the first eight bytes of a ping or its echo.
pub fn bytes_sequence(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("payload of at least 8 bytes"))
}

/// Unix-domain-socket peer: connects to `path`, then answers each `request`-byte message
/// with a `response`-byte one carrying the same sequence, until the bench hangs up. With
/// `spin`, the socket is non-blocking and reads are retried in a busy loop.
pub fn uds_echo(path: &Path, request: usize, response: usize, spin: bool) -> Result<(), Error> {
    let mut stream = UnixStream::connect(path)?;
    stream.set_nonblocking(spin)?;
    let mut inbox = vec![0u8; request];
    let mut outbox = vec![0u8; response];
    loop {
        match read_full(&mut stream, &mut inbox) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e.into()),
        }
        outbox[..8].copy_from_slice(&inbox[..8]);
        write_full(&mut stream, &outbox)?;
    }
}

/// Runs `step(done)` until `len` bytes are done; `WouldBlock` (a non-blocking socket) is
/// retried in a busy loop; a step of 0 bytes is the peer hanging up.
fn transfer(len: usize, mut step: impl FnMut(usize) -> std::io::Result<usize>) -> std::io::Result<()> {
    let mut done = 0;
    while done < len {
        match step(done) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => done += n,
            Err(e)
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted) =>
            {
                std::hint::spin_loop()
            }
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// `read_exact` that also works on a non-blocking socket.
pub fn read_full(stream: &mut UnixStream, buf: &mut [u8]) -> std::io::Result<()> {
    transfer(buf.len(), |done| stream.read(&mut buf[done..]))
}

/// `write_all` that also works on a non-blocking socket.
pub fn write_full(stream: &mut UnixStream, buf: &[u8]) -> std::io::Result<()> {
    transfer(buf.len(), |done| stream.write(&buf[done..]))
}

/// `count` extra subscribers on the cell's sensor service, one thread and node each, that
/// drain and drop the samples every [`services::POLL_INTERVAL`] (as the planner reads them).
pub fn drain_sensor(prefix: &str, count: usize) -> Result<(), Error> {
    let threads: Vec<_> = (0..count)
        .map(|i| {
            let prefix = prefix.to_string();
            std::thread::spawn(move || -> Result<(), String> {
                let node =
                    services::create_node(&prefix, &format!("sensor-sink{i}")).map_err(|e| e.to_string())?;
                let sub = services::SENSOR.subscriber(&node, &prefix).map_err(|e| e.to_string())?;
                loop {
                    while sub.receive().map_err(|e| format!("{e:?}"))?.is_some() {}
                    std::thread::sleep(services::POLL_INTERVAL);
                }
            })
        })
        .collect();
    for t in threads {
        t.join().map_err(|_| "sensor sink thread panicked")??;
    }
    Ok(())
}

/// Subscribers currently attached to the cell's sensor service.
pub fn sensor_subscribers(node: &Node<ipc::Service>, prefix: &str) -> Result<usize, Error> {
    Ok(services::SENSOR.open(node, prefix)?.dynamic_config().number_of_subscribers())
}
