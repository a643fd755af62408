//! `planner`: measures the part's offset from probe runout and plans each strike. Event
//! driven and allowed to be slow in real time: motion never waits for it. Under the
//! lockstep clock it is one participant of the plant's barrier (`plant_sim::barrier`): it
//! reads each sample after motion's answer to it, in the order the in-process lab delivers
//! them (`cell_lab::Lab`), and acknowledges the sample once its decisions are published.

use std::time::{Duration, Instant};

use cell_runtime::daemon::DaemonResult;
use cell_runtime::lockstep::{Greeting, PendingRequests, Waiter};
use cell_runtime::process;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::*;
use cell_shared::period_order::{self, PlannerInput};
use cell_shared::services::{self, NumberedPublisher, PortError, Publisher, Subscriber};
use planner::cycle::{Output, Planner};

const STATUS_INTERVAL: Duration = Duration::from_millis(100);
/// Motion reports every `STATUS_EVERY_PERIODS` servo periods (and each sensor timeout when
/// the plant is gone); this many of its intervals without a status, and at least
/// `MIN_MOTION_SILENCE`, mean motion is dead or stalled.
const MOTION_SILENT_INTERVALS: u32 = 10;
const MIN_MOTION_SILENCE: Duration = Duration::from_secs(2);

fn main() {
    cell_runtime::daemon::run_daemon("planner", "Strike planner of the positioning cell", run)
}

struct Ports {
    sensor: Subscriber<SensorSample>,
    reports: Subscriber<ImpulseReport>,
    control: Subscriber<ControlRequest>,
    motion_status: Subscriber<MotionStatus>,
    impulses: Publisher<ImpulseCommand>,
    events: NumberedPublisher<CycleEvent>,
    status: NumberedPublisher<PlannerStatus>,
}

fn run(config: &CellConfig) -> DaemonResult {
    let prefix = &config.cell.prefix;
    let node = services::create_node(prefix, "planner")?;
    let ports = Ports {
        sensor: services::SENSOR.subscriber(&node, prefix)?,
        reports: services::IMPULSE_REPORT.subscriber(&node, prefix)?,
        control: services::CONTROL.subscriber(&node, prefix)?,
        motion_status: services::MOTION_STATUS.subscriber(&node, prefix)?,
        impulses: services::IMPULSE.publisher(&node, prefix)?,
        events: services::CYCLE_EVENTS.numbered_publisher(&node, prefix)?,
        status: services::PLANNER_STATUS.numbered_publisher(&node, prefix)?,
    };
    let mut planner = Planner::new(config);
    let progress = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    process::spawn_watchdog_feeder(progress.clone());
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %prefix, strategy = ?config.planner.strategy, "planner running");
    let mut cell =
        Cell { ports, planner: &mut planner, out: Vec::with_capacity(16), next_status: Instant::now() };
    if config.cell.clock == ClockMode::Lockstep {
        let drive = services::DRIVE.subscriber(&node, prefix)?;
        let acks = services::LOCKSTEP_ACK.publisher(&node, prefix)?;
        run_lockstep(&mut cell, prefix, &drive, &acks, &progress)?;
    } else {
        run_realtime(&mut cell, config, &progress)?;
    }
    tracing::info!("planner stopped");
    Ok(())
}

/// The planner with its ports and the outputs its inputs drew.
struct Cell<'p> {
    ports: Ports,
    planner: &'p mut Planner,
    out: Vec<Output>,
    next_status: Instant,
}

/// A supervisor request; a shutdown also ends this process's loop.
fn on_control(planner: &mut Planner, out: &mut Vec<Output>, request: &ControlRequest) {
    if ControlKind::from_code(request.kind) == Some(ControlKind::Shutdown) {
        process::request_termination();
    }
    planner.on_control(request, out);
}

impl Cell<'_> {
    fn on_sample(&mut self, sample: &SensorSample) {
        let rejected = self.planner.rejected_samples();
        self.planner.on_sample(sample, &mut self.out);
        if self.planner.rejected_samples() > rejected && rejected.is_multiple_of(1000) {
            tracing::warn!(
                sequence = sample.sequence,
                rejected = rejected + 1,
                "sensor sample ignored: not a valid successor of the last (repeated, stale, mis-stamped or an encoder jump)"
            );
        }
    }

    fn drain_reports(&mut self) -> Result<(), PortError> {
        while let Some(report) = self.ports.reports.receive()? {
            self.planner.on_report(&report, &mut self.out);
        }
        Ok(())
    }

    /// Publishes what the inputs drew: impulses to motion, events to everyone.
    fn publish(&mut self) -> Result<(), PortError> {
        for item in self.out.drain(..) {
            match item {
                Output::Impulse(cmd) => {
                    tracing::info!(
                        strike = cmd.strike_number,
                        velocity_mm_per_min = cmd.strike_velocity_m_per_s * 60_000.0,
                        "strike planned"
                    );
                    self.ports.impulses.send_copy(cmd)?;
                }
                Output::Event(event) => {
                    self.ports.events.send(event)?;
                }
            }
        }
        Ok(())
    }

    fn publish_status_when_due(&mut self) -> Result<(), PortError> {
        if Instant::now() >= self.next_status {
            self.ports.status.send(self.planner.status())?;
            self.next_status = Instant::now() + STATUS_INTERVAL;
        }
        Ok(())
    }
}

/// Real time: polls every input, acts on a decision as soon as it is made.
fn run_realtime(
    cell: &mut Cell,
    config: &CellConfig,
    progress: &std::sync::atomic::AtomicU64,
) -> Result<(), PortError> {
    let mut motion = MotionWatch::new(config);
    while !process::termination_requested() {
        // Motion first: a start request is judged on motion's latest state.
        motion.poll(&cell.ports.motion_status, cell.planner, &mut cell.out)?;
        while let Some(request) = cell.ports.control.receive()? {
            on_control(cell.planner, &mut cell.out, &request);
            cell.next_status = Instant::now(); // its sender waits for the answer
        }
        cell.drain_reports()?;
        while let Some(sample) = cell.ports.sensor.receive()? {
            cell.on_sample(&sample);
            if !cell.out.is_empty() {
                break; // act on a decision before reading further samples
            }
        }
        cell.publish()?;
        cell.publish_status_when_due()?;
        progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        std::thread::sleep(services::POLL_INTERVAL);
    }
    Ok(())
}

/// Lockstep: for each sample, motion's answer first, then the planner's inputs in the
/// lockstep order ([`period_order::PLANNER`]); the decisions are published and the sample
/// acknowledged.
fn run_lockstep(
    cell: &mut Cell,
    prefix: &str,
    drive: &Subscriber<DriveCommand>,
    acks: &Publisher<LockstepAck>,
    progress: &std::sync::atomic::AtomicU64,
) -> Result<(), PortError> {
    let role = LockstepRole::Planner.code();
    let process_id = std::process::id().into();
    let mut greeting = Some(Greeting::new(LockstepRole::Planner));
    let mut samples: Vec<SensorSample> = Vec::with_capacity(8);
    let mut pending = PendingRequests::default();
    let mut motion = LockstepMotion { answered: None, gone: false, periods_since_status: 0 };
    let mut waiter = Waiter::new();
    while !process::termination_requested() {
        progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        cell.publish_status_when_due()?;
        while let Some(sample) = cell.ports.sensor.receive()? {
            samples.push(*sample);
        }
        // The newest sample is the period's (a faulty stream may repeat an older one behind it).
        let Some(&SensorSample { sequence: newest, .. }) = samples.iter().max_by_key(|s| s.sequence) else {
            if let Some(hello) = greeting.as_mut().and_then(Greeting::due) {
                acks.send_copy(hello)?;
            }
            waiter.pause();
            continue;
        };
        greeting = None;
        waiter = Waiter::new();
        motion.await_answer(prefix, drive, newest)?;
        let mut answered = false;
        for input in period_order::PLANNER {
            match input {
                PlannerInput::MotionStatus => {
                    let periods = samples.len() as u64;
                    motion.poll_status(&cell.ports.motion_status, cell.planner, &mut cell.out, periods)?;
                }
                PlannerInput::ReleasedRequests => {
                    let control = &cell.ports.control;
                    let mut take = |request: &ControlRequest| {
                        on_control(cell.planner, &mut cell.out, request);
                        answered = true;
                        Ok(())
                    };
                    // Each sample lets one request through: every sample's, in the plant's order.
                    let mut releases: Vec<(u64, u64)> =
                        samples.iter().map(|s| (s.sequence, s.last_released_request_id)).collect();
                    releases.sort_unstable();
                    for (_, released) in releases {
                        pending.take_released(released, || Ok(control.receive()?.map(|r| *r)), &mut take)?;
                    }
                }
                PlannerInput::Reports => cell.drain_reports()?,
                PlannerInput::Samples => {
                    for sample in samples.drain(..) {
                        cell.on_sample(&sample);
                    }
                }
            }
        }
        cell.publish()?;
        if answered {
            cell.next_status = Instant::now(); // its sender waits for the answer
            cell.publish_status_when_due()?;
        }
        let idle = cell.planner.phase() == PlannerPhase::Idle;
        let flags = if idle { PLANNER_IDLE } else { 0 };
        acks.send_copy(LockstepAck { answers_sequence: newest, role, flags, process_id })?;
    }
    Ok(())
}

/// Motion as the lockstep planner follows it: its answer to each sample, and its status
/// (silence counted in samples: the plant's clock, not the wall's).
struct LockstepMotion {
    answered: Option<u64>,
    /// The node registry no longer lists motion: samples are taken without its answer.
    gone: bool,
    periods_since_status: u64,
}

impl LockstepMotion {
    /// Waits for motion's drive command to `sequence` (it is published after motion's report
    /// and status of that period). A stopped motion pauses the wait; a dead one ends it.
    fn await_answer(
        &mut self,
        prefix: &str,
        drive: &Subscriber<DriveCommand>,
        sequence: u64,
    ) -> Result<(), PortError> {
        let mut waiter = Waiter::new();
        let mut noted = false;
        loop {
            while let Some(cmd) = drive.receive()? {
                // The newest answered (motion also answers a stale sample a faulty stream
                // repeats behind a newer one).
                self.answered = self.answered.max(Some(cmd.answers_sequence));
                self.gone = false;
            }
            if self.gone || self.answered.is_some_and(|a| a >= sequence) || process::termination_requested() {
                return Ok(());
            }
            if waiter.waited() > Duration::from_secs(5) && !noted {
                noted = true;
                tracing::warn!(
                    sequence,
                    last_answered = ?self.answered,
                    "lockstep: the planner waits for motion's answer to a sample (motion stopped or stalled?)"
                );
            }
            if waiter.liveness_check_due() && !services::node_alive(prefix, "motion") {
                tracing::warn!("lockstep: motion is gone; samples are taken without its answer");
                self.gone = true;
            }
            waiter.pause();
        }
    }

    fn poll_status(
        &mut self,
        sub: &Subscriber<MotionStatus>,
        planner: &mut Planner,
        out: &mut Vec<Output>,
        periods: u64,
    ) -> Result<(), PortError> {
        let was_silent = self.silent();
        self.periods_since_status += periods;
        while let Some(m) = sub.receive()? {
            planner.on_motion_status(&m, out);
            self.periods_since_status = 0;
        }
        let silent = self.silent();
        if silent != was_silent {
            motion_silence_changed(silent, planner, out);
        }
        Ok(())
    }

    fn silent(&self) -> bool {
        self.periods_since_status > MOTION_SILENT_INTERVALS as u64 * services::STATUS_EVERY_PERIODS
    }
}

/// Motion's status stopped arriving (`silent`) or came back: logged, and told the planner.
fn motion_silence_changed(silent: bool, planner: &mut Planner, out: &mut Vec<Output>) {
    if silent {
        tracing::warn!("motion stopped reporting its status: cycle ended, none starts until it reports");
    } else {
        tracing::info!("motion reports again");
    }
    planner.set_motion_silent(silent, out);
}

/// Motion's status as the real-time planner follows it: its state, and whether it stopped
/// arriving.
struct MotionWatch {
    heard: Instant,
    silent: bool,
    limit: Duration,
}

impl MotionWatch {
    fn new(config: &CellConfig) -> Self {
        let interval =
            Duration::from_secs_f64(services::STATUS_EVERY_PERIODS as f64 * config.servo_period_s());
        Self {
            heard: Instant::now(),
            silent: false,
            limit: (interval * MOTION_SILENT_INTERVALS).max(MIN_MOTION_SILENCE),
        }
    }

    fn poll(
        &mut self,
        sub: &Subscriber<MotionStatus>,
        planner: &mut Planner,
        out: &mut Vec<Output>,
    ) -> Result<(), PortError> {
        while let Some(m) = sub.receive()? {
            planner.on_motion_status(&m, out);
            self.heard = Instant::now();
        }
        let silent = self.heard.elapsed() > self.limit;
        if silent != self.silent {
            self.silent = silent;
            motion_silence_changed(silent, planner, out);
        }
        Ok(())
    }
}
