//! `run` and `start`: a cycle, followed to its end (or, detached, to its acceptance).

use std::time::{Duration, Instant};

use cell_runtime::process;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::*;
use serde_json::json;

use super::options::{cycle_overrides, load_config, lockstep_if};
use super::{require_up, READY_TIMEOUT};
use crate::cli::{CellArgs, CycleArgs};
use crate::client::{start_request, CellClient};
use crate::daemons::{self, Daemons};
use crate::follow::{CycleFollower, Next};
use crate::output::{self, CycleSummary, Printer};
use crate::record::{CycleRecorder, Origin};
use crate::{CliError, CliResult};

/// How often a followed cycle looks at the cell's status (for the planner and the
/// progress line's activity).
const STATUS_POLL: Duration = Duration::from_millis(200);

fn summary_code(s: &CycleSummary) -> i32 {
    if s.converged {
        exit::OK
    } else {
        exit::CYCLE_FAILED
    }
}

/// `run`: a whole cell, one cycle, and down again.
pub fn run(cell: &CellArgs, fast: bool, cycle: &CycleArgs) -> CliResult {
    let mut options = cycle_overrides(cycle);
    options.extend(lockstep_if(fast));
    let config = load_config(cell, &options)?;
    let printer = Printer::new(cell.json);
    let summary = cycle_on_new_daemons(&config, &printer)?;
    printer.emit(output::done_json(&summary), || output::done_text(&summary));
    Ok(summary_code(&summary))
}

/// The four daemons started for `config`, one cycle followed to its end, the daemons
/// stopped again.
pub fn cycle_on_new_daemons(config: &CellConfig, printer: &Printer) -> CliResult<CycleSummary> {
    daemons::ensure_not_up(&config.cell.prefix)?;
    let mut daemons = Daemons::spawn(config, false)?;
    let result = (|| -> CliResult<CycleSummary> {
        let mut client = CellClient::open_with_truth(config)?;
        client.wait_ready(READY_TIMEOUT, || daemons.exited())?;
        let summary = follow_cycle(&mut client, config, printer, Origin::NewCell, || daemons.exited())?;
        client.send_control(ControlKind::Shutdown)?;
        Ok(summary)
    })();
    daemons.stop();
    result
}

/// `start`: a cycle on a running cell.
pub fn start(cell: &CellArgs, detach: bool, cycle: &CycleArgs) -> CliResult {
    let config = load_config(cell, &cycle_overrides(cycle))?;
    let printer = Printer::new(cell.json);
    let prefix = config.cell.prefix.clone();
    require_up(&prefix)?;
    let mut client = CellClient::open_with_truth(&config)?;
    refuse_in_error_stop(&mut client)?;
    if detach {
        return start_detached(&client, &config, &printer);
    }
    // The node registry is a folder scan: look at it twice a second, not every poll.
    let mut next_check = Instant::now();
    let summary = follow_cycle(&mut client, &config, &printer, Origin::RunningCell, || {
        if Instant::now() < next_check {
            return None;
        }
        next_check = Instant::now() + Duration::from_millis(500);
        require_up(&prefix).err().map(|e| e.message)
    })?;
    printer.emit(output::done_json(&summary), || output::done_text(&summary));
    Ok(summary_code(&summary))
}

/// Sends a start request and returns once the planner accepted it.
fn start_detached(client: &CellClient, config: &CellConfig, printer: &Printer) -> CliResult {
    let request = start_request(config);
    client.discard_events()?;
    let id = client.send(request)?;
    let mut follower = CycleFollower::new(id, config, Instant::now());
    loop {
        while let Some(event) = client.next_event()? {
            if !follower.ours(&event) {
                continue;
            }
            match follower.on_event(&event) {
                Next::ShowStart(e) => {
                    printer.emit(json!({"event": "cycle_started", "cycle_id": e.cycle_id}), || {
                        format!("cycle {} started", e.cycle_id)
                    });
                    return Ok(exit::OK);
                }
                Next::Fail { error, .. } => return Err(error),
                _ => {}
            }
        }
        if let Next::Fail { error, .. } = follower.on_tick(Instant::now()) {
            return Err(error);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Refuses a start while motion is latched in error-stop (the planner refuses it too; this
/// names motion's fault).
fn refuse_in_error_stop(client: &mut CellClient) -> CliResult<()> {
    let deadline = Instant::now() + Duration::from_secs(1);
    let motion = loop {
        let m = client.poll_status()?.motion;
        if m.is_some() || Instant::now() > deadline {
            break m;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    match motion.filter(|m| AxisState::from_code(m.state) == Some(AxisState::ErrorStop)) {
        Some(m) => Err(CliError::new(
            exit::ERROR_STOP,
            format!(
                "motion is latched in error-stop ({}): run `supervisor reset` first, then start again",
                Reason::from_code(m.last_reason).map_or("unknown cause", Reason::describe)
            ),
        )),
        None => Ok(()),
    }
}

/// Sends a start request and follows the cycle to its end, printing each strike.
fn follow_cycle(
    client: &mut CellClient,
    config: &CellConfig,
    printer: &Printer,
    origin: Origin,
    mut daemon_gone: impl FnMut() -> Option<String>,
) -> CliResult<CycleSummary> {
    let request = start_request(config);
    client.discard_events()?;
    // Recording starts before the request, so it holds the whole exchange.
    let mut recorder = CycleRecorder::start(config, request.request_id, origin);
    recorder.poll();
    let id = client.send(request)?;
    let mut follower = CycleFollower::new(id, config, Instant::now());
    let mut status_polled = Instant::now();
    loop {
        while let Some(event) = client.next_event()? {
            if !follower.ours(&event) {
                continue;
            }
            recorder.on_event(&event);
            if let Some(done) = carry_out(follower.on_event(&event), client, printer)? {
                let mut summary = follower.summary(&done, &client.poll_status()?, Instant::now());
                summary.end_detail = end_detail(config, summary.end);
                wait_for_the_slide_home(client, config, &mut recorder)?;
                write_record(recorder, config, &summary, printer);
                return Ok(summary);
            }
        }
        recorder.poll();
        if status_polled.elapsed() > STATUS_POLL {
            status_polled = Instant::now();
            let status = client.poll_status()?;
            carry_out(follower.on_status(&status, Instant::now()), client, printer)?;
        }
        if follower.accepted() {
            printer.progress(|| follower.progress_line());
        }
        carry_out(follower.on_tick(Instant::now()), client, printer)?;
        if process::termination_requested() {
            carry_out(follower.on_interrupt(), client, printer)?;
        }
        if let Some(why) = daemon_gone() {
            carry_out(follower.on_daemon_gone(&why), client, printer)?;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Longest a finished cycle waits for the slide to be home.
const HOME_TIMEOUT: Duration = Duration::from_secs(10);

/// On the fly the slide waits beside the part until the cycle ends, then goes home: the
/// command returns once it is there (or motion is stopped in error-stop, or has no torque),
/// so what comes next (`place`, another `start`) finds the cell idle. The record holds the
/// move. Gives up quietly after [`HOME_TIMEOUT`]: the cycle's result stands.
fn wait_for_the_slide_home(
    client: &mut CellClient,
    config: &CellConfig,
    recorder: &mut CycleRecorder,
) -> CliResult<()> {
    let deadline = Instant::now() + HOME_TIMEOUT;
    while Instant::now() < deadline {
        recorder.poll();
        if let Some(m) = client.poll_status()?.motion {
            let home = (m.slide_position_m - config.axes.slide_home_m).abs() < 1e-4;
            match AxisState::from_code(m.state) {
                Some(AxisState::Standstill) if home => return Ok(()),
                Some(AxisState::ErrorStop | AxisState::Disabled) => return Ok(()),
                _ => {}
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// What the configuration adds to a cycle's end: a part beyond the probe's range is told
/// the range and where it would be measured.
fn end_detail(config: &CellConfig, end: CycleEnd) -> Option<String> {
    (end == CycleEnd::ProbeOutOfRange)
        .then(|| cell_shared::probe::Probe::new(&config.axes).beyond_range_advice(config.part.radius_m))
}

/// Does what the follower decided; returns the cycle's `Done` event once it came.
fn carry_out(next: Next, client: &CellClient, printer: &Printer) -> CliResult<Option<CycleEvent>> {
    match next {
        Next::Follow => {}
        Next::ShowStart(e) => printer.emit(output::cycle_started_json(&e), || output::cycle_started_text(&e)),
        Next::ShowStrike(e) => printer.emit(output::strike_json(&e), || output::strike_text(&e)),
        Next::Abort => {
            client.send_control(ControlKind::Abort)?;
        }
        Next::Finish(done) => return Ok(Some(done)),
        Next::Fail { abort, error } => {
            if abort {
                client.send_control(ControlKind::Abort)?;
            }
            return Err(error);
        }
    }
    Ok(None)
}

/// Writes the cycle's run record. One that cannot be written (full disk, say) is reported;
/// the cycle's result stands.
fn write_record(recorder: CycleRecorder, config: &CellConfig, summary: &CycleSummary, printer: &Printer) {
    match recorder.write(config, summary) {
        Ok(dir) => printer
            .emit(json!({"event": "run_record", "folder": dir}), || format!("run record: {}", dir.display())),
        Err(why) => {
            printer.emit(json!({"event": "run_record_failed", "message": why}), || format!("warning: {why}"))
        }
    }
}
