//! The servo loop: iceoryx2 ports in, the axis in the middle, ports out. Everything is
//! created in [`ServoPorts::open`] and [`Servo::new`]; [`Servo::run`] then allocates nothing
//! of its own (iceoryx2 allocates one small bookkeeping record per published sample), logs
//! nothing and blocks only in the wait for the next sample.
//!
//! Under the lockstep clock the same loop is one participant of the plant's barrier
//! (`plant_sim::barrier`): it greets the plant once, polls for samples instead of blocking
//! (a hand-over costs microseconds, a wake-up ~70 µs), acts on a control request only at
//! the sample that lets it through, and publishes its drive command last, so whoever sees
//! the command also sees the report and status of the same period.

use core::time::Duration;

use cell_runtime::lockstep::{Greeting, PendingRequests, Waiter};
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::*;
use cell_shared::period_order::{self, MotionInput};
use cell_shared::services::{
    self, Listener, Notifier, NumberedPublisher, PortCreateError, PortError, Publisher, Subscriber,
};
use iceoryx2::prelude::*;

use crate::timing::LoopTiming;
use crate::{Axis, AxisOutput};

/// How a period of the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Period {
    Served,
    /// Shutting down, the sensor went silent: nothing left to bring to rest.
    LastOfShutdown,
}

/// Lockstep: how often motion re-publishes its status while the plant holds its clock.
const HELD_STATUS_INTERVAL: Duration = Duration::from_millis(100);

/// Motion's ports, opened through the shared service definitions.
pub struct ServoPorts {
    sensor: Subscriber<SensorSample>,
    drive: Publisher<DriveCommand>,
    impulses: Subscriber<ImpulseCommand>,
    reports: Publisher<ImpulseReport>,
    control: Subscriber<ControlRequest>,
    cycles: Subscriber<CycleEvent>,
    status: NumberedPublisher<MotionStatus>,
    lockstep_ack: Publisher<LockstepAck>,
    sample_arrived: Listener,
    /// Announces each drive command (for a peer that blocks on it: a hardware bridge, the
    /// IPC bench; the lockstep plant polls).
    wake_plant: Notifier,
}

impl ServoPorts {
    pub fn open(node: &Node<ipc::Service>, prefix: &str) -> Result<Self, PortCreateError> {
        use services::*;
        Ok(Self {
            sensor: SENSOR.subscriber(node, prefix)?,
            drive: DRIVE.publisher(node, prefix)?,
            impulses: IMPULSE.subscriber(node, prefix)?,
            reports: IMPULSE_REPORT.publisher(node, prefix)?,
            control: CONTROL.subscriber(node, prefix)?,
            cycles: CYCLE_EVENTS.subscriber(node, prefix)?,
            status: MOTION_STATUS.numbered_publisher(node, prefix)?,
            lockstep_ack: LOCKSTEP_ACK.publisher(node, prefix)?,
            sample_arrived: SENSOR_WAKEUP.listener(node, prefix)?,
            wake_plant: DRIVE_WAKEUP.notifier(node, prefix)?,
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
    /// The cell's prefix: a lockstep wait asks the node registry whether the plant lives.
    prefix: String,
    /// Lockstep: the current wait for a sample.
    waiter: Waiter,
    /// Lockstep: control requests received, not yet let through by the plant.
    pending_requests: PendingRequests,
    /// Lockstep: the plant's process is gone (its requests can no longer be released).
    plant_gone: bool,
    /// Lockstep: how long into a wait for a sample the status is next re-published.
    next_held_status: Duration,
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
            prefix: config.cell.prefix.clone(),
            waiter: Waiter::new(),
            pending_requests: PendingRequests::default(),
            plant_gone: false,
            next_held_status: HELD_STATUS_INTERVAL,
            // A lockstep plant's clock is not wall time: there only a plant the node
            // registry no longer lists has stopped the samples.
            sensor_timeout_ns: if realtime_clock {
                config.motion.sensor_timeout_periods as u64 * period_ns
            } else {
                u64::MAX / 2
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

    /// A counter of the loop's progress (answered samples, and lockstep waits), for a
    /// watchdog outside the loop.
    pub fn progress(&self) -> std::sync::Arc<std::sync::atomic::AtomicU64> {
        self.progress.clone()
    }

    /// Samples this loop has published (each costs iceoryx2 one allocation).
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Asks the loop to bring the slide to rest and return.
    pub fn begin_shutdown(&mut self, ports: &ServoPorts) -> Result<(), PortError> {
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
    ) -> Result<(), PortError> {
        let mut greeting = Greeting::new(LockstepRole::Motion);
        loop {
            if !self.realtime_clock && self.last_sequence.is_none() {
                if let Some(hello) = greeting.due() {
                    ports.lockstep_ack.send_copy(hello)?;
                }
            }
            if !keep_going(self, ports) {
                return Ok(());
            }
            if self.shutting_down && self.axis.at_rest() {
                return self.publish_status(ports);
            }
            self.wait_for_sample(ports, &clock_ns)?;
            let woke_ns = clock_ns();

            // Answer only the newest sample (highest sequence): older ones are periods already
            // missed, and one arriving behind a newer one (repeated, out of order) is refused.
            let mut newest: Option<SensorSample> = None;
            while let Some(sample) = ports.sensor.receive()? {
                match newest {
                    Some(n) if sample.sequence <= n.sequence => self.axis.note_superseded_sample(),
                    _ => newest = Some(*sample),
                }
            }
            if self.take_period(ports, newest.as_ref(), woke_ns, &clock_ns)? == Period::LastOfShutdown {
                return Ok(());
            }
        }
    }

    /// Real time: blocks until a sample is announced, the sensor timeout is due, or a
    /// period has passed. Lockstep: one pause of the current poll (yielding, later sleeping)
    /// and, once a second of waiting, a look whether the plant still exists.
    fn wait_for_sample(&mut self, ports: &ServoPorts, clock_ns: &impl Fn() -> u64) -> Result<(), PortError> {
        if self.realtime_clock {
            let until_timeout = (self.last_sample_ns + self.sensor_timeout_ns).saturating_sub(clock_ns());
            let wait = Duration::from_nanos(until_timeout.clamp(1_000, self.period_ns));
            // A signal (SIGTERM, or any other) only cuts the wait short.
            return ports.sample_arrived.wait(wait);
        }
        self.progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // A held plant sends nothing: the status stays fresh for `status` and for late
        // subscribers (iceoryx2 hands them its history only when the publisher next sends).
        // The planner reads the same state again, which changes nothing.
        if self.waiter.waited() >= self.next_held_status {
            self.next_held_status += HELD_STATUS_INTERVAL;
            self.publish_status(ports)?;
        }
        if !self.plant_gone && self.waiter.liveness_check_due() {
            self.plant_gone = !services::node_alive(&self.prefix, "plant-sim");
        }
        self.waiter.pause();
        Ok(())
    }

    /// One period's inputs in the lockstep order ([`period_order::MOTION`]; the real-time
    /// loop takes them in the same order): supervisor requests, cycle events, impulses, and
    /// the newest sample, answered (or, none for too long, the sensor timeout).
    fn take_period(
        &mut self,
        ports: &ServoPorts,
        sample: Option<&SensorSample>,
        woke_ns: u64,
        clock_ns: &impl Fn() -> u64,
    ) -> Result<Period, PortError> {
        for input in period_order::MOTION {
            match input {
                MotionInput::ReleasedRequest => self.take_requests(ports, sample)?,
                MotionInput::CycleEvents => {
                    while let Some(event) = ports.cycles.receive()? {
                        self.axis.handle_cycle_event(&event);
                    }
                }
                MotionInput::Impulses => {
                    while let Some(cmd) = ports.impulses.receive()? {
                        if let Some(refusal) = self.axis.handle_impulse(&cmd) {
                            self.publish_report(ports, refusal)?;
                        }
                    }
                }
                MotionInput::Sample => match sample {
                    Some(sample) => self.answer(ports, sample, woke_ns, clock_ns)?,
                    None if self.plant_gone
                        || woke_ns.saturating_sub(self.last_sample_ns) >= self.sensor_timeout_ns =>
                    {
                        if let Some(report) = self.axis.on_sensor_timeout() {
                            self.publish_report(ports, report)?;
                        }
                        if self.shutting_down {
                            self.publish_status(ports)?;
                            return Ok(Period::LastOfShutdown); // nothing left to bring to rest
                        }
                        self.last_sample_ns = woke_ns;
                        self.publish_status(ports)?;
                    }
                    None => {}
                },
            }
        }
        Ok(Period::Served)
    }

    /// The control requests of this period. Under the lockstep clock only those `sample`
    /// lets through are read (and none without a sample, unless the plant is gone): each
    /// takes effect at the same simulated instant every run.
    fn take_requests(&mut self, ports: &ServoPorts, sample: Option<&SensorSample>) -> Result<(), PortError> {
        if self.realtime_clock || self.plant_gone {
            while let Some(request) = ports.control.receive()? {
                self.on_control(ports, &request)?;
            }
        } else if let Some(sample) = sample {
            let mut pending = self.pending_requests;
            pending.take_released(
                sample.last_released_request_id,
                || Ok(ports.control.receive()?.map(|r| *r)),
                |request| self.on_control(ports, request),
            )?;
            self.pending_requests = pending;
        }
        Ok(())
    }

    fn on_control(&mut self, ports: &ServoPorts, request: &ControlRequest) -> Result<(), PortError> {
        if ControlKind::from_code(request.kind) == Some(ControlKind::Shutdown) {
            self.begin_shutdown(ports)?;
        }
        self.last_request_result =
            if ControlKind::from_code(request.kind).is_some() { Reason::None } else { Reason::UnknownCode };
        if let Some(report) = self.axis.handle_control(request) {
            self.publish_report(ports, report)?;
        }
        Ok(())
    }

    fn answer(
        &mut self,
        ports: &ServoPorts,
        sample: &SensorSample,
        woke_ns: u64,
        clock_ns: &impl Fn() -> u64,
    ) -> Result<(), PortError> {
        self.last_sample_ns = woke_ns;
        if !self.realtime_clock {
            // A new lockstep wait begins (no clock read in the real-time loop).
            self.waiter = Waiter::new();
            self.next_held_status = HELD_STATUS_INTERVAL;
        }
        self.axis.on_sample(sample, &mut self.out);
        // Report and status before the drive command: a lockstep planner takes the command
        // as motion's word that the period's other messages are out.
        if let Some(report) = self.out.report {
            self.publish_report(ports, report)?;
        }
        if self.axis.status_due(sample.sequence) {
            self.publish_status(ports)?;
        }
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
        self.progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(())
    }

    fn publish_report(&mut self, ports: &ServoPorts, report: ImpulseReport) -> Result<(), PortError> {
        ports.reports.send_copy(report)?;
        self.published += 1;
        Ok(())
    }

    fn publish_status(&mut self, ports: &ServoPorts) -> Result<(), PortError> {
        ports.status.send(self.status())?;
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
