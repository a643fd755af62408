//! `up`, `down`, `status` and `watch`: the cell as a whole.

use std::time::{Duration, Instant};

use cell_client::client::{CellClient, CellStatus};
use cell_client::output::status::{Daemon, StatusReport};
use cell_client::output::{self, Printer};
use cell_runtime::process;
use cell_shared::config::CellConfig;
use cell_shared::messages::*;
use cell_shared::{exit, services};
use serde_json::json;

use super::options::{load_config, lockstep_if};
use super::running::{require_up, READY_TIMEOUT};
use crate::cli::CellArgs;
use crate::daemons::{self, Daemons};
use crate::{CliError, CliResult};

/// `up`: daemons in the foreground (until Ctrl-C) or detached.
pub fn up(cell: &CellArgs, detach: bool, fast: bool) -> CliResult {
    let config = load_config(cell, &lockstep_if(fast))?;
    let printer = Printer::new(cell.json);
    let prefix = config.cell.prefix.clone();
    daemons::ensure_not_up(&prefix)?;
    let mut daemons = Daemons::spawn(&config, detach)?;
    let mut client = CellClient::open(&config)?;
    client.wait_ready(READY_TIMEOUT, || daemons.exited())?;
    let pids: Vec<String> = daemons::alive_nodes(&prefix)
        .iter()
        .filter(|n| n.role != "supervisor")
        .map(|n| format!("{} pid {}", n.role, n.process_id))
        .collect();
    printer.emit(json!({"event": "up", "prefix": prefix, "daemons": pids, "logs": daemons.log_dir}), || {
        format!("cell '{prefix}' up ({}); logs in {}", pids.join(", "), daemons.log_dir.display())
    });
    if detach {
        daemons.release();
        return Ok(exit::OK);
    }
    let ending = keep_up(&mut daemons, &config, &printer)?;
    client.send_control(ControlKind::Shutdown)?;
    daemons.stop();
    let stopped_by = match ending {
        UpEnding::Failed(why) => return Err(CliError::new(exit::INTERNAL, format!("daemon failed: {why}"))),
        UpEnding::Interrupted => None,
        UpEnding::StoppedBy(role) => Some(role),
    };
    let how = stopped_by.map_or(String::new(), |role| format!(" ({role} was asked to stop)"));
    let text = format!("cell '{prefix}' down{how}");
    printer
        .emit(json!({"event": "down", "message": text, "stopped_on_request": stopped_by}), || text.clone());
    Ok(exit::OK)
}

/// Why a foreground `up` brings its cell down.
enum UpEnding {
    /// Ctrl-C or a termination signal.
    Interrupted,
    /// This daemon exited 0: it was asked to stop (`supervisor down` from another shell, say).
    StoppedBy(&'static str),
    /// A daemon died: motion or the plant, or the planner beyond its restarts.
    Failed(String),
}

/// Watches the daemons until the cell must come down. A dead planner or recorder is
/// restarted within `supervisor.planner_restarts` (the servo waits on neither; a restarted
/// recorder finishes what its predecessor left as a lost cycle's record); motion is never
/// restarted silently after a fault.
fn keep_up(daemons: &mut Daemons, config: &CellConfig, printer: &Printer) -> CliResult<UpEnding> {
    let mut restarts_left = config.supervisor.planner_restarts;
    while !process::termination_requested() {
        let Some(gone) = daemons.exited_role() else {
            std::thread::sleep(Duration::from_millis(50));
            continue;
        };
        if gone.orderly {
            return Ok(UpEnding::StoppedBy(gone.role));
        }
        if !["planner", "recorder"].contains(&gone.role) || restarts_left == 0 {
            return Ok(UpEnding::Failed(gone.why));
        }
        restarts_left -= 1;
        printer.emit(
            json!({"event": "restart", "daemon": gone.role, "why": gone.why, "restarts_left": restarts_left}),
            || format!("{}: restarting it ({restarts_left} restarts left)", gone.why),
        );
        daemons.restart(gone.role)?;
    }
    Ok(UpEnding::Interrupted)
}

/// `down`: stops the daemons of a prefix, whoever started them.
pub fn down(cell: &CellArgs) -> CliResult {
    let config = load_config(cell, &[])?;
    let prefix = config.cell.prefix.clone();
    let printer = Printer::new(cell.json);
    let running = daemons::alive_nodes(&prefix).iter().any(|n| daemons::DAEMONS.contains(&n.role.as_str()));
    if !running {
        return Err(CliError::new(exit::NOT_RUNNING, format!("cell '{prefix}' is not running")));
    }
    // The request's publisher lives until the daemons are gone: iceoryx2 takes a sample
    // away with its publisher, and a lockstep plant holding its clock reads it only at its
    // next look.
    let client = CellClient::open(&config)?;
    client.send_control(ControlKind::Shutdown)?;
    let killed = daemons::stop_foreign(&prefix, Duration::from_secs(5));
    drop(client);
    if killed.is_empty() {
        printer.info("down", &format!("cell '{prefix}' down"));
    } else {
        printer
            .info("down", &format!("cell '{prefix}' down; killed after no response: {}", killed.join(", ")));
    }
    Ok(exit::OK)
}

/// `status`: every daemon, from the node registry and the status services.
pub fn status(cell: &CellArgs) -> CliResult {
    let config = load_config(cell, &[])?;
    let prefix = config.cell.prefix.clone();
    let nodes = daemons::alive_nodes(&prefix);
    let alive = |role: &str| nodes.iter().find(|n| n.role == role).map(|n| n.process_id);
    let mut client = CellClient::open(&config)?;
    let waited = wait_for_reports(&mut client, &config, |role| alive(role).is_some())?;
    let report = StatusReport {
        waited,
        motion: Daemon::found(&prefix, "motion", alive("motion"), client.status.motion),
        planner: Daemon::found(&prefix, "planner", alive("planner"), client.status.planner),
        plant: Daemon::found(&prefix, "plant-sim", alive("plant-sim"), client.status.plant),
        recorder: Daemon::found(&prefix, "recorder", alive("recorder"), client.status.recorder),
        prefix,
    };
    Printer::new(cell.json).emit(report.json(), || report.text());
    Ok(report.exit_code())
}

/// Waits until every live daemon has reported; returns how long that took. Status services
/// keep their last sample: live publishers get three status intervals.
fn wait_for_reports(
    client: &mut CellClient,
    config: &CellConfig,
    alive: impl Fn(&str) -> bool,
) -> CliResult<Duration> {
    let started = Instant::now();
    let interval = Duration::from_secs_f64(services::STATUS_EVERY_PERIODS as f64 * config.servo_period_s());
    let wait = (interval * 3).max(Duration::from_millis(300));
    loop {
        let s = client.poll_status()?;
        let heard = [
            ("motion", s.motion.is_some()),
            ("planner", s.planner.is_some()),
            ("plant-sim", s.plant.is_some()),
            ("recorder", s.recorder.is_some()),
        ];
        if heard.iter().all(|(role, h)| *h || !alive(role)) || started.elapsed() > wait {
            return Ok(started.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `watch`: one line per change (motion state, planner phase, cycle start, measurement,
/// strike, cycle end) and a timing line every few seconds, each stamped, until Ctrl-C,
/// `--for-seconds`, or the cell going away (exit 3, within a second of `down`). It opens
/// with the cell's current state (and the cycle in progress, if any).
pub fn watch(cell: &CellArgs, for_seconds: Option<f64>) -> CliResult {
    use output::watch::Stamp;
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    let prefix = &config.cell.prefix;
    require_up(prefix)?;
    let mut client = CellClient::open(&config)?;
    // None: until Ctrl-C (also for a span beyond what the clock can hold).
    let until = for_seconds
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
        .and_then(|span| Instant::now().checked_add(span));
    let plant_s = |s: &CellStatus| s.plant.map(|p| p.time_ns as f64 * 1e-9);
    // The current state first: motion and the planner have both reported (or a second passed).
    let opened = Instant::now();
    let mut s = client.poll_status()?;
    while (s.motion.is_none() || s.planner.is_none()) && opened.elapsed() < WATCH_FIRST_STATUS {
        std::thread::sleep(Duration::from_millis(20));
        s = client.poll_status()?;
    }
    let states = |s: &CellStatus| (s.motion.map(|m| m.state), s.planner.map(|p| p.phase));
    let mut last = states(&s);
    output::watch::states(&printer, Stamp::now(plant_s(&s)), last.0, last.1);
    if let Some(p) = &s.planner {
        output::watch::running(&printer, Stamp::now(plant_s(&s)), p);
    }
    let mut next_timing = Instant::now();
    let mut next_presence = Instant::now() + WATCH_PRESENCE_EVERY;
    while !process::termination_requested() && until.is_none_or(|t| Instant::now() < t) {
        let s = client.poll_status()?;
        let stamp = Stamp::now(plant_s(&s));
        if states(&s) != last {
            last = states(&s);
            output::watch::states(&printer, stamp, last.0, last.1);
        }
        while let Some(e) = client.next_event()? {
            output::watch::event(&printer, stamp, &e);
        }
        if let Some(m) = s.motion.filter(|_| Instant::now() >= next_timing) {
            next_timing = Instant::now() + WATCH_TIMING_EVERY;
            output::watch::timing(&printer, stamp, &m);
        }
        if Instant::now() >= next_presence {
            next_presence = Instant::now() + WATCH_PRESENCE_EVERY;
            let missing = super::running::missing_daemons(prefix);
            if !missing.is_empty() {
                output::watch::gone(&printer, stamp, &missing);
                let why = format!("cell '{prefix}' went away ({} not running)", missing.join(", "));
                return Err(CliError::new(exit::NOT_RUNNING, why));
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(exit::OK)
}

/// How long `watch` waits for motion and the planner to report before its first line.
const WATCH_FIRST_STATUS: Duration = Duration::from_secs(1);
/// How often `watch` prints motion's timing.
const WATCH_TIMING_EVERY: Duration = Duration::from_secs(5);
/// How often `watch` checks that the cell's daemons are still there.
const WATCH_PRESENCE_EVERY: Duration = Duration::from_millis(300);
