//! One positioning cycle: measure → strike → measure … until the offset is inside the
//! tolerance (with the fit's standard error counted) or the strike limit is reached.
//! Pure logic: samples, reports and requests go in; impulse commands and cycle events
//! come out.

use core::f64::consts::{PI, TAU};

use cell_shared::config::{key, CellConfig, PlannerMode};
use cell_shared::geometry::Encoders;
use cell_shared::messages::{
    AxisState, ControlKind, ControlRequest, CycleEnd, CycleEvent, CycleEventKind, CyclePhaseTimes,
    ImpulseCommand, ImpulseMode, ImpulseOutcome, ImpulseReport, MotionStatus, PlannerPhase, PlannerStatus,
    Reason, SensorSample, Strategy,
};
use cell_shared::probe::Probe;
use cell_shared::request_order::AbortLine;
use cell_shared::stream::SuccessorCheck;
use nalgebra::Vector2;

use crate::contact_bias::ContactBias;
use cell_models::cycle_time::MIN_MEASUREMENT_ARC_RAD;
use crate::estimate::{EstimateError, OffsetEstimate, RunoutFit};
use crate::identify::{Identifier, StrikeObservation};
use crate::on_the_fly::{FlyingStrike, FlyingStrikeRequest};
use crate::strategy::{plan_impulse, Impulse};
use cell_models::strike_model::StrikeModel;
use cell_shared::geometry::GRAVITY_M_PER_S2;
use crate::strike_geometry::StrikeGeometry;

/// Plant time motion has to finish a strike before the cycle gives up.
const STRIKE_TIMEOUT_NS: u64 = 30_000_000_000;
/// A measurement may take this many revolution times (of the table's speed at its start).
const MEASURE_TIMEOUT_REVOLUTIONS: f64 = 3.0;
/// On the fly, a measurement shorter than a turn is tried every this many samples.
const ARC_CHECK_EVERY: usize = 25;
/// On the fly, an estimate from less than a turn is taken when its standard error is below
/// this share of the offset plus [`ARC_TOLERANCE_SHARE`] of the tolerance.
const ARC_OFFSET_SHARE: f64 = 0.02;
const ARC_TOLERANCE_SHARE: f64 = 0.1;
/// On the fly, the table turns no faster than lets this share of the believed kinetic
/// friction hold the part against its centripetal acceleration (priors may be 50 % high).
const HOLD_FRICTION_SHARE: f64 = 0.5;
/// The part rests by this many times its predicted slide after the contact (the friction
/// may be lower than believed) before the window of a measurement opens.
const SLIDE_TIME_MARGIN: f64 = 1.5;
/// Parked after a strike, the slide keeps outside the circle the part may sweep if it
/// travels up to this many times the predicted distance (past the axis), plus
/// [`PARK_SIDEWAYS_SHARE`] of it sideways.
const PARK_TRAVEL_RATIO: f64 = 2.5;
const PARK_SIDEWAYS_SHARE: f64 = 0.3;
/// An impulse that moved the part less than this share of what it was planned to had no
/// effect (two in a row: the part is stuck).
const WITHOUT_EFFECT_SHARE: f64 = 0.1;
/// Standard errors added to the measured offset before comparing with the tolerance.
const CONFIDENCE_SIGMAS: f64 = 2.0;
/// What the tip's contact may differ from the believed radius and calibration before any
/// impulse has shown it (a part's radius tolerance and the tip's calibration together).
const CONTACT_BIAS_PRIOR_STD_M: f64 = 0.3e-3;

/// The offset as a vector in the table frame.
fn offset_vector(e: &OffsetEstimate) -> Vector2<f64> {
    let (s, c) = e.table_frame_angle_rad.sin_cos();
    Vector2::new(c, s) * e.magnitude_m
}

/// Distance the part moved along the strike's direction (toward the axis), from the
/// offset vectors before and after (both in the table frame, where the resting part stays).
pub fn travel_along_strike(before: &OffsetEstimate, after: &OffsetEstimate) -> f64 {
    let (sb, cb) = before.table_frame_angle_rad.sin_cos();
    let (sa, ca) = after.table_frame_angle_rad.sin_cos();
    let along_after = after.magnitude_m * (ca * cb + sa * sb);
    before.magnitude_m - along_after
}

/// One impulse as planned, before it becomes a command.
#[derive(Debug, Clone, Copy)]
struct Shot {
    mode: ImpulseMode,
    velocity_m_per_s: f64,
    push_distance_m: f64,
    /// 0: stopped.
    table_rad_per_s: f64,
    /// On the fly: how the tip meets the part, turned for the aim (None: head-on, straight
    /// at the axis).
    geometry: Option<StrikeGeometry>,
    slide_s: f64,
    path_over_chord: f64,
    /// How far the part is predicted to go.
    travel_m: f64,
}

impl Shot {
    const STRAIGHT: Shot = Shot {
        mode: ImpulseMode::Strike,
        velocity_m_per_s: 0.0,
        push_distance_m: 0.0,
        table_rad_per_s: 0.0,
        geometry: None,
        slide_s: 0.0,
        path_over_chord: 1.0,
        travel_m: 0.0,
    };
}

/// The part's velocity a slide velocity gives, as the strategy believes it (eq. 15 for an
/// infinitely heavy slide, eq. 13 for a free one; the model's impact otherwise).
fn strategy_part_velocity(strategy: Strategy, model: &StrikeModel, slide_m_per_s: f64) -> f64 {
    match strategy {
        Strategy::EnergyEq15 => slide_m_per_s * (1.0 + model.restitution),
        Strategy::EnergyEq13 => slide_m_per_s / model.slide_velocity_eq13(1.0),
        _ => model.part_velocity_from_slide(slide_m_per_s),
    }
}

/// Where the slide parks after a strike from `expected_contact_m` (the part `offset_m` from
/// the axis, predicted to travel `travel_m`): outside the circle the part sweeps wherever it
/// ends, should it travel up to [`PARK_TRAVEL_RATIO`] times as far (past the axis) and a
/// share of that sideways, by the clearance.
fn park_position_m(expected_contact_m: f64, offset_m: f64, travel_m: f64, clearance_m: f64) -> f64 {
    let furthest_m = (PARK_TRAVEL_RATIO * travel_m - offset_m).max(offset_m) + PARK_SIDEWAYS_SHARE * travel_m;
    expected_contact_m - (furthest_m - offset_m) - clearance_m
}

/// What the planner sends.
#[derive(Debug, Clone, Copy)]
pub enum Output {
    Impulse(ImpulseCommand),
    Event(CycleEvent),
}

/// Start parameters, validated.
#[derive(Debug, Clone, Copy)]
struct Settings {
    cycle_id: u64,
    strategy: Strategy,
    tolerance_m: f64,
    max_strikes: u32,
    constant_velocity_m_per_s: f64,
}

/// What a start request may ask for: the ranges of the configuration keys it stands in
/// for, in this planner's configuration (a foreign or stale supervisor may send anything).
#[derive(Debug, Clone)]
struct StartLimits(CellConfig);

impl StartLimits {
    fn admit(&self, s: &Settings) -> bool {
        let admits = |name, value| key(name).admits(&self.0, value);
        admits("planner.tolerance_m", s.tolerance_m)
            && self.0.axes.probe_spindle_uncertainty_m <= CellConfig::max_spindle_uncertainty_m(s.tolerance_m)
            && admits("planner.max_strikes", s.max_strikes as f64)
            && admits("planner.constant_velocity_m_per_s", s.constant_velocity_m_per_s)
    }
}

// The fit is kept inline (≈1 KiB): one Phase per planner, and moving it is not hot.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Phase {
    /// Waiting for the part to come to rest before measuring.
    Settling { until_ns: u64 },
    /// Collecting probe runout: a revolution (stopped), or on the fly from a quarter turn
    /// on until the estimate is precise enough (at most a revolution).
    Measuring { fit: RunoutFit, start_rad: f64, deadline_ns: u64 },
    /// Waiting for motion's report on the strike.
    Striking { sent_ns: u64 },
}

#[derive(Debug, Clone)]
struct Active {
    settings: Settings,
    phase: Phase,
    strikes: u32,
    /// Consecutive strikes that moved the part less than a tenth of what was planned.
    strikes_without_effect: u32,
    estimate: Option<OffsetEstimate>,
    /// The strike in flight, published once the next measurement is in.
    strike: Option<StrikeInFlight>,
    /// Where the tip meets this part, against the believed radius and calibration.
    contact_bias: ContactBias,
    accepted_ns: u64,
    /// The latest sample's time: each period is charged to the phase it was spent in.
    last_sample_ns: u64,
    times: CyclePhaseTimes,
    /// The table's speed now (the measuring speed until the first strike on the fly).
    table_rad_per_s: f64,
}

impl Active {
    /// Charges the plant time since the last sample to the planner's own phase (motion's
    /// impulse times come with its report).
    fn charge(&mut self, time_ns: u64) {
        let dt_s = time_ns.saturating_sub(self.last_sample_ns) as f64 * 1e-9;
        self.last_sample_ns = self.last_sample_ns.max(time_ns);
        match self.phase {
            Phase::Settling { .. } => self.times.settling_s += dt_s,
            Phase::Measuring { .. } => self.times.measuring_s += dt_s,
            Phase::Striking { .. } => {}
        }
    }

    fn cycle_time_s(&self) -> f64 {
        self.last_sample_ns.saturating_sub(self.accepted_ns) as f64 * 1e-9
    }

    /// An event of this cycle with its settings, mode and times filled in.
    fn event(&self, kind: CycleEventKind, mode: PlannerMode, time_ns: u64) -> CycleEvent {
        let s = &self.settings;
        CycleEvent {
            cycle_id: s.cycle_id,
            kind: kind.code(),
            strike_number: self.strikes,
            strategy: s.strategy.code(),
            planner_mode: mode.code(),
            max_strikes: s.max_strikes,
            tolerance_m: s.tolerance_m,
            plant_time_ns: time_ns,
            cycle_time_s: self.cycle_time_s(),
            phase_times: self.times,
            ..Default::default()
        }
    }
}

/// A strike sent to motion: what was asked, from which estimate, and motion's report once
/// it arrives.
#[derive(Debug, Clone, Copy)]
struct StrikeInFlight {
    cmd: ImpulseCommand,
    /// The contact bias the command's expected contact includes.
    bias_m: f64,
    offset_before: OffsetEstimate,
    report: Option<ImpulseReport>,
    /// The part's predicted free slide (on the fly: on the turning table).
    slide_s: f64,
    /// Its path length over the chord from start to rest (1 when straight): a curved slide
    /// lands short of its length, which is what friction sees.
    path_over_chord: f64,
    /// On the fly: the contact it was planned for.
    geometry: Option<StrikeGeometry>,
}

#[derive(Clone)]
pub struct Planner {
    /// The configured (prior) model.
    model: StrikeModel,
    /// Friction and restitution learnt from the strikes so far (kept across cycles).
    identifier: Identifier,
    max_fit_residual_m: f64,
    /// Beyond this offset the part is out of the slide's reach.
    max_offset_m: f64,
    encoders: Encoders,
    probe_angle_rad: f64,
    probe: Probe,
    part_radius_m: f64,
    settle_ns: u64,
    period_s: f64,
    push_velocity_m_per_s: f64,
    mode: PlannerMode,
    measure_rad_per_s: f64,
    strike_table_velocity_rad_per_s: f64,
    park_clearance_m: f64,
    travel_min_m: f64,
    /// `axes.probe_spindle_uncertainty_m`.
    spindle_uncertainty_m: f64,
    start_limits: StartLimits,
    defaults: Settings,
    active: Option<Active>,
    last: PlannerStatus,
    latest_time_ns: u64,
    successor: SuccessorCheck,
    last_valid: Option<SensorSample>,
    rejected_samples: u64,
    /// Motion's state from its latest status (None until the first arrives).
    motion_state: Option<AxisState>,
    /// Motion's status stopped arriving (judged by the caller, who owns the clock).
    motion_silent: bool,
    /// The starts the aborts handled so far cancel.
    aborts: AbortLine,
    /// The cycle the newest abort stopped (0: none was running).
    aborted_cycle_id: u64,
}

impl Planner {
    pub fn new(config: &CellConfig) -> Self {
        let p = &config.planner;
        let model = StrikeModel::prior(config);
        Self {
            model,
            identifier: Identifier::new(
                &model,
                config.axes.slide_encoder_resolution_m / config.servo_period_s(),
            ),
            max_fit_residual_m: p.max_fit_residual_m,
            max_offset_m: config.max_part_offset_m(),
            encoders: Encoders::new(&config.axes),
            probe_angle_rad: config.axes.probe_angle_rad,
            probe: Probe::new(&config.axes),
            part_radius_m: config.part.radius_m,
            settle_ns: (p.settle_s * 1e9) as u64,
            period_s: config.servo_period_s(),
            push_velocity_m_per_s: p.push_velocity_m_per_s,
            mode: p.mode,
            measure_rad_per_s: config.motion.measure_table_velocity_rad_per_s,
            strike_table_velocity_rad_per_s: p
                .strike_table_velocity_rad_per_s
                .min(config.axes.table_max_velocity_rad_per_s),
            park_clearance_m: config.motion.park_clearance_m,
            travel_min_m: config.axes.slide_travel_min_m,
            spindle_uncertainty_m: config.axes.probe_spindle_uncertainty_m,
            start_limits: StartLimits(config.clone()),
            defaults: Settings {
                cycle_id: 0,
                strategy: p.strategy,
                tolerance_m: config.tolerance_m(),
                max_strikes: p.max_strikes,
                constant_velocity_m_per_s: p.constant_velocity_m_per_s,
            },
            active: None,
            last: PlannerStatus::default(),
            latest_time_ns: 0,
            successor: SuccessorCheck::new(config),
            last_valid: None,
            rejected_samples: 0,
            motion_state: None,
            motion_silent: false,
            aborts: AbortLine::default(),
            aborted_cycle_id: 0,
        }
    }

    /// Samples ignored as not a valid successor of the last (see [`SuccessorCheck`]).
    pub fn rejected_samples(&self) -> u64 {
        self.rejected_samples
    }

    pub fn phase(&self) -> PlannerPhase {
        match self.active.as_ref().map(|a| &a.phase) {
            None => PlannerPhase::Idle,
            Some(Phase::Striking { .. }) => PlannerPhase::Striking,
            Some(_) => PlannerPhase::Measuring,
        }
    }

    pub fn status(&self) -> PlannerStatus {
        let mut s = self.last;
        s.process_id = std::process::id();
        s.phase = self.phase().code();
        s.mode = self.mode.code();
        s.aborts_through_request_id = self.aborts.through_request_id();
        s.aborted_cycle_id = self.aborted_cycle_id;
        if let Some(a) = &self.active {
            s.cycle_id = a.settings.cycle_id;
            s.strikes = a.strikes;
            s.strategy = a.settings.strategy.code();
            s.last_offset_m = a.estimate.map_or(f64::NAN, |e| e.magnitude_m);
            s.cycle_time_s = a.cycle_time_s();
            s.phase_times = a.times;
        }
        s
    }

    /// Motion's periodic status: a start is refused while motion is latched in error-stop.
    /// Motion's latest status. Motion latched in error-stop ends the cycle in progress at
    /// once, naming motion's fault (no strike report carries a fault that came between
    /// strikes, and a quick reset must not let the cycle carry on as if nothing happened);
    /// no cycle starts until motion is reset.
    pub fn on_motion_status(&mut self, status: &MotionStatus, out: &mut Vec<Output>) {
        self.motion_state = AxisState::from_code(status.state);
        if self.motion_state == Some(AxisState::ErrorStop) {
            self.finish(CycleEnd::MotionErrorStop, status.last_reason, out);
        }
    }

    /// Whether motion's status has stopped arriving. A cycle in progress ends at once (its
    /// strike report may never come), and no cycle starts until motion reports again.
    pub fn set_motion_silent(&mut self, silent: bool, out: &mut Vec<Output>) {
        self.motion_silent = silent;
        if silent {
            self.finish(CycleEnd::MotionSilent, 0, out);
        }
    }

    /// Start and abort requests. Zero values in a start request mean "configured default".
    pub fn on_control(&mut self, req: &ControlRequest, out: &mut Vec<Output>) {
        match ControlKind::from_code(req.kind) {
            Some(ControlKind::StartCycle) => self.start(req, out),
            Some(ControlKind::Abort) | Some(ControlKind::Shutdown) => self.abort(req, out),
            Some(ControlKind::Reset) | Some(ControlKind::PlacePart) | None => {}
        }
    }

    /// Stops the cycle running if it was asked for before this abort (a shutdown stops any),
    /// and refuses from now on every start asked for before it that comes late.
    fn abort(&mut self, req: &ControlRequest, out: &mut Vec<Output>) {
        let shutdown = ControlKind::from_code(req.kind) == Some(ControlKind::Shutdown);
        let running = self.active.as_ref().map(|a| a.settings.cycle_id);
        let stops = running.filter(|&id| shutdown || id <= req.request_id);
        self.aborts.on_abort(req.request_id);
        if stops.is_some() {
            self.finish(CycleEnd::Aborted, 0, out);
        }
        if req.request_id >= self.aborts.through_request_id() {
            self.aborted_cycle_id = stops.unwrap_or(0);
        }
    }

    fn start(&mut self, req: &ControlRequest, out: &mut Vec<Output>) {
        let reject = |end: CycleEnd, out: &mut Vec<Output>| {
            out.push(Output::Event(CycleEvent {
                cycle_id: req.request_id,
                kind: CycleEventKind::Rejected.code(),
                end: end.code(),
                ..Default::default()
            }))
        };
        if self.aborts.cancels(req.request_id) {
            return reject(CycleEnd::Aborted, out);
        }
        if self.active.is_some() {
            return reject(CycleEnd::Busy, out);
        }
        if self.motion_silent {
            return reject(CycleEnd::MotionSilent, out);
        }
        if self.motion_state == Some(AxisState::ErrorStop) {
            return reject(CycleEnd::MotionErrorStop, out);
        }
        let d = self.defaults;
        let or = |v: f64, default: f64| if v == 0.0 { default } else { v };
        let settings = Settings {
            cycle_id: req.request_id,
            strategy: match Strategy::from_code(req.strategy) {
                Some(s) => s,
                None => return reject(CycleEnd::InvalidRequest, out),
            },
            tolerance_m: or(req.tolerance_m, d.tolerance_m),
            max_strikes: if req.max_strikes == 0 { d.max_strikes } else { req.max_strikes },
            constant_velocity_m_per_s: or(req.constant_velocity_m_per_s, d.constant_velocity_m_per_s),
        };
        if req.request_id == 0 || !self.start_limits.admit(&settings) {
            return reject(CycleEnd::InvalidRequest, out);
        }
        out.push(Output::Event(CycleEvent {
            cycle_id: settings.cycle_id,
            kind: CycleEventKind::Accepted.code(),
            strategy: settings.strategy.code(),
            planner_mode: self.mode.code(),
            max_strikes: settings.max_strikes,
            tolerance_m: settings.tolerance_m,
            plant_time_ns: self.latest_time_ns,
            ..Default::default()
        }));
        self.active = Some(Active {
            settings,
            phase: Phase::Settling { until_ns: self.latest_time_ns },
            strikes: 0,
            strikes_without_effect: 0,
            estimate: None,
            strike: None,
            contact_bias: ContactBias::new(CONTACT_BIAS_PRIOR_STD_M),
            accepted_ns: self.latest_time_ns,
            last_sample_ns: self.latest_time_ns,
            times: CyclePhaseTimes::default(),
            table_rad_per_s: self.measure_rad_per_s,
        });
    }

    pub fn on_sample(&mut self, sample: &SensorSample, out: &mut Vec<Output>) {
        // Only a valid successor of the last accepted sample counts (motion faults on a
        // broken stream; the fit must not take a repeated, stale or mis-stamped reading).
        if let Some(prev) = &self.last_valid {
            if self.successor.check(prev, sample).is_err() {
                self.rejected_samples += 1;
                return;
            }
        }
        self.last_valid = Some(*sample);
        self.latest_time_ns = sample.time_ns;
        let table_rad = self.encoders.table_angle_rad(sample.table_encoder_counts);
        let on_the_fly = self.mode == PlannerMode::OnTheFly;
        let Some(active) = self.active.as_mut() else { return };
        active.charge(sample.time_ns);
        let measure_timeout_ns =
            (MEASURE_TIMEOUT_REVOLUTIONS * TAU / active.table_rad_per_s.abs().max(1e-3) * 1e9) as u64;
        match &mut active.phase {
            Phase::Settling { until_ns } => {
                if sample.time_ns >= *until_ns {
                    active.phase = Phase::Measuring {
                        fit: RunoutFit::new(self.probe),
                        start_rad: table_rad,
                        deadline_ns: sample.time_ns + measure_timeout_ns,
                    };
                }
            }
            Phase::Measuring { fit, start_rad, deadline_ns } => {
                if sample.time_ns > *deadline_ns {
                    // The table stopped turning (motion in error-stop, say): no estimate.
                    return self.finish(CycleEnd::BadMeasurement, 0, out);
                }
                if sample.probe_runout_m.is_finite() {
                    fit.add(table_rad, sample.probe_runout_m);
                }
                let arc_rad = (table_rad - *start_rad).abs();
                if arc_rad >= TAU {
                    let result = fit.estimate(self.probe_angle_rad, self.part_radius_m);
                    match result {
                        Ok(estimate) => self.measured(estimate, table_rad, sample.time_ns, out),
                        Err(EstimateError::ProbeFrozen { .. }) => self.finish(CycleEnd::ProbeFrozen, 0, out),
                        Err(EstimateError::OutOfProbeRange { .. }) => {
                            self.finish(CycleEnd::ProbeOutOfRange, 0, out)
                        }
                        Err(_) => self.finish(CycleEnd::BadMeasurement, 0, out),
                    }
                } else if on_the_fly
                    && arc_rad >= MIN_MEASUREMENT_ARC_RAD
                    && fit.samples().is_multiple_of(ARC_CHECK_EVERY)
                {
                    let tolerance_m = active.settings.tolerance_m;
                    match fit.estimate(self.probe_angle_rad, self.part_radius_m) {
                        // The part still moved when the window opened: open it again.
                        Ok(e) if e.residual_rms_m > self.max_fit_residual_m => {
                            *fit = RunoutFit::new(self.probe);
                            *start_rad = table_rad;
                        }
                        Ok(e)
                            if e.magnitude_std_error_m
                                <= ARC_OFFSET_SHARE * e.magnitude_m + ARC_TOLERANCE_SHARE * tolerance_m =>
                        {
                            self.measured(e, table_rad, sample.time_ns, out)
                        }
                        // Not precise enough yet, or not yet measurable: more arc.
                        _ => {}
                    }
                }
            }
            Phase::Striking { sent_ns } => {
                if sample.time_ns.saturating_sub(*sent_ns) > STRIKE_TIMEOUT_NS {
                    self.finish(CycleEnd::Timeout, 0, out);
                }
            }
        }
    }

    /// A revolution's estimate: learn from the strike it follows, publish both, then end the
    /// cycle or plan the next impulse.
    fn measured(&mut self, estimate: OffsetEstimate, table_rad: f64, time_ns: u64, out: &mut Vec<Output>) {
        if estimate.residual_rms_m > self.max_fit_residual_m {
            // Noise, a probe fault, or the part moving while the table turned.
            return self.finish(CycleEnd::BadMeasurement, 0, out);
        }
        let Some(mut active) = self.active.take() else { return };
        active.estimate = Some(estimate);
        let strike = active.strike.take();
        let mut missed_the_part = false;
        if let Some(flight @ StrikeInFlight { bias_m, report: Some(report), .. }) = strike {
            if report_felt_no_contact(&report) {
                // Motion felt nothing; the measurement says whether the tip met the part
                // (samples missed through a slow strike's contact hide it) or missed it.
                let travel = travel_along_strike(&flight.offset_before, &estimate);
                missed_the_part = travel < WITHOUT_EFFECT_SHARE * self.planned_travel_m(&flight.cmd);
            } else {
                let bias = (&mut active.contact_bias, bias_m);
                let without_effect = self.learn_from_strike(&flight, bias, &report, &estimate);
                active.strikes_without_effect =
                    if without_effect { active.strikes_without_effect + 1 } else { 0 };
            }
        }
        out.push(Output::Event(CycleEvent {
            offset_before_m: estimate.magnitude_m,
            offset_phase_rad: estimate.table_frame_angle_rad,
            ..active.event(CycleEventKind::Measured, self.mode, time_ns)
        }));
        if let Some(strike) = strike {
            out.push(Output::Event(self.strike_event(&active, &strike, &estimate, time_ns)));
        }
        let end = self.end_after(&active, &estimate);
        self.active = Some(active);
        match end {
            Some(end) => self.finish(end, 0, out),
            None if missed_the_part => self.finish(CycleEnd::MotionFault, Reason::NoContact.code(), out),
            None => self.send_next_impulse(estimate, table_rad, time_ns, out),
        }
    }

    /// Feeds a strike's outcome to the identifier; true when it had no effect: moved the
    /// part less than [`WITHOUT_EFFECT_SHARE`] of what the configured model expected (a push
    /// teaches nothing about free-slide friction or restitution and is judged against its
    /// own distance). Where the tip met the part (against `bias`: the contact bias and the
    /// value the command used) is learnt from both. A strike without effect teaches nothing:
    /// motion may have taken something else for the contact (seen: a false alarm 0.5 mm
    /// short of a 0.11 kg part, whose position taken for the contact's put the next pushes
    /// short of the part), and its velocities are not an impact's.
    fn learn_from_strike(
        &mut self,
        flight: &StrikeInFlight,
        (bias, bias_used_m): (&mut ContactBias, f64),
        report: &ImpulseReport,
        after: &OffsetEstimate,
    ) -> bool {
        let (cmd, before) = (&flight.cmd, &flight.offset_before);
        let travel = travel_along_strike(before, after);
        let travel_std_m =
            (before.magnitude_std_error_m.powi(2) + after.magnitude_std_error_m.powi(2)).sqrt().max(1e-8);
        let prior = self.model;
        if cmd.impulse_mode() == Some(ImpulseMode::Push) {
            bias.observe_push(bias_used_m, cmd.push_distance_m, travel, travel_std_m);
        }
        if travel < WITHOUT_EFFECT_SHARE * self.planned_travel_m(cmd) {
            return true;
        }
        if matches!(cmd.impulse_mode(), Some(ImpulseMode::Push | ImpulseMode::Drive)) {
            // A push teaches only the contact bias; the paper's baseline (drive) plans from
            // the geometry alone and learns nothing.
            return false;
        }
        bias.observe_strike(
            cmd.expected_contact_m - bias_used_m,
            report.contact_position_m,
            cmd.strike_velocity_m_per_s,
            self.period_s,
        );
        // On the fly the identifier reads the contact as the head-on strike it models.
        let (before_m_per_s, after_m_per_s) = match flight.geometry {
            Some(g) => g.head_on_velocities(
                report.velocity_before_contact_m_per_s,
                report.velocity_after_contact_m_per_s,
            ),
            None => (report.velocity_before_contact_m_per_s, report.velocity_after_contact_m_per_s),
        };
        self.identifier.observe(
            &prior,
            &StrikeObservation {
                velocity_before_m_per_s: before_m_per_s,
                velocity_after_m_per_s: after_m_per_s,
                // What friction saw: the curved path's length, not its chord.
                travel_m: travel * flight.path_over_chord,
                travel_std_m,
            },
        );
        false
    }

    /// How far the configured model expects `cmd` to move the part: a push or a drive its
    /// own distance, a strike its velocity's free slide.
    fn planned_travel_m(&self, cmd: &ImpulseCommand) -> f64 {
        match cmd.impulse_mode() {
            Some(ImpulseMode::Push | ImpulseMode::Drive) => cmd.push_distance_m,
            _ => self
                .model
                .slide_distance_stribeck(self.model.part_velocity_from_slide(cmd.strike_velocity_m_per_s)),
        }
    }

    /// The strike event: what was asked, what motion measured, what the offset became, and
    /// what the identifier now believes.
    fn strike_event(
        &self,
        active: &Active,
        strike: &StrikeInFlight,
        after: &OffsetEstimate,
        time_ns: u64,
    ) -> CycleEvent {
        let (cmd, before) = (&strike.cmd, &strike.offset_before);
        let mut report = strike.report.unwrap_or_default();
        if report_felt_no_contact(&report) {
            // Not known: the contact, if any, was not felt.
            report.velocity_before_contact_m_per_s = f64::NAN;
            report.velocity_after_contact_m_per_s = f64::NAN;
        }
        let believed = self.identifier.model(&self.model);
        CycleEvent {
            strike_number: cmd.strike_number,
            mode: cmd.mode,
            offset_before_m: before.magnitude_m,
            offset_phase_rad: before.table_frame_angle_rad,
            offset_after_m: after.magnitude_m,
            commanded_velocity_m_per_s: cmd.strike_velocity_m_per_s,
            velocity_before_contact_m_per_s: report.velocity_before_contact_m_per_s,
            velocity_after_contact_m_per_s: report.velocity_after_contact_m_per_s,
            friction_estimate: believed.friction_kinetic,
            restitution_estimate: self.identifier.impact.restitution(),
            slide_mass_estimate_kg: believed.impact().effective_slide_mass_kg(),
            part_mass_estimate_kg: believed.part_mass_kg,
            table_velocity_rad_per_s: cmd.table_velocity_rad_per_s,
            ..active.event(CycleEventKind::Strike, self.mode, time_ns)
        }
    }

    /// How the cycle ends after this measurement, if it does.
    fn end_after(&self, active: &Active, estimate: &OffsetEstimate) -> Option<CycleEnd> {
        let s = &active.settings;
        // What no measurement shows, the spindle calibration's uncertainty, is counted in.
        let bound_m = estimate.magnitude_m
            + CONFIDENCE_SIGMAS * estimate.magnitude_std_error_m
            + self.spindle_uncertainty_m;
        if bound_m < s.tolerance_m {
            Some(CycleEnd::Converged)
        } else if active.strikes >= s.max_strikes {
            Some(CycleEnd::StrikeLimit)
        } else if active.strikes_without_effect >= 2 {
            Some(CycleEnd::PartStuck)
        } else if estimate.magnitude_m > self.max_offset_m {
            Some(CycleEnd::PartLost)
        } else {
            None
        }
    }

    /// Plans the next impulse from the estimate with the strategy's model and sends it.
    fn send_next_impulse(
        &mut self,
        estimate: OffsetEstimate,
        table_rad: f64,
        time_ns: u64,
        out: &mut Vec<Output>,
    ) {
        let model = match self.active.as_ref().map(|a| a.settings.strategy) {
            Some(Strategy::Adaptive) => self.identifier.model(&self.model),
            _ => self.model,
        };
        let Some(settings) = self.active.as_ref().map(|a| a.settings) else { return };
        let shot = self.plan_shot(&settings, &model, &estimate);
        let on_the_fly = self.mode == PlannerMode::OnTheFly;
        let (radius_m, clearance_m, travel_min_m) =
            (self.part_radius_m, self.park_clearance_m, self.travel_min_m);
        let Some(active) = self.active.as_mut() else { return };
        active.strikes += 1;
        if shot.table_rad_per_s != 0.0 {
            active.table_rad_per_s = shot.table_rad_per_s;
        }
        let bias_m = active.contact_bias.bias_m();
        let (alpha_rad, contact_m) = match shot.geometry {
            Some(g) => (g.alpha_rad, g.contact_m),
            None => (0.0, -(estimate.magnitude_m + radius_m)),
        };
        let expected_contact_m = contact_m + bias_m;
        let cmd = ImpulseCommand {
            cycle_id: settings.cycle_id,
            measured_at_ns: time_ns,
            strike_number: active.strikes,
            mode: shot.mode.code(),
            // Turn the table so the offset points from the slide toward the axis (world −x),
            // or on the fly past that line by the aim's α.
            table_angle_rad: table_rad
                + cell_shared::geometry::wrap_pi(PI + alpha_rad - estimate.table_frame_angle_rad - table_rad),
            expected_contact_m,
            strike_velocity_m_per_s: shot.velocity_m_per_s,
            push_distance_m: shot.push_distance_m,
            table_velocity_rad_per_s: shot.table_rad_per_s,
            park_position_m: if on_the_fly {
                park_position_m(expected_contact_m, estimate.magnitude_m, shot.travel_m, clearance_m)
                    .max(travel_min_m)
            } else {
                0.0
            },
        };
        active.strike = Some(StrikeInFlight {
            cmd,
            bias_m,
            offset_before: estimate,
            report: None,
            slide_s: shot.slide_s,
            path_over_chord: shot.path_over_chord,
            geometry: shot.geometry,
        });
        active.phase = Phase::Striking { sent_ns: time_ns };
        out.push(Output::Impulse(cmd));
    }

    /// The impulse for this estimate. Stopped, and for a push (it would drag the tip across
    /// a turning part): straight at the axis with the table still. On the fly: at the table
    /// speed the part's friction allows, aimed for the curved path it takes.
    fn plan_shot(&self, s: &Settings, model: &StrikeModel, estimate: &OffsetEstimate) -> Shot {
        let d = estimate.magnitude_m;
        let part_velocity = |slide_m_per_s: f64| strategy_part_velocity(s.strategy, model, slide_m_per_s);
        match plan_impulse(s.strategy, model, d, s.constant_velocity_m_per_s) {
            Impulse::Push { distance_m } => Shot {
                mode: ImpulseMode::Push,
                velocity_m_per_s: self.push_velocity_m_per_s,
                push_distance_m: distance_m,
                travel_m: distance_m,
                ..Shot::STRAIGHT
            },
            // Through the part with the table still, as a push (stopped or on the fly).
            Impulse::Drive { velocity_m_per_s, distance_m } => Shot {
                mode: ImpulseMode::Drive,
                velocity_m_per_s,
                push_distance_m: distance_m,
                travel_m: distance_m,
                ..Shot::STRAIGHT
            },
            Impulse::Strike { velocity_m_per_s } if self.mode == PlannerMode::Stopped => Shot {
                velocity_m_per_s,
                travel_m: model.slide_distance_stribeck(part_velocity(velocity_m_per_s)),
                ..Shot::STRAIGHT
            },
            Impulse::Strike { .. } => self.plan_on_the_fly(s, model, estimate),
        }
    }

    /// A strike with the table turning at the speed the part's friction allows, aimed for
    /// the curved path the part takes: the aim's direction comes from where the table brings
    /// the part's centre to the slide's line (see [`StrikeGeometry`]), and its part speed
    /// from a slide velocity that counts the part's own motion along the contact normal.
    fn plan_on_the_fly(&self, s: &Settings, model: &StrikeModel, estimate: &OffsetEstimate) -> Shot {
        let omega = self.strike_table_velocity(model, estimate.magnitude_m);
        let part_m = offset_vector(estimate);
        let request = FlyingStrikeRequest {
            strategy: s.strategy,
            model,
            part_m,
            part_radius_m: self.part_radius_m,
            table_rad_per_s: omega,
            constant_velocity_m_per_s: s.constant_velocity_m_per_s,
        };
        let strike = FlyingStrike::plan(&request, true);
        Shot {
            mode: ImpulseMode::Strike,
            velocity_m_per_s: strike.slide_velocity_m_per_s,
            push_distance_m: 0.0,
            table_rad_per_s: omega,
            geometry: Some(strike.geometry),
            slide_s: strike.aim.slide_duration_s,
            path_over_chord: strike.path_over_chord(model, part_m),
            travel_m: (strike.aim.landing_m - part_m).norm(),
        }
    }

    /// The fastest the table may turn for a strike with the part `d` from the axis: the
    /// configured speed, and no faster than a share of the believed friction holds the part.
    fn strike_table_velocity(&self, model: &StrikeModel, offset_m: f64) -> f64 {
        let hold_m_per_s2 = HOLD_FRICTION_SHARE * model.friction_kinetic * GRAVITY_M_PER_S2;
        self.strike_table_velocity_rad_per_s.min((hold_m_per_s2 / offset_m.max(1e-9)).sqrt())
    }

    pub fn on_report(&mut self, report: &ImpulseReport, out: &mut Vec<Output>) {
        let settle_ns = self.settle_ns;
        let now = self.latest_time_ns;
        let Some(active) = self.active.as_mut() else { return };
        let Some(strike) = active.strike.as_mut() else { return };
        if report.cycle_id != strike.cmd.cycle_id || report.strike_number != strike.cmd.strike_number {
            return; // an old cycle's report
        }
        active.times.add_impulse(&report.times);
        let felt_nothing = report_felt_no_contact(report);
        if ImpulseOutcome::from_code(report.outcome) == Some(ImpulseOutcome::Completed) || felt_nothing {
            strike.report = Some(*report);
            // From when the strike ended, not from how far this planner has read: a planner
            // running behind would otherwise measure samples taken while the part moved. On
            // the fly the slide parks while the part slides: from the part's predicted rest.
            // A contact motion did not feel may have come at any time before its report;
            // the slide goes home then, with the table stopped until it is there, so the
            // measurement's arc cannot close before motion takes the next impulse.
            let slide_ns = (SLIDE_TIME_MARGIN * strike.slide_s * 1e9) as u64;
            let rest_ns = if felt_nothing {
                report.completed_at_ns + slide_ns
            } else if strike.cmd.table_velocity_rad_per_s != 0.0 {
                report.completed_at_ns.max(report.contact_time_ns + slide_ns)
            } else {
                report.completed_at_ns
            };
            active.phase = Phase::Settling { until_ns: now.max(rest_ns) + settle_ns };
        } else {
            self.finish(CycleEnd::MotionFault, report.reason, out);
        }
    }

    fn finish(&mut self, end: CycleEnd, motion_reason: u32, out: &mut Vec<Output>) {
        let Some(active) = self.active.take() else { return };
        let s = active.settings;
        let event = CycleEvent {
            end: end.code(),
            motion_reason,
            offset_after_m: active.estimate.map_or(f64::NAN, |e| e.magnitude_m),
            ..active.event(CycleEventKind::Done, self.mode, self.latest_time_ns)
        };
        self.last = PlannerStatus {
            cycle_id: s.cycle_id,
            strikes: active.strikes,
            strategy: s.strategy.code(),
            last_offset_m: event.offset_after_m,
            cycle_time_s: event.cycle_time_s,
            phase_times: event.phase_times,
            ..Default::default()
        };
        out.push(Output::Event(event));
    }
}

/// A strike motion gave up at the end of its search window, having felt no contact. It may
/// still have met the part: a contact while motion missed samples (a stall of the machine)
/// shows only as the slide lagging the drive's hold (`motion::axis::contact::contact_in_gap`),
/// too little at a slow strike, and made up by the drive's velocity loop in a gap longer than
/// ~20 periods at any speed (`lab/tests/stall_at_contact.rs`); the next measurement tells.
fn report_felt_no_contact(report: &ImpulseReport) -> bool {
    ImpulseOutcome::from_code(report.outcome) == Some(ImpulseOutcome::Failed)
        && Reason::from_code(report.reason) == Some(Reason::NoContact)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slide at home (-100 mm at 50 nm per count): a reading the stream check accepts.
    const HOME_COUNTS: i64 = -2_000_000;

    /// The cell with `planner.mode = "stopped"`.
    fn stopped() -> CellConfig {
        CellConfig::from_toml_with_overrides("", &["planner.mode=stopped".into()]).unwrap()
    }

    fn only_impulse(out: &[Output]) -> ImpulseCommand {
        let mut impulses =
            out.iter().filter_map(|o| if let Output::Impulse(c) = o { Some(*c) } else { None });
        let cmd = impulses.next().expect("an impulse");
        assert!(impulses.next().is_none(), "{out:?}");
        cmd
    }

    #[test]
    fn on_the_fly_a_quarter_turn_plans_a_capped_strike_timed_to_the_turning_part() {
        let config = CellConfig::default();
        // The table at π rad/s: a quarter turn is 500 samples; past it the estimate is taken.
        let quarter_turn = |samples| {
            let mut p = Planner::new(&config);
            start(&mut p, 5, Strategy::Adaptive);
            let (mut out, mut t) = (Vec::new(), 0);
            turn(&mut p, 0.020, 1.0, samples, &mut t, &mut out);
            (p, out)
        };
        let (_, early) = quarter_turn(480);
        assert!(early.iter().all(|o| matches!(o, Output::Event(_))), "{early:?}");
        let (p, out) = quarter_turn(540);
        let cmd = only_impulse(&out);
        let measured = out.iter().find_map(|o| match o {
            Output::Event(e) if e.event_kind() == Some(CycleEventKind::Measured) => Some(*e),
            _ => None,
        });
        assert!((measured.expect("a measurement").offset_before_m - 0.020).abs() < 1e-6);
        // Capped, with the table as fast as half the believed friction holds the part at
        // 20 mm: ω² d = 0.5 μk g.
        assert_eq!(cmd.strike_velocity_m_per_s, config.axes.slide_max_velocity_m_per_s);
        let hold = (0.5 * 0.14 * GRAVITY_M_PER_S2 / 0.020f64).sqrt();
        assert!((cmd.table_velocity_rad_per_s - hold).abs() < 1e-3 * hold, "{cmd:?}");
        // Aimed past the straight line (the part before the slide's line at contact, so it
        // curves onto the radial line), meeting the tip short of its edge's extreme.
        let straight = cell_shared::geometry::wrap_pi(PI - 1.0);
        let past = cell_shared::geometry::wrap_pi(cmd.table_angle_rad - straight);
        assert!((-0.3..-0.05).contains(&past), "α = {past}");
        assert!(cmd.expected_contact_m > -0.050 && cmd.expected_contact_m < -0.0485, "{cmd:?}");
        // Parked outside the circle the part sweeps, by at least the clearance.
        assert!(cmd.park_position_m <= cmd.expected_contact_m - config.motion.park_clearance_m, "{cmd:?}");
        // The cycle's times so far: measuring, but for the first sample's settle, until the
        // strike went out (motion's report brings the strike's own times).
        let status = p.status();
        assert_eq!(status.mode, PlannerMode::OnTheFly.code());
        let measured_s = cmd.measured_at_ns as f64 * 1e-9;
        assert!((status.phase_times.measuring_s - (measured_s - 1e-3)).abs() < 2e-3, "{status:?}");
        assert!((status.cycle_time_s - 0.54).abs() < 2e-3, "{status:?}");
    }

    #[test]
    fn on_the_fly_a_push_stops_the_table_and_an_impulse_report_adds_motions_times() {
        let mut p = Planner::new(&CellConfig::default());
        start(&mut p, 5, Strategy::Adaptive);
        let (mut out, mut t) = (Vec::new(), 0);
        // 3 µm: below the slowest strike's slide, so pushed, with the table still.
        turn(&mut p, 3e-6, 1.0, 2100, &mut t, &mut out);
        let cmd = only_impulse(&out);
        assert_eq!(cmd.impulse_mode(), Some(ImpulseMode::Push));
        assert_eq!(cmd.table_velocity_rad_per_s, 0.0);
        let times = cell_shared::messages::ImpulseTimes {
            aligning_s: 0.3,
            approach_s: 0.2,
            strike_s: 0.1,
            retract_s: 0.0,
        };
        let before = p.status().phase_times;
        p.on_report(
            &ImpulseReport {
                cycle_id: 5,
                strike_number: 1,
                outcome: ImpulseOutcome::Completed.code(),
                completed_at_ns: t,
                times,
                ..Default::default()
            },
            &mut out,
        );
        let after = p.status().phase_times;
        assert!((after.awaiting_angle_s - before.awaiting_angle_s - 0.3).abs() < 1e-12);
        assert!((after.approach_s - before.approach_s - 0.2).abs() < 1e-12);
        assert!((after.striking_s - before.striking_s - 0.1).abs() < 1e-12);
    }

    fn start(planner: &mut Planner, id: u64, strategy: Strategy) -> Vec<Output> {
        let mut out = Vec::new();
        planner.on_control(
            &ControlRequest {
                request_id: id,
                kind: ControlKind::StartCycle.code(),
                strategy: strategy.code(),
                ..Default::default()
            },
            &mut out,
        );
        out
    }

    /// Feeds a revolution of exact runout for a part at `d` along table-frame angle `psi`.
    fn revolution(planner: &mut Planner, d: f64, psi: f64, t0_ns: &mut u64, out: &mut Vec<Output>) {
        turn(planner, d, psi, 2100, t0_ns, out)
    }

    /// Feeds `samples` periods (1 ms, table at π rad/s) of exact runout.
    fn turn(planner: &mut Planner, d: f64, psi: f64, samples: u64, t0_ns: &mut u64, out: &mut Vec<Output>) {
        let config = CellConfig::default();
        let enc = Encoders::new(&config.axes);
        for i in 0..samples {
            let table = i as f64 * PI / 1000.0;
            let world = psi + table;
            let along = d * (world - config.axes.probe_angle_rad).cos();
            let r = config.part.radius_m;
            *t0_ns += 1_000_000;
            planner.on_sample(
                &SensorSample {
                    sequence: *t0_ns / 1_000_000,
                    time_ns: *t0_ns,
                    table_encoder_counts: enc.table_counts(table),
                    slide_encoder_counts: HOME_COUNTS,
                    probe_runout_m: along + (r * r - d * d + along * along).sqrt() - r,
                    ..Default::default()
                },
                out,
            );
        }
    }

    fn first_event(out: &[Output], kind: CycleEventKind) -> Option<CycleEvent> {
        out.iter().find_map(|o| match o {
            Output::Event(e) if e.kind == kind.code() => Some(*e),
            _ => None,
        })
    }

    fn only_event(out: &[Output]) -> CycleEvent {
        match out {
            [Output::Event(e)] => *e,
            other => panic!("expected one event, got {other:?}"),
        }
    }

    fn control(planner: &mut Planner, id: u64, kind: ControlKind) -> Vec<Output> {
        let mut out = Vec::new();
        planner.on_control(
            &ControlRequest { request_id: id, kind: kind.code(), ..Default::default() },
            &mut out,
        );
        out
    }

    /// Two CLIs' requests reach the planner in either order: an abort cancels every start
    /// asked for before it, running or still to come, and no start asked for after it.
    #[test]
    fn an_abort_cancels_the_starts_asked_for_before_it_whichever_arrives_first() {
        let config = CellConfig::default();
        // The abort first, then the start asked for before it: refused as aborted.
        let mut p = Planner::new(&config);
        assert!(control(&mut p, 20, ControlKind::Abort).is_empty(), "nothing was running");
        assert_eq!((p.status().aborts_through_request_id, p.status().aborted_cycle_id), (20, 0));
        let refused = only_event(&start(&mut p, 10, Strategy::Adaptive));
        assert_eq!(refused.event_kind(), Some(CycleEventKind::Rejected));
        assert_eq!(CycleEnd::from_code(refused.end), Some(CycleEnd::Aborted));
        assert_eq!(p.phase(), PlannerPhase::Idle);
        // A start asked for after it runs, and an older abort arriving late leaves it alone.
        let accepted = only_event(&start(&mut p, 30, Strategy::Adaptive));
        assert_eq!(accepted.event_kind(), Some(CycleEventKind::Accepted));
        assert!(control(&mut p, 25, ControlKind::Abort).is_empty());
        assert_ne!(p.phase(), PlannerPhase::Idle);
        assert_eq!(p.status().aborts_through_request_id, 25);
        // A newer abort ends it and says so.
        let done = only_event(&control(&mut p, 40, ControlKind::Abort));
        assert_eq!(
            (done.event_kind(), CycleEnd::from_code(done.end)),
            (Some(CycleEventKind::Done), Some(CycleEnd::Aborted))
        );
        assert_eq!((p.status().aborts_through_request_id, p.status().aborted_cycle_id), (40, 30));
        // A shutdown stops any cycle.
        start(&mut p, 50, Strategy::Adaptive);
        let done = only_event(&control(&mut p, 45, ControlKind::Shutdown));
        assert_eq!(CycleEnd::from_code(done.end), Some(CycleEnd::Aborted));
    }

    #[test]
    fn start_outside_the_keys_ranges_is_refused() {
        let config = CellConfig::default();
        let mut p = Planner::new(&config);
        let request = |edit: fn(&mut ControlRequest)| {
            let mut req = ControlRequest {
                request_id: 3,
                kind: ControlKind::StartCycle.code(),
                strategy: Strategy::Constant.code(),
                ..Default::default()
            };
            edit(&mut req);
            req
        };
        let too_fast = |r: &mut ControlRequest| r.constant_velocity_m_per_s = 0.1;
        let too_fine = |r: &mut ControlRequest| r.tolerance_m = 1e-9;
        let too_many = |r: &mut ControlRequest| r.max_strikes = 1001;
        let nan = |r: &mut ControlRequest| r.tolerance_m = f64::NAN;
        for edit in [too_fast, too_fine, too_many, nan] {
            let mut out = Vec::new();
            p.on_control(&request(edit), &mut out);
            assert_eq!(CycleEnd::from_code(only_event(&out).end), Some(CycleEnd::InvalidRequest));
        }
        let mut out = Vec::new();
        p.on_control(&request(|r| r.max_strikes = 1000), &mut out);
        assert_eq!(only_event(&out).event_kind(), Some(CycleEventKind::Accepted));
    }

    #[test]
    fn start_is_refused_while_motion_is_in_error_stop_and_taken_after_reset() {
        let mut p = Planner::new(&CellConfig::default());
        let state = |s: AxisState| MotionStatus { state: s.code(), ..Default::default() };
        p.on_motion_status(&state(AxisState::ErrorStop), &mut Vec::new());
        let refused = only_event(&start(&mut p, 7, Strategy::Adaptive));
        assert_eq!(refused.event_kind(), Some(CycleEventKind::Rejected));
        assert_eq!(CycleEnd::from_code(refused.end), Some(CycleEnd::MotionErrorStop));
        assert!(CycleEnd::MotionErrorStop.describe().contains("supervisor reset"));
        assert_eq!(p.phase(), PlannerPhase::Idle);
        p.on_motion_status(&state(AxisState::Retract), &mut Vec::new()); // reset: motion goes home
        let accepted = only_event(&start(&mut p, 8, Strategy::Adaptive));
        assert_eq!(accepted.event_kind(), Some(CycleEventKind::Accepted));
    }

    #[test]
    fn an_error_stop_between_strikes_ends_the_cycle_naming_motions_fault() {
        let mut p = Planner::new(&stopped());
        start(&mut p, 12, Strategy::Adaptive);
        let (mut out, mut t) = (Vec::new(), 0);
        // Half a revolution into the measurement (no strike in flight), motion latches.
        turn(&mut p, 0.020, 1.0, 1000, &mut t, &mut out);
        assert_eq!(p.phase(), PlannerPhase::Measuring);
        let latched = MotionStatus {
            state: AxisState::ErrorStop.code(),
            last_reason: Reason::SensorTimeout.code(),
            ..Default::default()
        };
        out.clear();
        p.on_motion_status(&latched, &mut out);
        let done = only_event(&out);
        assert_eq!((done.cycle_id, done.event_kind()), (12, Some(CycleEventKind::Done)));
        assert_eq!(CycleEnd::from_code(done.end), Some(CycleEnd::MotionErrorStop));
        assert_eq!(Reason::from_code(done.motion_reason), Some(Reason::SensorTimeout));
        assert_eq!(p.phase(), PlannerPhase::Idle);
        // A reset (motion goes home) does not bring the cycle back.
        out.clear();
        p.on_motion_status(
            &MotionStatus { state: AxisState::Retract.code(), ..Default::default() },
            &mut out,
        );
        turn(&mut p, 0.020, 1.0, 2000, &mut t, &mut out);
        assert!(out.is_empty(), "{out:?}");
    }

    #[test]
    fn silent_motion_ends_the_cycle_and_refuses_the_next_until_it_reports() {
        let mut p = Planner::new(&CellConfig::default());
        start(&mut p, 9, Strategy::Adaptive);
        let mut out = Vec::new();
        let mut t = 0;
        revolution(&mut p, 0.020, 1.0, &mut t, &mut out);
        assert_eq!(p.phase(), PlannerPhase::Striking);
        out.clear();
        p.set_motion_silent(true, &mut out);
        let done = only_event(&out);
        assert_eq!((done.cycle_id, done.event_kind()), (9, Some(CycleEventKind::Done)));
        assert_eq!(CycleEnd::from_code(done.end), Some(CycleEnd::MotionSilent));
        assert_eq!(p.phase(), PlannerPhase::Idle, "the planner leaves striking");
        let refused = only_event(&start(&mut p, 10, Strategy::Adaptive));
        assert_eq!(CycleEnd::from_code(refused.end), Some(CycleEnd::MotionSilent));
        out.clear();
        p.set_motion_silent(false, &mut out);
        assert!(out.is_empty());
        assert_eq!(
            only_event(&start(&mut p, 11, Strategy::Adaptive)).event_kind(),
            Some(CycleEventKind::Accepted)
        );
    }

    #[test]
    fn first_measurement_plans_a_capped_strike_toward_the_axis() {
        let mut p = Planner::new(&stopped());
        let accepted = start(&mut p, 5, Strategy::EnergyEq13);
        assert!(matches!(accepted[0], Output::Event(e) if e.kind == CycleEventKind::Accepted.code()));
        let mut out = Vec::new();
        let mut t = 0;
        revolution(&mut p, 0.020, 1.0, &mut t, &mut out);
        let cmd = out
            .iter()
            .find_map(|o| if let Output::Impulse(c) = o { Some(*c) } else { None })
            .expect("a strike");
        assert_eq!(cmd.strike_number, 1);
        assert_eq!(cmd.strike_velocity_m_per_s, 5.0 / 60.0);
        assert!((cmd.expected_contact_m + 0.050).abs() < 1e-5, "{}", cmd.expected_contact_m);
        // At that table angle the offset (table frame 1.0 rad) points along world −x.
        assert!(cell_shared::geometry::wrap_pi(1.0 + cmd.table_angle_rad - PI).abs() < 1e-3);
        assert_eq!(p.phase(), PlannerPhase::Striking);
    }

    #[test]
    fn converges_when_inside_tolerance_and_rejects_a_second_start() {
        let mut p = Planner::new(&CellConfig::default());
        start(&mut p, 5, Strategy::EnergyEq13);
        let busy = start(&mut p, 6, Strategy::EnergyEq13);
        assert!(
            matches!(busy[0], Output::Event(e) if e.kind == CycleEventKind::Rejected.code() && e.end == CycleEnd::Busy.code())
        );
        let mut out = Vec::new();
        let mut t = 0;
        revolution(&mut p, 1.0e-6, 0.0, &mut t, &mut out);
        let done = first_event(&out, CycleEventKind::Done);
        assert_eq!(done.expect("done").end, CycleEnd::Converged.code());
        assert_eq!(p.phase(), PlannerPhase::Idle);
    }

    /// A part measured 2.2 µm off is centred within 2.5 µm, but not if the spindle's
    /// calibration may be 0.4 µm off (which no measurement shows); a calibration as uncertain
    /// as half the tolerance is refused outright.
    #[test]
    fn the_spindle_calibrations_uncertainty_counts_against_the_tolerance() {
        let with = |uncertainty_m: f64| {
            CellConfig::from_toml_with_overrides(
                "",
                &[format!("axes.probe_spindle_uncertainty_m={uncertainty_m}")],
            )
        };
        let converges = |uncertainty_m: f64| {
            let mut p = Planner::new(&with(uncertainty_m).unwrap());
            start(&mut p, 5, Strategy::EnergyEq13);
            let (mut out, mut t) = (Vec::new(), 0);
            revolution(&mut p, 2.2e-6, 0.0, &mut t, &mut out);
            out.iter().any(|o| {
                matches!(o, Output::Event(e) if e.kind == CycleEventKind::Done.code() && e.end == CycleEnd::Converged.code())
            })
        };
        assert!(converges(0.0));
        assert!(!converges(0.4e-6));
        let refused = with(1.3e-6).unwrap_err().to_string();
        assert!(refused.contains("axes.probe_spindle_uncertainty_m"), "{refused}");
    }

    #[test]
    fn a_lagging_planner_measures_only_after_the_strike_ended() {
        let mut p = Planner::new(&CellConfig::default());
        start(&mut p, 5, Strategy::EnergyEq13);
        let mut out = Vec::new();
        let mut t = 0;
        revolution(&mut p, 0.020, 1.0, &mut t, &mut out);
        // Motion finished the strike 3 s (plant time) after the newest sample read so far.
        let completed_at = t + 3_000_000_000;
        p.on_report(
            &ImpulseReport {
                cycle_id: 5,
                strike_number: 1,
                outcome: ImpulseOutcome::Completed.code(),
                completed_at_ns: completed_at,
                ..Default::default()
            },
            &mut out,
        );
        out.clear();
        // Two more revolutions of samples, all taken before the strike ended: none may count.
        revolution(&mut p, 0.013, 1.0, &mut t, &mut out);
        assert!(t < completed_at);
        assert!(out.is_empty(), "measured from samples taken during the strike: {out:?}");
        // Samples after the end (plus the settle time) do.
        t = completed_at;
        turn(&mut p, 0.013, 1.0, 2400, &mut t, &mut out);
        let measured = first_event(&out, CycleEventKind::Measured);
        assert!((measured.expect("a measurement").offset_before_m - 0.013).abs() < 1e-5);
    }

    #[test]
    fn a_table_that_stops_turning_ends_the_measurement() {
        let mut p = Planner::new(&CellConfig::default());
        start(&mut p, 5, Strategy::EnergyEq13);
        let mut out = Vec::new();
        // Samples keep coming but the table angle never changes.
        for k in 1..=7_000u64 {
            p.on_sample(
                &SensorSample {
                    sequence: k,
                    time_ns: k * 1_000_000,
                    slide_encoder_counts: HOME_COUNTS,
                    ..Default::default()
                },
                &mut out,
            );
        }
        let done = first_event(&out, CycleEventKind::Done);
        assert_eq!(done.expect("gave up").end, CycleEnd::BadMeasurement.code());
    }

    #[test]
    fn a_refused_strike_ends_the_cycle_with_motions_reason() {
        let mut p = Planner::new(&CellConfig::default());
        start(&mut p, 5, Strategy::Constant);
        let mut out = Vec::new();
        let mut t = 0;
        revolution(&mut p, 0.010, 0.0, &mut t, &mut out);
        out.clear();
        p.on_report(
            &ImpulseReport {
                cycle_id: 5,
                strike_number: 1,
                outcome: ImpulseOutcome::Refused.code(),
                reason: 3,
                ..Default::default()
            },
            &mut out,
        );
        assert!(
            matches!(out[0], Output::Event(e) if e.end == CycleEnd::MotionFault.code() && e.motion_reason == 3)
        );
    }
    /// A strike motion gave up on at the end of its search window, having felt no contact:
    /// the next measurement decides. The part moved (a contact motion missed samples
    /// through): the cycle goes on, and the strike's event says its velocities are not known.
    /// It did not: the cycle ends naming motion's reason, as it did at the report before.
    #[test]
    fn a_strike_that_felt_no_contact_is_judged_by_the_measurement_after_it() {
        let after = |offset_after_m: f64| {
            let mut p = Planner::new(&stopped());
            start(&mut p, 5, Strategy::EnergyEq13);
            let (mut out, mut t) = (Vec::new(), 0);
            revolution(&mut p, 0.020, 1.0, &mut t, &mut out);
            assert_eq!(only_impulse(&out).strike_number, 1);
            out.clear();
            let report = ImpulseReport {
                cycle_id: 5,
                strike_number: 1,
                outcome: ImpulseOutcome::Failed.code(),
                reason: Reason::NoContact.code(),
                completed_at_ns: t,
                ..Default::default()
            };
            p.on_report(&report, &mut out);
            assert!(out.is_empty(), "the report alone decides nothing: {out:?}");
            assert_eq!(p.phase(), PlannerPhase::Measuring);
            // The part's slide and the settling, then a revolution (one turn of the table:
            // its angle must run on without a jump).
            turn(&mut p, offset_after_m, 1.0, 8_000, &mut t, &mut out);
            out
        };
        let moved = after(0.012);
        let strike = first_event(&moved, CycleEventKind::Strike).expect("the strike's event");
        assert!((strike.offset_after_m - 0.012).abs() < 1e-5, "{strike:?}");
        assert!(
            strike.velocity_before_contact_m_per_s.is_nan() && strike.velocity_after_contact_m_per_s.is_nan()
        );
        assert_eq!(only_impulse(&moved).strike_number, 2, "the cycle goes on: {moved:?}");

        let missed = after(0.020);
        let done = first_event(&missed, CycleEventKind::Done).expect("the cycle's end");
        assert_eq!((done.end, done.motion_reason), (CycleEnd::MotionFault.code(), Reason::NoContact.code()));
        assert!(!missed.iter().any(|o| matches!(o, Output::Impulse(_))), "{missed:?}");
    }
}
