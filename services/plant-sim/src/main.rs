//! `plant-sim`: the simulated cell behind the same services a hardware bridge would offer.
//! Publishes one sensor sample per servo period and applies the drive command that answers
//! it; in `realtime` the period is wall-clock time, in `lockstep` the plant advances as soon
//! as every participant has answered the sample ([`plant_sim::barrier`]).

use std::sync::atomic::AtomicU64;
use std::time::Duration;

use cell_runtime::daemon::DaemonResult;
use cell_runtime::lockstep::Waiter;
use cell_runtime::process;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::{ControlRequest, DriveCommand, LockstepAck, LockstepRole};
use cell_shared::services::{self, PortError};
use plant_sim::barrier::Barrier;
use plant_sim::runner::{Pacer, Runner};
use plant_sim::PlantInputs;

/// A lockstep wait this long is logged once (a participant stopped, stalled or stuck).
const LONG_WAIT: Duration = Duration::from_secs(5);
/// How often a held lockstep plant re-publishes its status and ground truth.
const HELD_REFRESH: Duration = Duration::from_millis(100);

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
    let sensor = services::SENSOR.publisher(&node, prefix)?;
    let truth = services::GROUND_TRUTH.publisher(&node, prefix)?;
    let status = services::PLANT_STATUS.numbered_publisher(&node, prefix)?;
    let drive = services::DRIVE.subscriber(&node, prefix)?;
    let control = services::CONTROL.subscriber(&node, prefix)?;
    let acks = services::LOCKSTEP_ACK.subscriber(&node, prefix)?;
    let wake_motion = services::SENSOR_WAKEUP.notifier(&node, prefix)?;

    let rt = cell_runtime::realtime::apply_unless_lockstep(config, config.plant.realtime_priority, -1);
    for missing in &rt.missing {
        tracing::warn!("real-time set-up incomplete: {missing}");
    }
    let lockstep = config.cell.clock == ClockMode::Lockstep;
    let period_ns = (config.servo_period_s() * 1e9).round() as u64;
    let mut runner = Runner::new(config, std::process::id());
    let mut pacer = Pacer::new(period_ns, process::monotonic_ns());
    let mut barrier = Barrier::new();
    let progress = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    process::spawn_watchdog_feeder(progress.clone());
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %prefix, lockstep, rate_hz = config.cell.servo_rate_hz, "plant-sim running");
    if lockstep {
        await_participants(&acks, &mut barrier, &progress)?;
    }

    // Lockstep: requests received and not yet let through. One is let through a period, so
    // each participant applies exactly the one the sample names, whatever order the
    // requests of several senders reached it in (`cell_runtime::lockstep::PendingRequests`).
    let mut queued: std::collections::VecDeque<ControlRequest> =
        std::collections::VecDeque::with_capacity(16);
    // While the clock is held: the wait, and when its status is next refreshed.
    let mut holding: Option<(Waiter, Duration)> = None;
    while !process::termination_requested() {
        progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let next = runner.next_sequence();
        while let Some(request) = control.receive()? {
            queued.push_back(*request);
        }
        while let Some(request) = queued.pop_front() {
            runner.on_control(&request);
            barrier.release(request.request_id, next);
            if lockstep {
                break;
            }
        }
        if lockstep {
            if barrier.hold(next, || runner.world_still()) {
                // Still there for `status` and late subscribers (iceoryx2 hands a new
                // subscriber its history only when the publisher next sends).
                let (waiter, next_refresh) = holding.get_or_insert_with(|| (Waiter::new(), Duration::ZERO));
                if waiter.waited() >= *next_refresh {
                    *next_refresh += HELD_REFRESH;
                    status.send(runner.status())?;
                    truth.send_copy(runner.publish_ground_truth())?;
                }
                // A participant that dies while the clock is held lets it go: simulated time
                // steps on without it, and without motion the drive's watchdog stops the axes.
                if waiter.liveness_check_due() {
                    let present = LockstepRole::ALL.iter().copied().filter(|r| barrier.present(*r)).collect();
                    step_on_without_the_dead(prefix, &mut barrier, present);
                }
                waiter.pause();
                continue;
            }
            holding = None;
        }
        for sample in runner.begin_period(barrier.released(), process::monotonic_ns) {
            sensor.send_copy(*sample)?;
        }
        wake_motion.notify()?;
        truth.send_copy(runner.publish_ground_truth())?;

        let sequence = runner.awaited_sequence();
        let answer = if lockstep {
            barrier.begin(sequence);
            await_answers(prefix, &drive, &acks, &mut barrier)?
        } else {
            process::sleep_until_ns(pacer.next_tick_ns());
            latest_answer(&drive, sequence)?
        };
        runner.apply_answer(answer.map(|c| PlantInputs::from_command(&c)).as_ref());
        if !lockstep {
            runner.run_through_stall(pacer.overslept(process::monotonic_ns()));
        }
        if let Some(plant_status) = runner.end_period() {
            status.send(plant_status)?;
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

/// Lockstep start-up: waits until motion and the planner have greeted, so neither misses
/// the first sample.
fn await_participants(
    acks: &AckSubscriber,
    barrier: &mut Barrier,
    progress: &AtomicU64,
) -> Result<(), PortError> {
    let mut waiter = Waiter::new();
    let mut next_note = Duration::from_secs(5);
    while !barrier.all_present() && !process::termination_requested() {
        while let Some(ack) = acks.receive()? {
            barrier.on_ack(&ack);
        }
        if waiter.waited() > next_note {
            next_note += Duration::from_secs(5);
            tracing::info!(
                motion = barrier.present(LockstepRole::Motion),
                planner = barrier.present(LockstepRole::Planner),
                "lockstep: simulated time starts once motion and the planner are up"
            );
        }
        progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        waiter.pause();
    }
    Ok(())
}

/// Lockstep: waits until every participant present has answered this period's sample, and
/// returns motion's drive command (`None` once motion is found gone). A stopped participant
/// pauses simulated time; only one the node registry no longer lists is stepped past.
fn await_answers(
    prefix: &str,
    drive: &DriveSubscriber,
    acks: &AckSubscriber,
    barrier: &mut Barrier,
) -> Result<Option<DriveCommand>, PortError> {
    let mut answer = None;
    let mut waiter = Waiter::new();
    let mut noted = false;
    loop {
        while let Some(cmd) = drive.receive()? {
            barrier.on_drive(&cmd);
            if cmd.answers_sequence == barrier.sequence() {
                answer = Some(*cmd);
            }
        }
        while let Some(ack) = acks.receive()? {
            barrier.on_ack(&ack);
        }
        if barrier.complete() || process::termination_requested() {
            return Ok(answer);
        }
        if waiter.liveness_check_due() {
            if waiter.waited() > LONG_WAIT && !noted {
                noted = true;
                let awaited: Vec<String> = barrier.awaited().map(|r| r.to_string()).collect();
                tracing::warn!(
                    sequence = barrier.sequence(),
                    waited_s = waiter.waited().as_secs_f64(),
                    "lockstep: simulated time waits for {} (stopped or stalled?)",
                    awaited.join(" and ")
                );
            }
            step_on_without_the_dead(prefix, barrier, barrier.awaited().collect());
        }
        waiter.pause();
    }
}

/// Of `roles`, those the node registry no longer lists are taken out of the barrier.
fn step_on_without_the_dead(prefix: &str, barrier: &mut Barrier, roles: Vec<LockstepRole>) {
    for role in roles.into_iter().filter(|r| !services::node_alive(prefix, &r.to_string())) {
        tracing::warn!(
            "lockstep: {role} is gone; simulated time steps on without it until it is back{}",
            if role == LockstepRole::Motion { " (the drive's watchdog stops the slide)" } else { "" }
        );
        barrier.gone(role);
    }
}

type DriveSubscriber = services::Subscriber<DriveCommand>;
type AckSubscriber = services::Subscriber<LockstepAck>;

/// Drains the drive service; returns the newest command that answers `sequence`. Older
/// answers are discarded (they arrived too late to matter).
fn latest_answer(drive: &DriveSubscriber, sequence: u64) -> Result<Option<DriveCommand>, PortError> {
    let mut found = None;
    while let Some(cmd) = drive.receive()? {
        if cmd.answers_sequence == sequence {
            found = Some(*cmd);
        }
    }
    Ok(found)
}
