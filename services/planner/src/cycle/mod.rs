//! One positioning cycle: measure → strike → measure … until the offset is inside the
//! tolerance (with the fit's standard error counted) or the strike limit is reached.
//! Pure logic: samples, reports and requests go in; impulse commands and cycle events
//! come out.

use core::f64::consts::TAU;

use cell_models::cycle_time::MIN_MEASUREMENT_ARC_RAD;
use cell_models::strike_model::StrikeModel;
use cell_shared::config::{BeliefUncertainty, CellConfig, PlannerMode};
use cell_shared::geometry::Encoders;
use cell_shared::messages::{
    AxisState, ControlKind, ControlRequest, CycleEnd, CycleEvent, CycleEventKind, CyclePhaseTimes,
    ImpulseCommand, ImpulseOutcome, ImpulseReport, MeasuredForm, MotionStatus, PlannerPhase, PlannerStatus,
    Reason, SensorSample, Strategy,
};
use cell_shared::probe::Probe;
use cell_shared::request_order::AbortLine;
use cell_shared::stream::SuccessorCheck;

use crate::contact_bias::ContactBias;
use crate::deflection::StrikeDeflection;
use crate::estimate::{EstimateError, OffsetEstimate, RunoutFit};
use crate::form::{self, FormHarmonics};
use crate::identify::Identifier;
use crate::impulse_plan::{self, ImpulseInFlight, PlanLimits, PlanRequest};
use crate::start::StartLimits;

mod active;
mod strike_effect;
use active::{Active, Stage};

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
/// The part rests by this many times its predicted slide after the contact (the friction
/// may be lower than believed) before the window of a measurement opens.
const SLIDE_TIME_MARGIN: f64 = 1.5;
/// Standard errors added to the measured offset before comparing with the tolerance.
const CONFIDENCE_SIGMAS: f64 = 2.0;
/// On the fly, a window whose fit leaves more than `planner.max_fit_residual_m` and a form
/// at the roundness tolerance could (the part still moving when it opened) is opened again
/// at most this often; then it runs on to a whole turn, which tells a moving part from one
/// out of round.
const MAX_WINDOW_RESTARTS: u32 = 2;
/// A part out of round is judged from a measurement this share of its radius off the axis
/// at most (30 µm on the default part, where the default 20 µm line offset the cell does not
/// know is worth at most d·e/R = 20 nm of runout, against 3.3 µm at 20 mm).
const FORM_VERDICT_OFFSET_SHARE: f64 = 1e-3;
/// Two whole turns measure the same form when their difference's peak-to-valley is below
/// this share of the roundness tolerance.
const FORM_AGREEMENT_SHARE: f64 = 0.2;
/// Angles at which the form's leakage into a shorter measurement is evaluated.
const LEAKAGE_ANGLES: usize = 200;
/// What the tip's contact may differ from the believed radius and calibration before any
/// impulse has shown it (a part's radius tolerance and the tip's calibration together).
const CONTACT_BIAS_PRIOR_STD_M: f64 = 0.3e-3;

/// What the planner sends.
// An event (with the form it measured, ≈0.5 KiB) goes out a few times a cycle, never per
// sample: boxing it would allocate for each instead.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum Output {
    Impulse(ImpulseCommand),
    Event(CycleEvent),
}

#[derive(Clone)]
pub struct Planner {
    /// The configured (prior) model.
    model: StrikeModel,
    /// Friction and restitution learnt from the strikes so far (kept across cycles).
    identifier: Identifier,
    /// How far a strike on the fly turns the part off its direction (kept across cycles:
    /// the tip's and the part's).
    deflection: StrikeDeflection,
    max_fit_residual_m: f64,
    /// `part.roundness_tolerance_m`.
    roundness_tolerance_m: f64,
    /// Beyond this offset the part is out of the slide's reach.
    max_offset_m: f64,
    encoders: Encoders,
    probe_angle_rad: f64,
    probe: Probe,
    part_radius_m: f64,
    settle_ns: u64,
    period_s: f64,
    mode: PlannerMode,
    measure_rad_per_s: f64,
    plan_limits: PlanLimits,
    /// `axes.probe_spindle_uncertainty_m`.
    spindle_uncertainty_m: f64,
    start_limits: StartLimits,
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
                &BeliefUncertainty::of(config),
                config.axes.slide_encoder_resolution_m / config.servo_period_s(),
            ),
            deflection: StrikeDeflection::default(),
            max_fit_residual_m: p.max_fit_residual_m,
            roundness_tolerance_m: config.part.roundness_tolerance_m,
            max_offset_m: config.max_part_offset_m(),
            encoders: Encoders::new(&config.axes),
            probe_angle_rad: config.axes.probe_angle_rad,
            probe: Probe::new(&config.axes),
            part_radius_m: config.part.radius_m,
            settle_ns: (p.settle_s * 1e9) as u64,
            period_s: config.servo_period_s(),
            mode: p.mode,
            measure_rad_per_s: config.motion.measure_table_velocity_rad_per_s,
            plan_limits: PlanLimits::new(config),
            spindle_uncertainty_m: config.axes.probe_spindle_uncertainty_m,
            start_limits: StartLimits::new(config),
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
        match self.active.as_ref().map(|a| &a.stage) {
            None => PlannerPhase::Idle,
            Some(Stage::Striking { .. }) => PlannerPhase::Striking,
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
        let Some(settings) = self.start_limits.settings(req) else {
            return reject(CycleEnd::InvalidRequest, out);
        };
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
            stage: Stage::Settling { until_ns: self.latest_time_ns },
            strikes: 0,
            strikes_without_effect: 0,
            estimate: None,
            strike: None,
            contact_bias: ContactBias::new(CONTACT_BIAS_PRIOR_STD_M),
            accepted_ns: self.latest_time_ns,
            last_sample_ns: self.latest_time_ns,
            times: CyclePhaseTimes::default(),
            table_rad_per_s: self.measure_rad_per_s,
            form: MeasuredForm::default(),
            unconfirmed_form: None,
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
        let restart_above_m = self.max_fit_residual_m + self.form_rms_allowance_m();
        let Some(active) = self.active.as_mut() else { return };
        active.charge(sample.time_ns);
        let measure_timeout_ns =
            (MEASURE_TIMEOUT_REVOLUTIONS * TAU / active.table_rad_per_s.abs().max(1e-3) * 1e9) as u64;
        match &mut active.stage {
            Stage::Settling { until_ns } => {
                if sample.time_ns >= *until_ns {
                    active.stage = Stage::Measuring {
                        fit: RunoutFit::sampled_every(self.probe, self.period_s),
                        start_rad: table_rad,
                        deadline_ns: sample.time_ns + measure_timeout_ns,
                        restarts: 0,
                    };
                }
            }
            Stage::Measuring { fit, start_rad, deadline_ns, restarts } => {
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
                        // The part still moved when the window opened: open it again. (Up to
                        // the RMS of a form at the roundness tolerance, the residual may be
                        // form, which only a whole turn tells.)
                        Ok(e) if e.residual_rms_m > restart_above_m && *restarts < MAX_WINDOW_RESTARTS => {
                            *fit = RunoutFit::sampled_every(self.probe, self.period_s);
                            *start_rad = table_rad;
                            *restarts += 1;
                        }
                        Ok(e)
                            if e.residual_rms_m <= self.max_fit_residual_m
                                && e.magnitude_std_error_m
                                    <= ARC_OFFSET_SHARE * e.magnitude_m
                                        + ARC_TOLERANCE_SHARE * tolerance_m
                                && !self.may_be_centred(&e, arc_rad, tolerance_m) =>
                        {
                            self.measured(e, table_rad, sample.time_ns, out)
                        }
                        // Not precise enough yet, or not yet measurable: more arc.
                        _ => {}
                    }
                }
            }
            Stage::Striking { sent_ns } => {
                if sample.time_ns.saturating_sub(*sent_ns) > STRIKE_TIMEOUT_NS {
                    self.finish(CycleEnd::Timeout, 0, out);
                }
            }
        }
    }

    /// Whether a part measured `e` over `arc_rad` (less than a turn) may be inside the
    /// tolerance once the form it may have taken for offset is counted: as much as the
    /// worst lobe of a form at the roundness tolerance leaks into this arc's fit. Such a
    /// measurement runs on to a whole turn.
    fn may_be_centred(&self, e: &OffsetEstimate, arc_rad: f64, tolerance_m: f64) -> bool {
        let angles = form::arc_angles(arc_rad, LEAKAGE_ANGLES);
        let leakage = (form::MIN_LOBE..=form::MAX_LOBE)
            .map(|lobe| form::first_harmonic_leakage(angles.clone(), lobe as u32))
            .fold(0.0, f64::max);
        let form_leak_m = leakage * 0.5 * self.roundness_tolerance_m;
        e.magnitude_m - CONFIDENCE_SIGMAS * e.magnitude_std_error_m - form_leak_m < tolerance_m
    }

    /// The RMS of a single lobe whose peak-to-valley is the roundness tolerance.
    fn form_rms_allowance_m(&self) -> f64 {
        0.5 * self.roundness_tolerance_m * core::f64::consts::FRAC_1_SQRT_2
    }

    /// A revolution's estimate: learn from the strike it follows, publish both, then end the
    /// cycle or plan the next impulse.
    fn measured(&mut self, estimate: OffsetEstimate, table_rad: f64, time_ns: u64, out: &mut Vec<Output>) {
        if estimate.residual_rms_m > self.max_fit_residual_m {
            // Noise, a probe fault, or the part moving while the table turned.
            return self.finish(CycleEnd::BadMeasurement, 0, out);
        }
        let Some(mut active) = self.active.take() else { return };
        // A part still moving while the table turned reads as form too: a part out of round
        // is called so only when a second whole turn measures the same form.
        let mut out_of_round = false;
        // Far off the axis the tip meets the edge away from its line and what the believed
        // geometry misses reads as form: the verdict is taken near the axis only.
        let near_axis = estimate.magnitude_m < FORM_VERDICT_OFFSET_SHARE * self.part_radius_m;
        let beyond = |f: &FormHarmonics| f.peak_to_valley_m() > self.roundness_tolerance_m;
        if let Some(form) = estimate.form.filter(|f| near_axis && beyond(f)) {
            let agrees = |first: &FormHarmonics| {
                form.minus(first).peak_to_valley_m() < FORM_AGREEMENT_SHARE * self.roundness_tolerance_m
            };
            out_of_round = active.unconfirmed_form.as_ref().is_some_and(agrees);
            if !out_of_round && active.unconfirmed_form.is_none() {
                active.unconfirmed_form = Some(form);
                let timeout_s = MEASURE_TIMEOUT_REVOLUTIONS * TAU / active.table_rad_per_s.abs().max(1e-3);
                active.stage = Stage::Measuring {
                    fit: RunoutFit::sampled_every(self.probe, self.period_s),
                    start_rad: table_rad,
                    deadline_ns: time_ns + (timeout_s * 1e9) as u64,
                    restarts: 0,
                };
                self.active = Some(active);
                return;
            }
        }
        active.unconfirmed_form = None;
        active.estimate = Some(estimate);
        if let Some(form) = estimate.form {
            active.form = MeasuredForm::of(&form);
        }
        let strike = active.strike.take();
        let mut missed_the_part = false;
        if let Some(flight @ ImpulseInFlight { bias_m, report: Some(report), .. }) = strike {
            if report.felt_no_contact() {
                missed_the_part = self.missed_the_part(&flight, &estimate);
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
            form: estimate.form.map_or_else(Default::default, |f| MeasuredForm::of(&f)),
            ..active.event(CycleEventKind::Measured, self.mode, time_ns)
        }));
        if let Some(strike) = strike {
            out.push(Output::Event(self.strike_event(&active, &strike, &estimate, time_ns)));
        }
        let end = if out_of_round {
            // Its centre is not what a drawing's tolerance means: no strike mends it.
            Some(CycleEnd::FormOutOfTolerance)
        } else {
            self.end_after(&active, &estimate)
        };
        self.active = Some(active);
        match end {
            Some(end) => self.finish(end, 0, out),
            None if missed_the_part => self.finish(CycleEnd::MotionFault, Reason::NoContact.code(), out),
            None => self.send_next_impulse(estimate, table_rad, time_ns, out),
        }
    }

    /// The strike event: what was asked, what motion measured, what the offset became, and
    /// what the identifier now believes.
    fn strike_event(
        &self,
        active: &Active,
        strike: &ImpulseInFlight,
        after: &OffsetEstimate,
        time_ns: u64,
    ) -> CycleEvent {
        let (cmd, before) = (&strike.cmd, &strike.offset_before);
        let mut report = strike.report.unwrap_or_default();
        if report.felt_no_contact() {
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
            form: after.form.map_or_else(Default::default, |f| MeasuredForm::of(&f)),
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
        if estimate.form.is_some() && bound_m < s.tolerance_m {
            // Only a whole turn tells the form from the offset.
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
        let (model, deflection_rad) = match self.active.as_ref().map(|a| a.settings.strategy) {
            Some(Strategy::Adaptive) => (self.identifier.model(&self.model), self.deflection.rad()),
            _ => (self.model, 0.0),
        };
        let Some(active) = self.active.as_mut() else { return };
        active.strikes += 1;
        let strike = impulse_plan::plan(
            &self.plan_limits,
            &PlanRequest {
                settings: &active.settings,
                model: &model,
                estimate,
                table_rad,
                measured_at_ns: time_ns,
                strike_number: active.strikes,
                contact_bias_m: active.contact_bias.bias_m(),
                deflection_rad,
            },
        );
        let cmd = strike.cmd;
        if cmd.table_velocity_rad_per_s != 0.0 {
            active.table_rad_per_s = cmd.table_velocity_rad_per_s;
        }
        active.strike = Some(strike);
        active.stage = Stage::Striking { sent_ns: time_ns };
        out.push(Output::Impulse(cmd));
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
        let felt_nothing = report.felt_no_contact();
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
            active.stage = Stage::Settling { until_ns: now.max(rest_ns) + settle_ns };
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
            form: active.form,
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

#[cfg(test)]
mod tests;
