//! One function per subcommand. Each returns the process exit code or a [`CliError`].

use std::time::{Duration, Instant};

use cell_shared::config::{CellConfig, ConfigError};
use cell_shared::messages::*;
use cell_shared::{exit, process, services};
use serde_json::json;

use crate::cli::{CellArgs, CycleArgs, ExperimentKind, StrategyArg};
use crate::client::{place_request, start_request, CellClient, ANSWER_TIMEOUT};
use crate::daemons::{self, Daemons};
use crate::follow::{refusal, CycleFollower, Next};
use crate::output::status::{Daemon, StatusReport};
use crate::output::{self, CycleSummary, Printer};
use crate::presence::Presence;
use crate::record::{self, CycleRecorder};
use crate::{CliError, CliResult};

const READY_TIMEOUT: Duration = Duration::from_secs(20);
/// How often a followed cycle looks at the cell's status (for the planner and the
/// progress line's activity).
const STATUS_POLL: Duration = Duration::from_millis(200);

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
        let name = match s {
            StrategyArg::Constant => "constant",
            StrategyArg::EnergyEq13 => "energy-eq13",
            StrategyArg::EnergyEq15 => "energy-eq15",
            StrategyArg::Adaptive => "adaptive",
        };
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
        client.send_control(ControlKind::Shutdown)?;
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
    client.discard_events()?;
    // Recording starts before the request, so it holds the whole exchange.
    let mut recorder = CycleRecorder::start(config, request.request_id);
    recorder.poll();
    let id = client.send(request)?;
    let mut follower = CycleFollower::new(id, config.planner.max_strikes, Instant::now());
    let mut status_polled = Instant::now();
    loop {
        while let Some(event) = client.next_event()? {
            if !follower.ours(&event) {
                continue;
            }
            recorder.on_event(&event);
            if let Some(done) = carry_out(follower.on_event(&event), client, printer)? {
                let summary = follower.summary(&done, &client.poll_status()?, Instant::now());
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
            printer.progress(|| follower.progress_line(Instant::now()));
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

/// Watches the daemons until the cell must come down. A dead planner is restarted within
/// `supervisor.planner_restarts` (the servo never waits on it); motion is never restarted
/// silently after a fault.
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
        if gone.role != "planner" || restarts_left == 0 {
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
    let id = client.send_control(kind)?;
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
    refuse_while_cycling(&mut client, deadline)?;
    let id = client.send(place_request(offset_mm * 1e-3, angle_deg.to_radians()))?;
    match place_answer(&mut client, id, deadline)? {
        Some(PlaceResult::Placed) => {
            printer.emit(json!({"event": "placed", "offset_mm": offset_mm, "angle_deg": angle_deg}), || {
                format!("part placed {offset_mm} mm off-centre at {angle_deg}°")
            });
            Ok(exit::OK)
        }
        refusal => {
            let why = refusal.map_or("an unknown result code", PlaceResult::describe);
            Err(CliError::new(
                exit::USAGE,
                format!("plant-sim refused the part ({offset_mm} mm at {angle_deg}°): {why}"),
            ))
        }
    }
}

/// A part is placed only on an idle cell. Waits up to `deadline` for the planner's and the
/// plant's status first.
fn refuse_while_cycling(client: &mut CellClient, deadline: Instant) -> CliResult<()> {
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
    Ok(())
}

/// Plant-sim's answer to place request `id` (None: a result code unknown here).
fn place_answer(client: &mut CellClient, id: u64, deadline: Instant) -> CliResult<Option<PlaceResult>> {
    while Instant::now() < deadline {
        if let Some(p) = client.poll_status()?.plant.filter(|p| p.last_place_request_id == id) {
            return Ok(PlaceResult::from_code(p.last_place_result));
        }
        std::thread::sleep(Duration::from_millis(10));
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
    let report = StatusReport {
        waited: started.elapsed(),
        motion: daemon(&prefix, "motion", alive("motion"), client.status.motion),
        planner: daemon(&prefix, "planner", alive("planner"), client.status.planner),
        plant: daemon(&prefix, "plant-sim", alive("plant-sim"), client.status.plant),
        prefix,
    };
    Printer::new(cell.json).emit(report.json(), || report.text());
    Ok(report.exit_code())
}

/// A daemon's last status counts only while the daemon is alive.
fn daemon<T>(prefix: &str, role: &str, pid: Option<i32>, status: Option<T>) -> Daemon<T> {
    let status = status.filter(|_| pid.is_some());
    Daemon { pid, presence: Presence::of(prefix, role, pid, status.is_some()), status }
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
            output::watch::states(&printer, states.0, states.1);
        }
        while let Some(e) = client.next_event()? {
            output::watch::event(&printer, &e);
        }
        if let Some(m) = s.motion.filter(|_| Instant::now() >= next_timing) {
            next_timing = Instant::now() + Duration::from_secs(5);
            output::watch::timing(&printer, &m);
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
        client.send_control(ControlKind::Shutdown)?;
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
    print!("{}", CellConfig::default().to_toml());
    Ok(exit::OK)
}

pub fn config_check(cell: &CellArgs, file: &std::path::Path) -> CliResult {
    CellConfig::load(Some(file), &cell.overrides).map_err(usage)?;
    Printer::new(cell.json).info("config_ok", &format!("{}: valid", file.display()));
    Ok(exit::OK)
}
