//! The slide/table axis: a PLCopen-like state machine that executes impulse commands
//! (align → approach → strike or push → brake → retract). One call per sensor sample; the
//! output is written into a caller-owned buffer so the loop never allocates.
//!
//! Its parts, each testable on its own: the [`stream_guard`] decodes and refuses samples,
//! the [`monitor`] trips error-stop, the [`controller`] makes the slide follow its reference
//! ([`drive_hold`]: also where the drive took it through periods it held),
//! the [`contact`] detector sees the part, [`table`] drives the rotary table; [`phase`] is
//! the state with its data, and `sequence` steps it.

mod contact;
mod controller;
mod current_loop;
mod drive_hold;
mod monitor;
mod phase;
mod sequence;
mod stops;
mod stream_guard;
mod table;

use cell_shared::config::CellConfig;
use cell_shared::geometry::wrap_pi;
use cell_shared::messages::{
    AxisState, ControlKind, ControlRequest, CycleEvent, CycleEventKind, DriveCommand, ImpulseCommand,
    ImpulseOutcome, ImpulseReport, MotionStatus, Reason, SensorSample, DRIVE_ENABLED, DRIVE_HOLD,
    DRIVE_QUICK_STOP, MOTION_AT_REST,
};
use cell_shared::request_order::AbortLine;

use crate::validate::{check_impulse, ImpulseLimits};
use contact::DetectorSettings;
use controller::PositionController;
use current_loop::CurrentLoop;
use drive_hold::{DriveHold, HoldSetPoint};
use monitor::{Commanded, Monitor};
use phase::{Phase, RunningImpulse};
use stream_guard::{Measured, StreamGuard};
use table::TableAxis;

/// Slide is "home" within this distance.
const HOME_TOLERANCE_M: f64 = 10e-6;
/// Longest a parked slide waits for the next impulse of its cycle: well above the longest
/// gap between strikes on the fly (settling, a measuring turn, a push's table stop: a few
/// seconds), so a live cycle never loses its park to it.
const PARK_TIMEOUT_S: f64 = 10.0;

/// What one period produces: the drive command (always) and, sometimes, a report.
#[derive(Debug, Clone, Copy, Default)]
pub struct AxisOutput {
    pub drive: DriveCommand,
    pub report: Option<ImpulseReport>,
}

#[derive(Clone)]
pub struct Axis {
    limits: ImpulseLimits,
    period_s: f64,
    home_m: f64,
    approach_velocity_m_per_s: f64,
    approach_acceleration_m_per_s2: f64,
    align_timeout_periods: u64,
    max_command_age_ns: u64,
    error_stop_deceleration_m_per_s2: f64,
    /// The planner may read samples motion has not processed yet (commands are drained before
    /// the newest sample; a lockstep plant steps on without a slow motion): up to 1 s of plant
    /// time "ahead" is not the future.
    future_allowance_ns: u64,
    guard: StreamGuard,
    monitor: Monitor,
    controller: PositionController,
    table: TableAxis,
    detector: DetectorSettings,

    phase: Phase,
    periods_in_state: u64,
    periods: u64,
    last_reason: Reason,
    active_cycle_id: u64,
    last_strike_number: u32,
    last_request_id: u64,
    /// The request id the last status published said was handled.
    reported_request_id: u64,
    /// The starts the aborts handled so far cancel: motion follows no such cycle, whatever
    /// the planner (which may hear of the abort later) announces.
    aborts: AbortLine,
    /// Plant time the last impulse ended: measurements before it are out of date.
    last_impulse_end_ns: u64,
    /// The force the last command wanted over its period (its mean).
    last_force_n: f64,
    /// The drive's current loop: the demand that gives that mean.
    current_loop: CurrentLoop,
    /// What the drive holds through a missing command.
    drive_hold: DriveHold,
    /// Consecutive periods motion has commanded the drive enabled.
    enabled_periods: u32,
    /// The state the last status published said.
    reported_state: Option<AxisState>,
    /// On the fly: the slide position behind which (toward home) the tip is outside the
    /// circle the turning part sweeps, as the last impulse said (where it waited to strike);
    /// home until an impulse of this part says.
    clear_line_m: f64,
}

/// Below this the slide counts as still: 20 counts of the 50 nm encoder per millisecond
/// period, well above its quantisation and well below any move.
const SETTLED_SLIDE_SPEED_M_PER_S: f64 = 1e-3;
/// Below this the table counts as still (a few counts of its encoder per period).
const SETTLED_TABLE_RATE_RAD_PER_S: f64 = 0.02;

impl Axis {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let m = &config.motion;
        let period_s = config.servo_period_s();
        let guard = StreamGuard::new(config);
        Self {
            limits: ImpulseLimits::new(config),
            period_s,
            home_m: a.slide_home_m,
            approach_velocity_m_per_s: m.approach_velocity_m_per_s,
            // A ramp of several periods: a 40 Hz position loop follows it without overshoot.
            approach_acceleration_m_per_s2: 0.05 * a.slide_max_acceleration_m_per_s2,
            align_timeout_periods: (m.align_timeout_s / period_s) as u64,
            max_command_age_ns: (m.max_command_age_s * 1e9) as u64,
            error_stop_deceleration_m_per_s2: m.error_stop_deceleration_m_per_s2,
            future_allowance_ns: 1_000_000_000,
            detector: DetectorSettings::new(config, guard.slide_resolution_m()),
            guard,
            monitor: Monitor::new(config),
            controller: PositionController::new(config),
            table: TableAxis::new(config),
            phase: Phase::Disabled,
            periods_in_state: 0,
            periods: 0,
            last_reason: Reason::None,
            active_cycle_id: 0,
            last_strike_number: 0,
            last_request_id: 0,
            reported_request_id: 0,
            aborts: AbortLine::default(),
            last_impulse_end_ns: 0,
            last_force_n: 0.0,
            current_loop: CurrentLoop::new(config),
            drive_hold: DriveHold::new(a.slide_home_m),
            enabled_periods: 0,
            reported_state: None,
            clear_line_m: a.slide_home_m,
        }
    }

    pub fn state(&self) -> AxisState {
        self.phase.state()
    }

    /// True when nothing moves the slide (safe to shut down).
    pub fn at_rest(&self) -> bool {
        matches!(self.phase, Phase::Disabled | Phase::Standstill | Phase::ErrorStop { .. })
            && self.controller.reference().velocity_m_per_s == 0.0
    }

    /// The turning part cannot come round into the tip: the table is still, or the slide
    /// is behind the line outside the part's swept circle. (The slide may still go to the
    /// part: this says what the part can do, the state what the slide does.)
    pub fn out_of_the_parts_way(&self) -> bool {
        let Some(m) = self.guard.latest() else { return false };
        m.table_rate_rad_per_s.abs() < SETTLED_TABLE_RATE_RAD_PER_S
            || m.slide_m <= self.clear_line_m + HOME_TOLERANCE_M
    }

    /// Both axes at rest by motion's own measurement: in a state that moves nothing, the
    /// slide still, and the table stopped where it is meant to stop (an error-stop, torque
    /// off, a standstill after an abort); a standstill table that is meant to turn (at the
    /// measuring speed, ready for the next cycle) is doing its idle duty. An error-stop is
    /// not rest until the slide and the table have come to a stop.
    pub fn axes_settled(&self) -> bool {
        let Some(m) = self.guard.latest() else { return false };
        let table_meant_to_stop = match self.phase {
            Phase::Standstill => self.table.standstill_rad_per_s == 0.0,
            _ => true,
        };
        self.at_rest()
            && m.slide_velocity_m_per_s.abs() < SETTLED_SLIDE_SPEED_M_PER_S
            && (!table_meant_to_stop || m.table_rate_rad_per_s.abs() < SETTLED_TABLE_RATE_RAD_PER_S)
    }

    /// Standing still beside the part, on the fly: the slide goes home when the cycle ends,
    /// so there is still something to do (a lockstep plant must not hold its clock).
    fn parked_away(&self) -> bool {
        matches!(self.phase, Phase::Standstill)
            && (self.controller.reference().position_m - self.home_m).abs() > HOME_TOLERANCE_M
    }

    /// Applies a supervisor request. Returns a report when it ends an impulse (abort).
    pub fn handle_control(&mut self, req: &ControlRequest) -> Option<ImpulseReport> {
        self.last_request_id = req.request_id;
        let kind = ControlKind::from_code(req.kind);
        // Whether it stops the running cycle is decided before it joins the line.
        let abort_applies = self.abort_applies(req.request_id);
        if matches!(kind, Some(ControlKind::Abort | ControlKind::Shutdown)) {
            self.aborts.on_abort(req.request_id);
        }
        match kind {
            // The planner decides whether a start is accepted; motion follows its
            // announcement (see `handle_cycle_event`), so a refused second start cannot
            // displace the running cycle.
            Some(ControlKind::StartCycle) => None,
            // A new part: only home is known to be outside its reach.
            Some(ControlKind::PlacePart) => {
                self.clear_line_m = self.home_m;
                None
            }
            Some(ControlKind::Abort) if !abort_applies => None,
            Some(ControlKind::Abort) | Some(ControlKind::Shutdown) => {
                self.active_cycle_id = 0;
                // Both axes stop: the table ramps down at its acceleration limit and stays
                // at rest until the next cycle; a slide parked near the part goes home.
                self.table.standstill_rad_per_s = 0.0;
                if matches!(self.phase, Phase::Standstill | Phase::Park { .. }) {
                    self.go_home_if_away();
                }
                if matches!(
                    self.phase,
                    Phase::Disabled | Phase::Standstill | Phase::Retract { impulse: None }
                ) {
                    return None;
                }
                if matches!(self.phase, Phase::ErrorStop { .. }) {
                    return None;
                }
                let deceleration_m_per_s2 = self.plan_stop_between_samples();
                self.end_impulse(
                    Phase::Stopping { deceleration_m_per_s2, settled: 0 },
                    ImpulseOutcome::Failed,
                    Reason::Aborted,
                )
            }
            Some(ControlKind::Reset) => {
                if let Phase::ErrorStop { .. } = self.phase {
                    self.last_reason = Reason::None;
                    // Re-enable where the slide is now (it may have moved since the stop).
                    let slide_m = self.guard.latest().map_or(self.home_m, |m| m.slide_m);
                    self.controller.rebase_at_rest(slide_m);
                    self.enter(Phase::Retract { impulse: None });
                }
                None
            }
            None => {
                self.last_reason = Reason::UnknownCode;
                None
            }
        }
    }

    /// An abort stops the cycle running when that cycle was asked for before it, and
    /// whatever moves when no cycle runs; a cycle asked for after the abort carries on.
    fn abort_applies(&self, abort_request_id: u64) -> bool {
        self.active_cycle_id == 0 || self.active_cycle_id <= abort_request_id
    }

    /// Follows the planner's cycle announcements: impulses are accepted only for the cycle
    /// the planner accepted and has not yet ended, and not for one an abort cancelled (the
    /// planner may announce it before it hears of the abort).
    pub fn handle_cycle_event(&mut self, event: &CycleEvent) {
        match event.event_kind() {
            Some(CycleEventKind::Accepted) if self.aborts.cancels(event.cycle_id) => {}
            Some(CycleEventKind::Accepted) => {
                self.active_cycle_id = event.cycle_id;
                self.last_strike_number = 0;
                self.table.standstill_rad_per_s = self.table.measure_rad_per_s;
            }
            Some(CycleEventKind::Done) if event.cycle_id == self.active_cycle_id => {
                self.active_cycle_id = 0;
                // The cycle is over: the slide leaves its park for home.
                self.table.standstill_rad_per_s = self.table.measure_rad_per_s;
                if matches!(self.phase, Phase::Standstill | Phase::Park { .. }) {
                    self.go_home_if_away();
                }
            }
            _ => {}
        }
    }

    /// From standstill away from home (parked beside the part): retract home.
    fn go_home_if_away(&mut self) {
        let slide_m = self.controller.reference().position_m;
        if (slide_m - self.home_m).abs() > HOME_TOLERANCE_M {
            self.enter(Phase::Retract { impulse: None });
        }
    }

    /// Accepts or refuses an impulse command. A refusal comes back as a report at once.
    pub fn handle_impulse(&mut self, cmd: &ImpulseCommand) -> Option<ImpulseReport> {
        // A refusal answers the sender in its report; `last_reason` keeps the last fault (so
        // status still says why motion latched error-stop after refusing what came next).
        let refusal = check_impulse(cmd, &self.limits).err().or_else(|| self.refusal(cmd));
        if let Some(reason) = refusal {
            return Some(ImpulseReport {
                cycle_id: cmd.cycle_id,
                strike_number: cmd.strike_number,
                outcome: ImpulseOutcome::Refused.code(),
                reason: reason.code(),
                commanded_velocity_m_per_s: cmd.strike_velocity_m_per_s,
                ..Default::default()
            });
        }
        let table_now = self.guard.latest().map_or(0.0, |m| m.table_rad);
        self.last_strike_number = cmd.strike_number;
        let on_the_fly = cmd.table_velocity_rad_per_s != 0.0;
        let impulse = RunningImpulse {
            cmd: *cmd,
            // Stopped: the shortest way round to the commanded orientation. On the fly: the
            // orientation, whichever revolution comes first.
            table_target_rad: if on_the_fly {
                cmd.table_angle_rad
            } else {
                table_now + wrap_pi(cmd.table_angle_rad - table_now)
            },
            report: ImpulseReport {
                cycle_id: cmd.cycle_id,
                strike_number: cmd.strike_number,
                commanded_velocity_m_per_s: cmd.strike_velocity_m_per_s,
                ..Default::default()
            },
            reruns: 0,
        };
        if on_the_fly {
            // The table comes to the strike's speed while the slide approaches.
            self.table.standstill_rad_per_s = cmd.table_velocity_rad_per_s;
            self.clear_line_m = self.approach_end_m(&impulse);
            self.enter(Phase::Approach { impulse });
        } else {
            self.enter(Phase::Aligning { impulse, aligned_periods: 0 });
        }
        None
    }

    /// Why a valid impulse cannot be taken now, if it cannot.
    fn refusal(&self, cmd: &ImpulseCommand) -> Option<Reason> {
        let now_ns = self.guard.latest().map_or(0, |m| m.time_ns);
        if let Phase::ErrorStop { .. } = self.phase {
            Some(Reason::InErrorStop)
        } else if self.active_cycle_id == 0 {
            Some(Reason::NoActiveCycle)
        } else if cmd.cycle_id != self.active_cycle_id {
            Some(Reason::WrongCycle)
        } else if cmd.strike_number <= self.last_strike_number {
            Some(Reason::Duplicate)
        } else if cmd.measured_at_ns > now_ns + self.future_allowance_ns
            || cmd.measured_at_ns < self.last_impulse_end_ns
            || now_ns.saturating_sub(cmd.measured_at_ns) > self.max_command_age_ns
        {
            // From the future, from before the last strike moved the part, or simply old.
            // (A measurement a little ahead of `now_ns` is allowed and has age zero: an unsigned
            // difference would wrap and call it ancient.)
            Some(Reason::Stale)
        } else if !matches!(self.phase, Phase::Standstill | Phase::Park { .. }) {
            Some(Reason::Busy)
        } else {
            None
        }
    }

    /// Samples stopped arriving: latch error-stop. (No drive command can be sent without a
    /// sample to answer; the drive's own watchdog stops the slide and takes torque off.)
    pub fn on_sensor_timeout(&mut self) -> Option<ImpulseReport> {
        if matches!(self.phase, Phase::Disabled | Phase::ErrorStop { .. }) {
            return None;
        }
        self.fault(Reason::SensorTimeout, self.guard.latest().as_ref())
    }

    /// One servo period: measure, monitor, step the state machine, command the drive.
    pub fn on_sample(&mut self, sample: &SensorSample, out: &mut AxisOutput) {
        out.report = None;
        let m = match self.guard.accept(sample) {
            Ok(m) => m,
            Err(fault) => return self.answer_refused(sample, fault, out),
        };
        self.periods += 1;
        self.periods_in_state += 1;
        if !matches!(self.phase, Phase::ErrorStop { .. }) {
            let commanded = Commanded {
                axis_enabled: !matches!(self.phase, Phase::Disabled),
                enabled_periods: self.enabled_periods,
            };
            if let Some(reason) = self.monitor.check(&m, commanded) {
                out.report = self.fault(reason, Some(&m));
            }
        }
        let table_velocity = self.step(&m, out);
        // Checked once the reference has advanced (and followed the drive through a gap).
        if self.phase.servoing() && self.monitor.following_error(self.controller.reference_now().0, m.slide_m)
        {
            out.report = self.fault_after_the_step(Reason::FollowingError, &m);
        }
        self.command_drive(sample.sequence, &m, table_velocity, out);
    }

    fn command_drive(&mut self, sequence: u64, m: &Measured, table_velocity: f64, out: &mut AxisOutput) {
        let torque_on = !self.phase.torque_off();
        let force = if torque_on { self.controller.force(m.slide_m, m.slide_velocity_m_per_s) } else { 0.0 };
        let reference = self.controller.reference();
        self.last_force_n = force;
        if m.held_periods > 0 || !torque_on {
            // The drive's own loop, or none, set the motor's force since the last demand.
            self.current_loop.reset(if torque_on { m.drive_force_n.unwrap_or(0.0) } else { 0.0 });
        }
        let demand_n = if torque_on { self.current_loop.demand_for(force) } else { 0.0 };
        let hold = HoldSetPoint {
            velocity_m_per_s: if torque_on { reference.velocity_m_per_s } else { 0.0 },
            limit_m: self.hold_limit_m(),
        };
        self.drive_hold.sent(hold);
        out.drive = DriveCommand {
            answers_sequence: sequence,
            slide_force_n: demand_n,
            slide_velocity_setpoint_m_per_s: hold.velocity_m_per_s,
            slide_hold_limit_m: hold.limit_m,
            slide_hold_deceleration_m_per_s2: self.error_stop_deceleration_m_per_s2,
            table_velocity_rad_per_s: self.table.limited(table_velocity),
            flags: if torque_on { DRIVE_ENABLED } else { 0 },
            motion_flags: self.motion_flags(),
        };
        self.enabled_periods = if torque_on { self.enabled_periods.saturating_add(1) } else { 0 };
    }

    /// What motion tells the lockstep plant with each answer. The plant holds its clock only
    /// once the axes have stopped moving: a clock held on a braking slide or a running-down
    /// table would freeze them.
    fn motion_flags(&self) -> u32 {
        if self.axes_settled() && !self.parked_away() {
            MOTION_AT_REST
        } else {
            0
        }
    }

    /// How far the drive may carry the slide on its own through missed commands (see
    /// `DriveCommand::slide_hold_limit_m`): where the state's own goal is (the approach's
    /// end, the strike's search limit, the push's end, home), else where the reference can
    /// stop at the error-stop deceleration.
    fn hold_limit_m(&self) -> f64 {
        match &self.phase {
            Phase::Approach { impulse } | Phase::AwaitingAngle { impulse, .. } => {
                self.approach_end_m(impulse)
            }
            Phase::Strike { impulse, .. } => impulse.cmd.expected_contact_m + self.limits.contact_search_m,
            Phase::Push { impulse } | Phase::Drive { impulse, .. } => {
                impulse.cmd.expected_contact_m + impulse.cmd.push_distance_m
            }
            Phase::Retract { .. } => self.home_m,
            Phase::Park { target_m, .. } => *target_m,
            _ => self.controller.stop_point_m(self.error_stop_deceleration_m_per_s2),
        }
    }

    /// A refused sample is never acted on: it is answered with `DRIVE_HOLD` (the drive holds
    /// the last velocity set-point; motion is alive, so its watchdog does not count it). A
    /// refusal the guard calls a fault latches error-stop; in error-stop without valid
    /// feedback the drive is told to stop the slide itself from its own encoder (quick stop,
    /// then torque off), never left to coast.
    fn answer_refused(&mut self, sample: &SensorSample, fault: Option<Reason>, out: &mut AxisOutput) {
        out.drive.answers_sequence = sample.sequence;
        if let (Some(reason), false) = (fault, matches!(self.phase, Phase::ErrorStop { .. })) {
            out.report = self.fault(reason, self.guard.latest().as_ref());
        }
        // Anew, not the last answer's: an error-stop latched here leaves the table that was
        // turning at the measuring speed to run down, and a clock held on it would freeze it.
        out.drive.motion_flags = self.motion_flags();
        if let Phase::ErrorStop { torque_off, .. } = self.phase {
            self.current_loop.reset(0.0);
            out.drive.slide_force_n = 0.0;
            out.drive.slide_velocity_setpoint_m_per_s = 0.0;
            out.drive.table_velocity_rad_per_s = 0.0;
            out.drive.flags = if torque_off { 0 } else { DRIVE_QUICK_STOP };
        } else {
            out.drive.flags |= DRIVE_HOLD;
        }
    }

    /// A sample that never reached the axis (an older one behind a newer in the same wake).
    pub fn note_superseded_sample(&mut self) {
        self.guard.note_superseded();
    }

    /// Whether the period of `sequence` publishes a status: every
    /// [`STATUS_EVERY_PERIODS`](cell_shared::services::STATUS_EVERY_PERIODS), and whenever the
    /// state has changed since the last (the planner and `watch` see each transition), and
    /// after each request handled (its sender waits for the answer).
    pub fn status_due(&mut self, sequence: u64) -> bool {
        let state = self.state();
        let due = sequence.is_multiple_of(cell_shared::services::STATUS_EVERY_PERIODS)
            || self.reported_state != Some(state)
            || self.reported_request_id != self.last_request_id;
        if due {
            self.reported_state = Some(state);
            self.reported_request_id = self.last_request_id;
        }
        due
    }

    /// Status snapshot for the supervisor.
    pub fn status(&self, realtime: bool) -> MotionStatus {
        let m = self.guard.latest().unwrap_or_default();
        MotionStatus {
            process_id: std::process::id(),
            state: self.phase.state().code(),
            last_reason: self.last_reason.code(),
            realtime: realtime as u32,
            active_cycle_id: self.active_cycle_id,
            last_handled_request_id: self.last_request_id,
            aborts_through_request_id: self.aborts.through_request_id(),
            periods: self.periods,
            slide_position_m: m.slide_m,
            slide_velocity_m_per_s: m.slide_velocity_m_per_s,
            table_angle_rad: m.table_rad,
            table_velocity_rad_per_s: m.table_rate_rad_per_s,
            axes_settled: self.axes_settled() as u32,
            out_of_the_parts_way: self.out_of_the_parts_way() as u32,
            last_sample_time_ns: m.time_ns,
            rejected_samples: self.guard.refused(),
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests;
