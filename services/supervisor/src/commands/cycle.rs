//! `run` and `start`: a cycle, followed to its end (or, detached, to its acceptance).

use std::time::{Duration, Instant};

use cell_client::client::{
    axes_at_rest, new_request_id, start_request, CellClient, HOME_TIMEOUT, START_KEYS,
};
use cell_client::follow::{CycleFollower, Next};
use cell_client::output::{self, CycleSummary, Printer};
use cell_runtime::process;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::*;
use serde_json::json;

use super::options::{cycle_overrides, load_config, lockstep_if};
use super::running::{require_up, READY_TIMEOUT};
use crate::cli::{CellArgs, CycleArgs};
use crate::daemons::{self, Daemons};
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
    let mut client = None;
    let result = (|| -> CliResult<CycleSummary> {
        let client = client.insert(CellClient::open_with_truth(config)?);
        client.wait_ready(READY_TIMEOUT, || daemons.exited())?;
        let request = start_request(config);
        let summary = follow_cycle(client, request, config, printer, || daemons.exited())?;
        client.send_control(ControlKind::Shutdown)?;
        Ok(summary)
    })();
    // The shutdown's publisher outlives the daemons (see `down`).
    daemons.stop();
    drop(client);
    result
}

/// `start`: a cycle on a running cell.
pub fn start(cell: &CellArgs, detach: bool, cycle: &CycleArgs) -> CliResult {
    // The id orders this start against the aborts (`cell_shared::request_order`): taken
    // when the operator asks, so an abort asked for after it cancels it, whichever of the
    // two reaches the daemons first.
    let asked_id = new_request_id();
    refuse_keys_a_start_cannot_apply(&cell.overrides)?;
    let config = load_config(cell, &cycle_overrides(cycle))?;
    let request = ControlRequest { request_id: asked_id, ..start_request(&config) };
    let printer = Printer::new(cell.json);
    let prefix = config.cell.prefix.clone();
    require_up(&prefix)?;
    let mut client = CellClient::open_with_truth(&config)?;
    refuse_in_error_stop(&mut client)?;
    if detach {
        return start_detached(&client, request, &config, &printer);
    }
    // The node registry is a folder scan: look at it twice a second, not every poll.
    let mut next_check = Instant::now();
    let summary = follow_cycle(&mut client, request, &config, &printer, || {
        if Instant::now() < next_check {
            return None;
        }
        next_check = Instant::now() + Duration::from_millis(500);
        require_up(&prefix).err().map(|e| e.message)
    })?;
    printer.emit(output::done_json(&summary), || output::done_text(&summary));
    Ok(summary_code(&summary))
}

/// A start request carries only the planner's cycle keys ([`START_KEYS`]); the running
/// daemons keep the rest of the configuration they were started with. `cell.prefix` names
/// the cell. Anything else would be recorded but not applied: refused, naming the keys.
fn refuse_keys_a_start_cannot_apply(overrides: &[String]) -> CliResult<()> {
    let key_of = |o: &String| o.split_once('=').map_or(o.trim(), |(k, _)| k.trim()).to_string();
    let refused: Vec<String> = overrides
        .iter()
        .map(key_of)
        .filter(|k| k != "cell.prefix" && !START_KEYS.contains(&k.as_str()))
        .collect();
    if refused.is_empty() {
        return Ok(());
    }
    Err(CliError::new(
        exit::USAGE,
        format!(
            "start cannot apply {} to a running cell: its daemons keep the configuration they were \
             started with. A start carries only {} (or --strategy, --tolerance-um, \
             --velocity-mm-per-min, --max-strikes). To run with them: `supervisor down`, then \
             `supervisor --set KEY=VALUE up`, or `supervisor --set KEY=VALUE run` for one cycle on \
             a new cell",
            refused.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", "),
            START_KEYS.join(", ")
        ),
    ))
}

/// Sends a start request and returns once the planner accepted it.
fn start_detached(
    client: &CellClient,
    request: ControlRequest,
    config: &CellConfig,
    printer: &Printer,
) -> CliResult {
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

/// Sends a start request and follows the cycle to its end, printing each strike; returns
/// once the slide is home and the recorder has written the cycle's record.
fn follow_cycle(
    client: &mut CellClient,
    request: ControlRequest,
    config: &CellConfig,
    printer: &Printer,
    mut daemon_gone: impl FnMut() -> Option<String>,
) -> CliResult<CycleSummary> {
    client.discard_events()?;
    let recorder = recorder_status(client)?;
    if recorder.is_none() {
        printer.emit(json!({"event": "not_recorded", "message": NO_RECORDER}), || {
            format!("warning: {NO_RECORDER}")
        });
    }
    let id = client.send(request)?;
    let mut follower = CycleFollower::new(id, config, Instant::now());
    let mut status_polled = Instant::now();
    loop {
        while let Some(event) = client.next_event()? {
            if !follower.ours(&event) {
                continue;
            }
            if let Some(done) = carry_out(follower.on_event(&event), client, printer)? {
                let summary = follower.summary(&done, &client.poll_status()?, Instant::now());
                wait_for_the_slide_home(client, config)?;
                if recorder.is_some() {
                    show_record(client, config, id, printer)?;
                }
                return Ok(summary);
            }
        }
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

/// The recorder's status, as soon as it comes (a new subscriber gets the last one a moment
/// after it connects), or None after a second: no recorder runs.
fn recorder_status(client: &mut CellClient) -> CliResult<Option<RecorderStatus>> {
    let deadline = Instant::now() + Duration::from_secs(1);
    loop {
        let recorder = client.poll_status()?.recorder;
        if recorder.is_some() || Instant::now() > deadline {
            return Ok(recorder);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

const NO_RECORDER: &str = "no recorder is running on this cell: the cycle leaves no run record (start the cell with `supervisor up`, or the cell-recorder unit)";

/// On the fly the slide waits beside the part until the cycle ends, then goes home: the
/// command returns once it is there (or motion is stopped in error-stop, or has no torque),
/// so what comes next (`place`, another `start`) finds the cell idle. Gives up quietly after
/// [`HOME_TIMEOUT`]: the cycle's result stands.
fn wait_for_the_slide_home(client: &mut CellClient, config: &CellConfig) -> CliResult<()> {
    let deadline = Instant::now() + HOME_TIMEOUT;
    while Instant::now() < deadline {
        if client.poll_status()?.motion.is_some_and(|m| axes_at_rest(&m, config)) {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// Waits for the recorder to say it wrote cycle `id`'s record, and says where it is.
fn show_record(client: &mut CellClient, config: &CellConfig, id: u64, printer: &Printer) -> CliResult<()> {
    let deadline = Instant::now() + HOME_TIMEOUT;
    while Instant::now() < deadline {
        if let Some(r) = client.poll_status()?.recorder.filter(|r| r.last_record_cycle_id == id) {
            let folder = std::path::Path::new(&config.supervisor.runs_dir).join(id.to_string());
            match RecordResult::from_code(r.last_record_result) {
                Some(result @ (RecordResult::Written | RecordResult::Lost)) => printer.emit(
                    json!({"event": "run_record", "folder": folder, "result": result.describe()}),
                    || format!("run record: {}", folder.display()),
                ),
                // The record stands; what is missing from it is said, not "written".
                Some(result @ RecordResult::WrittenWithoutRecording) => printer.emit(
                    json!({"event": "run_record", "folder": folder, "result": result.describe()}),
                    || format!("run record: {} ({})", folder.display(), result.describe()),
                ),
                _ => {
                    let why = format!(
                        "the recorder could not write the run record of cycle {id}: {}",
                        cell_client::records::last_error(&config.cell.prefix, id)
                            .unwrap_or_else(|| "see its log".into())
                    );
                    printer.emit(json!({"event": "run_record_failed", "message": why}), || {
                        format!("warning: {why}")
                    })
                }
            }
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let why = format!("the recorder did not say it wrote the record of cycle {id} within {HOME_TIMEOUT:?}");
    printer.emit(json!({"event": "run_record_failed", "message": why}), || format!("warning: {why}"));
    Ok(())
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
