//! The slide/table axis: a PLCopen-like state machine that executes impulse commands
//! (align → approach → strike or push → brake → retract) and the slide's position
//! controller. One call per sensor sample; the output is written into a caller-owned
//! buffer so the loop never allocates.

use cell_shared::config::CellConfig;
use cell_shared::geometry::{wrap_pi, Encoders};
use cell_shared::messages::{
    AxisState, ControlKind, ControlRequest, CycleEvent, CycleEventKind, DriveCommand, ImpulseCommand,
    ImpulseMode, ImpulseOutcome, ImpulseReport, MotionStatus, Reason, SensorSample, DRIVE_ENABLED,
    DRIVE_FAULT, DRIVE_HOLD, DRIVE_QUICK_STOP,
};

use cell_shared::stream::SuccessorCheck;

use crate::trajectory::{Goal, Reference};
use crate::validate::{check_impulse, ImpulseLimits, PUSH_SLOW_ZONE_M};

/// Samples averaged for the velocity before contact (and needed before detection arms).
const VELOCITY_WINDOW: usize = 8;
/// Contact is declared when the measured velocity falls this fraction below the cruise mean.
const CONTACT_DROP_FRACTION: f64 = 0.12;
/// ...and at least this many encoder counts per period below it (quantisation noise).
const CONTACT_DROP_MIN_COUNTS: f64 = 3.0;
/// Periods the table must stay inside the alignment tolerance.
const ALIGN_SETTLE_PERIODS: u32 = 10;
/// Periods the slide must stay settled after a stop (brake, abort, error-stop) before the
/// next step (retract, torque off).
const BRAKE_HOLD_PERIODS: u32 = 10;
/// Settled enough to retract after a brake or an abort.
const SETTLED_M_PER_S: f64 = 1e-3;
/// A controlled stop (abort, fault) takes at least this many periods.
const STOP_PERIODS: f64 = 4.0;
/// Proportional gain of the table's angle hold (1/s).
const TABLE_ANGLE_GAIN_PER_S: f64 = 20.0;
/// Periods of enabling commands after which a disabled drive at standstill is a fault (the
/// first samples still show the drive as it was before motion enabled it).
const DRIVE_ENABLE_SETTLE_PERIODS: u32 = 3;
/// Error-stop's controlled stop is complete (torque goes off) once the slide has stayed below
/// this speed for `BRAKE_HOLD_PERIODS`.
const SS1_AT_REST_M_PER_S: f64 = 1e-4;
/// ...or, whatever the slide does, this long after the stop began (then torque off anyway).
const SS1_MAX_S: f64 = 0.5;
/// Slide is "home" within this distance.
const HOME_TOLERANCE_M: f64 = 10e-6;

/// What one period produces: the drive command (always) and, sometimes, a report.
#[derive(Debug, Clone, Copy, Default)]
pub struct AxisOutput {
    pub drive: DriveCommand,
    pub report: Option<ImpulseReport>,
}

/// The impulse being executed and what was measured of it.
#[derive(Debug, Clone, Copy)]
struct Job {
    cmd: ImpulseCommand,
    table_target_rad: f64,
    report: ImpulseReport,
}

#[derive(Debug, Clone, Copy, Default)]
struct Measured {
    time_ns: u64,
    /// Sequence distance from the previous valid sample (1 unless periods were missed).
    periods_since_last: u64,
    drive_flags: u32,
    slide_m: f64,
    slide_velocity_m_per_s: f64,
    table_rad: f64,
    table_rate_rad_per_s: f64,
}

pub struct Axis {
    limits: ImpulseLimits,
    encoders: Encoders,
    period_s: f64,
    slide_mass_kg: f64,
    max_force_n: f64,
    kp_n_per_m: f64,
    kd_n_s_per_m: f64,
    friction_n: f64,
    viscous_n_s_per_m: f64,
    home_m: f64,
    approach_velocity_m_per_s: f64,
    approach_acceleration_m_per_s2: f64,
    table_measure_rad_per_s: f64,
    table_max_rad_per_s: f64,
    table_max_accel_rad_per_s2: f64,
    align_tolerance_rad: f64,
    align_timeout_periods: u64,
    max_command_age_ns: u64,
    successor: SuccessorCheck,
    /// The last sample accepted (the next must be its valid successor).
    last_valid: Option<SensorSample>,
    /// Consecutive refused samples after which the stream counts as faulty.
    stream_fault_limit: u32,
    rejected_samples: u64,
    consecutive_rejected: u32,
    /// Monitoring, every period: speed and following-error trips.
    overspeed_limit_m_per_s: f64,
    following_error_limit_m: f64,
    error_stop_deceleration_m_per_s2: f64,
    /// The hold limit of the last command sent (where the drive stops a held velocity).
    sent_hold_limit_m: f64,
    /// Error-stop's stop is over (or the drive stopped the slide itself): torque off until
    /// a reset.
    torque_off: bool,
    /// Periods in a row the slide has been settled after a stop (see `count_settled`).
    settled_periods: u32,
    /// Consecutive periods motion has commanded the drive enabled.
    enabled_periods: u32,
    /// Plant time the last impulse ended: measurements before it are out of date.
    last_impulse_end_ns: u64,
    /// The planner may read samples motion has not processed yet (commands are drained before
    /// the newest sample; a lockstep plant steps on without a slow motion): up to 1 s of plant
    /// time "ahead" is not the future.
    future_allowance_ns: u64,

    state: AxisState,
    last_reason: Reason,
    active_cycle_id: u64,
    last_strike_number: u32,
    last_request_id: u64,
    job: Option<Job>,
    reference: Reference,
    table_hold_rad: f64,
    now: Option<Measured>,
    periods_in_state: u64,
    aligned_periods: u32,
    velocities: [f64; VELOCITY_WINDOW],
    velocity_count: usize,
    cruise_periods: u64,
    arm_after_periods: u64,
    /// Force beyond friction compensation commanded for the period just applied.
    last_force_excess_n: f64,
    /// Deceleration of the controlled stop in progress.
    stop_deceleration_m_per_s2: f64,
    /// Force commanded for the period just applied.
    last_force_n: f64,
    /// Servo impulse that acted on the slide during the contact (removed from the
    /// after-contact velocity).
    servo_impulse_n_s: f64,
    /// The first braking period still has to yield the after-contact velocity.
    after_velocity_pending: bool,
    periods: u64,
}

impl Axis {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let m = &config.motion;
        let omega = core::f64::consts::TAU * m.position_bandwidth_hz;
        let period_s = config.servo_period_s();
        Self {
            limits: ImpulseLimits::new(config),
            encoders: Encoders::new(a),
            period_s,
            slide_mass_kg: a.slide_mass_kg,
            max_force_n: a.slide_max_force_n,
            kp_n_per_m: a.slide_mass_kg * omega * omega,
            kd_n_s_per_m: 2.0 * 0.8 * a.slide_mass_kg * omega,
            friction_n: m.slide_friction_n,
            viscous_n_s_per_m: m.slide_viscous_n_s_per_m,
            home_m: a.slide_home_m,
            approach_velocity_m_per_s: m.approach_velocity_m_per_s,
            // A ramp of several periods: a 40 Hz position loop follows it without overshoot.
            approach_acceleration_m_per_s2: 0.05 * a.slide_max_acceleration_m_per_s2,
            table_measure_rad_per_s: m.measure_table_velocity_rad_per_s,
            table_max_rad_per_s: a.table_max_velocity_rad_per_s,
            table_max_accel_rad_per_s2: a.table_max_acceleration_rad_per_s2,
            align_tolerance_rad: m.align_tolerance_rad,
            align_timeout_periods: (m.align_timeout_s / period_s) as u64,
            max_command_age_ns: (m.max_command_age_s * 1e9) as u64,
            successor: SuccessorCheck::new(config),
            last_valid: None,
            stream_fault_limit: m.sensor_timeout_periods,
            rejected_samples: 0,
            consecutive_rejected: 0,
            overspeed_limit_m_per_s: a.slide_max_velocity_m_per_s * (1.0 + m.overspeed_margin),
            following_error_limit_m: a.slide_max_velocity_m_per_s * m.following_error_time_s,
            error_stop_deceleration_m_per_s2: m.error_stop_deceleration_m_per_s2,
            sent_hold_limit_m: a.slide_home_m,
            torque_off: false,
            settled_periods: 0,
            enabled_periods: 0,
            last_impulse_end_ns: 0,
            future_allowance_ns: 1_000_000_000,
            state: AxisState::Disabled,
            last_reason: Reason::None,
            active_cycle_id: 0,
            last_strike_number: 0,
            last_request_id: 0,
            job: None,
            reference: Reference::default(),
            table_hold_rad: 0.0,
            now: None,
            periods_in_state: 0,
            aligned_periods: 0,
            velocities: [0.0; VELOCITY_WINDOW],
            velocity_count: 0,
            cruise_periods: 0,
            arm_after_periods: ((0.5 * m.strike_settle_s / period_s) as u64).max(VELOCITY_WINDOW as u64),
            last_force_excess_n: 0.0,
            stop_deceleration_m_per_s2: 1e-3,
            servo_impulse_n_s: 0.0,
            last_force_n: 0.0,
            after_velocity_pending: false,
            periods: 0,
        }
    }

    pub fn state(&self) -> AxisState {
        self.state
    }

    /// True when nothing moves the slide (safe to shut down).
    pub fn at_rest(&self) -> bool {
        matches!(self.state, AxisState::Disabled | AxisState::Standstill | AxisState::ErrorStop)
            && self.reference.velocity_m_per_s == 0.0
    }

    /// Applies a supervisor request. Returns a report when it ends an impulse (abort).
    pub fn handle_control(&mut self, req: &ControlRequest) -> Option<ImpulseReport> {
        self.last_request_id = req.request_id;
        match ControlKind::from_code(req.kind) {
            // The planner decides whether a start is accepted; motion follows its
            // announcement (see `handle_cycle_event`), so a refused second start cannot
            // displace the running cycle.
            Some(ControlKind::StartCycle) | Some(ControlKind::PlacePart) => None,
            Some(ControlKind::Abort) | Some(ControlKind::Shutdown) => {
                self.active_cycle_id = 0;
                if !matches!(self.state, AxisState::Disabled | AxisState::Standstill | AxisState::ErrorStop) {
                    self.enter(AxisState::Stopping);
                }
                self.finish_job(ImpulseOutcome::Failed, Reason::Aborted)
            }
            Some(ControlKind::Reset) => {
                if self.state == AxisState::ErrorStop {
                    self.last_reason = Reason::None;
                    self.torque_off = false;
                    // Re-enable where the slide is now (it may have moved since the stop).
                    self.reference = Reference::at_rest(self.now.map_or(self.home_m, |m| m.slide_m));
                    self.enter(AxisState::Retract);
                }
                None
            }
            None => {
                self.last_reason = Reason::UnknownCode;
                None
            }
        }
    }

    /// Follows the planner's cycle announcements: impulses are accepted only for the cycle
    /// the planner accepted and has not yet ended.
    pub fn handle_cycle_event(&mut self, event: &CycleEvent) {
        match event.event_kind() {
            Some(CycleEventKind::Accepted) => {
                self.active_cycle_id = event.cycle_id;
                self.last_strike_number = 0;
            }
            Some(CycleEventKind::Done) if event.cycle_id == self.active_cycle_id => self.active_cycle_id = 0,
            _ => {}
        }
    }

    /// Accepts or refuses an impulse command. A refusal comes back as a report at once.
    pub fn handle_impulse(&mut self, cmd: &ImpulseCommand) -> Option<ImpulseReport> {
        let refuse = |reason: Reason| {
            Some(ImpulseReport {
                cycle_id: cmd.cycle_id,
                strike_number: cmd.strike_number,
                outcome: ImpulseOutcome::Refused.code(),
                reason: reason.code(),
                commanded_velocity_m_per_s: cmd.strike_velocity_m_per_s,
                ..Default::default()
            })
        };
        // A refusal answers the sender in its report; `last_reason` keeps the last fault (so
        // status still says why motion latched error-stop after refusing what came next).
        if let Err(reason) = check_impulse(cmd, &self.limits) {
            return refuse(reason);
        }
        let now_ns = self.now.map_or(0, |m| m.time_ns);
        let reason = if self.state == AxisState::ErrorStop {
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
        } else if self.state != AxisState::Standstill || self.job.is_some() {
            Some(Reason::Busy)
        } else {
            None
        };
        if let Some(reason) = reason {
            return refuse(reason);
        }
        let table_now = self.now.map_or(0.0, |m| m.table_rad);
        self.last_strike_number = cmd.strike_number;
        self.job = Some(Job {
            cmd: *cmd,
            // Shortest way round to the commanded orientation.
            table_target_rad: table_now + wrap_pi(cmd.table_angle_rad - table_now),
            report: ImpulseReport {
                cycle_id: cmd.cycle_id,
                strike_number: cmd.strike_number,
                commanded_velocity_m_per_s: cmd.strike_velocity_m_per_s,
                ..Default::default()
            },
        });
        self.enter(AxisState::Aligning);
        None
    }

    /// Samples stopped arriving: latch error-stop. (No drive command can be sent without a
    /// sample to answer; the drive's own watchdog stops the slide and takes torque off.)
    pub fn on_sensor_timeout(&mut self) -> Option<ImpulseReport> {
        if self.state == AxisState::Disabled || self.state == AxisState::ErrorStop {
            return None;
        }
        self.fault(Reason::SensorTimeout)
    }

    /// One servo period: measure, step the state machine, compute the drive command.
    pub fn on_sample(&mut self, sample: &SensorSample, out: &mut AxisOutput) {
        out.report = None;
        let m = match self.measure(sample) {
            Ok(m) => m,
            Err(rejection) => return self.reject_sample(sample, rejection, out),
        };
        self.consecutive_rejected = 0;
        self.periods += 1;
        self.periods_in_state += 1;

        if let Some(reason) = self.monitor(sample, &m) {
            out.report = self.fault(reason);
        }
        let table_velocity = self.step_state(&m, out);
        if self.servoing() && (self.reference_now().0 - m.slide_m).abs() > self.following_error_limit_m {
            out.report = self.fault(Reason::FollowingError);
        }
        let force = self.slide_force(&m);
        self.sent_hold_limit_m = self.hold_limit_m();
        self.last_force_n = force;
        self.last_force_excess_n = force - self.friction_feed_forward(self.reference.velocity_m_per_s);
        let torque_on = self.state != AxisState::Disabled && !self.torque_off;
        out.drive = DriveCommand {
            answers_sequence: sample.sequence,
            slide_force_n: force,
            slide_velocity_setpoint_m_per_s: if torque_on { self.reference.velocity_m_per_s } else { 0.0 },
            slide_hold_limit_m: self.sent_hold_limit_m,
            slide_hold_deceleration_m_per_s2: self.error_stop_deceleration_m_per_s2,
            table_velocity_rad_per_s: table_velocity
                .clamp(-self.table_max_rad_per_s, self.table_max_rad_per_s),
            flags: if torque_on { DRIVE_ENABLED } else { 0 },
            _reserved: 0,
        };
        self.enabled_periods =
            if out.drive.flags & DRIVE_ENABLED != 0 { self.enabled_periods.saturating_add(1) } else { 0 };
    }

    /// Where the approach ends: the run-up's start before the expected contact.
    fn approach_end_m(&self, job: &Job) -> f64 {
        let run_up = if job.cmd.impulse_mode() == Some(ImpulseMode::Push) {
            self.limits.push_run_up_m()
        } else {
            self.limits.strike_run_up_m(job.cmd.strike_velocity_m_per_s)
        };
        job.cmd.expected_contact_m - run_up
    }

    /// How far the drive may carry the slide on its own through missed commands (see
    /// `DriveCommand::slide_hold_limit_m`): where the state's own goal is (the approach's
    /// end, the strike's search limit, the push's end, home), else where the reference can
    /// stop at the error-stop deceleration.
    fn hold_limit_m(&self) -> f64 {
        let r = &self.reference;
        let stop_m = r.position_m
            + r.velocity_m_per_s * r.velocity_m_per_s.abs() / (2.0 * self.error_stop_deceleration_m_per_s2);
        match (self.state, &self.job) {
            (AxisState::Approach, Some(job)) => self.approach_end_m(job),
            (AxisState::Strike, Some(job)) => job.cmd.expected_contact_m + self.limits.contact_search_m,
            (AxisState::Push, Some(job)) => job.cmd.expected_contact_m + job.cmd.push_distance_m,
            (AxisState::Retract, _) => self.home_m,
            _ => stop_m,
        }
    }

    /// The checks of every period (a drive's safety monitoring): travel, the drive's own
    /// state, speed. The following error is checked once the reference has advanced.
    fn monitor(&self, sample: &SensorSample, m: &Measured) -> Option<Reason> {
        if self.state == AxisState::ErrorStop {
            return None;
        }
        if m.slide_m > self.limits.travel_max_m || m.slide_m < self.limits.travel_min_m {
            return Some(Reason::SoftLimit);
        }
        if self.state != AxisState::Disabled && sample.drive_flags & DRIVE_FAULT != 0 {
            return Some(Reason::DriveFault);
        }
        // Torque taken off while motion holds it on — moving, or standing still after
        // commanding it for a while: the axis was not under control.
        let holding =
            self.state != AxisState::Disabled && self.enabled_periods >= DRIVE_ENABLE_SETTLE_PERIODS;
        if holding && sample.drive_flags & DRIVE_ENABLED == 0 {
            return Some(Reason::DriveDisabled);
        }
        if m.slide_velocity_m_per_s.abs() > self.overspeed_limit_m_per_s {
            return Some(Reason::Overspeed);
        }
        None
    }

    /// The slide follows a reference (the following error means something).
    fn servoing(&self) -> bool {
        !matches!(self.state, AxisState::Disabled | AxisState::ErrorStop)
    }

    /// Decodes a sample, refusing one that is not a valid successor of the last accepted one
    /// (see [`SuccessorCheck`]).
    fn measure(&mut self, sample: &SensorSample) -> Result<Measured, Reason> {
        let gap = match &self.last_valid {
            Some(prev) => Some(self.successor.check(prev, sample)?),
            None => None,
        };
        self.last_valid = Some(*sample);
        let slide_m = self.encoders.slide_position_m(sample.slide_encoder_counts);
        let table_rad = self.encoders.table_angle_rad(sample.table_encoder_counts);
        let mut measured = Measured {
            time_ns: sample.time_ns,
            slide_m,
            table_rad,
            periods_since_last: 1,
            drive_flags: sample.drive_flags,
            ..Default::default()
        };
        if let (Some(gap), Some(prev)) = (gap, self.now) {
            measured.periods_since_last = gap;
            let dt = gap as f64 * self.period_s;
            measured.slide_velocity_m_per_s = (slide_m - prev.slide_m) / dt;
            measured.table_rate_rad_per_s = (table_rad - prev.table_rad) / dt;
        }
        self.now = Some(measured);
        Ok(measured)
    }

    /// A refused sample is never acted on: it is answered with `DRIVE_HOLD` (the drive holds
    /// the last velocity set-point; motion is alive, so its watchdog does not count it). An encoder
    /// jump is a fault at once; any other refusal becomes one when it persists as long as a
    /// sensor timeout. In error-stop without valid feedback the drive is told to stop the
    /// slide itself from its own encoder (quick stop, then torque off), never left to coast.
    fn reject_sample(&mut self, sample: &SensorSample, rejection: Reason, out: &mut AxisOutput) {
        self.rejected_samples += 1;
        self.consecutive_rejected += 1;
        out.drive.answers_sequence = sample.sequence;
        let persistent = self.consecutive_rejected >= self.stream_fault_limit;
        if self.state != AxisState::ErrorStop && (rejection == Reason::EncoderFault || persistent) {
            let reason =
                if rejection == Reason::EncoderFault { rejection } else { Reason::SensorStreamFault };
            out.report = self.fault(reason);
        }
        if self.state == AxisState::ErrorStop {
            out.drive.slide_force_n = 0.0;
            out.drive.slide_velocity_setpoint_m_per_s = 0.0;
            out.drive.table_velocity_rad_per_s = 0.0;
            out.drive.flags = if self.torque_off { 0 } else { DRIVE_QUICK_STOP };
        } else {
            out.drive.flags |= DRIVE_HOLD;
        }
    }

    /// A sample that never reached the axis (an older one behind a newer in the same wake).
    pub fn note_superseded_sample(&mut self) {
        self.rejected_samples += 1;
    }

    /// Advances the state machine; returns the table velocity set-point.
    fn step_state(&mut self, m: &Measured, out: &mut AxisOutput) -> f64 {
        // Periods with no command (motion late, samples lost or refused) happened all the
        // same: the drive held the last velocity set-point up to its hold limit. The
        // reference goes where the drive took the slide, so the loop neither pulls it back
        // nor calls the hold a following error; then it takes this period's step.
        let missed = m.periods_since_last.saturating_sub(1);
        if missed > 0 && self.servoing() && self.enabled_periods > 0 {
            self.reference.hold(
                missed as f64 * self.period_s,
                self.sent_hold_limit_m,
                self.error_stop_deceleration_m_per_s2,
            );
        }
        let t = self.period_s;
        let slide_hold = |r: &mut Reference| {
            r.advance(Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: 0.0 }, t);
        };
        match self.state {
            AxisState::Disabled => {
                self.reference = Reference::at_rest(m.slide_m);
                self.table_hold_rad = m.table_rad;
                let next = if (m.slide_m - self.home_m).abs() > HOME_TOLERANCE_M {
                    AxisState::Retract
                } else {
                    AxisState::Standstill
                };
                self.enter(next);
                0.0
            }
            AxisState::Standstill => {
                slide_hold(&mut self.reference);
                self.table_hold_rad = m.table_rad;
                self.table_measure_rad_per_s
            }
            AxisState::Aligning => {
                slide_hold(&mut self.reference);
                let target = self.job.map_or(m.table_rad, |j| j.table_target_rad);
                self.table_hold_rad = target;
                let aligned = (target - m.table_rad).abs() < self.align_tolerance_rad
                    && m.table_rate_rad_per_s.abs() < 10.0 * self.align_tolerance_rad / self.period_s;
                self.aligned_periods = if aligned { self.aligned_periods + 1 } else { 0 };
                if self.aligned_periods >= ALIGN_SETTLE_PERIODS {
                    self.enter(AxisState::Approach);
                } else if self.periods_in_state >= self.align_timeout_periods {
                    out.report = self.fail_and_retract(Reason::AlignTimeout);
                }
                self.table_velocity_to(target, m)
            }
            AxisState::Approach => {
                let job = self.job.expect("approach has a job");
                let push = job.cmd.impulse_mode() == Some(ImpulseMode::Push);
                let goal = Goal::Position {
                    target_m: self.approach_end_m(&job),
                    max_velocity_m_per_s: self.approach_velocity_m_per_s,
                    acceleration_m_per_s2: self.approach_acceleration_m_per_s2,
                };
                if self.reference.advance(goal, t) {
                    self.velocity_count = 0;
                    self.cruise_periods = 0;
                    self.servo_impulse_n_s = 0.0;
                    if push {
                        if let Some(job) = self.job.as_mut() {
                            job.report.max_position_m = m.slide_m;
                        }
                        self.enter(AxisState::Push);
                    } else {
                        self.enter(AxisState::Strike);
                    }
                }
                self.table_velocity_to(self.table_hold_rad, m)
            }
            AxisState::Strike => {
                self.step_strike(m, out);
                self.table_velocity_to(self.table_hold_rad, m)
            }
            AxisState::Push => {
                self.step_push(m);
                self.table_velocity_to(self.table_hold_rad, m)
            }
            AxisState::ErrorStop => {
                self.step_error_stop(m);
                0.0
            }
            AxisState::Brake | AxisState::Stopping => {
                if self.after_velocity_pending {
                    self.record_after_contact_velocity(m);
                }
                // After a contact: the full brake (the part must not be hit twice). A stop from
                // anywhere else (abort, fault) spreads over at least STOP_PERIODS periods: a
                // one-period stop makes the position loop overshoot into reverse.
                let deceleration = if self.state == AxisState::Brake {
                    self.limits.brake_deceleration_m_per_s2
                } else {
                    self.stop_deceleration_m_per_s2
                };
                let goal = Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: deceleration };
                let stopped = self.reference.advance(goal, t);
                if let Some(job) = self.job.as_mut() {
                    job.report.max_position_m = job.report.max_position_m.max(m.slide_m);
                }
                // Retract only once the slide itself has settled, not just its reference: a
                // retract that starts while the stop still rings back adds the two speeds.
                if self.count_settled(stopped, m, SETTLED_M_PER_S) {
                    self.enter(AxisState::Retract);
                }
                if self.state == AxisState::Brake {
                    self.table_velocity_to(self.table_hold_rad, m)
                } else {
                    0.0
                }
            }
            AxisState::Retract => {
                let goal = Goal::Position {
                    target_m: self.home_m,
                    max_velocity_m_per_s: self.approach_velocity_m_per_s,
                    acceleration_m_per_s2: self.approach_acceleration_m_per_s2,
                };
                if self.reference.advance(goal, t) {
                    self.enter(AxisState::Standstill);
                    out.report = self.finish_job(ImpulseOutcome::Completed, Reason::None);
                }
                0.0
            }
        }
    }

    fn step_strike(&mut self, m: &Measured, out: &mut AxisOutput) {
        let period = self.period_s;
        let job = self.job.expect("strike has a job");
        let v_strike = job.cmd.strike_velocity_m_per_s;
        let at_speed = self.reference.advance(
            Goal::Velocity {
                target_m_per_s: v_strike,
                acceleration_m_per_s2: self.limits.strike_acceleration_m_per_s2,
            },
            period,
        );
        if m.slide_m > job.cmd.expected_contact_m + self.limits.contact_search_m {
            out.report = self.fail_and_brake(Reason::NoContact, m);
            return;
        }
        if !at_speed {
            self.cruise_periods = 0;
            return;
        }
        self.cruise_periods += 1;
        // Let the servo settle on the strike velocity before judging velocity drops.
        if self.cruise_periods <= self.arm_after_periods {
            return;
        }
        // Only a drop near where the part is expected counts as contact (a stall or a
        // disturbance during the run-up must not be mistaken for one).
        let near_part = m.slide_m >= job.cmd.expected_contact_m - self.limits.strike_margin_m;
        if near_part && self.velocity_count >= VELOCITY_WINDOW {
            let mean = self.velocities.iter().sum::<f64>() / VELOCITY_WINDOW as f64;
            let threshold = (CONTACT_DROP_FRACTION * v_strike)
                .max(CONTACT_DROP_MIN_COUNTS * self.encoders.slide_resolution_m / period);
            if m.slide_velocity_m_per_s < mean - threshold {
                // The newest window entry may already hold the start of the contact.
                let newest = self.velocities[(self.velocity_count - 1) % VELOCITY_WINDOW];
                let before = (mean * VELOCITY_WINDOW as f64 - newest) / (VELOCITY_WINDOW - 1) as f64;
                let report = &mut self.job.as_mut().expect("job").report;
                report.velocity_before_contact_m_per_s = before;
                report.contact_position_m = m.slide_m;
                report.contact_time_ns = m.time_ns;
                report.max_position_m = m.slide_m;
                // The period before detection may have seen the contact begin and the servo
                // push against the slow-down: that impulse is not the contact's doing.
                self.servo_impulse_n_s = self.last_force_excess_n * period;
                self.after_velocity_pending = true;
                // Brake at once: a slow part stops within a few milliseconds and the slide
                // must not catch it again. The first period halves the speed (the slide keeps
                // moving forward, so its velocity can be read back from that period).
                self.reference = Reference::moving(m.slide_m, m.slide_velocity_m_per_s);
                let half_speed = Goal::Velocity {
                    target_m_per_s: 0.5 * m.slide_velocity_m_per_s,
                    acceleration_m_per_s2: self.limits.brake_deceleration_m_per_s2,
                };
                self.reference.advance(half_speed, period);
                self.enter(AxisState::Brake);
                return;
            }
        }
        self.velocities[self.velocity_count % VELOCITY_WINDOW] = m.slide_velocity_m_per_s;
        self.velocity_count += 1;
    }

    /// Error-stop (SS1): a controlled stop from where the slide really is, at the configured
    /// deceleration, then torque off until a reset. Torque goes off at once when the drive
    /// has stopped the slide itself (its watchdog fired) or took torque off; and after
    /// `SS1_MAX_S` whatever happens.
    fn step_error_stop(&mut self, m: &Measured) {
        let drive_stopped = m.drive_flags & DRIVE_FAULT != 0 || m.drive_flags & DRIVE_ENABLED == 0;
        if self.torque_off || drive_stopped {
            self.torque_off = true;
            self.reference = Reference::at_rest(m.slide_m);
            return;
        }
        // After a gap (samples stopped or were refused) the stop planned at the latch is
        // stale: plan it again from this sample.
        if m.periods_since_last > 1 {
            self.plan_stop_from(m);
        }
        let goal =
            Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: self.stop_deceleration_m_per_s2 };
        let stopped = self.reference.advance(goal, self.period_s);
        if self.count_settled(stopped, m, SS1_AT_REST_M_PER_S) {
            self.torque_off = true;
        }
    }

    /// Counts periods with the reference stopped and the slide slower than `speed`; true
    /// after `BRAKE_HOLD_PERIODS` of them in a row (or, whatever the slide does, after
    /// `SS1_MAX_S` in the state).
    fn count_settled(&mut self, reference_stopped: bool, m: &Measured, speed_m_per_s: f64) -> bool {
        let settled = reference_stopped && m.slide_velocity_m_per_s.abs() < speed_m_per_s;
        self.settled_periods = if settled { self.settled_periods + 1 } else { 0 };
        self.settled_periods >= BRAKE_HOLD_PERIODS || self.periods_in_state as f64 * self.period_s > SS1_MAX_S
    }

    /// A controlled stop (abort or fault) from the measured state: spread over at least
    /// `STOP_PERIODS` periods (a one-period stop makes the position loop overshoot into
    /// reverse), never harder than the configured error-stop deceleration.
    fn plan_stop_from(&mut self, m: &Measured) {
        self.reference = Reference::moving(m.slide_m, m.slide_velocity_m_per_s);
        self.stop_deceleration_m_per_s2 = (m.slide_velocity_m_per_s.abs() / (STOP_PERIODS * self.period_s))
            .clamp(1e-3, self.error_stop_deceleration_m_per_s2);
    }

    /// Slow push: creep at the push velocity until the encoder shows the tip at the target,
    /// then stop the reference where the slide is. While pushing, the reference leads the
    /// slide by the part's friction over the position gain (≈3 µm at 40 Hz), so the target
    /// is judged by the encoder, not the reference; stopped there, the damping, the slide's
    /// and the part's friction bring both to rest within nanometres at creep speed (the
    /// creep's resolution is one period's travel: 0.1 µm at 6 mm/min).
    fn step_push(&mut self, m: &Measured) {
        let job = self.job.as_mut().expect("push has a job");
        let target_m = job.cmd.expected_contact_m + job.cmd.push_distance_m;
        job.report.max_position_m = job.report.max_position_m.max(m.slide_m);
        if m.slide_m >= target_m {
            job.report.contact_position_m = target_m;
            job.report.contact_time_ns = m.time_ns;
            self.reference = Reference::at_rest(m.slide_m);
            self.enter(AxisState::Brake);
            return;
        }
        let far = m.slide_m < job.cmd.expected_contact_m - PUSH_SLOW_ZONE_M;
        let creep = Goal::Velocity {
            target_m_per_s: if far {
                self.limits.min_strike_velocity_m_per_s
            } else {
                job.cmd.strike_velocity_m_per_s
            },
            acceleration_m_per_s2: self.limits.strike_acceleration_m_per_s2,
        };
        self.reference.advance(creep, self.period_s);
    }

    /// First braking period after a contact: under a constant force F the slide moves
    /// x₁ = x₀ + v₀T + ½(F − friction)/m·T², so the velocity at the start of the period is
    /// the mean velocity minus half the velocity change. The servo's impulse during the
    /// contact is removed, leaving the velocity the contact itself left the slide with.
    fn record_after_contact_velocity(&mut self, m: &Measured) {
        let t = self.period_s;
        let accel =
            (self.last_force_n - self.friction_feed_forward(m.slide_velocity_m_per_s)) / self.slide_mass_kg;
        let at_contact_end = m.slide_velocity_m_per_s - 0.5 * accel * t;
        if let Some(job) = self.job.as_mut() {
            job.report.velocity_after_contact_m_per_s =
                at_contact_end - self.servo_impulse_n_s / self.slide_mass_kg;
        }
        self.after_velocity_pending = false;
    }

    fn friction_feed_forward(&self, velocity_m_per_s: f64) -> f64 {
        let direction = if velocity_m_per_s > 0.0 {
            1.0
        } else if velocity_m_per_s < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.friction_n * direction + self.viscous_n_s_per_m * velocity_m_per_s
    }

    /// The reference is advanced to the end of the period the command will act over; the
    /// encoder shows the start of it (and its velocity is the mean of the last period). The
    /// loop compares like with like: the reference's position and velocity before this
    /// period's step. (Compared with the end of the step, the loop chases a one-period lead
    /// and adds the feed-forward's velocity step a second time: a retract from rest then
    /// overshoots its speed by half.)
    fn reference_now(&self) -> (f64, f64) {
        let r = &self.reference;
        let t = self.period_s;
        let velocity_before = r.velocity_m_per_s - r.acceleration_m_per_s2 * t;
        (r.position_m - (velocity_before + 0.5 * r.acceleration_m_per_s2 * t) * t, velocity_before)
    }

    fn slide_force(&self, m: &Measured) -> f64 {
        if self.state == AxisState::Disabled || self.torque_off {
            return 0.0;
        }
        let r = &self.reference;
        let (position_now, velocity_before) = self.reference_now();
        let force = self.slide_mass_kg * r.acceleration_m_per_s2
            + self.kp_n_per_m * (position_now - m.slide_m)
            + self.kd_n_s_per_m * (velocity_before - m.slide_velocity_m_per_s)
            + self.friction_feed_forward(r.velocity_m_per_s);
        force.clamp(-self.max_force_n, self.max_force_n)
    }

    /// Velocity set-point that brings the table to an angle and holds it there.
    fn table_velocity_to(&self, target_rad: f64, m: &Measured) -> f64 {
        let error = target_rad - m.table_rad;
        // Speed from which the table can still stop in the remaining angle (half its
        // acceleration as margin), and a proportional hold close in.
        let braking = (self.table_max_accel_rad_per_s2 * error.abs()).sqrt();
        error.signum() * braking.min(TABLE_ANGLE_GAIN_PER_S * error.abs()).min(self.table_max_rad_per_s)
    }

    fn enter(&mut self, state: AxisState) {
        if state == AxisState::Stopping || state == AxisState::ErrorStop {
            self.after_velocity_pending = false;
            // Brake from where the slide really is, not where it was told to be.
            if let Some(m) = self.now {
                self.plan_stop_from(&m);
            }
        }
        self.state = state;
        self.periods_in_state = 0;
        self.aligned_periods = 0;
        self.settled_periods = 0;
    }

    fn fault(&mut self, reason: Reason) -> Option<ImpulseReport> {
        self.last_reason = reason;
        self.enter(AxisState::ErrorStop);
        self.finish_job(ImpulseOutcome::Failed, reason)
    }

    fn fail_and_brake(&mut self, reason: Reason, m: &Measured) -> Option<ImpulseReport> {
        self.last_reason = reason;
        self.reference = Reference::moving(m.slide_m, m.slide_velocity_m_per_s);
        self.enter(AxisState::Brake);
        self.finish_job(ImpulseOutcome::Failed, reason)
    }

    fn fail_and_retract(&mut self, reason: Reason) -> Option<ImpulseReport> {
        self.last_reason = reason;
        self.enter(AxisState::Retract);
        self.finish_job(ImpulseOutcome::Failed, reason)
    }

    fn finish_job(&mut self, outcome: ImpulseOutcome, reason: Reason) -> Option<ImpulseReport> {
        let mut job = self.job.take()?;
        self.last_impulse_end_ns = self.now.map_or(0, |m| m.time_ns);
        job.report.completed_at_ns = self.last_impulse_end_ns;
        job.report.outcome = outcome.code();
        job.report.reason = reason.code();
        Some(job.report)
    }

    /// Status snapshot for the supervisor.
    pub fn status(&self, realtime: bool) -> MotionStatus {
        let m = self.now.unwrap_or_default();
        MotionStatus {
            process_id: std::process::id(),
            state: self.state.code(),
            last_reason: self.last_reason.code(),
            realtime: realtime as u32,
            active_cycle_id: self.active_cycle_id,
            last_handled_request_id: self.last_request_id,
            periods: self.periods,
            slide_position_m: m.slide_m,
            slide_velocity_m_per_s: m.slide_velocity_m_per_s,
            table_angle_rad: m.table_rad,
            last_sample_time_ns: m.time_ns,
            rejected_samples: self.rejected_samples,
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests;
