//! Motion's axis against the simulated plant, in one process (no IPC): the strike is held
//! at the commanded velocity, contact is found from the encoder alone, and the measured
//! velocities agree with the plant's truth.

use cell_lab::{ClosedLoop, Plant, PlantInputs};
use cell_shared::config::CellConfig;
use cell_shared::messages::{
    AxisState, ControlKind, ControlRequest, CycleEvent, CycleEventKind, GroundTruth, ImpulseCommand,
    ImpulseMode, ImpulseOutcome, ImpulseReport, Reason, DRIVE_ENABLED, DRIVE_QUICK_STOP,
};

/// The lab's closed loop, with the furthest the slide has gone.
struct Loop {
    servo: ClosedLoop,
    max_slide_m: f64,
}

impl Loop {
    fn new(config: &CellConfig) -> Self {
        Self::believing(config, config)
    }

    /// Motion configured with `belief`, the plant built from `truth`.
    fn believing(belief: &CellConfig, truth: &CellConfig) -> Self {
        Self { servo: ClosedLoop::believing(belief, truth), max_slide_m: f64::MIN }
    }

    /// Runs until a report arrives or `periods` pass; records the truth at contact.
    fn run(&mut self, periods: usize, mut on_period: impl FnMut(&Plant)) -> Option<ImpulseReport> {
        for _ in 0..periods {
            self.servo.step();
            self.max_slide_m = self.max_slide_m.max(self.servo.plant.ground_truth().slide_position_m);
            on_period(&self.servo.plant);
            if let Some(report) = self.servo.out.report {
                return Some(report);
            }
        }
        None
    }

    fn start_cycle(&mut self, id: u64) {
        self.servo.axis.handle_cycle_event(&CycleEvent {
            cycle_id: id,
            kind: CycleEventKind::Accepted.code(),
            ..Default::default()
        });
    }
}

/// The default cell with the part on the slide's line, the tip a pad and the part stuck
/// rigidly: the linear contact whose restitution the closed forms here check motion against
/// at every speed (a ball's Hertzian contact also compresses 0.3 µm under a push's newton,
/// and a pushed part springs back on its bristle when the tip leaves, 0.11 µm here: the planner's
/// contact bias closes both on the probe, motion alone does not).
fn config() -> CellConfig {
    let set = [
        "plant.initial_angle_rad=3.141592653589793".into(),
        "plant.tip_radius_m=0.0".into(),
        "plant.presliding_stiffness_n_per_m=0.0".into(),
    ];
    CellConfig::from_toml_with_overrides("", &set).unwrap()
}

/// Part/table friction off: the contact then obeys momentum and restitution alone, so the
/// slide's velocity after contact has a closed form to check motion's measurement against.
fn frictionless_part_config() -> CellConfig {
    let mut c = config();
    c.plant.friction_kinetic = 0.0;
    c.plant.friction_static = 0.0;
    c.plant.friction_viscous_n_s_per_m = 0.0;
    c.plant.friction_scatter = 0.0;
    c.plant.restitution_scatter = 0.0;
    c
}

/// Strike the part (20 mm off-centre, already on the slide axis) at `v`.
fn strike(v: f64, c: CellConfig) -> (ImpulseReport, GroundTruth, Loop) {
    let mut l = Loop::new(&c);
    l.run(50, |_| {});
    assert_eq!(l.servo.axis.state(), AxisState::Standstill);
    l.start_cycle(7);
    // The table spins while standing still; command it back to angle 0 (the part on -x).
    let cmd = ImpulseCommand {
        cycle_id: 7,
        strike_number: 1,
        table_angle_rad: 0.0,
        expected_contact_m: -0.020 - c.part.radius_m,
        strike_velocity_m_per_s: v,
        ..Default::default()
    };
    let refusal = l.servo.axis.handle_impulse(&cmd);
    assert!(refusal.is_none(), "refused: {refusal:?}");
    let report = l.run(20_000, |_| {}).expect("report");
    assert_eq!(l.servo.plant.contacts(), 1, "one strike, one contact");
    (report, l.servo.plant.ground_truth(), l)
}

const MM_PER_MIN: f64 = 1.0 / 60_000.0;

/// A strike at `v` toward a part expected at `contact_m`, in cycle `cycle_id`.
fn strike_command(cycle_id: u64, v: f64, contact_m: f64) -> ImpulseCommand {
    ImpulseCommand {
        cycle_id,
        strike_number: 1,
        table_angle_rad: 0.0,
        expected_contact_m: contact_m,
        strike_velocity_m_per_s: v,
        ..Default::default()
    }
}

/// Motion believing `belief`, the plant built from `truth`, settled at standstill, and `cmd`
/// accepted by motion in its cycle.
fn commanded(belief: &CellConfig, truth: &CellConfig, cmd: &ImpulseCommand) -> Loop {
    let mut l = Loop::believing(belief, truth);
    l.run(50, |_| {});
    l.start_cycle(cmd.cycle_id);
    let refusal = l.servo.axis.handle_impulse(cmd);
    assert!(refusal.is_none(), "refused: {refusal:?}");
    l
}

/// A cell whose slide is in the strike at 90 % of `v` toward a part expected at `contact_m`.
fn striking(c: &CellConfig, cycle_id: u64, v: f64, contact_m: f64) -> (Loop, ImpulseCommand) {
    let cmd = strike_command(cycle_id, v, contact_m);
    let mut l = commanded(c, c, &cmd);
    let mut periods = 0;
    while !(l.servo.axis.state() == AxisState::Strike
        && l.servo.plant.ground_truth().slide_velocity_m_per_s > 0.9 * v)
    {
        l.run(1, |_| {});
        periods += 1;
        assert!(periods < 20_000, "never reached the strike");
    }
    (l, cmd)
}

#[test]
fn strike_velocity_is_held_at_contact_by_ground_truth() {
    // Frictionless part: a closed form for the after-contact velocity as a second check.
    // From the slowest strike the slide delivers to the fastest.
    for mm_per_min in [120.0, 500.0, 2000.0, 5000.0] {
        let v = mm_per_min * MM_PER_MIN;
        let (report, truth, l) = strike(v, frictionless_part_config());
        assert_eq!(
            report.outcome,
            ImpulseOutcome::Completed.code(),
            "{mm_per_min}: reason {}",
            report.reason
        );
        // Held to ±1 % (or ±1 mm/min) at contact, by the plant's truth.
        let tolerance = (0.01 * v).max(MM_PER_MIN);
        let at_contact = truth.last_contact_slide_velocity_before_m_per_s;
        assert!((at_contact - v).abs() <= tolerance, "{mm_per_min} mm/min: truth at contact {at_contact}");
        // Momentum + restitution: slide after = v (m_s - ε m_p)/(m_s + m_p).
        let expected_after = v * (5.07 - 0.85 * 0.8) / (5.07 + 0.8);
        let truth_after = truth.last_contact_slide_velocity_after_m_per_s;
        assert!(
            (truth_after - expected_after).abs() <= 0.003 * v,
            "{mm_per_min}: {truth_after} vs {expected_after}"
        );
        // Never past the soft limit, and the furthest point is the one reported.
        assert!(l.max_slide_m <= report.max_position_m + 1e-6);
        assert!(l.max_slide_m < config().axes.slide_travel_max_m);
        assert_eq!(l.servo.axis.state(), AxisState::Standstill);
    }
}

#[test]
fn measured_contact_velocities_agree_with_ground_truth() {
    // The default part (full friction) at 500 mm/min and above: within 2 % of the truth.
    for mm_per_min in [500.0, 2000.0, 5000.0] {
        let v = mm_per_min * MM_PER_MIN;
        let (report, truth, _) = strike(v, config());
        let before = truth.last_contact_slide_velocity_before_m_per_s;
        let after = truth.last_contact_slide_velocity_after_m_per_s;
        let measured_before = report.velocity_before_contact_m_per_s;
        let measured_after = report.velocity_after_contact_m_per_s;
        assert!(
            (measured_before - before).abs() <= 0.02 * before,
            "{mm_per_min}: before {measured_before} vs {before}"
        );
        assert!(
            (measured_after - after).abs() <= 0.02 * after,
            "{mm_per_min}: after {measured_after} vs {after}"
        );
    }
}

#[test]
fn abort_mid_strike_stops_the_slide() {
    let c = config();
    let (mut l, cmd) = striking(&c, 9, 0.08, -0.050);
    let report = l
        .servo
        .axis
        .handle_control(&ControlRequest {
            request_id: 10,
            kind: ControlKind::Abort.code(),
            ..Default::default()
        })
        .expect("abort ends the impulse");
    assert_eq!(report.outcome, ImpulseOutcome::Failed.code());
    assert_eq!(l.servo.axis.state(), AxisState::Stopping);
    let at_abort = l.servo.plant.ground_truth().slide_position_m;
    // A controlled stop, then the slide settles before the retract begins.
    let mut periods = 0;
    let mut furthest = at_abort;
    while l.servo.axis.state() == AxisState::Stopping {
        l.run(1, |p| furthest = furthest.max(p.ground_truth().slide_position_m));
        periods += 1;
        assert!(periods <= 500, "still stopping after {periods} periods");
    }
    assert!(
        l.servo.plant.ground_truth().slide_velocity_m_per_s.abs() < 2e-3,
        "retract began before the slide settled"
    );
    assert!(furthest - at_abort < 0.3e-3, "ran {} m past the abort", furthest - at_abort);
    let truth = l.servo.plant.ground_truth();
    assert_eq!(truth.contacts, 0, "the aborted strike must not hit the part");
    // Then it retracts home, no faster than the approach velocity, and stands still; a new
    // impulse is refused without a cycle.
    let mut fastest = 0.0f64;
    l.run(5_000, |p| fastest = fastest.max(p.ground_truth().slide_velocity_m_per_s.abs()));
    assert!(fastest < 1.1 * c.motion.approach_velocity_m_per_s, "retract at {fastest} m/s");
    assert_eq!(
        l.servo.axis.state(),
        AxisState::Standstill,
        "{:?}",
        Reason::from_code(l.servo.axis.status(false).last_reason)
    );
    let again = ImpulseCommand { strike_number: 2, ..cmd };
    let refused = l.servo.axis.handle_impulse(&again).expect("refused");
    assert_eq!(refused.reason, cell_shared::messages::Reason::NoActiveCycle.code());
}

#[test]
fn a_command_planned_before_the_last_strike_is_stale() {
    let c = frictionless_part_config();
    let (_, _, mut l) = strike(0.03, c);
    // Strike 2 planned from a measurement taken before strike 1 finished: refused.
    let old = ImpulseCommand {
        cycle_id: 7,
        strike_number: 2,
        measured_at_ns: 1_000_000,
        table_angle_rad: 0.0,
        expected_contact_m: -0.05,
        strike_velocity_m_per_s: 0.01,
        ..Default::default()
    };
    let refusal = l.servo.axis.handle_impulse(&old).expect("refused");
    assert_eq!(refusal.reason, cell_shared::messages::Reason::Stale.code());
    // From the future: refused as well.
    let future = ImpulseCommand { measured_at_ns: u64::MAX / 2, strike_number: 3, ..old };
    assert_eq!(
        l.servo.axis.handle_impulse(&future).unwrap().reason,
        cell_shared::messages::Reason::Stale.code()
    );
}

#[test]
fn a_command_measured_slightly_ahead_of_motion_is_accepted() {
    // The planner can read a sample motion has not processed yet (CI caught the unsigned age
    // wrapping and refusing such a command as ancient).
    let c = frictionless_part_config();
    let (_, _, mut l) = strike(0.03, c);
    l.run(3_000, |_| {});
    assert_eq!(l.servo.axis.state(), AxisState::Standstill);
    let now_ns = l.servo.plant.ground_truth().time_ns;
    let ahead = ImpulseCommand {
        cycle_id: 7,
        strike_number: 2,
        measured_at_ns: now_ns + 2_000_000,
        table_angle_rad: 0.0,
        expected_contact_m: -0.05,
        strike_velocity_m_per_s: 0.01,
        ..Default::default()
    };
    assert!(l.servo.axis.handle_impulse(&ahead).is_none(), "a command measured 2 ms ahead was refused");
}

#[test]
fn a_slow_push_carries_the_part_onto_the_axis() {
    // A residual of 3 µm, below what the slowest strike (120 mm/min) would move: pushed at
    // 6 mm/min, with the part's real friction (it must stop with the tip, not slide on).
    for offset_m in [3e-6, 1.5e-6, 20e-6] {
        let mut c = config();
        c.plant.initial_offset_m = offset_m;
        c.plant.friction_scatter = 0.0;
        let mut l = Loop::new(&c);
        l.run(50, |_| {});
        l.start_cycle(7);
        let cmd = ImpulseCommand {
            cycle_id: 7,
            strike_number: 1,
            mode: ImpulseMode::Push.code(),
            table_angle_rad: 0.0,
            expected_contact_m: -offset_m - c.part.radius_m,
            strike_velocity_m_per_s: 0.1e-3,
            push_distance_m: offset_m,
            ..Default::default()
        };
        assert!(l.servo.axis.handle_impulse(&cmd).is_none());
        let mut pushing = 0;
        let report = l.run(20_000, |_| pushing += 1).expect("report");
        assert_eq!(report.outcome, ImpulseOutcome::Completed.code(), "reason {}", report.reason);
        let truth = l.servo.plant.ground_truth();
        assert!(truth.contacts >= 1, "the tip never touched the part");
        assert!(
            truth.offset_m() < 0.1e-6,
            "{offset_m} m pushed: {} µm left (part at x {} µm)",
            truth.offset_m() * 1e6,
            truth.part_x_m * 1e6
        );
        // The slide stopped where it was told (within a fraction of a micrometre) and is home.
        assert!(report.max_position_m < -c.part.radius_m + 0.5e-6, "{}", report.max_position_m);
        assert_eq!(l.servo.axis.state(), AxisState::Standstill);
        assert!(pushing > 0);
    }
}

/// The paper's baseline: a drive at a constant velocity through the contact to where the
/// part would be centred. The slide stops there (within a few micrometres: it brakes as
/// hard as the slide may), after catching the part again on the way (the part leaves the tip
/// faster than the slide and slows under friction), and the part slides on past the axis,
/// no further than one impact from a rigid slide would send it from rest: (1+ε)²v²/(2μk g).
#[test]
fn a_drive_carries_the_part_past_the_axis_and_stops_where_planned() {
    for mm_per_min in [500.0, 2000.0] {
        let v = mm_per_min * MM_PER_MIN;
        let mut c = config();
        let offset_m = 2e-3;
        c.plant.initial_offset_m = offset_m;
        c.plant.friction_scatter = 0.0;
        c.plant.restitution_scatter = 0.0;
        let mut l = Loop::new(&c);
        l.run(50, |_| {});
        l.start_cycle(7);
        let contact_m = -offset_m - c.part.radius_m;
        let cmd = ImpulseCommand {
            mode: ImpulseMode::Drive.code(),
            push_distance_m: offset_m,
            ..strike_command(7, v, contact_m)
        };
        assert!(l.servo.axis.handle_impulse(&cmd).is_none());
        let report = l.run(20_000, |_| {}).expect("report");
        assert_eq!(
            report.outcome,
            ImpulseOutcome::Completed.code(),
            "{mm_per_min}: reason {}",
            report.reason
        );
        let truth = l.servo.plant.ground_truth();
        assert!(
            truth.contacts >= 2,
            "{mm_per_min}: {} contacts: the slide never caught the part again",
            truth.contacts
        );
        // The first contact, as motion placed it, at the expected contact.
        assert!(
            (report.contact_position_m - contact_m).abs() < 20e-6,
            "{mm_per_min}: contact at {}",
            report.contact_position_m
        );
        let target_m = contact_m + offset_m;
        // Stopped from the velocity within one period, the position loop overshoots by less
        // than a period's travel (the paper's slide: 17 µm from full speed).
        let overshoot_m = l.max_slide_m - target_m;
        assert!(
            (0.0..v * c.servo_period_s()).contains(&overshoot_m),
            "{mm_per_min}: slide went {overshoot_m} m past {target_m}"
        );
        eprintln!("{mm_per_min} mm/min: {} contacts, overshoot {:.1} µm, part {:.1} µm past the axis (flight {:.1} µm)", truth.contacts, overshoot_m * 1e6, truth.part_x_m * 1e6, ((1.0 + c.plant.restitution) * v).powi(2) / (2.0 * c.plant.friction_kinetic * 9.81) * 1e6);
        let p = &c.plant;
        let flight_m = ((1.0 + p.restitution) * v).powi(2) / (2.0 * p.friction_kinetic * 9.81);
        assert!(
            truth.part_x_m > 0.0 && truth.part_x_m < flight_m,
            "{mm_per_min}: part at {} m (one flight {flight_m})",
            truth.part_x_m
        );
        assert_eq!(l.servo.axis.state(), AxisState::Standstill);
    }
}

#[test]
fn an_encoder_dropout_mid_strike_stops_the_slide_short_of_the_part() {
    // Full speed toward the part (20 mm off-centre); the encoders read zero for 50 periods.
    let c = config();
    let (mut l, _) = striking(&c, 7, 5.0 / 60.0, -0.020 - c.part.radius_m);
    let at_dropout = l.servo.plant.ground_truth().slide_position_m;
    let mut report = None;
    for _ in 0..50 {
        let mut sample = l.servo.plant.sample();
        sample.slide_encoder_counts = 0;
        sample.table_encoder_counts = 0;
        l.servo.answer(&sample);
        report = report.or(l.servo.out.report);
    }
    let report = report.expect("the dropout ends the strike");
    assert_eq!(report.reason, Reason::EncoderFault.code());
    assert_eq!(l.servo.axis.state(), AxisState::ErrorStop);
    let truth = l.servo.plant.ground_truth();
    // Blind, motion has the drive stop the slide on its own encoder (quick stop, then torque
    // off): at rest, not coasting, short of the part.
    assert!(
        truth.slide_velocity_m_per_s.abs() < 1e-4,
        "still moving at {} m/s",
        truth.slide_velocity_m_per_s
    );
    assert_eq!(l.servo.out.drive.flags, DRIVE_QUICK_STOP, "motion asks the drive to stop without feedback");
    assert_eq!(l.servo.plant.sample().drive_flags & DRIVE_ENABLED, 0, "torque off at rest");
    assert!(truth.slide_position_m - at_dropout < 0.5e-3, "ran {} m on", truth.slide_position_m - at_dropout);
    assert_eq!(truth.contacts, 0, "the blind slide must not hit the part");
    assert_eq!(l.servo.axis.status(false).rejected_samples, 50);
}

/// Runs until motion takes torque off (error-stop's stop is over); returns the periods.
fn until_torque_off(l: &mut Loop, limit: usize) -> usize {
    let mut periods = 0;
    while l.servo.out.drive.flags & DRIVE_ENABLED != 0 {
        l.run(1, |_| {});
        periods += 1;
        assert!(periods < limit, "torque still on after {periods} periods");
    }
    periods
}

#[test]
fn a_kicked_slide_trips_overspeed_and_is_stopped() {
    let c = config();
    let (mut l, _) = striking(&c, 7, 0.05, -0.020 - c.part.radius_m);
    // Something knocks the slide to 1.5x its speed limit, a few millimetres short of the part.
    let x = l.servo.plant.ground_truth().slide_position_m;
    l.servo.plant.set_slide(x, 1.5 * c.axes.slide_max_velocity_m_per_s);
    let report = l.run(5, |_| {}).expect("the trip ends the strike");
    assert_eq!(report.reason, Reason::Overspeed.code());
    assert_eq!(l.servo.axis.state(), AxisState::ErrorStop);
    until_torque_off(&mut l, 1000);
    let t = l.servo.plant.ground_truth();
    assert_eq!(t.slide_velocity_m_per_s, 0.0, "stopped");
    // 125 mm/s stopped at 100 m/s² is 78 µm, plus a period to see it.
    assert!(t.slide_position_m - x < 0.4e-3, "ran {} m on", t.slide_position_m - x);
    assert_eq!(t.contacts, 0);
}

#[test]
fn a_motor_weaker_than_believed_trips_following_error() {
    // Truth: the motor gives 10 N (a failing amplifier); motion believes in 1500 N. The
    // approach falls behind its reference, never faster than the limit.
    let belief = config();
    let mut truth = config();
    truth.axes.slide_max_force_n = 10.0;
    let mut l = commanded(&belief, &truth, &strike_command(7, 0.03, -0.050));
    let report = l.run(20_000, |_| {}).expect("a report");
    assert_eq!(report.reason, Reason::FollowingError.code(), "{:?}", Reason::from_code(report.reason));
    until_torque_off(&mut l, 1000);
    let t = l.servo.plant.ground_truth();
    assert!(t.slide_velocity_m_per_s.abs() < 1e-3, "still moving at {} m/s", t.slide_velocity_m_per_s);
    assert!(
        t.peak_slide_speed_m_per_s < belief.motion.approach_velocity_m_per_s,
        "{}",
        t.peak_slide_speed_m_per_s
    );
    assert_eq!(t.contacts, 0);
}

/// What a strike on a part of `ratio` × the slide's mass showed, against the plant's truth.
struct MassRatioStrike {
    report: ImpulseReport,
    truth: GroundTruth,
    /// Plant time the contact began, and the periods from it to motion's brake.
    contact_started_s: f64,
    detection_lag_periods: f64,
    contacts: u64,
}

/// A frictionless part of `ratio` × the slide's mass, 20 mm off-centre, struck at `v` (the
/// slowest strike lowered to 1 mm/s so that 100 mm/min is accepted).
fn strike_mass_ratio(ratio: f64, v: f64) -> MassRatioStrike {
    strike_mass_ratio_on(ratio, v, |_| {})
}

/// The same on a plant that `truth` changes from what motion believes.
fn strike_mass_ratio_on(ratio: f64, v: f64, truth: impl Fn(&mut CellConfig)) -> MassRatioStrike {
    let mut c = frictionless_part_config();
    c.part.mass_kg = ratio * c.axes.slide_mass_kg;
    c.axes.slide_min_strike_velocity_m_per_s = 1e-3;
    let mut plant = c.clone();
    truth(&mut plant);
    let mut l = commanded(&c, &plant, &strike_command(7, v, -0.020 - c.part.radius_m));
    let mut braked_s = None;
    let mut report = None;
    for _ in 0..40_000 {
        report = l.run(1, |_| {});
        if braked_s.is_none() && l.servo.axis.state() == AxisState::Brake {
            braked_s = Some(l.servo.plant.time_ns() as f64 * 1e-9);
        }
        if report.is_some() {
            break;
        }
    }
    let report = report.expect("a report");
    let period_s = c.servo_period_s();
    let contact_started_s = l.servo.plant.last_contact_started_s();
    // The brake's command answers the sample one period before the plant's clock now.
    let detection_lag_periods = braked_s.map_or(f64::NAN, |t| (t - period_s - contact_started_s) / period_s);
    MassRatioStrike {
        report,
        truth: l.servo.plant.ground_truth(),
        contact_started_s,
        detection_lag_periods,
        contacts: l.servo.plant.contacts(),
    }
}

#[test]
fn contact_is_placed_within_a_period_at_any_mass_ratio() {
    // Part/slide mass ratios 0.02 to 1, at the slowest strike (100 mm/min, below the default
    // slowest: lowered for this) and the fastest. The contact time is the detector's onset,
    // placed back from the residual (the brake itself comes up to two periods later).
    let period_s = config().servo_period_s();
    let count_per_period = config().axes.slide_encoder_resolution_m / period_s;
    for mm_per_min in [100.0, 5000.0] {
        let v = mm_per_min * MM_PER_MIN;
        for ratio in [0.02, 0.05, 0.1, 0.3, 1.0] {
            let s = strike_mass_ratio(ratio, v);
            let r = &s.report;
            println!(
                "{mm_per_min} mm/min ratio {ratio}: brake {:.2} periods after the contact began, onset {:+.3} ms / {:+.3} um off, before {:.5} (truth {:.5}) after {:.5} (analytic {:.5}) mm/s",
                s.detection_lag_periods,
                (r.contact_time_ns as f64 * 1e-9 - s.contact_started_s) * 1e3,
                (r.contact_position_m + 0.020 + config().part.radius_m) * 1e6,
                r.velocity_before_contact_m_per_s * 1e3,
                s.truth.last_contact_slide_velocity_before_m_per_s * 1e3,
                r.velocity_after_contact_m_per_s * 1e3,
                v * (1.0 - 0.85 * ratio) / (1.0 + ratio) * 1e3
            );
            let case = format!("{mm_per_min} mm/min, ratio {ratio}");
            assert_eq!(r.outcome, ImpulseOutcome::Completed.code(), "{case}: reason {}", r.reason);
            assert_eq!(r.part_touched, 1, "{case}");
            assert_eq!(s.contacts, 1, "{case}: one strike, one contact");
            let time_error_s = r.contact_time_ns as f64 * 1e-9 - s.contact_started_s;
            assert!(time_error_s.abs() <= period_s, "{case}: onset {} ms off", time_error_s * 1e3);
            // The part lies at rest 20 mm off-centre: the tip meets its edge there.
            let edge_m = -0.020 - config().part.radius_m;
            let position_error_m = r.contact_position_m - edge_m;
            assert!(
                position_error_m.abs() <= v * period_s,
                "{case}: contact {} um off",
                position_error_m * 1e6
            );
            assert!(
                s.detection_lag_periods <= 3.0,
                "{case}: braked {} periods late",
                s.detection_lag_periods
            );
            let before = s.truth.last_contact_slide_velocity_before_m_per_s;
            assert!(
                (r.velocity_before_contact_m_per_s - before).abs() <= 0.005 * before,
                "{case}: before {} vs {before}",
                r.velocity_before_contact_m_per_s
            );
            // Momentum + restitution: slide after = v (m_s − ε m_p)/(m_s + m_p), within 1 % of v
            // and a count per period (at 100 mm/min the slope after the corner comes from two
            // or three quantised samples).
            let tolerance = 0.01 * v + count_per_period;
            let analytic = v * (1.0 - 0.85 * ratio) / (1.0 + ratio);
            let after = r.velocity_after_contact_m_per_s;
            assert!((after - analytic).abs() <= tolerance, "{case}: after {after} vs {analytic}");
            let impulse = c_slide_mass() * (r.velocity_before_contact_m_per_s - after);
            assert!(
                (r.contact_impulse_n_s - impulse).abs() < 1e-9,
                "{case}: impulse {}",
                r.contact_impulse_n_s
            );
        }
    }
}

fn c_slide_mass() -> f64 {
    config().axes.slide_mass_kg
}

#[test]
fn bearings_rougher_than_believed_do_not_hide_a_contact() {
    // Twice the Coulomb and three times the viscous friction motion believes in: the servo
    // makes up the difference, which the free-slide model does not know of. (That they do not
    // make a contact either: `a_strike_that_meets_nothing_...`.)
    let rough = |c: &mut CellConfig| {
        c.plant.slide_friction_n = 4.0;
        c.plant.slide_viscous_n_s_per_m = 30.0;
    };
    for mm_per_min in [100.0, 500.0, 5000.0] {
        let v = mm_per_min * MM_PER_MIN;
        let s = strike_mass_ratio_on(0.05, v, rough);
        let r = &s.report;
        assert_eq!(r.outcome, ImpulseOutcome::Completed.code(), "{mm_per_min}: reason {}", r.reason);
        let time_error_s = r.contact_time_ns as f64 * 1e-9 - s.contact_started_s;
        assert!(time_error_s.abs() <= 1e-3, "{mm_per_min}: onset {} ms off", time_error_s * 1e3);
        let analytic = v * (1.0 - 0.85 * 0.05) / 1.05;
        let after = r.velocity_after_contact_m_per_s;
        assert!((after - analytic).abs() <= 0.01 * v + 50e-6, "{mm_per_min}: after {after} vs {analytic}");
    }
}

#[test]
fn a_strike_that_meets_nothing_stops_within_its_search_window_and_braking_distance() {
    // The part sits 5 mm further than expected: the search window (1 mm past the expected
    // contact) holds nothing.
    // Also on bearings rougher than motion believes (the servo's extra force must not look
    // like a contact).
    for (mm_per_min, rough) in
        [100.0, 500.0, 2000.0, 5000.0].into_iter().flat_map(|v| [(v, false), (v, true)])
    {
        let v = mm_per_min * MM_PER_MIN;
        let mut c = config();
        c.plant.initial_offset_m = 0.015;
        c.axes.slide_min_strike_velocity_m_per_s = 1e-3;
        let mut truth = c.clone();
        if rough {
            truth.plant.slide_friction_n = 4.0;
            truth.plant.slide_viscous_n_s_per_m = 30.0;
        }
        let expected_contact_m = -0.020 - c.part.radius_m;
        let mut l = commanded(&c, &truth, &strike_command(7, v, expected_contact_m));
        let report = l.run(40_000, |_| {}).expect("a report");
        assert_eq!(
            report.reason,
            Reason::NoContact.code(),
            "{mm_per_min}: {:?}",
            Reason::from_code(report.reason)
        );
        assert_eq!(report.part_touched, 0, "{mm_per_min}");
        l.run(2_000, |_| {});
        assert_eq!(l.servo.plant.contacts(), 0, "{mm_per_min}");
        let brake = 0.9 * c.axes.slide_max_acceleration_m_per_s2;
        let window_end_m = expected_contact_m + c.motion.contact_search_m;
        let past_m = l.max_slide_m - window_end_m;
        println!("{mm_per_min} mm/min: {:+.3} um past the window", past_m * 1e6);
        // The braking distance, with the one-period stop ramp's half period of travel (and
        // a count for the encoder the decision is taken on).
        let braking_m =
            v * v / (2.0 * brake) + 0.5 * v * c.servo_period_s() + c.axes.slide_encoder_resolution_m;
        assert!(past_m <= braking_m, "{mm_per_min} mm/min: {} um past the window", past_m * 1e6);
    }
}

#[test]
fn a_part_with_its_friction_is_struck_once_at_any_mass_ratio() {
    // The default part friction (μk 0.14): the part, slowed by the table, must not be caught
    // again by the slide, from the slowest default strike (120 mm/min) up. A light part gives
    // the slide only ~1 count per period of deficit, so it is braked for at once (no coasting
    // through the contact); a heavy one is left the period its contact may still last. Each
    // case at ten phases of the contact in the servo period (the part up to 1.8 µm off where
    // the strike expects it, 0.9 ms at 120 mm/min). The one limit: the lightest part (2 % of
    // the slide, 0.1 kg) at the slowest strike slides about 4.8 µm (v²/2μg from 3.6 mm/s),
    // and the slide, braking two or three periods after the onset and halving its speed over
    // the first, goes about as far: caught again at 6 of the 10 phases behind the real drive
    // (0 behind an ideal one).
    for mm_per_min in [120.0, 500.0] {
        for ratio in [0.02, 0.05, 0.1, 0.3, 1.0] {
            let mut caught = 0;
            for shift in 0..10 {
                let s = strike_mass_ratio_on(ratio, mm_per_min * MM_PER_MIN, |c| {
                    c.plant.friction_kinetic = 0.14;
                    c.plant.friction_static = 0.17;
                    c.plant.initial_offset_m += shift as f64 * 0.2e-6;
                });
                let case = format!("{mm_per_min} mm/min, ratio {ratio}, shifted {shift}");
                assert_eq!(
                    s.report.outcome,
                    ImpulseOutcome::Completed.code(),
                    "{case}: reason {}",
                    s.report.reason
                );
                assert_eq!(s.report.part_touched, 1, "{case}");
                caught += (s.contacts > 1) as u32;
            }
            let allowed = if (mm_per_min, ratio) == (120.0, 0.02) { 7 } else { 0 };
            assert!(caught <= allowed, "{mm_per_min} mm/min, ratio {ratio}: caught again at {caught} of 10");
        }
    }
}

/// Strikes at the velocity cap with motion missing `gap` samples from `gap_at` periods after
/// the plant's first contact (negative: before it), the drive holding on its own meanwhile
/// (as through a stall of this VM); the report, and the plant's contacts.
fn strike_through_a_gap(c: &CellConfig, offset_m: f64, gap_at: i64, gap: i64) -> (ImpulseReport, u64) {
    let cmd = strike_command(7, 5000.0 * MM_PER_MIN, -offset_m - c.part.radius_m);
    let mut l = commanded(c, c, &cmd);
    // Where the part is absent, the gap is placed by the expected contact instead.
    let mut reference_period = None;
    for period in 0..40_000i64 {
        let t = l.servo.plant.ground_truth();
        let at_part = t.contacts > 0 || t.slide_position_m >= cmd.expected_contact_m;
        if reference_period.is_none() && at_part {
            reference_period = Some(period);
        }
        let missed = reference_period.is_some_and(|p| (p + gap_at..p + gap_at + gap).contains(&period));
        if missed {
            l.servo.plant.sample();
            l.servo.plant.step_period(None);
            continue;
        }
        l.servo.step();
        if let Some(report) = l.servo.out.report {
            return (report, l.servo.plant.contacts());
        }
    }
    panic!("no report");
}

#[test]
fn a_contact_while_samples_are_missing_is_still_found_and_none_is_made_up() {
    let c = config();
    for gap_at in -3..=2 {
        for gap in [1, 2, 3, 5, 10] {
            let case = format!("{gap} periods missed from {gap_at}");
            // The part where it is expected: touched, whichever samples were missing.
            let mut c = c.clone();
            c.plant.initial_offset_m = 0.0136;
            let (report, contacts) = strike_through_a_gap(&c, 0.0136, gap_at, gap);
            assert_eq!(
                report.outcome,
                ImpulseOutcome::Completed.code(),
                "{case}: {:?}",
                Reason::from_code(report.reason)
            );
            assert_eq!((report.part_touched, contacts), (1, 1), "{case}");
            // Nothing there (the part 5 mm further): no contact is made up from the gap.
            let mut far = c.clone();
            far.plant.initial_offset_m = 0.015;
            let (report, contacts) = strike_through_a_gap(&far, 0.020, gap_at, gap);
            assert_eq!(
                (report.reason, report.part_touched, contacts),
                (Reason::NoContact.code(), 0, 0),
                "{case}"
            );
        }
    }
}

/// Where a run of late commands starts.
#[derive(Debug, Clone, Copy)]
enum LateFrom {
    /// This many periods after the strike state began (its run-up, at the strike acceleration).
    RunUp(i64),
    /// This many periods after the plant's first contact; negative, as many periods of the
    /// cruise's travel before the expected contact.
    Contact(i64),
}

/// Strikes at the velocity cap with motion answering every sample but `late` of them too
/// late to count (a loaded machine), from `from`; the drive holds on its own meanwhile and
/// each next sample, one period on, reports the hold. The report, the plant's contacts, and
/// whether the slide braked before the first (the run-up broken off).
fn strike_through_late_commands(c: &CellConfig, from: LateFrom, late: i64) -> (ImpulseReport, u64, bool) {
    let offset_m = c.plant.initial_offset_m;
    let cmd = strike_command(7, 5000.0 * MM_PER_MIN, -offset_m - c.part.radius_m);
    let cruise_m_per_period = cmd.strike_velocity_m_per_s * c.servo_period_s();
    let mut l = commanded(c, c, &cmd);
    let (mut first_late, mut broken_off) = (None, false);
    for period in 0..40_000i64 {
        let t = l.servo.plant.ground_truth();
        let (started, after) = match from {
            LateFrom::RunUp(n) => (l.servo.axis.state() == AxisState::Strike, n),
            LateFrom::Contact(n) => {
                let ahead_m = (-n).max(0) as f64 * cruise_m_per_period;
                (t.contacts > 0 || t.slide_position_m >= cmd.expected_contact_m - ahead_m, n.max(0))
            }
        };
        if first_late.is_none() && started {
            first_late = Some(period + after);
        }
        let sample = l.servo.plant.sample();
        l.servo.axis.on_sample(&sample, &mut l.servo.out);
        broken_off |= l.servo.axis.state() == AxisState::Brake && l.servo.plant.contacts() == 0;
        let is_late = first_late.is_some_and(|p| (p..p + late).contains(&period));
        let answer = PlantInputs::from_command(&l.servo.out.drive);
        l.servo.plant.step_period((!is_late).then_some(&answer));
        if let Some(report) = l.servo.out.report {
            return (report, l.servo.plant.contacts(), broken_off);
        }
    }
    panic!("no report");
}

/// 25 late commands as the strike's run-up accelerates: the drive holds the velocity of the
/// last it applied while motion's plan ramps on (0.6 mm ahead by the end); motion follows
/// the drive, so no following error, and the strike goes on to the part.
#[test]
fn late_commands_through_a_run_up_are_followed_and_the_strike_goes_on() {
    let mut c = config();
    c.plant.initial_offset_m = 0.0136;
    for after in [0, 5] {
        let (report, contacts, _) = strike_through_late_commands(&c, LateFrom::RunUp(after), 25);
        let reason = Reason::from_code(report.reason);
        assert_eq!(report.outcome, ImpulseOutcome::Completed.code(), "late from {after}: {reason:?}");
        assert_eq!((report.part_touched, contacts), (1, 1), "late from {after}");
    }
}

/// Late commands in the cruise before the contact and about it: the drive held, but it
/// reports the force it applied, so the detector's model holds through (taking each such
/// period as a gap would break the run-up off for a late command within 40 periods of the
/// part, and a strike on the fly off for a revolution), and the contact is found.
#[test]
fn late_commands_before_and_about_the_contact_leave_the_strike_whole() {
    let mut c = config();
    c.plant.initial_offset_m = 0.0136;
    for at in [-40, -20, -10, -5, -3, -2, -1, 0, 1, 2] {
        for late in [1, 2, 3, 5] {
            let (report, contacts, broken_off) =
                strike_through_late_commands(&c, LateFrom::Contact(at), late);
            let case = format!("{late} late from {at}: {:?}", Reason::from_code(report.reason));
            assert_eq!(report.outcome, ImpulseOutcome::Completed.code(), "{case}");
            assert_eq!((report.part_touched, contacts, broken_off), (1, 1, false), "{case}");
        }
    }
}
