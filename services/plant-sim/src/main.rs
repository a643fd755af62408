//! `plant-sim`: the simulated cell behind the same services a hardware bridge would offer.
//! Publishes one sensor sample per servo period and applies the drive command that answers
//! it; in `realtime` the period is wall-clock time, in `lockstep` the plant advances as soon
//! as the command arrives.

use std::time::Duration;

use cell_runtime::daemon::DaemonResult;
use cell_runtime::process;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::DriveCommand;
use cell_shared::services;
use iceoryx2::port::listener::ListenerWaitError;
use plant_sim::runner::{Pacer, Runner};
use plant_sim::PlantInputs;

fn main() {
    cell_runtime::daemon::run_daemon(
        "plant-sim",
        "Simulated positioning cell (slide, table, part, probe)",
        run,
    )
}

fn run(config: &CellConfig) -> DaemonResult {
    let prefix = &config.cell.prefix;
    let node = services::create_node(prefix, "plant-sim")?;
    let sensor = services::SENSOR.open(&node, prefix)?.publisher_builder().create()?;
    let truth = services::GROUND_TRUTH.open(&node, prefix)?.publisher_builder().create()?;
    let status = services::PLANT_STATUS.open(&node, prefix)?.publisher_builder().create()?;
    let drive = services::DRIVE.open(&node, prefix)?.subscriber_builder().create()?;
    let control = services::CONTROL.open(&node, prefix)?.subscriber_builder().create()?;
    let wake_motion = services::SENSOR_WAKEUP.open(&node, prefix)?.notifier_builder().create()?;
    let drive_arrived = services::DRIVE_WAKEUP.open(&node, prefix)?.listener_builder().create()?;

    let rt = cell_runtime::realtime::apply_unless_lockstep(config, config.plant.realtime_priority, -1);
    for missing in &rt.missing {
        tracing::warn!("real-time set-up incomplete: {missing}");
    }
    let lockstep = config.cell.clock == ClockMode::Lockstep;
    let period_ns = (config.servo_period_s() * 1e9).round() as u64;
    let lockstep_timeout = Duration::from_millis(config.plant.lockstep_timeout_ms as u64);
    let mut runner = Runner::new(config, std::process::id());
    let mut pacer = Pacer::new(period_ns, process::monotonic_ns());
    let progress = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    process::spawn_watchdog_feeder(progress.clone());
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %prefix, lockstep, rate_hz = config.cell.servo_rate_hz, "plant-sim running");

    while !process::termination_requested() {
        while let Some(request) = control.receive()? {
            runner.on_control(&request);
        }
        for sample in runner.begin_period(process::monotonic_ns) {
            sensor.send_copy(*sample)?;
        }
        wake_motion.notify()?;
        truth.send_copy(runner.publish_ground_truth())?;

        let sequence = runner.awaited_sequence();
        let mut answer = latest_answer(&drive, sequence)?;
        if lockstep {
            // Advance as soon as the answer to this sample arrives (or after the timeout).
            let deadline = std::time::Instant::now() + lockstep_timeout;
            while answer.is_none() && !process::termination_requested() {
                let left = deadline.saturating_duration_since(std::time::Instant::now());
                if left.is_zero() {
                    break;
                }
                match drive_arrived.timed_wait(|_| {}, left) {
                    // A signal (SIGTERM, or any other) only cuts the wait short.
                    Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                    Err(e) => return Err(e.into()),
                }
                answer = latest_answer(&drive, sequence)?;
            }
        } else {
            process::sleep_until_ns(pacer.next_tick_ns());
            answer = latest_answer(&drive, sequence)?.or(answer);
        }
        runner.apply_answer(answer.as_ref());
        if !lockstep {
            runner.run_through_stall(pacer.overslept(process::monotonic_ns()));
        }
        progress.store(sequence, std::sync::atomic::Ordering::Relaxed);
        if let Some(plant_status) = runner.end_period() {
            status.send_copy(plant_status)?;
        }
    }
    let stalls = runner.stalls();
    tracing::info!(
        late_commands = runner.late_commands(),
        stalls = stalls.episodes,
        stalled_periods = stalls.periods,
        "plant-sim stopped"
    );
    Ok(())
}

type DriveSubscriber =
    iceoryx2::port::subscriber::Subscriber<iceoryx2::service::ipc::Service, DriveCommand, ()>;

/// Drains the drive service; returns the newest command that answers `sequence`, as drive
/// inputs. Older answers are discarded (they arrived too late to matter).
fn latest_answer(
    drive: &DriveSubscriber,
    sequence: u64,
) -> Result<Option<PlantInputs>, Box<dyn std::error::Error>> {
    let mut found = None;
    while let Some(cmd) = drive.receive()? {
        if cmd.answers_sequence == sequence {
            found = Some(PlantInputs::from_command(&cmd));
        }
    }
    Ok(found)
}
