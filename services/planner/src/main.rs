//! `planner`: measures the part's offset from probe runout and plans each strike. Event
//! driven and allowed to be slow: motion never waits for it.

use std::time::{Duration, Instant};

use cell_runtime::daemon::DaemonResult;
use cell_runtime::process;
use cell_shared::config::CellConfig;
use cell_shared::messages::ControlKind;
use cell_shared::services;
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

fn run(config: &CellConfig) -> DaemonResult {
    let prefix = &config.cell.prefix;
    let node = services::create_node(prefix, "planner")?;
    let sensor = services::SENSOR.open(&node, prefix)?.subscriber_builder().create()?;
    let reports = services::IMPULSE_REPORT.open(&node, prefix)?.subscriber_builder().create()?;
    let control = services::CONTROL.open(&node, prefix)?.subscriber_builder().create()?;
    let impulses = services::IMPULSE.open(&node, prefix)?.publisher_builder().create()?;
    let events = services::CYCLE_EVENTS.open(&node, prefix)?.publisher_builder().create()?;
    let status = services::PLANNER_STATUS.open(&node, prefix)?.publisher_builder().create()?;
    let motion_status = services::MOTION_STATUS.open(&node, prefix)?.subscriber_builder().create()?;
    let mut motion = MotionWatch::new(config);

    let mut planner = Planner::new(config);
    let mut out = Vec::with_capacity(16);
    let mut next_status = Instant::now();
    let progress = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    process::spawn_watchdog_feeder(progress.clone());
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %prefix, strategy = ?config.planner.strategy, "planner running");

    while !process::termination_requested() {
        // Motion first: a start request is judged on motion's latest state.
        motion.poll(&motion_status, &mut planner, &mut out)?;
        while let Some(request) = control.receive()? {
            if ControlKind::from_code(request.kind) == Some(ControlKind::Shutdown) {
                process::request_termination();
            }
            planner.on_control(&request, &mut out);
        }
        while let Some(report) = reports.receive()? {
            planner.on_report(&report, &mut out);
        }
        while let Some(sample) = sensor.receive()? {
            let rejected = planner.rejected_samples();
            planner.on_sample(&sample, &mut out);
            if planner.rejected_samples() > rejected && rejected.is_multiple_of(1000) {
                tracing::warn!(
                    sequence = sample.sequence,
                    rejected = rejected + 1,
                    "sensor sample ignored: not a valid successor of the last (repeated, stale, mis-stamped or an encoder jump)"
                );
            }
            if !out.is_empty() {
                break; // act on a decision before reading further samples
            }
        }
        for item in out.drain(..) {
            match item {
                Output::Impulse(cmd) => {
                    tracing::info!(
                        strike = cmd.strike_number,
                        velocity_mm_per_min = cmd.strike_velocity_m_per_s * 60_000.0,
                        "strike planned"
                    );
                    impulses.send_copy(cmd)?;
                }
                Output::Event(event) => {
                    events.send_copy(event)?;
                }
            }
        }
        if Instant::now() >= next_status {
            status.send_copy(planner.status())?;
            next_status = Instant::now() + STATUS_INTERVAL;
        }
        progress.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        std::thread::sleep(services::POLL_INTERVAL);
    }
    tracing::info!("planner stopped");
    Ok(())
}

type MotionStatusSubscriber = iceoryx2::port::subscriber::Subscriber<
    iceoryx2::service::ipc::Service,
    cell_shared::messages::MotionStatus,
    (),
>;

/// Motion's status as the planner follows it: its state, and whether it stopped arriving.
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
        sub: &MotionStatusSubscriber,
        planner: &mut Planner,
        out: &mut Vec<Output>,
    ) -> DaemonResult {
        while let Some(m) = sub.receive()? {
            planner.on_motion_status(&m, out);
            self.heard = Instant::now();
        }
        let silent = self.heard.elapsed() > self.limit;
        if silent != self.silent {
            self.silent = silent;
            if silent {
                let silent_s = self.heard.elapsed().as_secs_f64();
                tracing::warn!(
                    silent_s,
                    "motion stopped reporting its status: cycle ended, none starts until it reports"
                );
            } else {
                tracing::info!("motion reports again");
            }
            planner.set_motion_silent(silent, out);
        }
        Ok(())
    }
}
