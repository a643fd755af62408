//! `motion`: the hard servo loop. Wakes on each sensor sample, answers it with a drive
//! command, executes impulse commands and refuses bad ones. Everything it needs is created
//! before the loop; inside the loop there is no allocation beyond iceoryx2's per-sample
//! bookkeeping, no logging and no blocking call other than the wait for the next sample.

use std::time::Duration;

use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::daemon::DaemonResult;
use cell_shared::messages::{ControlKind, ControlRequest};
use cell_shared::realtime;
use cell_shared::{process, services};
use iceoryx2::port::listener::ListenerWaitError;
use motion::{Axis, AxisOutput};

const STATUS_EVERY_PERIODS: u64 = 100;

fn main() {
    cell_shared::daemon::run_daemon("motion", "Servo loop of the positioning cell (slide and table)", run)
}

fn run(config: &CellConfig) -> DaemonResult {
    let prefix = &config.cell.prefix;
    let node = services::create_node(prefix, "motion")?;
    let sensor = services::SENSOR.open(&node, prefix)?.subscriber_builder().create()?;
    let drive = services::DRIVE.open(&node, prefix)?.publisher_builder().create()?;
    let impulses = services::IMPULSE.open(&node, prefix)?.subscriber_builder().create()?;
    let reports = services::IMPULSE_REPORT.open(&node, prefix)?.publisher_builder().create()?;
    let control = services::CONTROL.open(&node, prefix)?.subscriber_builder().create()?;
    let cycles = services::CYCLE_EVENTS.open(&node, prefix)?.subscriber_builder().create()?;
    let status = services::MOTION_STATUS.open(&node, prefix)?.publisher_builder().create()?;
    let sample_arrived = services::SENSOR_WAKEUP.open(&node, prefix)?.listener_builder().create()?;
    let wake_plant = services::DRIVE_WAKEUP.open(&node, prefix)?.notifier_builder().create()?;

    let rt = realtime::apply_unless_lockstep(config, config.motion.realtime_priority, config.motion.cpu);
    if rt.missing.is_empty() {
        tracing::info!(pinned_cpu = ?rt.pinned_cpu, "servo thread is real-time (SCHED_FIFO)");
    } else {
        for missing in &rt.missing {
            tracing::warn!(realtime = rt.realtime(), "real-time set-up incomplete: {missing}");
        }
    }

    let period_ns = (config.servo_period_s() * 1e9) as u64;
    // A lockstep plant's clock is not wall time: only a long silence means it is gone.
    let sensor_timeout_ns = match config.cell.clock {
        ClockMode::Realtime => config.motion.sensor_timeout_periods as u64 * period_ns,
        ClockMode::Lockstep => 1_000_000_000,
    };
    let wait = Duration::from_nanos(period_ns);
    let mut axis = Axis::new(config);
    let mut out = AxisOutput::default();
    let mut last_sample_ns = process::monotonic_ns();
    let mut shutting_down = false;
    tracing::info!(prefix = %prefix, rate_hz = config.cell.servo_rate_hz, "motion running");

    loop {
        if process::termination_requested() && !shutting_down {
            shutting_down = true;
            let stop = ControlRequest { kind: ControlKind::Shutdown.code(), ..Default::default() };
            if let Some(report) = axis.handle_control(&stop) {
                reports.send_copy(report)?;
            }
        }
        if shutting_down && axis.at_rest() {
            break;
        }

        match sample_arrived.timed_wait(|_| {}, wait) {
            // A signal (SIGTERM, or any other) only cuts the wait short.
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(e.into()),
        }

        while let Some(request) = control.receive()? {
            if ControlKind::from_code(request.kind) == Some(ControlKind::Shutdown) {
                process::request_termination();
            }
            if let Some(report) = axis.handle_control(&request) {
                reports.send_copy(report)?;
            }
        }
        while let Some(event) = cycles.receive()? {
            axis.handle_cycle_event(&event);
        }
        while let Some(cmd) = impulses.receive()? {
            if let Some(refusal) = axis.handle_impulse(&cmd) {
                reports.send_copy(refusal)?;
            }
        }

        // Answer only the newest sample: older ones are periods already missed.
        let mut newest = None;
        while let Some(sample) = sensor.receive()? {
            newest = Some(*sample);
        }
        let now_ns = process::monotonic_ns();
        match newest {
            Some(sample) => {
                last_sample_ns = now_ns;
                axis.on_sample(&sample, &mut out);
                drive.send_copy(out.drive)?;
                wake_plant.notify()?;
                if let Some(report) = out.report {
                    reports.send_copy(report)?;
                }
                if sample.sequence % STATUS_EVERY_PERIODS == 0 {
                    status.send_copy(axis.status(rt.realtime()))?;
                }
            }
            None if now_ns - last_sample_ns > sensor_timeout_ns => {
                if let Some(report) = axis.on_sensor_timeout() {
                    reports.send_copy(report)?;
                }
                if shutting_down {
                    break; // nothing left to bring to rest
                }
                last_sample_ns = now_ns;
                status.send_copy(axis.status(rt.realtime()))?;
            }
            None => {}
        }
    }
    status.send_copy(axis.status(rt.realtime()))?;
    tracing::info!(state = %axis.state(), "motion stopped");
    Ok(())
}
