//! The servo loop: iceoryx2 ports in, the axis in the middle, ports out. Everything is
//! created in [`ServoPorts::open`] and [`Servo::new`]; [`Servo::run`] then allocates nothing
//! of its own (iceoryx2 allocates one small bookkeeping record per published sample), logs
//! nothing and blocks only in the wait for the next sample.

use core::time::Duration;

use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::*;
use cell_shared::services;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::timing::LoopTiming;
use crate::{Axis, AxisOutput};

type Pub<T> = Publisher<ipc::Service, T, ()>;
type Sub<T> = Subscriber<ipc::Service, T, ()>;
pub type ServoError = Box<dyn std::error::Error>;

/// Motion's ports, opened through the shared service definitions.
pub struct ServoPorts {
    sensor: Sub<SensorSample>,
    drive: Pub<DriveCommand>,
    impulses: Sub<ImpulseCommand>,
    reports: Pub<ImpulseReport>,
    control: Sub<ControlRequest>,
    cycles: Sub<CycleEvent>,
    status: Pub<MotionStatus>,
    sample_arrived: Listener<ipc::Service>,
    wake_plant: Notifier<ipc::Service>,
}

impl ServoPorts {
    pub fn open(node: &Node<ipc::Service>, prefix: &str) -> Result<Self, ServoError> {
        use services::*;
        Ok(Self {
            sensor: SENSOR.open(node, prefix)?.subscriber_builder().create()?,
            drive: DRIVE.open(node, prefix)?.publisher_builder().create()?,
            impulses: IMPULSE.open(node, prefix)?.subscriber_builder().create()?,
            reports: IMPULSE_REPORT.open(node, prefix)?.publisher_builder().create()?,
            control: CONTROL.open(node, prefix)?.subscriber_builder().create()?,
            cycles: CYCLE_EVENTS.open(node, prefix)?.subscriber_builder().create()?,
            status: MOTION_STATUS.open(node, prefix)?.publisher_builder().create()?,
            sample_arrived: SENSOR_WAKEUP.open(node, prefix)?.listener_builder().create()?,
            wake_plant: DRIVE_WAKEUP.open(node, prefix)?.notifier_builder().create()?,
        })
    }
}

/// How the servo thread's real-time set-up turned out (reported in status).
#[derive(Debug, Clone, Copy, Default)]
pub struct RealtimeState {
    pub fifo: bool,
    pub missing_bits: u32,
}

pub struct Servo {
    axis: Axis,
    out: AxisOutput,
    timing: LoopTiming,
    rt: RealtimeState,
    period_ns: u64,
    realtime_clock: bool,
    sensor_timeout_ns: u64,
    last_sample_ns: u64,
    last_sequence: Option<u64>,
    shutting_down: bool,
    published: u64,
    last_request_result: Reason,
    /// Answered samples, shared with the watchdog feeder (a plain atomic store per period).
    progress: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl Servo {
    pub fn new(config: &CellConfig, rt: RealtimeState, now_ns: u64) -> Self {
        let period_ns = (config.servo_period_s() * 1e9) as u64;
        let realtime_clock = config.cell.clock == ClockMode::Realtime;
        Self {
            axis: Axis::new(config),
            out: AxisOutput::default(),
            timing: LoopTiming::default(),
            rt,
            period_ns,
            realtime_clock,
            // A lockstep plant's clock is not wall time: only a long silence means it is gone.
            sensor_timeout_ns: if realtime_clock {
                config.motion.sensor_timeout_periods as u64 * period_ns
            } else {
                1_000_000_000
            },
            last_sample_ns: now_ns,
            last_sequence: None,
            shutting_down: false,
            published: 0,
            last_request_result: Reason::None,
            progress: Default::default(),
        }
    }

    pub fn axis(&self) -> &Axis {
        &self.axis
    }

    pub fn timing(&self) -> &LoopTiming {
        &self.timing
    }

    /// A counter of answered samples, for a watchdog outside the loop.
    pub fn progress(&self) -> std::sync::Arc<std::sync::atomic::AtomicU64> {
        self.progress.clone()
    }

    /// Samples this loop has published (each costs iceoryx2 one allocation).
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Asks the loop to bring the slide to rest and return.
    pub fn begin_shutdown(&mut self, ports: &ServoPorts) -> Result<(), ServoError> {
        if !self.shutting_down {
            self.shutting_down = true;
            let stop = ControlRequest { kind: ControlKind::Shutdown.code(), ..Default::default() };
            if let Some(report) = self.axis.handle_control(&stop) {
                self.publish_report(ports, report)?;
            }
        }
        Ok(())
    }

    /// Runs until `keep_going` returns false (checked every iteration), or until a shutdown
    /// (`begin_shutdown`, or a shutdown request) has brought the slide to rest.
    pub fn run(
        &mut self,
        ports: &ServoPorts,
        clock_ns: impl Fn() -> u64,
        mut keep_going: impl FnMut(&mut Self, &ServoPorts) -> bool,
    ) -> Result<(), ServoError> {
        loop {
            if !keep_going(self, ports) {
                return Ok(());
            }
            if self.shutting_down && self.axis.at_rest() {
                return self.publish_status(ports);
            }
            let now = clock_ns();
            let until_timeout = (self.last_sample_ns + self.sensor_timeout_ns).saturating_sub(now);
            let wait = Duration::from_nanos(until_timeout.clamp(1_000, self.period_ns));
            match ports.sample_arrived.timed_wait(|_| {}, wait) {
                // A signal (SIGTERM, or any other) only cuts the wait short.
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(e.into()),
            }
            let woke_ns = clock_ns();
            self.drain_commands(ports)?;

            // Answer only the newest sample (highest sequence): older ones are periods already
            // missed, and one arriving behind a newer one (repeated, out of order) is refused.
            let mut newest: Option<SensorSample> = None;
            while let Some(sample) = ports.sensor.receive()? {
                match newest {
                    Some(n) if sample.sequence <= n.sequence => self.axis.note_superseded_sample(),
                    _ => newest = Some(*sample),
                }
            }
            match newest {
                Some(sample) => self.answer(ports, &sample, woke_ns, &clock_ns)?,
                None if woke_ns.saturating_sub(self.last_sample_ns) >= self.sensor_timeout_ns => {
                    if let Some(report) = self.axis.on_sensor_timeout() {
                        self.publish_report(ports, report)?;
                    }
                    if self.shutting_down {
                        return self.publish_status(ports); // nothing left to bring to rest
                    }
                    self.last_sample_ns = woke_ns;
                    self.publish_status(ports)?;
                }
                None => {}
            }
        }
    }

    fn drain_commands(&mut self, ports: &ServoPorts) -> Result<(), ServoError> {
        while let Some(request) = ports.control.receive()? {
            if ControlKind::from_code(request.kind) == Some(ControlKind::Shutdown) {
                self.begin_shutdown(ports)?;
            }
            self.last_request_result = if ControlKind::from_code(request.kind).is_some() {
                Reason::None
            } else {
                Reason::UnknownCode
            };
            if let Some(report) = self.axis.handle_control(&request) {
                self.publish_report(ports, report)?;
            }
        }
        while let Some(event) = ports.cycles.receive()? {
            self.axis.handle_cycle_event(&event);
        }
        while let Some(cmd) = ports.impulses.receive()? {
            if let Some(refusal) = self.axis.handle_impulse(&cmd) {
                self.publish_report(ports, refusal)?;
            }
        }
        Ok(())
    }

    fn answer(
        &mut self,
        ports: &ServoPorts,
        sample: &SensorSample,
        woke_ns: u64,
        clock_ns: &impl Fn() -> u64,
    ) -> Result<(), ServoError> {
        self.last_sample_ns = woke_ns;
        self.axis.on_sample(sample, &mut self.out);
        ports.drive.send_copy(self.out.drive)?;
        ports.wake_plant.notify()?;
        self.published += 1;
        let sent_ns = clock_ns();
        let skipped = match self.last_sequence {
            Some(last) if sample.sequence > last => sample.sequence - last - 1,
            _ => 0,
        };
        self.last_sequence = Some(sample.sequence);
        self.timing.record(
            sample.published_ns,
            woke_ns,
            sent_ns,
            self.period_ns,
            skipped,
            self.realtime_clock,
        );
        self.progress.store(self.timing.latency.count(), std::sync::atomic::Ordering::Relaxed);
        if let Some(report) = self.out.report {
            self.publish_report(ports, report)?;
        }
        if sample.sequence.is_multiple_of(services::STATUS_EVERY_PERIODS) {
            self.publish_status(ports)?;
        }
        Ok(())
    }

    fn publish_report(&mut self, ports: &ServoPorts, report: ImpulseReport) -> Result<(), ServoError> {
        ports.reports.send_copy(report)?;
        self.published += 1;
        Ok(())
    }

    fn publish_status(&mut self, ports: &ServoPorts) -> Result<(), ServoError> {
        ports.status.send_copy(self.status())?;
        self.published += 1;
        Ok(())
    }

    pub fn status(&self) -> MotionStatus {
        let mut s = self.axis.status(self.rt.fifo);
        let wake = self.timing.wake_lateness.summary();
        let latency = self.timing.latency.summary();
        s.realtime_missing = self.rt.missing_bits;
        s.last_request_result = self.last_request_result.code();
        s.missed_periods = self.timing.missed_periods;
        s.overruns = self.timing.overruns;
        s.wake_p50_ns = wake.p50_ns;
        s.wake_p99_ns = wake.p99_ns;
        s.wake_p999_ns = wake.p999_ns;
        s.wake_max_ns = wake.max_ns;
        s.latency_p50_ns = latency.p50_ns;
        s.latency_p99_ns = latency.p99_ns;
        s.latency_p999_ns = latency.p999_ns;
        s.latency_max_ns = latency.max_ns;
        s
    }
}
