//! Every service of the cell, defined once: name (under the cell's prefix), payload type and
//! QoS. All processes open services through these definitions, so their settings can never
//! disagree (iceoryx2 refuses to open a service whose settings differ from its creator's).

use core::fmt::Debug;
use core::marker::PhantomData;
use core::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::messages::*;

mod numbered;
mod open_error;
mod port_error;
mod ports;
pub use numbered::{Numbered, NumberedPublisher};
pub use open_error::OpenError;
pub use port_error::PortCreateError;
pub use ports::{Listener, Notifier, PortError, Publisher, Subscriber};

/// Publish-subscribe QoS of one topic.
#[derive(Debug, Clone, Copy)]
pub struct Qos {
    /// Samples a late-joining subscriber receives.
    pub history: usize,
    /// Samples a subscriber can hold before the oldest is overwritten (safe overflow).
    pub buffer: usize,
    pub max_publishers: usize,
    pub max_subscribers: usize,
}

/// A typed publish-subscribe service of the cell.
pub struct Topic<T> {
    pub suffix: &'static str,
    pub qos: Qos,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    const fn new(suffix: &'static str, qos: Qos) -> Self {
        Self { suffix, qos, _payload: PhantomData }
    }
}

/// An event service, used to wake a process when a sample was published.
pub struct Wakeup {
    pub suffix: &'static str,
}

const STREAM: Qos = Qos { history: 0, buffer: 16, max_publishers: 2, max_subscribers: 8 };
const STATUS: Qos = Qos { history: 1, buffer: 4, max_publishers: 2, max_subscribers: 16 };

/// Plant → motion, planner: one sample per servo period. The planner needs a whole table
/// revolution buffered when it runs behind (lockstep runs faster than real time).
pub const SENSOR: Topic<SensorSample> =
    Topic::new("sensor", Qos { history: 0, buffer: 8192, max_publishers: 1, max_subscribers: 8 });
/// Motion → plant (and the supervisor's recorder, which reads in bursts: a deep buffer).
pub const DRIVE: Topic<DriveCommand> =
    Topic::new("drive", Qos { history: 0, buffer: 8192, max_publishers: 2, max_subscribers: 8 });
/// Planner → motion.
pub const IMPULSE: Topic<ImpulseCommand> = Topic::new("impulse", STREAM);
/// Motion → planner.
pub const IMPULSE_REPORT: Topic<ImpulseReport> = Topic::new("impulse-report", STREAM);
/// Supervisor CLIs → motion, planner.
pub const CONTROL: Topic<ControlRequest> =
    Topic::new("control", Qos { history: 0, buffer: 16, max_publishers: 8, max_subscribers: 8 });
/// Planner → supervisor, motion: the cycle's story (motion accepts impulses only for the
/// cycle the planner announced).
pub const CYCLE_EVENTS: Topic<CycleEvent> =
    Topic::new("cycle-events", Qos { history: 4, buffer: 256, max_publishers: 1, max_subscribers: 8 });
/// Motion, planner → plant, lockstep only: the barrier that keeps simulated time from
/// running ahead of a participant.
pub const LOCKSTEP_ACK: Topic<LockstepAck> =
    Topic::new("lockstep-ack", Qos { history: 0, buffer: 64, max_publishers: 4, max_subscribers: 4 });
pub const MOTION_STATUS: Topic<MotionStatus> = Topic::new("status/motion", STATUS);
pub const PLANNER_STATUS: Topic<PlannerStatus> = Topic::new("status/planner", STATUS);
pub const PLANT_STATUS: Topic<PlantStatus> = Topic::new("status/plant-sim", STATUS);
pub const RECORDER_STATUS: Topic<RecorderStatus> = Topic::new("status/recorder", STATUS);
/// Plant → supervisor, tests. Simulation only. The recorder reads it in bursts and may be
/// stalled (descheduled, stopped): 8 s of samples at 1 kHz buffered, as for the sensor.
pub const GROUND_TRUTH: Topic<GroundTruth> =
    Topic::new("ground-truth", Qos { history: 1, buffer: 8192, max_publishers: 1, max_subscribers: 8 });

/// Plant notifies after each sensor sample (motion waits on it).
pub const SENSOR_WAKEUP: Wakeup = Wakeup { suffix: "sensor-wakeup" };
/// Motion notifies after each drive command, for a peer that blocks on it (a hardware
/// bridge, the IPC bench); the lockstep plant polls for its answers instead.
pub const DRIVE_WAKEUP: Wakeup = Wakeup { suffix: "drive-wakeup" };

/// Plant and motion publish their status every this many servo periods.
pub const STATUS_EVERY_PERIODS: u64 = 100;

/// Full service name under a cell prefix.
pub fn service_name(prefix: &str, suffix: &str) -> String {
    format!("{prefix}/{suffix}")
}

impl<T: Debug + ZeroCopySend + 'static> Topic<T> {
    pub fn open(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<PubSubFactory<ipc::Service, T, ()>, OpenError> {
        let service = service_name(prefix, self.suffix);
        let name: ServiceName = service.as_str().try_into().map_err(|source| OpenError::ServiceName {
            prefix: prefix.into(),
            service: service.clone(),
            source,
        })?;
        node.service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .history_size(self.qos.history)
            .subscriber_max_buffer_size(self.qos.buffer)
            .max_publishers(self.qos.max_publishers)
            .max_subscribers(self.qos.max_subscribers)
            .max_nodes(16)
            .open_or_create()
            .map_err(|source| OpenError::Topic { prefix: prefix.into(), service, source })
    }

    fn build_subscriber(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<Subscriber<T>, PortCreateError> {
        let port = self.suffix;
        self.open(node, prefix)?
            .subscriber_builder()
            .create()
            .map(|inner| Subscriber::new(inner, port))
            .map_err(|source| PortCreateError::Subscriber { port, source })
    }

    fn build_publisher(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<Publisher<T>, PortCreateError> {
        let port = self.suffix;
        self.open(node, prefix)?
            .publisher_builder()
            .create()
            .map(|inner| Publisher::new(inner, port))
            .map_err(|source| PortCreateError::Publisher { port, source })
    }
}

/// The payload of one of the cell's topics, whose ports are built in this crate, once per
/// type. iceoryx2's service and port builders are generic over the payload, and a crate
/// that called them compiled a copy of its own (~80 % of the 225 000 lines of LLVM IR of
/// one small test binary; the planner's `main` took 33 s of release build, 6 s after);
/// these impls are not generic, so the crates using them only link this one.
pub trait Payload: Debug + ZeroCopySend + Sized + 'static {
    fn create_subscriber(
        topic: &Topic<Self>,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<Subscriber<Self>, PortCreateError>;
    fn create_publisher(
        topic: &Topic<Self>,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<Publisher<Self>, PortCreateError>;
}

macro_rules! payloads {
    ($($t:ty),* $(,)?) => {$(
        impl Payload for $t {
            #[inline(never)]
            fn create_subscriber(
                topic: &Topic<Self>,
                node: &Node<ipc::Service>,
                prefix: &str,
            ) -> Result<Subscriber<Self>, PortCreateError> {
                topic.build_subscriber(node, prefix)
            }
            #[inline(never)]
            fn create_publisher(
                topic: &Topic<Self>,
                node: &Node<ipc::Service>,
                prefix: &str,
            ) -> Result<Publisher<Self>, PortCreateError> {
                topic.build_publisher(node, prefix)
            }
        }
    )*};
}
payloads!(
    SensorSample,
    DriveCommand,
    ImpulseCommand,
    ImpulseReport,
    ControlRequest,
    CycleEvent,
    LockstepAck,
    MotionStatus,
    PlannerStatus,
    PlantStatus,
    RecorderStatus,
    GroundTruth,
);

impl<T: Payload> Topic<T> {
    /// A subscriber on this topic, the service opened (or created) first.
    pub fn subscriber(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<Subscriber<T>, PortCreateError> {
        T::create_subscriber(self, node, prefix)
    }

    /// A publisher on this topic, the service opened (or created) first.
    pub fn publisher(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<Publisher<T>, PortCreateError> {
        T::create_publisher(self, node, prefix)
    }
}

impl<T: Payload + Numbered> Topic<T> {
    /// A publisher that numbers what it sends (see [`NumberedPublisher`]).
    pub fn numbered_publisher(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<NumberedPublisher<T>, PortCreateError> {
        Ok(NumberedPublisher::new(self.publisher(node, prefix)?))
    }
}

impl Wakeup {
    /// A listener for this wake-up, the service opened (or created) first.
    pub fn listener(&self, node: &Node<ipc::Service>, prefix: &str) -> Result<Listener, PortCreateError> {
        let port = self.suffix;
        self.open(node, prefix)?
            .listener_builder()
            .create()
            .map(|inner| Listener::new(inner, port))
            .map_err(|source| PortCreateError::Listener { port, source })
    }

    /// A notifier of this wake-up, the service opened (or created) first.
    pub fn notifier(&self, node: &Node<ipc::Service>, prefix: &str) -> Result<Notifier, PortCreateError> {
        let port = self.suffix;
        self.open(node, prefix)?
            .notifier_builder()
            .create()
            .map(|inner| Notifier::new(inner, port))
            .map_err(|source| PortCreateError::Notifier { port, source })
    }

    pub fn open(
        &self,
        node: &Node<ipc::Service>,
        prefix: &str,
    ) -> Result<EventFactory<ipc::Service>, OpenError> {
        let service = service_name(prefix, self.suffix);
        let name: ServiceName = service.as_str().try_into().map_err(|source| OpenError::ServiceName {
            prefix: prefix.into(),
            service: service.clone(),
            source,
        })?;
        node.service_builder(&name)
            .event()
            .max_notifiers(2)
            .max_listeners(4)
            .max_nodes(16)
            .open_or_create()
            .map_err(|source| OpenError::Wakeup { prefix: prefix.into(), service, source })
    }
}

/// Creates the process's node, `<prefix>/<role>`. Signal handling stays ours
/// (see `cell_runtime::process`), so iceoryx2 installs no handlers.
pub fn create_node(prefix: &str, role: &str) -> Result<Node<ipc::Service>, OpenError> {
    let node = format!("{prefix}/{role}");
    let name: NodeName = node.as_str().try_into().map_err(|source| OpenError::NodeName {
        prefix: prefix.into(),
        node: node.clone(),
        source,
    })?;
    NodeBuilder::new()
        .name(&name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|source| OpenError::Node { prefix: prefix.into(), node, source })
}

/// A node of this cell as seen in iceoryx2's node registry.
#[derive(Debug, Clone)]
pub struct NodeEntry {
    pub role: String,
    pub process_id: i32,
    pub alive: bool,
}

/// Lists the nodes of one cell prefix, dead ones included. Nothing is removed: removing a
/// dead node's stale resources while the cell runs stalls the servo of the live processes
/// connected to it (seen: 60–140 ms of motion after a killed planner, past the drive's
/// watchdog), so only [`remove_dead_nodes`] does that, where the cell is not servoing.
pub fn list_cell_nodes(prefix: &str) -> Vec<NodeEntry> {
    visit_cell_nodes(prefix, false)
}

/// Removes the stale resources of the prefix's dead nodes (a crashed run never blocks the
/// next one); returns the nodes seen. Call it before the daemons start and after they stop.
pub fn remove_dead_nodes(prefix: &str) -> Vec<NodeEntry> {
    visit_cell_nodes(prefix, true)
}

fn visit_cell_nodes(prefix: &str, remove_dead: bool) -> Vec<NodeEntry> {
    let mut entries = Vec::new();
    let config = Config::global_config();
    let node_prefix = format!("{prefix}/");
    let _ = Node::<ipc::Service>::list(config, |state| {
        let (view_details, alive) = match &state {
            NodeState::Alive(view) => (view.details().clone(), true),
            NodeState::Dead(view) => (view.details().clone(), false),
            _ => return CallbackProgression::Continue,
        };
        if let Some(details) = view_details {
            if let Some(role) = details.name().as_str().strip_prefix(&node_prefix) {
                entries.push(NodeEntry {
                    role: role.to_string(),
                    process_id: details.process_id().value(),
                    alive,
                });
                if let (NodeState::Dead(view), true) = (state, remove_dead) {
                    let _ = view.try_remove_stale_resources();
                }
            }
        }
        CallbackProgression::Continue
    });
    entries
}

/// Lockstep: a wait for a participant longer than this asks the node registry whether it
/// is still alive (a stopped process pauses simulated time; only a dead one is stepped past).
pub const LIVENESS_CHECK_INTERVAL: Duration = Duration::from_secs(1);

/// Lockstep: periods the servo gets to settle after start-up or a request before the plant
/// holds its clock for the next one (the in-process lab starts its cycles there too).
pub const SETTLE_PERIODS: u64 = 20;

/// Whether the node `<prefix>/<role>` is alive on the registry.
pub fn node_alive(prefix: &str, role: &str) -> bool {
    list_cell_nodes(prefix).iter().any(|n| n.role == role && n.alive)
}

/// How long daemons sleep between polls of slow (non-servo) inputs.
pub const POLL_INTERVAL: Duration = Duration::from_millis(2);
