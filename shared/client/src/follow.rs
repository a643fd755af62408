//! Following one cycle from its start request to its end: what the supervisor decides about
//! each thing it hears (a cycle event, the cell's status, the clock, Ctrl-C, a daemon gone).
//! No IPC here: `commands` feeds the follower and carries out what it decides.

use std::time::{Duration, Instant};

use cell_models::cycle_time::{self, CycleTimeBound};
use cell_shared::config::{CellConfig, PlannerMode};
use cell_shared::exit;
use cell_shared::messages::*;

use crate::client::{CellStatus, ANSWER_TIMEOUT};
use crate::output::{strategy_of, CycleProgress, CycleSummary};
use crate::CliError;

/// Generous wall-time bound per strike (a real-time strike takes a few seconds).
const STRIKE_WALL_TIMEOUT: Duration = Duration::from_secs(60);
/// How long an idle planner may show another cycle before ours counts as forgotten: the
/// first status samples after the start may still be older than the acceptance.
const FOREIGN_PLANNER_GRACE: Duration = Duration::from_secs(1);

/// What the follower wants done next.
#[derive(Debug)]
pub enum Next {
    /// Keep following.
    Follow,
    /// Show that the planner accepted the cycle.
    ShowStart(CycleEvent),
    /// Show a strike's report.
    ShowStrike(CycleEvent),
    /// Ask motion to stop (Ctrl-C) and keep following: the cycle then ends as aborted.
    Abort,
    /// The cycle ended with this event: summarise it.
    Finish(CycleEvent),
    /// Give up following, telling motion to stop first when `abort`.
    Fail { abort: bool, error: CliError },
}

/// Where one cycle stands, as far as the supervisor following it knows.
#[derive(Debug)]
pub struct CycleFollower {
    id: u64,
    started: Instant,
    deadline: Instant,
    /// Plant time of the planner's acceptance; None until it accepts.
    accepted_at_plant_ns: Option<u64>,
    abort_sent: bool,
    progress: CycleProgress,
    /// What the planner and motion are doing, for the progress line.
    activity: String,
    planner: PlannerWatch,
    /// The cycle's configuration (its `planner.mode` the one the planner named), for the
    /// lower bound of its time.
    config: CellConfig,
    /// The cycle's first measured offset: the start of the lower bound (before it,
    /// `plant.initial_offset_m`).
    first_offset_m: Option<f64>,
}

impl CycleFollower {
    /// Following cycle `id` (its start request's id, sent for `config`) from `now`.
    pub fn new(id: u64, config: &CellConfig, now: Instant) -> Self {
        Self {
            id,
            started: now,
            deadline: now + STRIKE_WALL_TIMEOUT * (config.planner.max_strikes + 1),
            accepted_at_plant_ns: None,
            abort_sent: false,
            progress: CycleProgress { offset_m: f64::NAN, ..Default::default() },
            activity: String::from("starting"),
            planner: PlannerWatch::default(),
            config: config.clone(),
            first_offset_m: None,
        }
    }

    /// The offset the lower bound starts from: the cycle's first measurement, else the
    /// configured initial offset.
    fn bound_start_offset_m(&self) -> f64 {
        self.first_offset_m.unwrap_or(self.config.plant.initial_offset_m)
    }

    /// The fastest this cycle could be (`cell_models::cycle_time::lower_bound`).
    pub fn lower_bound(&self) -> CycleTimeBound {
        cycle_time::lower_bound(&self.config, self.bound_start_offset_m())
    }

    /// Whether `event` belongs to this cycle (the stream carries every cycle's events).
    pub fn ours(&self, event: &CycleEvent) -> bool {
        event.cycle_id == self.id
    }

    pub fn accepted(&self) -> bool {
        self.accepted_at_plant_ns.is_some()
    }

    /// An event of this cycle (see [`Self::ours`]).
    pub fn on_event(&mut self, event: &CycleEvent) -> Next {
        if let Some(mode) = PlannerMode::from_code(event.planner_mode) {
            self.config.planner.mode = mode;
        }
        self.progress.cycle_time_s = self.progress.cycle_time_s.max(event.cycle_time_s);
        match event.event_kind() {
            Some(CycleEventKind::Measured) => {
                if self.progress.start_offset_m == 0.0 {
                    self.progress.start_offset_m = event.offset_before_m;
                }
                if self.first_offset_m.is_none() && event.offset_before_m.is_finite() {
                    self.first_offset_m = Some(event.offset_before_m);
                }
                self.progress.offset_m = event.offset_before_m;
                Next::Follow
            }
            Some(CycleEventKind::Accepted) => {
                self.accepted_at_plant_ns = Some(event.plant_time_ns);
                self.progress.max_strikes = event.max_strikes;
                self.progress.tolerance_m = event.tolerance_m;
                Next::ShowStart(*event)
            }
            Some(CycleEventKind::Rejected) => Next::Fail { abort: false, error: refusal(event) },
            Some(CycleEventKind::Strike) => {
                self.progress.strikes = event.strike_number;
                self.progress.offset_m = event.offset_after_m;
                Next::ShowStrike(*event)
            }
            Some(CycleEventKind::Done) => Next::Finish(*event),
            None => Next::Follow,
        }
    }

    /// The cell's status at `now`: a planner that forgot the cycle loses it.
    pub fn on_status(&mut self, status: &CellStatus, now: Instant) -> Next {
        if let Some(p) = status.planner.filter(|_| self.accepted()) {
            if self.planner.forgot(self.id, &p, now) {
                let error = CliError::new(
                    exit::CYCLE_FAILED,
                    format!(
                        "cycle lost: the planner (now pid {}) does not know it, it must have restarted; \
                         motion was told to stop; start a new cycle",
                        p.process_id
                    ),
                );
                return Next::Fail { abort: true, error };
            }
        }
        self.activity = activity(status);
        if let Some(t) = self.cycle_time_s(status) {
            self.progress.cycle_time_s = self.progress.cycle_time_s.max(t);
        }
        Next::Follow
    }

    /// Plant time since the acceptance as `status` tells it: the planner's count for this
    /// cycle, else the plant's clock.
    fn cycle_time_s(&self, status: &CellStatus) -> Option<f64> {
        let accepted_ns = self.accepted_at_plant_ns?;
        let planner = status.planner.filter(|p| p.cycle_id == self.id && p.cycle_time_s > 0.0);
        planner
            .map(|p| p.cycle_time_s)
            .or_else(|| status.plant.map(|p| p.time_ns.saturating_sub(accepted_ns) as f64 * 1e-9))
    }

    /// The clock: the planner must answer the start, and the cycle end, in time.
    pub fn on_tick(&self, now: Instant) -> Next {
        let fail = |why: &str| Next::Fail { abort: false, error: CliError::new(exit::TIMEOUT, why) };
        if !self.accepted() && now.duration_since(self.started) > ANSWER_TIMEOUT {
            return fail("the planner did not answer the start request within 5 s");
        }
        if now > self.deadline {
            return fail("cycle did not finish in time");
        }
        Next::Follow
    }

    /// Ctrl-C (or a termination signal): motion is asked to stop once, and the cycle's end
    /// still awaited.
    pub fn on_interrupt(&mut self) -> Next {
        if std::mem::replace(&mut self.abort_sent, true) {
            Next::Follow
        } else {
            Next::Abort
        }
    }

    /// A daemon the cycle needs is gone: its end will never come.
    pub fn on_daemon_gone(&self, why: &str) -> Next {
        Next::Fail { abort: false, error: CliError::new(exit::CYCLE_FAILED, format!("cycle lost: {why}")) }
    }

    /// The progress line.
    pub fn progress_line(&self) -> String {
        let progress = CycleProgress { lower_bound_s: self.lower_bound().total_s, ..self.progress };
        progress.line(&self.activity)
    }

    /// How the cycle ended, from its `Done` event and the cell's status at `now`.
    pub fn summary(&self, done: &CycleEvent, status: &CellStatus, now: Instant) -> CycleSummary {
        let end = CycleEnd::from_code(done.end).unwrap_or(CycleEnd::None);
        let plant_ns = done.plant_time_ns.saturating_sub(self.accepted_at_plant_ns.unwrap_or(0));
        let plant_time_s = plant_ns as f64 * 1e-9;
        CycleSummary {
            cycle_id: self.id,
            converged: end == CycleEnd::Converged,
            strikes: done.strike_number,
            final_offset_m: done.offset_after_m,
            true_offset_m: status.truth.map(|t| t.offset_m()),
            strategy: strategy_of(done),
            end,
            motion_reason: motion_reason(done, end, status),
            tolerance_m: done.tolerance_m,
            end_detail: end_detail(&self.config, done),
            plant_time_s,
            wall_time_s: now.duration_since(self.started).as_secs_f64(),
            planner_mode: PlannerMode::from_code(done.planner_mode),
            // A planner that counts no cycle time: the plant's clock from the acceptance.
            cycle_time_s: if done.cycle_time_s > 0.0 { done.cycle_time_s } else { plant_time_s },
            phase_times: done.phase_times,
            lower_bound: self.lower_bound(),
            lower_bound_start_offset_m: self.bound_start_offset_m(),
            form: done.form,
            true_roundness_m: status.truth.map(|t| t.part_roundness_m),
        }
    }
}

/// What the configuration adds to a cycle's end: a part beyond the probe's range is told
/// the range and where it would be measured; a part out of round, by how much against what.
fn end_detail(config: &CellConfig, done: &CycleEvent) -> Option<String> {
    match CycleEnd::from_code(done.end)? {
        CycleEnd::ProbeOutOfRange => {
            Some(cell_shared::probe::Probe::new(&config.axes).beyond_range_advice(config.part.radius_m))
        }
        CycleEnd::FormOutOfTolerance => Some(format!(
            "form {:.2} µm peak-to-valley exceeds part.roundness_tolerance_m = {:.2} µm",
            done.form.peak_to_valley_m * 1e6,
            config.part.roundness_tolerance_m * 1e6
        )),
        _ => None,
    }
}

/// Motion's part in the end: the reason the `Done` event carries, else — for a cycle that
/// failed while motion latched error-stop (between strikes, say) — motion's own fault,
/// which no strike report carried.
fn motion_reason(done: &CycleEvent, end: CycleEnd, status: &CellStatus) -> Option<Reason> {
    let latched = status
        .motion
        .filter(|m| end != CycleEnd::Converged && AxisState::from_code(m.state) == Some(AxisState::ErrorStop))
        .and_then(|m| Reason::from_code(m.last_reason));
    Reason::from_code(done.motion_reason)
        .filter(|r| *r != Reason::None)
        .or(latched)
        .filter(|r| *r != Reason::None)
}

/// What the cell is doing, in a word or two: motion's state while it moves, else the
/// planner's phase.
fn activity(status: &CellStatus) -> String {
    let motion = status.motion.and_then(|m| AxisState::from_code(m.state));
    match motion {
        Some(AxisState::Standstill | AxisState::Disabled) | None => {
            status.planner.and_then(|p| PlannerPhase::from_code(p.phase)).map_or("?", PlannerPhase::describe)
        }
        Some(state) => state.describe(),
    }
    .to_string()
}

/// The planner's refusal of a start request, as the CLI reports it.
fn refusal(event: &CycleEvent) -> CliError {
    let end = CycleEnd::from_code(event.end).unwrap_or(CycleEnd::InvalidRequest);
    if end == CycleEnd::Aborted {
        return CliError::new(
            exit::CYCLE_FAILED,
            format!(
                "cycle {} aborted before it began: an abort was asked for after this start",
                event.cycle_id
            ),
        );
    }
    let code = match end {
        CycleEnd::Busy => exit::BUSY,
        CycleEnd::MotionErrorStop => exit::ERROR_STOP,
        CycleEnd::MotionSilent => exit::TIMEOUT,
        _ => exit::USAGE,
    };
    CliError::new(code, format!("planner refused the cycle: {end}"))
}

/// Notices a planner that restarted mid-cycle (a watcher brought it back): it knows nothing
/// of the cycle, whose end will then never come. Seen as another pid than the one that ran
/// the cycle, or as an idle planner on another cycle for longer than the grace.
#[derive(Debug, Default)]
struct PlannerWatch {
    cycle_pid: Option<u32>,
    foreign_since: Option<Instant>,
}

impl PlannerWatch {
    fn forgot(&mut self, id: u64, planner: &PlannerStatus, now: Instant) -> bool {
        let idle = PlannerPhase::from_code(planner.phase) == Some(PlannerPhase::Idle);
        let foreign = planner.cycle_id != id && idle;
        self.foreign_since = if foreign { self.foreign_since.or(Some(now)) } else { None };
        if planner.cycle_id == id && self.cycle_pid.is_none() {
            self.cycle_pid = Some(planner.process_id);
        }
        let restarted = self.cycle_pid.is_some_and(|pid| pid != planner.process_id);
        restarted || self.foreign_since.is_some_and(|t| now.duration_since(t) > FOREIGN_PLANNER_GRACE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ID: u64 = 77;

    fn event(kind: CycleEventKind) -> CycleEvent {
        CycleEvent {
            cycle_id: ID,
            kind: kind.code(),
            max_strikes: 30,
            tolerance_m: 2.5e-6,
            ..Default::default()
        }
    }

    fn accepted(now: Instant) -> CycleFollower {
        let mut f = CycleFollower::new(ID, &CellConfig::default(), now);
        let accept = CycleEvent { plant_time_ns: 2_000_000_000, ..event(CycleEventKind::Accepted) };
        assert!(matches!(f.on_event(&accept), Next::ShowStart(e) if e.cycle_id == ID));
        f
    }

    fn planner(pid: u32, cycle_id: u64, phase: PlannerPhase) -> CellStatus {
        let p = PlannerStatus { process_id: pid, cycle_id, phase: phase.code(), ..Default::default() };
        CellStatus { planner: Some(p), ..Default::default() }
    }

    fn failure(next: Next) -> (bool, CliError) {
        match next {
            Next::Fail { abort, error } => (abort, error),
            other => panic!("expected a failure, got {other:?}"),
        }
    }

    #[test]
    fn other_cycles_events_are_not_ours() {
        let f = CycleFollower::new(ID, &CellConfig::default(), Instant::now());
        assert!(f.ours(&event(CycleEventKind::Strike)));
        assert!(!f.ours(&CycleEvent { cycle_id: ID + 1, ..event(CycleEventKind::Done) }));
    }

    #[test]
    fn the_planner_must_answer_the_start_in_time() {
        let t0 = Instant::now();
        let waiting = CycleFollower::new(ID, &CellConfig::default(), t0);
        assert!(!waiting.accepted());
        assert!(matches!(waiting.on_tick(t0 + Duration::from_secs(4)), Next::Follow));
        let (abort, error) = failure(waiting.on_tick(t0 + Duration::from_millis(5001)));
        assert!(!abort);
        assert_eq!(error.code, exit::TIMEOUT);
        assert!(error.message.contains("did not answer the start request"), "{}", error.message);
        let running = accepted(t0);
        assert!(matches!(running.on_tick(t0 + Duration::from_secs(60)), Next::Follow));
    }

    #[test]
    fn the_cycle_times_out_after_a_minute_per_allowed_strike() {
        let t0 = Instant::now();
        let f = accepted(t0);
        assert!(matches!(f.on_tick(t0 + Duration::from_secs(31 * 60)), Next::Follow));
        let (_, error) = failure(f.on_tick(t0 + Duration::from_secs(31 * 60 + 1)));
        assert_eq!((error.code, error.message.as_str()), (exit::TIMEOUT, "cycle did not finish in time"));
    }

    #[test]
    fn a_refusal_fails_with_the_exit_code_of_its_cause() {
        let mut f = CycleFollower::new(ID, &CellConfig::default(), Instant::now());
        let busy = CycleEvent { end: CycleEnd::Busy.code(), ..event(CycleEventKind::Rejected) };
        let (abort, error) = failure(f.on_event(&busy));
        assert!(!abort);
        assert_eq!(error.code, exit::BUSY);
        assert_eq!(error.message, "planner refused the cycle: a cycle is already running");
        assert_eq!(
            refusal(&CycleEvent { end: CycleEnd::MotionErrorStop.code(), ..busy }).code,
            exit::ERROR_STOP
        );
        assert_eq!(refusal(&CycleEvent { end: 999, ..busy }).code, exit::USAGE);
    }

    #[test]
    fn ctrl_c_asks_motion_to_stop_once() {
        let mut f = accepted(Instant::now());
        assert!(matches!(f.on_interrupt(), Next::Abort));
        assert!(matches!(f.on_interrupt(), Next::Follow));
    }

    #[test]
    fn a_daemon_gone_loses_the_cycle() {
        let f = accepted(Instant::now());
        let (abort, error) = failure(f.on_daemon_gone("motion exited (signal 9)"));
        assert!(!abort);
        assert_eq!(error.code, exit::CYCLE_FAILED);
        assert_eq!(error.message, "cycle lost: motion exited (signal 9)");
    }

    #[test]
    fn a_planner_with_another_pid_lost_the_cycle_and_motion_is_told_to_stop() {
        let t0 = Instant::now();
        let mut f = accepted(t0);
        assert!(matches!(f.on_status(&planner(10, ID, PlannerPhase::Striking), t0), Next::Follow));
        let (abort, error) = failure(f.on_status(&planner(11, ID, PlannerPhase::Striking), t0));
        assert!(abort);
        assert_eq!(error.code, exit::CYCLE_FAILED);
        assert!(error.message.starts_with("cycle lost: the planner (now pid 11)"), "{}", error.message);
    }

    #[test]
    fn an_idle_planner_on_another_cycle_loses_it_only_after_the_grace() {
        let t0 = Instant::now();
        let mut f = accepted(t0);
        let foreign = planner(10, ID - 1, PlannerPhase::Idle);
        assert!(matches!(f.on_status(&foreign, t0), Next::Follow));
        assert!(matches!(f.on_status(&foreign, t0 + Duration::from_millis(900)), Next::Follow));
        // Back on our cycle: the grace starts over.
        assert!(matches!(
            f.on_status(&planner(10, ID, PlannerPhase::Measuring), t0 + Duration::from_millis(950)),
            Next::Follow
        ));
        assert!(matches!(f.on_status(&foreign, t0 + Duration::from_millis(1500)), Next::Follow));
        assert!(matches!(
            f.on_status(&foreign, t0 + Duration::from_millis(2600)),
            Next::Fail { abort: true, .. }
        ));
    }

    #[test]
    fn before_the_acceptance_the_planner_is_not_judged() {
        let t0 = Instant::now();
        let mut f = CycleFollower::new(ID, &CellConfig::default(), t0);
        let foreign = planner(10, ID - 1, PlannerPhase::Idle);
        assert!(matches!(f.on_status(&foreign, t0), Next::Follow));
        assert!(matches!(f.on_status(&foreign, t0 + Duration::from_secs(3)), Next::Follow));
    }

    #[test]
    fn the_progress_line_follows_measurements_strikes_and_activity() {
        let t0 = Instant::now();
        let mut f = accepted(t0);
        // Before any measurement, the bound starts from the configured 20 mm (4.60 s).
        assert!(f.progress_line().ends_with("starting  0.0 s (≥ 4.6 s)"), "{}", f.progress_line());
        // The first measurement sets the bound's start: 12 mm, one capped strike and the
        // final one; the slide's 58 mm to the contact take 0.6962 s, one revolution between
        // the strikes 1 s, the final measurement a whole turn, 1 s: 2.6962 s.
        let measured =
            CycleEvent { offset_before_m: 12e-3, cycle_time_s: 0.6, ..event(CycleEventKind::Measured) };
        assert!(matches!(f.on_event(&measured), Next::Follow));
        let bound = cycle_time::lower_bound(&CellConfig::default(), 12e-3);
        assert_eq!(f.lower_bound(), bound);
        assert_eq!(bound.strikes, 2);
        assert!((bound.total_s - 2.696_208).abs() < 1e-6, "{bound:?}");
        // A later measurement does not move it.
        let again = CycleEvent { offset_before_m: 20e-3, ..measured };
        f.on_event(&again);
        assert_eq!(f.lower_bound(), bound);
        let strike = CycleEvent { strike_number: 1, offset_after_m: 0.5e-3, ..event(CycleEventKind::Strike) };
        assert!(matches!(f.on_event(&strike), Next::ShowStrike(_)));
        // The planner's cycle time for our cycle, motion's state while it moves.
        let mut status = planner(10, ID, PlannerPhase::Striking);
        status.planner.as_mut().unwrap().cycle_time_s = 2.46;
        status.motion = Some(MotionStatus { state: AxisState::AwaitingAngle.code(), ..Default::default() });
        f.on_status(&status, t0);
        let line = f.progress_line();
        assert_eq!(
            line,
            format!(
                "[####------] strike 1/30  offset 500.000 µm  awaiting angle  2.5 s (≥ {:.1} s)",
                bound.total_s
            )
        );
        // Standing still, the planner's phase; without the planner's count, the plant's clock
        // from the acceptance (at 2 s).
        let mut status = planner(10, ID, PlannerPhase::Measuring);
        status.motion = Some(MotionStatus { state: AxisState::Standstill.code(), ..Default::default() });
        status.plant = Some(PlantStatus { time_ns: 5_100_000_000, ..Default::default() });
        f.on_status(&status, t0);
        assert!(f.progress_line().ends_with("  measuring  3.1 s (≥ 2.7 s)"), "{}", f.progress_line());
    }

    #[test]
    fn the_lower_bound_follows_the_mode_the_planner_names() {
        let t0 = Instant::now();
        let mut f = CycleFollower::new(ID, &CellConfig::default(), t0);
        let stopped = CycleEvent {
            plant_time_ns: 1,
            planner_mode: PlannerMode::Stopped.code(),
            ..event(CycleEventKind::Accepted)
        };
        f.on_event(&stopped);
        let mut config = CellConfig::default();
        config.planner.mode = PlannerMode::Stopped;
        assert_eq!(f.lower_bound(), cycle_time::lower_bound(&config, 20e-3));
        assert!(f.lower_bound().total_s > 14.0);
        // An event without a mode (code 0) changes nothing.
        f.on_event(&event(CycleEventKind::Measured));
        assert_eq!(f.config.planner.mode, PlannerMode::Stopped);
    }

    #[test]
    fn the_summary_carries_the_planners_times_and_the_bound_from_the_first_measurement() {
        let t0 = Instant::now();
        let mut f = accepted(t0);
        let measured = CycleEvent { offset_before_m: 15e-3, ..event(CycleEventKind::Measured) };
        f.on_event(&measured);
        let phase_times = CyclePhaseTimes {
            measuring_s: 1.1,
            settling_s: 0.8,
            awaiting_angle_s: 2.4,
            approach_s: 0.6,
            striking_s: 1.22,
        };
        let done = CycleEvent {
            end: CycleEnd::Converged.code(),
            strike_number: 4,
            plant_time_ns: 8_200_000_000,
            planner_mode: PlannerMode::OnTheFly.code(),
            cycle_time_s: 6.12,
            phase_times,
            ..event(CycleEventKind::Done)
        };
        let s = f.summary(&done, &CellStatus::default(), t0);
        assert_eq!(
            (s.cycle_time_s, s.phase_times, s.planner_mode),
            (6.12, phase_times, Some(PlannerMode::OnTheFly))
        );
        assert_eq!(s.lower_bound, cycle_time::lower_bound(&CellConfig::default(), 15e-3));
        assert_eq!(s.lower_bound_start_offset_m, 15e-3);
        let v = crate::output::done_json(&s);
        assert_eq!(
            (v["cycle_time_s"].as_f64(), v["planner_mode"].as_str()),
            (Some(6.12), Some("on-the-fly"))
        );
        assert_eq!(v["cycle_time_lower_bound_s"].as_f64(), Some(s.lower_bound.total_s));
        assert_eq!(v["phase_times_s"]["awaiting_angle"], 2.4);
        // With no measurement, the configured start offset (20 mm: 4.60 s).
        let unmeasured = accepted(t0).summary(&done, &CellStatus::default(), t0);
        assert_eq!(unmeasured.lower_bound_start_offset_m, 20e-3);
        assert!((unmeasured.lower_bound.total_s - 4.600_208).abs() < 1e-6, "{:?}", unmeasured.lower_bound);
    }

    #[test]
    fn the_summary_names_motions_latched_fault_only_for_a_failed_cycle() {
        let t0 = Instant::now();
        let f = accepted(t0);
        let done = CycleEvent {
            end: CycleEnd::MotionFault.code(),
            strike_number: 4,
            plant_time_ns: 12_000_000_000,
            ..event(CycleEventKind::Done)
        };
        let latched = MotionStatus {
            state: AxisState::ErrorStop.code(),
            last_reason: Reason::FollowingError.code(),
            ..Default::default()
        };
        let status = CellStatus { motion: Some(latched), ..Default::default() };
        let s = f.summary(&done, &status, t0 + Duration::from_secs(3));
        assert!(!s.converged);
        assert_eq!((s.cycle_id, s.strikes, s.end), (ID, 4, CycleEnd::MotionFault));
        assert_eq!(s.motion_reason, Some(Reason::FollowingError));
        assert!((s.plant_time_s - 10.0).abs() < 1e-9 && (s.wall_time_s - 3.0).abs() < 1e-9);
        // No cycle time from the planner: the plant's clock; no mode named.
        assert_eq!((s.cycle_time_s, s.planner_mode), (s.plant_time_s, None));
        let carried = CycleEvent { motion_reason: Reason::NoContact.code(), ..done };
        assert_eq!(f.summary(&carried, &status, t0).motion_reason, Some(Reason::NoContact));
        let converged = CycleEvent { end: CycleEnd::Converged.code(), ..done };
        let s = f.summary(&converged, &status, t0);
        assert!(s.converged);
        assert_eq!(s.motion_reason, None);
    }
}
