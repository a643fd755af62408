//! `motion`: the hard servo loop. Wakes on each sensor sample, answers it with a drive
//! command, executes impulse commands and refuses bad ones. The loop itself is
//! [`motion::servo::Servo::run`]; this file only creates the node and ports, applies the
//! real-time set-up and reports it.

use cell_runtime::daemon::DaemonResult;
use cell_runtime::{process, realtime};
use cell_shared::config::CellConfig;
use cell_shared::services;
use motion::servo::{RealtimeState, Servo, ServoPorts};

fn main() {
    cell_runtime::daemon::run_daemon("motion", "Servo loop of the positioning cell (slide and table)", run)
}

fn run(config: &CellConfig) -> DaemonResult {
    let prefix = &config.cell.prefix;
    let node = services::create_node(prefix, "motion")?;
    let ports = ServoPorts::open(&node, prefix)?;

    // After every port exists, so the memory lock covers the shared memory too.
    let rt = realtime::apply_unless_lockstep(config, config.motion.realtime_priority, config.motion.cpu);
    if rt.missing.is_empty() {
        tracing::info!(pinned_cpu = ?rt.pinned_cpu, "servo thread is real-time (SCHED_FIFO, memory locked)");
    }
    for missing in &rt.missing {
        tracing::warn!(realtime = rt.realtime(), "real-time set-up incomplete: {missing}");
    }
    let mut servo = Servo::new(
        config,
        RealtimeState { fifo: rt.fifo, missing_bits: rt.missing_bits },
        process::monotonic_ns(),
    );
    // systemd: ready now; its watchdog is fed only while the loop answers samples.
    process::spawn_watchdog_feeder(servo.progress());
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %prefix, rate_hz = config.cell.servo_rate_hz, "motion running");
    servo.run(&ports, process::monotonic_ns, |servo, ports| {
        if process::termination_requested() {
            // Keep looping until the slide is at rest; run() returns then.
            let _ = servo.begin_shutdown(ports);
        }
        true
    })?;
    let t = servo.timing();
    tracing::info!(
        state = %servo.axis().state(),
        missed_periods = t.missed_periods,
        overruns = t.overruns,
        wake_p99_us = t.wake_lateness.quantile_ns(0.99) as f64 / 1e3,
        latency_p99_us = t.latency.quantile_ns(0.99) as f64 / 1e3,
        "motion stopped"
    );
    Ok(())
}
