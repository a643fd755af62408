//! `plant-sim`: the simulated cell behind the same services a hardware bridge would offer.
//! Publishes one sensor sample per servo period and applies the drive command that answers
//! it; in `realtime` the period is wall-clock time, in `lockstep` the plant advances as soon
//! as the command arrives.

use std::time::Duration;

use cell_runtime::daemon::DaemonResult;
use cell_runtime::process;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::{
    ControlKind, ControlRequest, DriveCommand, PlaceResult, PlantStatus, SensorSample, TRUTH_HARD_STOP,
    TRUTH_PART_LOST, TRUTH_PART_SLIPPING_UNPUSHED, TRUTH_WATCHDOG_TRIPPED,
};
use cell_shared::services;
use iceoryx2::port::listener::ListenerWaitError;
use plant_sim::stream_fault::StreamFaultInjector;
use plant_sim::{Plant, PlantInputs};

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
    let mut plant = Plant::new(config);
    let mut faults = StreamFaultInjector::new(config);
    let mut published = [SensorSample::default(); 2];
    let mut late_commands = 0u64;
    let mut stalls = Stalls::default();
    // The last place-part request handled and its result, reported in status.
    let mut place = (0u64, PlaceResult::Placed);
    let mut publish_status = false;
    let mut flags = plant.ground_truth().flags;
    let mut next_tick_ns = process::monotonic_ns();
    let progress = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    process::spawn_watchdog_feeder(progress.clone());
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %prefix, lockstep, rate_hz = config.cell.servo_rate_hz, "plant-sim running");

    while !process::termination_requested() {
        while let Some(request) = control.receive()? {
            if ControlKind::from_code(request.kind) == Some(ControlKind::PlacePart) {
                place = (request.request_id, place_part(&mut plant, &request, config));
                publish_status = true; // the asking CLI waits for this answer
            }
        }
        let mut sample = plant.sample();
        sample.published_ns = process::monotonic_ns();
        let count = faults.apply(sample, &mut published);
        for faulty in &published[..count] {
            sensor.send_copy(*faulty)?;
        }
        wake_motion.notify()?;
        truth.send_copy(plant.publish_ground_truth())?;

        let mut answer = latest_answer(&drive, sample.sequence)?;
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
                answer = latest_answer(&drive, sample.sequence)?;
            }
        } else {
            next_tick_ns += period_ns;
            process::sleep_until_ns(next_tick_ns);
            answer = latest_answer(&drive, sample.sequence)?.or(answer);
        }
        if answer.is_none() {
            late_commands += 1;
        }
        plant.step_period(answer.as_ref());
        if !lockstep {
            // A real plant does not pause: periods this process overslept happened all the
            // same, with no command reaching the drive (nobody had a sample to answer). The
            // drive's own fault reaction runs through them; they are never replayed later on
            // stale commands.
            let behind = process::monotonic_ns().saturating_sub(next_tick_ns) / period_ns;
            if behind > 0 {
                for _ in 0..behind {
                    plant.step_period(None);
                }
                next_tick_ns += behind * period_ns;
                stalls.count(behind);
            }
        }
        progress.store(sample.sequence, std::sync::atomic::Ordering::Relaxed);
        let now = plant.ground_truth().flags;
        if now != flags {
            report_flag_changes(flags, now, config.plant.watchdog_periods);
            flags = now;
        }

        if publish_status || sample.sequence.is_multiple_of(services::STATUS_EVERY_PERIODS) {
            publish_status = false;
            status.send_copy(PlantStatus {
                process_id: std::process::id(),
                lockstep: lockstep as u32,
                flags,
                _reserved: 0,
                time_ns: plant.time_ns(),
                periods: sample.sequence,
                late_commands,
                strikes: plant.contacts(),
                stalls: stalls.episodes,
                stalled_periods: stalls.periods,
                last_place_request_id: place.0,
                last_place_result: place.1.code(),
                _reserved_place: 0,
            })?;
        }
    }
    tracing::info!(
        late_commands,
        stalls = stalls.episodes,
        stalled_periods = stalls.periods,
        "plant-sim stopped"
    );
    Ok(())
}

/// Stalls of this process in real time (it woke a whole period or more late).
#[derive(Default)]
struct Stalls {
    episodes: u64,
    periods: u64,
}

impl Stalls {
    fn count(&mut self, periods: u64) {
        self.episodes += 1;
        self.periods += periods;
        if periods >= 10 {
            tracing::warn!(
                periods,
                "plant-sim stalled: the drive ran its own fault reaction through the gap"
            );
        }
    }
}

/// Puts a new part down if the plant allows it (see [`Plant::place_part`]); logs the outcome.
fn place_part(plant: &mut Plant, request: &ControlRequest, config: &CellConfig) -> PlaceResult {
    let (offset_m, angle_rad) = (request.part_offset_m, request.part_angle_rad);
    let result = plant.place_part(offset_m, angle_rad, config.max_part_offset_m());
    if result == PlaceResult::Placed {
        tracing::info!(offset_mm = offset_m * 1e3, angle_rad, "a new part was placed");
    } else {
        tracing::warn!(offset_m, angle_rad, "place-part refused: {result}");
    }
    result
}

/// Logs what changed in the simulated world's condition (never in a hot path: only on change).
fn report_flag_changes(before: u32, now: u32, watchdog_periods: u32) {
    let rose = |bit: u32| now & bit != 0 && before & bit == 0;
    let fell = |bit: u32| now & bit == 0 && before & bit != 0;
    if rose(TRUTH_WATCHDOG_TRIPPED) {
        tracing::warn!(
            periods = watchdog_periods,
            "drive watchdog: no drive command, quick stop then torque off"
        );
    }
    if fell(TRUTH_WATCHDOG_TRIPPED) {
        tracing::info!("drive watchdog: fault acknowledged by motion (torque off at rest)");
    }
    if rose(TRUTH_HARD_STOP) {
        tracing::error!("slide hit a travel hard stop");
    }
    if rose(TRUTH_PART_SLIPPING_UNPUSHED) {
        tracing::warn!("part slips on the table without being pushed (too far out for the table speed?)");
    }
    if rose(TRUTH_PART_LOST) {
        tracing::error!("part is beyond the probe's reach");
    }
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
