//! One function per subcommand. Each returns the process exit code or a [`CliError`].

use std::time::{Duration, Instant};

use cell_runtime::process;
use cell_shared::config::{CellConfig, ConfigError};
use cell_shared::messages::*;
use cell_shared::{exit, services};
use serde_json::json;

use crate::cli::{CellArgs, CycleArgs, ExperimentKind};
use crate::client::{new_request_id, CellClient};
use crate::daemons::{self, Daemons};
use crate::output::{self, CycleSummary, Printer};
use crate::presence::Presence;
use crate::record::{self, CycleRecorder};
use crate::{CliError, CliResult};

const READY_TIMEOUT: Duration = Duration::from_secs(20);
const ANSWER_TIMEOUT: Duration = Duration::from_secs(5);
/// Generous wall-time bound per strike (a real-time strike takes a few seconds).
const STRIKE_WALL_TIMEOUT: Duration = Duration::from_secs(60);

fn usage(e: ConfigError) -> CliError {
    CliError::new(exit::USAGE, e.to_string())
}

/// A command-line option passed on as a configuration override. A value the configuration
/// refuses is reported under the option's name, with the key's allowed range.
pub struct OptionOverride {
    flag: &'static str,
    shown: String,
    key: &'static str,
    set: String,
}

impl OptionOverride {
    /// `flag shown` on the command line becomes `key=value`.
    pub fn new(flag: &'static str, shown: impl ToString, key: &'static str, value: impl ToString) -> Self {
        Self { flag, shown: shown.to_string(), key, set: format!("{key}={}", value.to_string()) }
    }
}

/// The configuration from `--config`, `--set` and any subcommand options (as overrides).
pub fn load_config(cell: &CellArgs, options: &[OptionOverride]) -> CliResult<CellConfig> {
    let mut overrides = cell.overrides.clone();
    overrides.extend(options.iter().map(|o| o.set.clone()));
    CellConfig::load(cell.config.as_deref(), &overrides).map_err(|e| option_error(e, options))
}

fn option_error(e: ConfigError, options: &[OptionOverride]) -> CliError {
    if let ConfigError::OutOfRange { key, value, allowed } = &e {
        if let Some(o) = options.iter().find(|o| o.key == *key) {
            return CliError::new(
                exit::USAGE,
                format!("{} {} is not allowed: as {key} = {value} it must be {allowed}", o.flag, o.shown),
            );
        }
    }
    usage(e)
}

fn lockstep_if(fast: bool) -> Vec<OptionOverride> {
    if fast {
        vec![OptionOverride::new("--fast", "", "cell.clock", "lockstep")]
    } else {
        vec![]
    }
}

fn cycle_overrides(c: &CycleArgs) -> Vec<OptionOverride> {
    let mut v = Vec::new();
    if let Some(s) = c.strategy {
        let name = s.describe();
        v.push(OptionOverride::new("--strategy", name, "planner.strategy", name));
    }
    if let Some(t) = c.tolerance_um {
        v.push(OptionOverride::new("--tolerance-um", t, "planner.tolerance_um", format!("{t:e}")));
    }
    if let Some(n) = c.max_strikes {
        v.push(OptionOverride::new("--max-strikes", n, "planner.max_strikes", n));
    }
    if let Some(mm) = c.velocity_mm_per_min {
        let m_per_s = format!("{:e}", mm / 60_000.0);
        v.push(OptionOverride::new(
            "--velocity-mm-per-min",
            mm,
            "planner.constant_velocity_m_per_s",
            m_per_s,
        ));
    }
    v
}

/// `experiment paper` / `experiment montecarlo` on the in-process cell.
pub fn experiment(cell: &CellArgs, which: &ExperimentKind, out: &std::path::Path) -> CliResult {
    let printer = Printer::new(cell.json);
    match which {
        ExperimentKind::Paper { offset_mm } => {
            let offset =
                OptionOverride::new("--offset-mm", offset_mm, "plant.initial_offset_m", offset_mm * 1e-3);
            let config = load_config(cell, &[offset])?;
            crate::experiment::paper(&config, *offset_mm, out, &printer)
        }
        ExperimentKind::Montecarlo { runs, friction_bias } => {
            let config = load_config(cell, &[])?;
            crate::experiment::montecarlo(&config, *runs, *friction_bias, out, &printer)
        }
    }
}

fn start_request(config: &CellConfig) -> ControlRequest {
    let p = &config.planner;
    ControlRequest {
        request_id: new_request_id(),
        kind: ControlKind::StartCycle.code(),
        strategy: p.strategy.code(),
        tolerance_m: config.tolerance_m(),
        constant_velocity_m_per_s: p.constant_velocity_m_per_s,
        max_strikes: p.max_strikes,
        ..Default::default()
    }
}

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
    daemons::ensure_not_up(&config.cell.prefix)?;
    let mut daemons = Daemons::spawn(&config, false)?;
    let result = (|| -> CliResult<CycleSummary> {
        let mut client = CellClient::open_with_truth(&config)?;
        client.wait_ready(READY_TIMEOUT, || daemons.exited())?;
        let summary = follow_cycle(&mut client, &config, &printer, || daemons.exited())?;
        client.send(ControlRequest {
            kind: ControlKind::Shutdown.code(),
            request_id: new_request_id(),
            ..Default::default()
        })?;
        Ok(summary)
    })();
    daemons.stop();
    let summary = result?;
    printer.emit(output::done_json(&summary), || output::done_text(&summary));
    Ok(summary_code(&summary))
}

/// Sends a start request and follows the cycle to its end, printing each strike.
fn follow_cycle(
    client: &mut CellClient,
    config: &CellConfig,
    printer: &Printer,
    mut daemon_gone: impl FnMut() -> Option<String>,
) -> CliResult<CycleSummary> {
    let request = start_request(config);
    let id = request.request_id;
    client.discard_events()?;
    // Recording starts before the request, so it holds the whole exchange.
    let mut recorder = CycleRecorder::start(config, id);
    recorder.poll();
    client.send(request)?;
    let started = Instant::now();
    let deadline = started + STRIKE_WALL_TIMEOUT * (config.planner.max_strikes + 1);
    let mut accepted = false;
    let mut started_plant_ns = 0;
    let mut abort_sent = false;
    let mut progress = output::CycleProgress { offset_m: f64::NAN, ..Default::default() };
    let mut activity = String::from("starting");
    let mut activity_polled = Instant::now();
    let mut cycle_planner_pid = None;
    let mut foreign_since: Option<Instant> = None;
    loop {
        while let Some(event) = client.next_event()? {
            if event.cycle_id != id {
                continue;
            }
            recorder.on_event(&event);
            match event.event_kind() {
                Some(CycleEventKind::Measured) => {
                    if progress.start_offset_m == 0.0 {
                        progress.start_offset_m = event.offset_before_m;
                    }
                    progress.offset_m = event.offset_before_m;
                }
                Some(CycleEventKind::Accepted) => {
                    accepted = true;
                    started_plant_ns = event.plant_time_ns;
                    progress.max_strikes = event.max_strikes;
                    progress.tolerance_m = event.tolerance_m;
                    printer.emit(
                        json!({"event": "cycle_started", "cycle_id": id, "strategy": strategy_of(&event).describe(),
                               "max_strikes": event.max_strikes, "tolerance_um": event.tolerance_m * 1e6}),
                        || format!("cycle {id} started: {}, tolerance {:.3} µm, at most {} strikes",
                                   strategy_of(&event), event.tolerance_m * 1e6, event.max_strikes),
                    );
                }
                Some(CycleEventKind::Rejected) => return Err(refusal(&event)),
                Some(CycleEventKind::Strike) => {
                    progress.strikes = event.strike_number;
                    progress.offset_m = event.offset_after_m;
                    printer.emit(output::strike_json(&event), || output::strike_text(&event));
                }
                Some(CycleEventKind::Done) => {
                    let status = client.poll_status()?;
                    let truth = status.truth.map(|t| t.offset_m());
                    let end = CycleEnd::from_code(event.end).unwrap_or(CycleEnd::None);
                    // A cycle that failed while motion latched error-stop (between strikes,
                    // say) names motion's fault even when no strike report carried it.
                    let motion_fault = status
                        .motion
                        .filter(|m| {
                            end != CycleEnd::Converged
                                && AxisState::from_code(m.state) == Some(AxisState::ErrorStop)
                        })
                        .and_then(|m| Reason::from_code(m.last_reason));
                    let summary = CycleSummary {
                        cycle_id: id,
                        converged: end == CycleEnd::Converged,
                        strikes: event.strike_number,
                        final_offset_m: event.offset_after_m,
                        true_offset_m: truth,
                        strategy: strategy_of(&event),
                        end,
                        motion_reason: Reason::from_code(event.motion_reason)
                            .filter(|r| *r != Reason::None)
                            .or(motion_fault)
                            .filter(|r| *r != Reason::None),
                        tolerance_m: event.tolerance_m,
                        plant_time_s: event.plant_time_ns.saturating_sub(started_plant_ns) as f64 * 1e-9,
                        wall_time_s: started.elapsed().as_secs_f64(),
                    };
                    // A record that cannot be written (full disk, say) is reported; the
                    // cycle's result stands.
                    match recorder.write(config, &summary) {
                        Ok(dir) => printer.emit(json!({"event": "run_record", "folder": dir}), || {
                            format!("run record: {}", dir.display())
                        }),
                        Err(why) => printer
                            .emit(json!({"event": "run_record_failed", "message": why}), || {
                                format!("warning: {why}")
                            }),
                    }
                    return Ok(summary);
                }
                None => {}
            }
        }
        recorder.poll();
        if activity_polled.elapsed() > Duration::from_millis(200) {
            activity_polled = Instant::now();
            let status = client.poll_status()?;
            // A planner that restarted (a watcher brought it back) knows nothing of this
            // cycle: its end will never come. Seen as another pid than the one that ran the
            // cycle, or as an idle planner on another cycle for a whole second (the first
            // samples after the start may still be older than the acceptance).
            if let Some(p) = status.planner.filter(|_| accepted) {
                let theirs = p.cycle_id != id && PlannerPhase::from_code(p.phase) == Some(PlannerPhase::Idle);
                foreign_since = if theirs { foreign_since.or(Some(Instant::now())) } else { None };
                if p.cycle_id == id && cycle_planner_pid.is_none() {
                    cycle_planner_pid = Some(p.process_id);
                }
                let restarted = cycle_planner_pid.is_some_and(|pid| pid != p.process_id);
                if restarted || foreign_since.is_some_and(|t| t.elapsed() > Duration::from_secs(1)) {
                    client.send(ControlRequest {
                        request_id: new_request_id(),
                        kind: ControlKind::Abort.code(),
                        ..Default::default()
                    })?;
                    return Err(CliError::new(
                        exit::CYCLE_FAILED,
                        format!(
                            "cycle lost: the planner (now pid {}) does not know it, it must have restarted; \
                             motion was told to stop; start a new cycle",
                            p.process_id
                        ),
                    ));
                }
            }
            activity = format!(
                "planner {}, motion {}",
                status
                    .planner
                    .and_then(|p| PlannerPhase::from_code(p.phase))
                    .map_or("?", PlannerPhase::describe),
                status.motion.and_then(|m| AxisState::from_code(m.state)).map_or("?", AxisState::describe),
            );
        }
        if accepted {
            progress.elapsed_s = started.elapsed().as_secs_f64();
            printer.progress(|| progress.line(&activity));
        }
        if !accepted && started.elapsed() > ANSWER_TIMEOUT {
            return Err(CliError::new(
                exit::TIMEOUT,
                "the planner did not answer the start request within 5 s",
            ));
        }
        if process::termination_requested() && !abort_sent {
            abort_sent = true;
            client.send(ControlRequest {
                request_id: new_request_id(),
                kind: ControlKind::Abort.code(),
                ..Default::default()
            })?;
        }
        if let Some(why) = daemon_gone() {
            return Err(CliError::new(exit::CYCLE_FAILED, format!("cycle lost: {why}")));
        }
        if Instant::now() > deadline {
            return Err(CliError::new(exit::TIMEOUT, "cycle did not finish in time"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The planner's refusal of a start request, as the CLI reports it.
fn refusal(event: &CycleEvent) -> CliError {
    let end = CycleEnd::from_code(event.end).unwrap_or(CycleEnd::InvalidRequest);
    let code = match end {
        CycleEnd::Busy => exit::BUSY,
        CycleEnd::MotionErrorStop => exit::ERROR_STOP,
        CycleEnd::MotionSilent => exit::TIMEOUT,
        _ => exit::USAGE,
    };
    CliError::new(code, format!("planner refused the cycle: {end}"))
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

fn strategy_of(e: &CycleEvent) -> Strategy {
    Strategy::from_code(e.strategy).unwrap_or(Strategy::Adaptive)
}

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
    // Watch the daemons. A daemon that exits 0 was asked to stop (`supervisor down` from
    // another shell, say): the cell comes down in order and `up` exits 0. A dead planner is
    // restarted within `supervisor.planner_restarts` (the servo never waits on it); a dead
    // motion or plant brings the cell down — motion is never restarted silently after a fault.
    let mut failure = None;
    let mut stopped_by = None;
    let mut restarts_left = config.supervisor.planner_restarts;
    while !process::termination_requested() {
        if let Some(gone) = daemons.exited_role() {
            if gone.orderly {
                stopped_by = Some(gone.role);
                break;
            }
            if gone.role == "planner" && restarts_left > 0 {
                restarts_left -= 1;
                printer.emit(
                    json!({"event": "restart", "daemon": gone.role, "why": gone.why, "restarts_left": restarts_left}),
                    || format!("{}: restarting it ({restarts_left} restarts left)", gone.why),
                );
                daemons.restart(gone.role)?;
                continue;
            }
            failure = Some(gone.why);
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    client.send(ControlRequest {
        kind: ControlKind::Shutdown.code(),
        request_id: new_request_id(),
        ..Default::default()
    })?;
    daemons.stop();
    match failure {
        Some(why) => Err(CliError::new(exit::INTERNAL, format!("daemon failed: {why}"))),
        None => {
            let how = stopped_by.map_or(String::new(), |role| format!(" ({role} was asked to stop)"));
            let text = format!("cell '{prefix}' down{how}");
            printer.emit(json!({"event": "down", "message": text, "stopped_on_request": stopped_by}), || {
                text.clone()
            });
            Ok(exit::OK)
        }
    }
}

/// Fails with NOT_RUNNING unless all three daemons are alive on the prefix.
fn require_up(prefix: &str) -> CliResult<()> {
    let alive = daemons::alive_nodes(prefix);
    let missing: Vec<&str> =
        daemons::DAEMONS.iter().copied().filter(|r| !alive.iter().any(|n| n.role == *r)).collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(CliError::new(
            exit::NOT_RUNNING,
            format!(
                "cell '{prefix}' is not running ({} missing); start it with `supervisor up`",
                missing.join(", ")
            ),
        ))
    }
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
    let summary = follow_cycle(&mut client, &config, &printer, || {
        if Instant::now() < next_check {
            return None;
        }
        next_check = Instant::now() + Duration::from_millis(500);
        require_up(&prefix).err().map(|e| e.message)
    })?;
    printer.emit(output::done_json(&summary), || output::done_text(&summary));
    Ok(summary_code(&summary))
}

fn start_detached(client: &CellClient, config: &CellConfig, printer: &Printer) -> CliResult {
    let request = start_request(config);
    client.discard_events()?;
    client.send(request)?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    while Instant::now() < deadline {
        while let Some(e) = client.next_event()? {
            if e.cycle_id != request.request_id {
                continue;
            }
            match e.event_kind() {
                Some(CycleEventKind::Accepted) => {
                    printer.emit(json!({"event": "cycle_started", "cycle_id": e.cycle_id}), || {
                        format!("cycle {} started", e.cycle_id)
                    });
                    return Ok(exit::OK);
                }
                Some(CycleEventKind::Rejected) => return Err(refusal(&e)),
                _ => {}
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Err(CliError::new(exit::TIMEOUT, "the planner did not answer the start request within 5 s"))
}

/// `abort` and `reset`: a control request that motion must acknowledge.
pub fn control(cell: &CellArgs, kind: ControlKind) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    let id = new_request_id();
    client.send(ControlRequest { request_id: id, kind: kind.code(), ..Default::default() })?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    while Instant::now() < deadline {
        if let Some(m) = client.poll_status()?.motion {
            if m.last_handled_request_id == id {
                let state = AxisState::from_code(m.state).map_or("?", AxisState::describe);
                printer
                    .emit(json!({"event": kind.describe(), "request_id": id, "motion_state": state}), || {
                        format!("{kind}: done, motion is {state}")
                    });
                return Ok(exit::OK);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Err(CliError::new(exit::TIMEOUT, format!("motion did not acknowledge the {kind} request within 5 s")))
}

/// `place`: the simulated operator puts a new part down. Plant-sim checks it against the
/// slide's reach and the tip where it is now, and answers in its status at once.
pub fn place(cell: &CellArgs, offset_mm: f64, angle_deg: f64) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    let max_mm = config.max_part_offset_m() * 1e3;
    if !(0.0..=max_mm).contains(&offset_mm) {
        return Err(CliError::new(
            exit::USAGE,
            format!("--offset-mm {offset_mm} is not allowed: must be in [0, {max_mm}] (the slide's reach)"),
        ));
    }
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    let status = loop {
        let s = client.poll_status()?;
        if s.planner.is_some() && s.plant.is_some() || Instant::now() > deadline {
            break s;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if status.planner.is_some_and(|p| PlannerPhase::from_code(p.phase) != Some(PlannerPhase::Idle)) {
        return Err(CliError::new(exit::BUSY, "a cycle is running: abort it before placing a part"));
    }
    let id = new_request_id();
    client.send(ControlRequest {
        request_id: id,
        kind: ControlKind::PlacePart.code(),
        part_offset_m: offset_mm * 1e-3,
        part_angle_rad: angle_deg.to_radians(),
        ..Default::default()
    })?;
    while Instant::now() < deadline {
        let answer = client.poll_status()?.plant.filter(|p| p.last_place_request_id == id);
        match answer.map(|p| PlaceResult::from_code(p.last_place_result)) {
            Some(Some(PlaceResult::Placed)) => {
                printer
                    .emit(json!({"event": "placed", "offset_mm": offset_mm, "angle_deg": angle_deg}), || {
                        format!("part placed {offset_mm} mm off-centre at {angle_deg}°")
                    });
                return Ok(exit::OK);
            }
            Some(refusal) => {
                let why = refusal.map_or("an unknown result code", PlaceResult::describe);
                return Err(CliError::new(
                    exit::USAGE,
                    format!("plant-sim refused the part ({offset_mm} mm at {angle_deg}°): {why}"),
                ));
            }
            None => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    Err(CliError::new(exit::TIMEOUT, "plant-sim did not answer the place request within 5 s"))
}

/// `status`: every daemon, from the node registry and the status services.
pub fn status(cell: &CellArgs) -> CliResult {
    let config = load_config(cell, &[])?;
    let prefix = config.cell.prefix.clone();
    let nodes = daemons::alive_nodes(&prefix);
    let alive = |role: &str| nodes.iter().find(|n| n.role == role).map(|n| n.process_id);
    let mut client = CellClient::open(&config)?;
    // Status services keep their last sample; give live publishers three status intervals.
    let started = Instant::now();
    let interval = Duration::from_secs_f64(services::STATUS_EVERY_PERIODS as f64 * config.servo_period_s());
    let wait = (interval * 3).max(Duration::from_millis(300));
    loop {
        let s = client.poll_status()?;
        let heard = [
            ("motion", s.motion.is_some()),
            ("planner", s.planner.is_some()),
            ("plant-sim", s.plant.is_some()),
        ];
        if heard.iter().all(|(role, h)| *h || alive(role).is_none()) || started.elapsed() > wait {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let waited = started.elapsed();
    let s = client.status;
    let motion = s.motion.filter(|_| alive("motion").is_some());
    let planner = s.planner.filter(|_| alive("planner").is_some());
    let plant = s.plant.filter(|_| alive("plant-sim").is_some());
    let presence = [
        ("motion", Presence::of(&prefix, "motion", alive("motion"), motion.is_some())),
        ("planner", Presence::of(&prefix, "planner", alive("planner"), planner.is_some())),
        ("plant-sim", Presence::of(&prefix, "plant-sim", alive("plant-sim"), plant.is_some())),
    ];
    let absent = |role: &str| {
        let p = presence.iter().find(|(r, _)| *r == role).map(|(_, p)| p).expect("a daemon role");
        format!("  {role:<10} {}", p.text(waited).unwrap_or_default())
    };
    let value = json!({
        "event": "status",
        "prefix": prefix,
        "daemons": presence.iter().map(|(role, p)| (role.to_string(), p.json())).collect::<serde_json::Map<_, _>>(),
        "motion": motion.map(|m| json!({
            "pid": alive("motion"),
            "state": AxisState::from_code(m.state).map(AxisState::describe),
            "last_fault": Reason::from_code(m.last_reason).map(Reason::describe),
            "realtime": m.realtime != 0,
            "realtime_missing": realtime_missing(m.realtime_missing),
            "periods": m.periods,
            "missed_periods": m.missed_periods,
            "overruns": m.overruns,
            "rejected_samples": m.rejected_samples,
            "wake_lateness_us": percentiles_us(m.wake_p50_ns, m.wake_p99_ns, m.wake_p999_ns, m.wake_max_ns),
            "latency_us": percentiles_us(m.latency_p50_ns, m.latency_p99_ns, m.latency_p999_ns, m.latency_max_ns),
            "last_request_result": Reason::from_code(m.last_request_result).map(Reason::describe),
            "active_cycle_id": m.active_cycle_id,
            "slide_position_mm": m.slide_position_m * 1e3,
        })),
        "planner": planner.map(|p| json!({
            "pid": alive("planner"),
            "phase": PlannerPhase::from_code(p.phase).map(PlannerPhase::describe),
            "cycle_id": p.cycle_id,
            "strikes": p.strikes,
            "last_offset_um": if p.last_offset_m.is_finite() { json!(p.last_offset_m * 1e6) } else { json!(null) },
        })),
        "plant_sim": plant.map(|p| json!({
            "pid": alive("plant-sim"),
            "lockstep": p.lockstep != 0,
            "time_s": p.time_ns as f64 * 1e-9,
            "late_commands": p.late_commands,
            "contacts": p.strikes,
            "drive_watchdog_tripped": p.flags & TRUTH_WATCHDOG_TRIPPED != 0,
            "slide_at_hard_stop": p.flags & TRUTH_HARD_STOP != 0,
            "part_slipping_unpushed": p.flags & TRUTH_PART_SLIPPING_UNPUSHED != 0,
        })),
    });
    let printer = Printer::new(cell.json);
    printer.emit(value.clone(), || {
        let mut lines = vec![format!("cell '{prefix}'")];
        lines.push(match motion {
            Some(m) => format!(
                "  motion     pid {:<7} {:<12} fault: {}\n             realtime: {}{}  periods {} missed {} overruns {} rejected samples {}\n             \
                 wake-up lateness p50/p99/p99.9/max {:.0}/{:.0}/{:.0}/{:.0} µs  latency {:.0}/{:.0}/{:.0}/{:.0} µs",
                alive("motion").unwrap_or(0),
                AxisState::from_code(m.state).map_or("?", AxisState::describe),
                Reason::from_code(m.last_reason).map_or("?", Reason::describe),
                m.realtime != 0,
                if m.realtime_missing != 0 { format!(" (missing: {})", realtime_missing(m.realtime_missing).join(", ")) } else { String::new() },
                m.periods,
                m.missed_periods,
                m.overruns,
                m.rejected_samples,
                m.wake_p50_ns as f64 / 1e3,
                m.wake_p99_ns as f64 / 1e3,
                m.wake_p999_ns as f64 / 1e3,
                m.wake_max_ns as f64 / 1e3,
                m.latency_p50_ns as f64 / 1e3,
                m.latency_p99_ns as f64 / 1e3,
                m.latency_p999_ns as f64 / 1e3,
                m.latency_max_ns as f64 / 1e3,
            ),
            None => absent("motion"),
        });
        lines.push(match planner {
            Some(p) if p.cycle_id == 0 => format!(
                "  planner    pid {:<7} {:<12} no cycle yet",
                alive("planner").unwrap_or(0),
                PlannerPhase::from_code(p.phase).map_or("?", PlannerPhase::describe)
            ),
            Some(p) => format!(
                "  planner    pid {:<7} {:<12} cycle {} strikes {} offset {:.3} µm",
                alive("planner").unwrap_or(0),
                PlannerPhase::from_code(p.phase).map_or("?", PlannerPhase::describe),
                p.cycle_id,
                p.strikes,
                p.last_offset_m * 1e6
            ),
            None => absent("planner"),
        });
        lines.push(match plant {
            Some(p) => format!(
                "  plant-sim  pid {:<7} {} t = {:.1} s, late commands {}{}",
                alive("plant-sim").unwrap_or(0),
                if p.lockstep != 0 { "lockstep" } else { "realtime" },
                p.time_ns as f64 * 1e-9,
                p.late_commands,
                plant_conditions(p.flags)
            ),
            None => absent("plant-sim"),
        });
        lines.join("\n")
    });
    Ok(status_code(presence.map(|(_, p)| p)))
}

/// `status`'s exit code: 3 when a daemon is not running, 5 when one is alive but silent.
fn status_code(presence: [Presence; 3]) -> i32 {
    if presence.iter().any(|p| matches!(p, Presence::NotRunning { .. })) {
        exit::NOT_RUNNING
    } else if presence.iter().any(|p| matches!(p, Presence::Silent { .. })) {
        exit::TIMEOUT
    } else {
        exit::OK
    }
}

fn realtime_missing(bits: u32) -> Vec<&'static str> {
    [(RT_NO_FIFO, "SCHED_FIFO"), (RT_NO_MEMLOCK, "memory lock"), (RT_NO_PIN, "CPU pinning")]
        .into_iter()
        .filter(|(bit, _)| bits & bit != 0)
        .map(|(_, what)| what)
        .collect()
}

fn percentiles_us(p50: u64, p99: u64, p999: u64, max: u64) -> serde_json::Value {
    json!({"p50": p50 as f64 / 1e3, "p99": p99 as f64 / 1e3, "p99_9": p999 as f64 / 1e3, "max": max as f64 / 1e3})
}

fn plant_conditions(flags: u32) -> String {
    let mut text = String::new();
    for (bit, what) in [
        (TRUTH_WATCHDOG_TRIPPED, "drive watchdog tripped (torque off)"),
        (TRUTH_HARD_STOP, "slide at a hard stop"),
        (TRUTH_PART_SLIPPING_UNPUSHED, "part slipping on the table"),
        (TRUTH_PART_LOST, "part beyond the probe"),
    ] {
        if flags & bit != 0 {
            text.push_str(", ");
            text.push_str(what);
        }
    }
    text
}

/// `watch`: one line per change (motion state, planner phase, measurement, strike, cycle
/// end) and a timing line every few seconds, until Ctrl-C or `--for-seconds`.
pub fn watch(cell: &CellArgs, for_seconds: Option<f64>) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    // None: until Ctrl-C (also for a span beyond what the clock can hold).
    let until = for_seconds
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
        .and_then(|span| Instant::now().checked_add(span));
    let mut last = (None, None);
    let mut next_timing = Instant::now();
    while !process::termination_requested() && until.is_none_or(|t| Instant::now() < t) {
        let s = client.poll_status()?;
        let states = (s.motion.map(|m| m.state), s.planner.map(|p| p.phase));
        if states != last {
            last = states;
            let motion = states.0.and_then(AxisState::from_code).map_or("?", AxisState::describe);
            let planner = states.1.and_then(PlannerPhase::from_code).map_or("?", PlannerPhase::describe);
            printer.emit(json!({"event": "state", "motion": motion, "planner": planner}), || {
                format!("state: motion {motion}, planner {planner}")
            });
        }
        while let Some(e) = client.next_event()? {
            match e.event_kind() {
                Some(CycleEventKind::Measured) => printer.emit(
                    json!({"event": "measured", "cycle_id": e.cycle_id, "after_strikes": e.strike_number, "offset_um": e.offset_before_m * 1e6}),
                    || format!("measured {:.3} µm after {} strikes", e.offset_before_m * 1e6, e.strike_number),
                ),
                Some(CycleEventKind::Strike) => printer.emit(output::strike_json(&e), || output::strike_text(&e)),
                Some(CycleEventKind::Done) => {
                    let end = CycleEnd::from_code(e.end).unwrap_or(CycleEnd::None);
                    printer.emit(json!({"event": "cycle_end", "cycle_id": e.cycle_id, "end": end.describe()}), || {
                        format!("cycle {} ended: {end}", e.cycle_id)
                    });
                }
                _ => {}
            }
        }
        if Instant::now() >= next_timing {
            if let Some(m) = s.motion {
                next_timing = Instant::now() + Duration::from_secs(5);
                printer.emit(
                    json!({"event": "timing", "missed_periods": m.missed_periods, "wake_p99_us": m.wake_p99_ns as f64 / 1e3, "latency_p99_us": m.latency_p99_ns as f64 / 1e3}),
                    || format!("timing: missed {} periods, wake-up p99 {:.0} µs, latency p99 {:.0} µs", m.missed_periods, m.wake_p99_ns as f64 / 1e3, m.latency_p99_ns as f64 / 1e3),
                );
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(exit::OK)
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
    {
        let client = CellClient::open(&config)?;
        client.send(ControlRequest {
            request_id: new_request_id(),
            kind: ControlKind::Shutdown.code(),
            ..Default::default()
        })?;
    }
    let killed = daemons::stop_foreign(&prefix, Duration::from_secs(5));
    if killed.is_empty() {
        printer.info("down", &format!("cell '{prefix}' down"));
    } else {
        printer
            .info("down", &format!("cell '{prefix}' down; killed after no response: {}", killed.join(", ")));
    }
    Ok(exit::OK)
}

/// `runs list`: the run records, newest first.
pub fn runs_list(cell: &CellArgs) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    let dir = std::path::Path::new(&config.supervisor.runs_dir);
    let rows = record::list(dir)
        .map_err(|e| CliError::new(exit::INTERNAL, format!("cannot read {}: {e}", dir.display())))?;
    for (name, summary) in rows {
        match summary {
            Some(v) => {
                let r = &v["result"];
                printer.emit(json!({"event": "run", "id": name, "result": r}), || {
                    format!(
                        "{name}  {:<12} {:<11} {:>2} strikes  final {:>9.3} µm",
                        r["strategy"].as_str().unwrap_or("?"),
                        if r["converged"] == true { "centred" } else { "not centred" },
                        r["strikes"],
                        r["final_offset_um"].as_f64().unwrap_or(f64::NAN)
                    )
                });
            }
            None => printer.emit(json!({"event": "run", "id": name, "incomplete": true}), || {
                format!("{name}  (incomplete)")
            }),
        }
    }
    Ok(exit::OK)
}

/// `runs show ID`: one record's summary.
pub fn runs_show(cell: &CellArgs, id: &str) -> CliResult {
    let config = load_config(cell, &[])?;
    let path = std::path::Path::new(&config.supervisor.runs_dir).join(id).join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        CliError::new(
            exit::USAGE,
            format!("no run record '{id}' ({}: {e}); see `supervisor runs list`", path.display()),
        )
    })?;
    if cell.json {
        let v: serde_json::Value = serde_json::from_str(&text)?;
        println!("{v}");
    } else {
        println!("{text}");
    }
    Ok(exit::OK)
}

/// `config default` and `config check`.
pub fn config_default() -> CliResult {
    print!("{}", cell_shared::config::documented_toml(&CellConfig::default()));
    Ok(exit::OK)
}

pub fn config_check(cell: &CellArgs, file: &std::path::Path) -> CliResult {
    CellConfig::load(Some(file), &cell.overrides).map_err(usage)?;
    Printer::new(cell.json).info("config_ok", &format!("{}: valid", file.display()));
    Ok(exit::OK)
}
