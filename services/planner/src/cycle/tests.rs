use super::*;
use cell_shared::geometry::GRAVITY_M_PER_S2;
use cell_shared::messages::ImpulseMode;
use core::f64::consts::PI;

/// The slide at home (-100 mm at 50 nm per count): a reading the stream check accepts.
const HOME_COUNTS: i64 = -2_000_000;

/// The cell with `planner.mode = "stopped"`.
fn stopped() -> CellConfig {
    CellConfig::from_toml_with_overrides("", &["planner.mode=stopped".into()]).unwrap()
}

fn only_impulse(out: &[Output]) -> ImpulseCommand {
    let mut impulses = out.iter().filter_map(|o| if let Output::Impulse(c) = o { Some(*c) } else { None });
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
    let m = measured.expect("a measurement");
    assert!((m.offset_before_m - 0.020).abs() < 1e-6, "{m:?}");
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
    turn_of_form(planner, d, psi, |_| 0.0, samples, t0_ns, out)
}

/// [`turn`] of a part out of round by `form_m` (of the table angle; at micrometre offsets
/// the probe meets the edge on its own line), read through the probe the cell believes in
/// (its tip, and its lag as a delay).
fn turn_of_form(
    planner: &mut Planner,
    d: f64,
    psi: f64,
    form_m: impl Fn(f64) -> f64,
    samples: u64,
    t0_ns: &mut u64,
    out: &mut Vec<Output>,
) {
    let config = CellConfig::default();
    let enc = Encoders::new(&config.axes);
    let probe = Probe::new(&config.axes);
    for i in 0..samples {
        let table = i as f64 * PI / 1000.0;
        let seen = table - PI * probe.lag_s;
        let beta = psi + seen - config.axes.probe_angle_rad;
        *t0_ns += 1_000_000;
        planner.on_sample(
            &SensorSample {
                sequence: *t0_ns / 1_000_000,
                time_ns: *t0_ns,
                table_encoder_counts: enc.table_counts(table),
                slide_encoder_counts: HOME_COUNTS,
                probe_runout_m: probe.geometry.runout_m(d, beta, config.part.radius_m) + form_m(seen),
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
    planner.on_control(&ControlRequest { request_id: id, kind: kind.code(), ..Default::default() }, &mut out);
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
    p.on_motion_status(&MotionStatus { state: AxisState::Retract.code(), ..Default::default() }, &mut out);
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
    let cmd =
        out.iter().find_map(|o| if let Output::Impulse(c) = o { Some(*c) } else { None }).expect("a strike");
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

/// Whether the cycle ended in `out`, and how.
fn end_of(out: &[Output]) -> Option<CycleEnd> {
    first_event(out, CycleEventKind::Done).and_then(|e| CycleEnd::from_code(e.end))
}

/// On the fly a quarter turn measures a part near the axis, but only a whole turn calls it
/// centred: an oval part (2 µm peak-to-valley) 0.8 µm off reads up to 7 µm off over a
/// quarter turn; the whole turn measures 0.8 µm and the oval, and reports it.
#[test]
fn on_the_fly_only_a_whole_turn_calls_a_part_centred_and_it_reports_the_form() {
    let oval = |table: f64| 1.0e-6 * (2.0 * table + 0.7).cos();
    let mut p = Planner::new(&CellConfig::default());
    start(&mut p, 5, Strategy::Adaptive);
    let (mut out, mut t) = (Vec::new(), 0);
    turn_of_form(&mut p, 0.8e-6, 0.3, oval, 2100, &mut t, &mut out);
    let done = first_event(&out, CycleEventKind::Done).expect("done after a whole turn");
    // Measured from 1 ms on, at π rad/s: a whole turn is in at 2.001 s.
    assert!(done.plant_time_ns >= 2_001_000_000, "{done:?}");
    assert_eq!(CycleEnd::from_code(done.end), Some(CycleEnd::Converged));
    assert!((done.offset_after_m - 0.8e-6).abs() < 0.05e-6, "{done:?}");
    assert!((done.form.peak_to_valley_m - 2.0e-6).abs() < 0.02e-6, "{:?}", done.form);
    assert_eq!(done.form.dominant_lobes(1)[0].0, 2);
    let measured = first_event(&out, CycleEventKind::Measured).unwrap();
    assert_eq!(measured.form, done.form);
}

/// A part out of round beyond `part.roundness_tolerance_m` (5 µm) ends the cycle with that
/// verdict once a second whole turn has measured the same form (a part still moving reads
/// as form too), long before the measurement's timeout (3 turns): 6 µm
/// and 5.2 µm peak-to-valley in three lobes near the axis (a quarter turn cannot tell it
/// from offset, so the turn is whole). Within its tolerance, the part is struck.
#[test]
fn a_part_out_of_round_beyond_its_tolerance_ends_with_that_verdict_not_a_timeout() {
    let trilobe = |amplitude_m: f64| move |table: f64| amplitude_m * (3.0 * table - 0.4).cos();
    let run = |config: &CellConfig, d: f64, amplitude_m: f64| {
        let mut p = Planner::new(config);
        start(&mut p, 5, Strategy::Adaptive);
        let (mut out, mut t) = (Vec::new(), 0);
        turn_of_form(&mut p, d, 0.3, trilobe(amplitude_m), 4200, &mut t, &mut out);
        out
    };
    let default = CellConfig::default();
    for (d, amplitude_m) in [(5e-6, 3e-6), (2e-6, 2.6e-6)] {
        let out = run(&default, d, amplitude_m);
        let done = first_event(&out, CycleEventKind::Done).expect("a verdict");
        assert_eq!(CycleEnd::from_code(done.end), Some(CycleEnd::FormOutOfTolerance), "{done:?}");
        assert!((done.form.peak_to_valley_m - 2.0 * amplitude_m).abs() < 0.05e-6, "{:?}", done.form);
        assert_eq!(done.strike_number, 0);
        let done_s = done.plant_time_ns as f64 * 1e-9;
        assert!((4.0..4.1).contains(&done_s), "{done:?}");
    }
    let tolerant =
        CellConfig::from_toml_with_overrides("", &["part.roundness_tolerance_m=7e-6".into()]).unwrap();
    let out = run(&tolerant, 5e-6, 3e-6);
    assert_eq!(end_of(&out), None, "{out:?}");
    only_impulse(&out);
    let measured = first_event(&out, CycleEventKind::Measured).unwrap();
    assert!((measured.offset_before_m - 5e-6).abs() < 0.1e-6, "{measured:?}");
    assert!((measured.form.peak_to_valley_m - 6e-6).abs() < 0.05e-6, "{measured:?}");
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
