//! The axis's monitoring against synthetic encoder samples: each trip latches error-stop with
//! its own cause, and error-stop stops the slide, then takes torque off.

use super::stops::BRAKE_HOLD_PERIODS;
use super::*;
use cell_shared::messages::DRIVE_FAULT;

const PERIOD_NS: u64 = 1_000_000;

/// Feeds samples to an axis one period apart, with the drive reporting torque on.
struct Feed {
    axis: Axis,
    out: AxisOutput,
    sequence: u64,
    /// The drive's held-period counter the samples report.
    drive_held_periods: u32,
    config: CellConfig,
}

impl Feed {
    fn new(config: CellConfig) -> Self {
        Feed {
            axis: Axis::new(&config),
            out: AxisOutput::default(),
            sequence: 0,
            drive_held_periods: 0,
            config,
        }
    }

    /// An axis standing still at home.
    fn at_home() -> Self {
        let config = CellConfig::default();
        let mut feed = Feed::new(config);
        for _ in 0..10 {
            feed.sample(feed.config.axes.slide_home_m, DRIVE_ENABLED);
        }
        assert_eq!(feed.axis.state(), AxisState::Standstill);
        feed
    }

    fn sample(&mut self, slide_m: f64, drive_flags: u32) -> &AxisOutput {
        self.sequence += 1;
        let sample = SensorSample {
            sequence: self.sequence,
            time_ns: self.sequence * PERIOD_NS,
            slide_encoder_counts: (slide_m / self.config.axes.slide_encoder_resolution_m).round() as i64,
            drive_flags,
            drive_held_periods: self.drive_held_periods,
            ..Default::default()
        };
        self.axis.on_sample(&sample, &mut self.out);
        &self.out
    }

    /// The planner announces that it accepted cycle `cycle_id`.
    fn accept_cycle(&mut self, cycle_id: u64) {
        let accepted = CycleEvent { cycle_id, kind: CycleEventKind::Accepted.code(), ..Default::default() };
        self.axis.handle_cycle_event(&accepted);
    }

    fn latched(&self) -> Option<Reason> {
        (self.axis.state() == AxisState::ErrorStop)
            .then(|| Reason::from_code(self.axis.status(false).last_reason))
            .flatten()
    }
}

#[test]
fn overspeed_latches_error_stop() {
    let mut f = Feed::at_home();
    let limit = f.config.axes.slide_max_velocity_m_per_s * (1.0 + f.config.motion.overspeed_margin);
    let home = f.config.axes.slide_home_m;
    // Just under the trip: 1 % below the limit with its margin (a following-error trip would
    // need 5 ms of this; one period is 83 µm).
    f.sample(home + 0.99 * limit * 1e-3, DRIVE_ENABLED);
    assert_eq!(f.latched(), None);
    f.sample(home + 0.99 * limit * 1e-3 + 1.02 * limit * 1e-3, DRIVE_ENABLED);
    assert_eq!(f.latched(), Some(Reason::Overspeed));
}

#[test]
fn following_error_latches_error_stop_below_the_speed_limit() {
    let mut f = Feed::at_home();
    let bound = f.config.axes.slide_max_velocity_m_per_s * f.config.motion.following_error_time_s;
    let home = f.config.axes.slide_home_m;
    // Something drags the slide at 50 mm/s while it is told to stand still.
    let step = 50e-6;
    let mut x = home;
    while f.latched().is_none() {
        x += step;
        f.sample(x, DRIVE_ENABLED);
        assert!(x - home < bound + 2.0 * step, "no trip at {} m from the reference", x - home);
    }
    assert_eq!(f.latched(), Some(Reason::FollowingError));
    assert!(x - home > bound, "tripped at {} m, inside the bound {bound} m", x - home);
    // The stop starts from where the slide is in the period it trips (a reference put at the
    // sample after the step lags the slide by a period's travel, here 50 µm).
    let now_m = f.axis.controller.reference_now().0;
    assert!((now_m - x).abs() < 1e-6, "the stop starts {} m from the slide", now_m - x);
}

/// An abort comes between samples. The stop starts from where the slide is, so a slide
/// that follows its reference stays on it through the whole stop: a reference put back at
/// the last sample lagged it by a period's travel to the end (the loop pulling back 16 N at
/// 50 mm/s, and the stop ending a period short).
#[test]
fn an_abort_between_samples_stops_the_slide_from_where_it_is() {
    let mut f = Feed::at_home();
    f.accept_cycle(3);
    let v = f.config.motion.approach_velocity_m_per_s;
    let cmd = ImpulseCommand {
        cycle_id: 3,
        strike_number: 1,
        measured_at_ns: f.sequence * PERIOD_NS,
        expected_contact_m: -0.040,
        strike_velocity_m_per_s: 0.05,
        ..Default::default()
    };
    assert!(f.axis.handle_impulse(&cmd).is_none());
    let mut x = f.config.axes.slide_home_m;
    let mut at_speed = 0;
    while at_speed < 5 {
        f.sample(x, DRIVE_ENABLED);
        x = f.axis.controller.reference().position_m;
        let cruising = f.axis.state() == AxisState::Approach
            && (f.axis.controller.reference().velocity_m_per_s - v).abs() < 1e-9;
        at_speed = if cruising { at_speed + 1 } else { 0 };
        assert!(f.sequence < 10_000, "never reached the approach's speed: {:?}", f.axis.state());
    }
    let abort = ControlRequest { request_id: 4, kind: ControlKind::Abort.code(), ..Default::default() };
    let report = f.axis.handle_control(&abort);
    assert_eq!(report.map(|r| Reason::from_code(r.reason)), Some(Some(Reason::Aborted)));
    let mut last_m = x;
    while f.axis.state() == AxisState::Stopping {
        f.sample(x, DRIVE_ENABLED);
        let now_m = f.axis.controller.reference_now().0;
        assert!((now_m - x).abs() < 1e-6, "the stop's reference is {} m from the slide", now_m - x);
        assert!(x >= last_m - 1e-9, "the slide was pulled back to {x} m from {last_m} m");
        last_m = x;
        x = f.axis.controller.reference().position_m;
        assert!(f.sequence < 20_000, "the stop never ended");
    }
}

#[test]
fn a_drive_fault_latches_and_torque_goes_off_at_once() {
    let mut f = Feed::at_home();
    let home = f.config.axes.slide_home_m;
    // The drive has stopped the slide itself: error-stop takes torque off in the same period
    // (which also acknowledges the drive's fault), and keeps it off.
    for _ in 0..3 {
        let out = f.sample(home, DRIVE_FAULT);
        assert_eq!((out.drive.flags, out.drive.slide_force_n), (0, 0.0));
        assert_eq!(f.latched(), Some(Reason::DriveFault));
    }
}

#[test]
fn error_stop_stops_then_takes_torque_off_until_reset() {
    let mut f = Feed::at_home();
    let home = f.config.axes.slide_home_m;
    // Knocked 0.2 mm in one period (200 mm/s): overspeed; then the slide is still.
    let x = home + 0.2e-3;
    f.sample(x, DRIVE_ENABLED);
    assert_eq!(f.latched(), Some(Reason::Overspeed));
    let mut periods = 0;
    while f.sample(x, DRIVE_ENABLED).drive.flags != 0 {
        periods += 1;
        assert!(periods < 100, "torque still on {periods} periods after the stop");
    }
    assert!(periods >= BRAKE_HOLD_PERIODS as usize - 1, "torque off after {periods} periods");
    // Stays off, then a reset re-enables it where the slide is.
    assert_eq!(f.sample(x, 0).drive.flags, 0);
    f.axis.handle_control(&ControlRequest { kind: ControlKind::Reset.code(), ..Default::default() });
    assert_eq!(f.axis.state(), AxisState::Retract);
    let out = f.sample(x, 0);
    assert_eq!(out.drive.flags, DRIVE_ENABLED);
    assert!(
        out.drive.slide_force_n.abs() < 100.0,
        "reset jolts the slide with {} N",
        out.drive.slide_force_n
    );
}

#[test]
fn a_sensor_timeout_plans_the_stop_from_the_next_valid_sample() {
    let mut f = Feed::at_home();
    let home = f.config.axes.slide_home_m;
    assert!(f.axis.on_sensor_timeout().is_none(), "no impulse in flight");
    assert_eq!(f.latched(), Some(Reason::SensorTimeout));
    // Samples resume 30 periods later with the slide 2 mm away (the drive held a set-point):
    // motion stops it where it is (braking 67 mm/s over four periods: ~85 N), it does not
    // pull it back to where it was (the position gain alone would ask ~640 N for 2 mm).
    f.sequence += 30;
    let out = f.sample(home + 2e-3, DRIVE_ENABLED);
    let force = out.drive.slide_force_n;
    assert!(force < 0.0 && force > -150.0, "{force} N: not a stop from where the slide is");
}

/// An axis enabled 10 mm from home, retracting with its slide on the reference, after 20
/// periods of the ramp up to the approach velocity; and the slide's position.
fn retracting() -> (Feed, f64) {
    let config = CellConfig::default();
    let mut x = config.axes.slide_home_m + 10e-3;
    let mut f = Feed::new(config);
    for _ in 0..20 {
        f.sample(x, DRIVE_ENABLED);
        x = f.axis.controller.reference().position_m;
    }
    assert_eq!(f.axis.state(), AxisState::Retract, "enabled away from home: retract");
    (f, x)
}

#[test]
fn a_stall_is_no_following_error_when_the_drive_held_the_set_point() {
    let (mut f, x) = retracting();
    let v = f.axis.controller.reference().velocity_m_per_s;
    assert!(v < -0.04, "retracting at {v} m/s");
    // Motion stalls 30 periods; the drive holds v (it is 4 mm from home: no limit reached).
    f.sequence += 29;
    let force = f.sample(x + v * 30.0 * f.config.servo_period_s(), DRIVE_ENABLED).drive.slide_force_n;
    assert_eq!(f.latched(), None, "a hold the drive was told to make is not a fault");
    assert!(force.abs() < 20.0, "{force} N after the gap");
    // A slide that did not move through the same gap has fallen 1.5 mm behind: a fault.
    let (mut g, y) = retracting();
    g.sequence += 29;
    g.sample(y, DRIVE_ENABLED);
    assert_eq!(g.latched(), Some(Reason::FollowingError));
}

/// Motion answers late for 25 periods in a row just as a retract sets off from rest (a loaded
/// machine): the drive holds the set-point of the last command it applied, and each sample,
/// one period on as ever, reports the hold. The reference follows the drive (it would have
/// ramped on to the retract's speed, 0.75 mm ahead of the slide by the end: a following
/// error), and once commands arrive in time again the ramp goes on from there.
#[test]
fn late_commands_the_drive_held_through_are_followed_not_a_following_error() {
    let config = CellConfig::default();
    let (period_s, approach_m_per_s) = (config.servo_period_s(), config.motion.approach_velocity_m_per_s);
    let mut x = config.axes.slide_home_m + 10e-3;
    let mut f = Feed::new(config);
    for _ in 0..3 {
        f.sample(x, DRIVE_ENABLED);
        x = f.axis.controller.reference().position_m;
    }
    assert_eq!(f.axis.state(), AxisState::Retract);
    let held_m_per_s = f.out.drive.slide_velocity_setpoint_m_per_s;
    assert!(-approach_m_per_s < held_m_per_s && held_m_per_s < 0.0, "mid-ramp: {held_m_per_s} m/s");
    // The last command applied; the one answering this sample comes late, and so on.
    f.sample(x, DRIVE_ENABLED);
    for n in 0..25 {
        x += held_m_per_s * period_s;
        f.drive_held_periods += 1;
        f.sample(x, DRIVE_ENABLED);
        assert_eq!(f.latched(), None, "held period {n}: {:?}", f.axis.controller.reference());
        // Re-based on the drive's velocity where the hold took the slide, before this
        // period's step of the ramp.
        let (now_m, now_m_per_s) = f.axis.controller.reference_now();
        assert!((now_m_per_s - held_m_per_s).abs() < 1e-12, "{now_m_per_s} m/s, held {held_m_per_s}");
        assert!((now_m - x).abs() < 1e-6, "{} µm from the slide", (now_m - x) * 1e6);
    }
    for _ in 0..10 {
        x = f.axis.controller.reference().position_m;
        f.sample(x, DRIVE_ENABLED);
        assert_eq!(f.latched(), None);
    }
    assert_eq!(f.axis.controller.reference().velocity_m_per_s, -approach_m_per_s, "the ramp went on");
}

/// The contact detector's model integrates the force over each period: a period the drive
/// held breaks it when that force is the one motion commanded (never applied), not when the
/// drive reported the force it applied instead.
#[test]
fn a_held_period_breaks_the_contact_model_unless_the_drive_reports_its_force() {
    let f = Feed::at_home();
    let on_time = Measured { periods_since_last: 1, ..Default::default() };
    let held = Measured { held_periods: 1, ..on_time };
    assert!(f.axis.strike_period(true, true, &on_time).contiguous);
    assert!(!f.axis.strike_period(true, true, &held).contiguous, "the commanded force was not applied");
    let reported = Measured { drive_force_n: Some(3.0), ..held };
    assert!(f.axis.strike_period(true, true, &reported).contiguous, "the applied force is known");
    let gap = Measured { periods_since_last: 2, ..reported };
    assert!(!f.axis.strike_period(true, true, &gap).contiguous, "a gap is never contiguous");
}

#[test]
fn a_refused_sample_asks_the_drive_to_hold_and_blind_error_stop_to_quick_stop() {
    let mut f = Feed::at_home();
    let home = f.config.axes.slide_home_m;
    // A repeated sample is refused: the drive holds its set-point (counted by its watchdog).
    f.sequence -= 1;
    let out = f.sample(home, DRIVE_ENABLED);
    assert_ne!(out.drive.flags & DRIVE_HOLD, 0);
    // An encoder jump latches error-stop; without valid feedback the drive stops the slide.
    let out = f.sample(0.0, DRIVE_ENABLED);
    assert_eq!(out.drive.flags, DRIVE_QUICK_STOP);
    assert_eq!(f.latched(), Some(Reason::EncoderFault));
}

/// A lockstep plant holds its clock while motion says the axes are at rest. An error-stop
/// latched on a refused sample, the table turning at the measuring speed, is not rest: the
/// answer must say so, not repeat the last one's "at rest" (a held clock froze the table
/// mid-turn, and the cycle's record waited out its 10 s cap for a rest that never came).
#[test]
fn an_error_stop_on_a_refused_sample_is_not_rest_while_the_table_turns() {
    let mut f = Feed::at_home();
    f.accept_cycle(1);
    let home = f.config.axes.slide_home_m;
    let counts_per_rad = f.config.axes.table_encoder_counts_per_rev as f64 / std::f64::consts::TAU;
    let measure_rad_per_s = f.axis.table.measure_rad_per_s;
    assert!(measure_rad_per_s > 0.0);
    let first = f.sequence;
    let turning = |f: &mut Feed, slide_m: f64| {
        f.sequence += 1;
        let t_s = (f.sequence - first) as f64 * PERIOD_NS as f64 * 1e-9;
        let sample = SensorSample {
            sequence: f.sequence,
            time_ns: f.sequence * PERIOD_NS,
            slide_encoder_counts: (slide_m / f.config.axes.slide_encoder_resolution_m).round() as i64,
            table_encoder_counts: (measure_rad_per_s * t_s * counts_per_rad).round() as i64,
            drive_flags: DRIVE_ENABLED,
            ..Default::default()
        };
        f.axis.on_sample(&sample, &mut f.out);
        f.out.drive
    };
    let mut answer = turning(&mut f, home);
    for _ in 0..20 {
        answer = turning(&mut f, home);
    }
    assert_eq!(
        (answer.motion_flags, f.axis.state()),
        (MOTION_AT_REST, AxisState::Standstill),
        "standing by for the measurement, the table at its duty"
    );
    // An encoder jump: refused, and error-stop latches with the table still turning.
    let refused = turning(&mut f, home - 0.05);
    assert_eq!(f.latched(), Some(Reason::EncoderFault));
    assert_eq!(refused.answers_sequence, f.sequence);
    assert_eq!(refused.motion_flags, 0, "an error-stop with the table turning is not rest");
}

/// On the fly, against an ideal plant (the slide on motion's reference, the table turning at
/// the commanded speed within its acceleration limit): the slide waits at the run-up's start
/// with the table at the strike's speed, and the run-up begins in the period from which the
/// reference meets the part at the commanded angle (modulo a turn).
#[test]
fn on_the_fly_the_run_up_meets_the_part_at_the_strike_angle() {
    on_the_fly_run_up(None);
}

/// Samples stop for 3 periods 1.5 mm before the part, in the run-up: the contact detector
/// (which starts afresh after a gap) would not be ready by the contact, so the run-up is
/// broken off, the slide brakes, goes back to the run-up's start and is timed again, and
/// meets the part at the strike angle a revolution later.
#[test]
fn on_the_fly_a_gap_close_before_the_part_breaks_the_run_up_off_and_times_it_again() {
    on_the_fly_run_up(Some(1.5e-3));
}

fn on_the_fly_run_up(gap_before_contact_m: Option<f64>) {
    let mut f = Feed::at_home();
    let encoders = cell_shared::geometry::Encoders::new(&f.config.axes);
    let (omega, target_rad, contact_m, v) = (6.0, 2.0, -0.040, 0.05);
    let alpha_max = f.config.axes.table_max_acceleration_rad_per_s2;
    f.accept_cycle(3);
    let cmd = ImpulseCommand {
        cycle_id: 3,
        strike_number: 1,
        measured_at_ns: f.sequence * PERIOD_NS,
        table_angle_rad: target_rad,
        expected_contact_m: contact_m,
        strike_velocity_m_per_s: v,
        table_velocity_rad_per_s: omega,
        park_position_m: contact_m - 5e-3,
        ..Default::default()
    };
    assert!(f.axis.handle_impulse(&cmd).is_none());
    let waiting_at = f.axis.limits.awaiting_position_m(contact_m, v);
    let (mut table_rad, mut rate) = (0.0f64, 0.0f64);
    let (mut waited, mut gap_pending, mut broken_off) = (false, gap_before_contact_m, false);
    for _ in 0..20_000 {
        f.sequence += 1;
        if let Some(before_m) = gap_pending {
            if f.axis.state() == AxisState::Strike
                && f.axis.controller.reference().position_m > contact_m - before_m
            {
                // Three periods without a sample: the drive holds the set-point meanwhile.
                for _ in 0..3 {
                    let r = f.axis.controller.reference_mut();
                    r.position_m += r.velocity_m_per_s * 1e-3;
                    table_rad += rate * 1e-3;
                }
                f.sequence += 3;
                gap_pending = None;
            }
        }
        let slide_m = f.axis.controller.reference().position_m;
        let sample = SensorSample {
            sequence: f.sequence,
            time_ns: f.sequence * PERIOD_NS,
            slide_encoder_counts: (slide_m / f.config.axes.slide_encoder_resolution_m).round() as i64,
            table_encoder_counts: encoders.table_counts(table_rad),
            drive_flags: DRIVE_ENABLED,
            ..Default::default()
        };
        f.axis.on_sample(&sample, &mut f.out);
        let state = f.axis.state();
        let breaks_off = gap_before_contact_m.is_some() && gap_pending.is_none() && state == AxisState::Brake;
        if breaks_off && !broken_off {
            // It brakes from where the slide is, from this very period (a reference put at the
            // sample, not advanced over the period, would pull the slide back 50 µm).
            let (now_m, velocity_m_per_s) = f.axis.controller.reference_now();
            let resolution_m = f.config.axes.slide_encoder_resolution_m;
            assert!((now_m - slide_m).abs() <= resolution_m, "reference {now_m} m, slide {slide_m} m");
            assert!(f.axis.controller.reference().velocity_m_per_s < velocity_m_per_s, "brakes this period");
        }
        broken_off |= breaks_off;
        waited |= state == AxisState::AwaitingAngle;
        if state != AxisState::Strike {
            // Outside the run-up until it (once broken off, outside the part's swept circle).
            let limit_m = if broken_off { contact_m } else { waiting_at };
            assert!(f.axis.controller.reference().position_m <= limit_m + 1e-9, "{state:?}");
        }
        if f.axis.controller.reference().position_m >= contact_m {
            assert_eq!(state, AxisState::Strike);
            assert!(waited, "it waited for the angle");
            assert_eq!(broken_off, gap_before_contact_m.is_some(), "broke the run-up off for the gap");
            // The slide follows its reference a period later, when the table has turned on.
            let at_contact = table_rad + rate * 1e-3;
            let error = cell_shared::geometry::wrap_pi(at_contact - target_rad);
            assert!(error.abs() <= omega * 1.5e-3, "met the part {error} rad from the strike's angle");
            return;
        }
        let dw = (f.out.drive.table_velocity_rad_per_s - rate).clamp(-alpha_max * 1e-3, alpha_max * 1e-3);
        rate += dw;
        table_rad += rate * 1e-3;
    }
    panic!("the run-up never reached the part");
}

/// On the fly the slide parks beside the part between strikes. When no impulse comes (the
/// planner died mid-cycle), it waits out `PARK_TIMEOUT_S`, not a moment less, then goes home.
#[test]
fn a_parked_slide_goes_home_when_no_impulse_comes() {
    let mut f = Feed::at_home();
    f.accept_cycle(3);
    let home_m = f.config.axes.slide_home_m;
    let park_m = home_m + 0.03;
    f.axis.enter(Phase::Park { target_m: park_m, table_rad_per_s: 0.0 });
    let timeout_periods = (super::PARK_TIMEOUT_S * 1e3) as usize;
    let mut parked_at = None;
    for i in 0..3 * timeout_periods {
        let slide_m = f.axis.controller.reference().position_m;
        f.sample(slide_m, DRIVE_ENABLED);
        let state = f.axis.state();
        if parked_at.is_none() && state == AxisState::Standstill && (slide_m - park_m).abs() < 1e-6 {
            parked_at = Some(i);
        }
        let Some(p) = parked_at else { continue };
        if i - p < timeout_periods - 10 {
            assert!((slide_m - park_m).abs() < 1e-6, "left the park after {} periods", i - p);
        }
        if state == AxisState::Standstill && (slide_m - home_m).abs() < 1e-5 {
            assert!(i - p >= timeout_periods, "home after {} periods", i - p);
            return;
        }
    }
    panic!("the slide never went home: {:?} at {}", f.axis.state(), f.axis.controller.reference().position_m);
}

fn abort(request_id: u64) -> ControlRequest {
    ControlRequest { request_id, kind: ControlKind::Abort.code(), ..Default::default() }
}

fn strike_of(f: &Feed, cycle_id: u64) -> ImpulseCommand {
    ImpulseCommand {
        cycle_id,
        strike_number: 1,
        measured_at_ns: f.sequence * PERIOD_NS,
        expected_contact_m: -0.040,
        strike_velocity_m_per_s: 0.05,
        ..Default::default()
    }
}

/// The planner may announce a cycle after motion heard of an abort asked for after that
/// cycle's start (the two requests came from two CLIs, each through its own publisher):
/// motion follows no such cycle, and refuses its strikes.
#[test]
fn a_cycle_asked_for_before_an_abort_is_not_followed_when_announced_after_it() {
    let mut f = Feed::at_home();
    f.sample(f.config.axes.slide_home_m, DRIVE_ENABLED);
    assert!(f.axis.handle_control(&abort(8)).is_none(), "nothing to stop at standstill");
    f.accept_cycle(5);
    let refusal = f.axis.handle_impulse(&strike_of(&f, 5)).expect("refused");
    assert_eq!(refusal.outcome, ImpulseOutcome::Refused.code());
    assert_eq!(f.axis.state(), AxisState::Standstill);
    // A cycle asked for after the abort is followed.
    f.accept_cycle(9);
    assert!(f.axis.handle_impulse(&strike_of(&f, 9)).is_none(), "accepted");
    assert_ne!(f.axis.state(), AxisState::Standstill);
}

/// An abort asked for before the running cycle's start (it came late) leaves that cycle
/// alone; one asked for after it stops it. Each is answered in the next status.
#[test]
fn an_abort_stops_only_a_cycle_asked_for_before_it_and_is_answered_at_once() {
    let mut f = Feed::at_home();
    f.sample(f.config.axes.slide_home_m, DRIVE_ENABLED);
    f.accept_cycle(5);
    assert!(f.axis.handle_impulse(&strike_of(&f, 5)).is_none());
    let x = f.axis.controller.reference().position_m;
    f.sample(x, DRIVE_ENABLED);
    let moving = f.axis.state();
    assert!(f.axis.handle_control(&abort(4)).is_none(), "an older abort stops nothing");
    assert_eq!(f.axis.state(), moving);
    assert!(f.axis.status_due(f.sequence * 100 + 1), "the request is answered in the next status");
    assert_eq!(f.axis.status(false).last_handled_request_id, 4);
    assert!(!f.axis.status_due(f.sequence * 100 + 1), "and only once");
    assert!(f.axis.handle_control(&abort(6)).is_some(), "the impulse ends aborted");
    assert_eq!(f.axis.state(), AxisState::Stopping);
}
