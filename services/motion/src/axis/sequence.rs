//! The sequencer: one step of the axis's state per accepted sample, and the transitions
//! (faults, failures, stops) that end or carry on an impulse.

use cell_shared::messages::{ImpulseMode, ImpulseOutcome, ImpulseReport, Reason};

use super::contact::{contact_in_gap, ContactDetector, StrikePeriod};
use super::phase::{Phase, RunningImpulse, SettledPeriods};
use super::stream_guard::Measured;
use super::table::TableAxis;
use super::{Axis, AxisOutput, HOME_TOLERANCE_M, PARK_TIMEOUT_S};
use crate::trajectory::{stopping_distance_m, Goal, Reference};
use crate::validate::PUSH_SLOW_ZONE_M;
use core::f64::consts::TAU;

/// Periods the table must stay inside the alignment tolerance.
const ALIGN_SETTLE_PERIODS: u32 = 10;
/// Run-ups an impulse may break off for gaps in the samples (see `Phase::Rerun`).
const MAX_RERUNS: u8 = 3;
/// A run-up longer than this is not timed further (the approach's end is never that far).
const MAX_RUN_UP_PERIODS: u32 = 100_000;
/// On the fly, the table may turn this many revolutions (plus a second to come to speed)
/// before the strike is given up.
const AWAIT_REVOLUTIONS: f64 = 2.5;

impl Axis {
    /// Advances the state one period; returns the table velocity set-point.
    pub(super) fn step(&mut self, m: &Measured, out: &mut AxisOutput) -> f64 {
        self.follow_the_drive_through_a_gap(m);
        self.phase.charge_period(self.period_s);
        match self.phase {
            Phase::Disabled => self.step_disabled(m),
            Phase::Standstill => {
                // A slide parked beside the part waits for its cycle's next impulse; when none
                // comes (the planner died, a cycle nobody ends) it goes home rather than stay
                // in the part's way.
                if self.periods_in_state as f64 * self.period_s > PARK_TIMEOUT_S {
                    self.go_home_if_away();
                }
                self.hold_slide();
                self.table.hold_rad = m.table_rad;
                self.table.standstill_rad_per_s
            }
            Phase::Aligning { impulse, aligned_periods } => {
                self.step_aligning(impulse, aligned_periods, m, out)
            }
            Phase::Approach { impulse } => {
                self.step_approach(impulse, m);
                self.impulse_table_velocity(&impulse, m)
            }
            Phase::AwaitingAngle { impulse, run_up_periods } => {
                self.step_awaiting_angle(impulse, run_up_periods, m, out);
                self.impulse_table_velocity(&impulse, m)
            }
            Phase::Strike { impulse, detector } => {
                self.step_strike(impulse, detector, m, out);
                self.impulse_table_velocity(&impulse, m)
            }
            Phase::Push { impulse } => {
                self.step_push(impulse, m);
                self.impulse_table_velocity(&impulse, m)
            }
            Phase::Drive { impulse, detector } => {
                self.step_drive(impulse, detector, m);
                self.impulse_table_velocity(&impulse, m)
            }
            Phase::Brake { impulse, onset, settled } => self.step_brake(impulse, onset, settled, m, out),
            Phase::Rerun { impulse, settled } => {
                let mut settled = settled;
                if self.stop_settled(self.limits.brake_deceleration_m_per_s2, &mut settled, m) {
                    self.enter(Phase::Approach { impulse });
                } else {
                    self.phase = Phase::Rerun { impulse, settled };
                }
                self.impulse_table_velocity(&impulse, m)
            }
            Phase::Stopping { deceleration_m_per_s2, settled } => {
                let mut settled = settled;
                let settled_now = self.stop_settled(deceleration_m_per_s2, &mut settled, m);
                // With the table turning, a tip stopped in the part's path is met by it: it
                // leaves as soon as it has stopped, without waiting to settle.
                let in_the_parts_way = !self.out_of_the_parts_way();
                if settled_now || in_the_parts_way && self.controller.reference().velocity_m_per_s == 0.0 {
                    self.enter(Phase::Retract { impulse: None });
                } else {
                    self.phase = Phase::Stopping { deceleration_m_per_s2, settled };
                }
                0.0
            }
            Phase::Retract { .. } => {
                if self.move_slide_to(self.home_m) {
                    out.report = self.end_impulse(Phase::Standstill, ImpulseOutcome::Completed, Reason::None);
                }
                // After an abort, a failure or a reset the tip may be near the part: the
                // table waits for it to be home.
                0.0
            }
            Phase::Park { target_m, table_rad_per_s } => {
                if self.move_slide_to(target_m) {
                    self.enter(Phase::Standstill);
                }
                table_rad_per_s
            }
            Phase::ErrorStop { deceleration_m_per_s2, settled, torque_off } => {
                self.step_error_stop(deceleration_m_per_s2, settled, torque_off, m);
                0.0
            }
        }
    }

    /// The table's set-point while an impulse runs: on the fly, its strike's speed; stopped,
    /// holding the strike's angle.
    fn impulse_table_velocity(&self, impulse: &RunningImpulse, m: &Measured) -> f64 {
        if impulse.on_the_fly() {
            impulse.cmd.table_velocity_rad_per_s
        } else {
            self.table.velocity_to(self.table.hold_rad, m)
        }
    }

    /// One period of a move to `target_m` at the approach's velocity; true once there.
    fn move_slide_to(&mut self, target_m: f64) -> bool {
        let goal = Goal::Position {
            target_m,
            max_velocity_m_per_s: self.approach_velocity_m_per_s,
            acceleration_m_per_s2: self.approach_acceleration_m_per_s2,
        };
        self.controller.toward(goal)
    }

    /// Periods with no fresh command (motion late, samples lost or refused) happened all the
    /// same: the drive held a velocity set-point up to its hold limit. The reference goes
    /// where the drive took the slide (see [`super::drive_hold`]); then it takes this
    /// period's step.
    fn follow_the_drive_through_a_gap(&mut self, m: &Measured) {
        let servoing = self.phase.servoing() && self.enabled_periods > 0;
        let decel = self.error_stop_deceleration_m_per_s2;
        self.drive_hold.follow(&mut self.controller, m, self.period_s, decel, servoing);
    }

    /// The slide keeps its reference's (zero) velocity.
    fn hold_slide(&mut self) {
        let hold = Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: 0.0 };
        self.controller.toward(hold);
    }

    fn step_disabled(&mut self, m: &Measured) -> f64 {
        self.controller.rebase_at_rest(m.slide_m);
        self.table.hold_rad = m.table_rad;
        if (m.slide_m - self.home_m).abs() > HOME_TOLERANCE_M {
            self.enter(Phase::Retract { impulse: None });
        } else {
            self.enter(Phase::Standstill);
        }
        0.0
    }

    fn step_aligning(
        &mut self,
        impulse: RunningImpulse,
        aligned_periods: u32,
        m: &Measured,
        out: &mut AxisOutput,
    ) -> f64 {
        self.hold_slide();
        let target = impulse.table_target_rad;
        self.table.hold_rad = target;
        let aligned_periods = if self.table.aligned(target, m) { aligned_periods + 1 } else { 0 };
        if aligned_periods >= ALIGN_SETTLE_PERIODS {
            self.enter(Phase::Approach { impulse });
        } else if self.periods_in_state >= self.align_timeout_periods {
            out.report = self.fail_and_retract(Reason::AlignTimeout);
        } else {
            self.phase = Phase::Aligning { impulse, aligned_periods };
        }
        self.table.velocity_to(target, m)
    }

    /// Where the approach ends: the run-up's start before the expected contact (on the fly,
    /// never closer to the part's swept circle than the park clearance).
    pub(super) fn approach_end_m(&self, impulse: &RunningImpulse) -> f64 {
        if impulse.on_the_fly() {
            return self
                .limits
                .awaiting_position_m(impulse.cmd.expected_contact_m, impulse.cmd.strike_velocity_m_per_s);
        }
        let run_up = if impulse.cmd.impulse_mode() == Some(ImpulseMode::Push) {
            self.limits.push_run_up_m()
        } else {
            self.limits.strike_run_up_m(impulse.cmd.strike_velocity_m_per_s)
        };
        impulse.cmd.expected_contact_m - run_up
    }

    fn step_approach(&mut self, impulse: RunningImpulse, m: &Measured) {
        let goal = Goal::Position {
            target_m: self.approach_end_m(&impulse),
            max_velocity_m_per_s: self.approach_velocity_m_per_s,
            acceleration_m_per_s2: self.approach_acceleration_m_per_s2,
        };
        if !self.controller.toward(goal) {
            return;
        }
        if impulse.cmd.impulse_mode() == Some(ImpulseMode::Push) {
            let mut impulse = impulse;
            impulse.report.max_position_m = m.slide_m;
            self.enter(Phase::Push { impulse });
        } else if impulse.cmd.impulse_mode() == Some(ImpulseMode::Drive) {
            self.enter(Phase::Drive { impulse, detector: ContactDetector::default() });
        } else if impulse.on_the_fly() {
            let run_up_periods = self.run_up_periods(&impulse);
            self.enter(Phase::AwaitingAngle { impulse, run_up_periods });
        } else {
            self.enter(Phase::Strike { impulse, detector: ContactDetector::default() });
        }
    }

    /// Periods from the start of a run-up (at rest at the approach's end) until the
    /// reference reaches the expected contact: the reference generator itself, run ahead.
    fn run_up_periods(&self, impulse: &RunningImpulse) -> u32 {
        let goal = Goal::Velocity {
            target_m_per_s: impulse.cmd.strike_velocity_m_per_s,
            acceleration_m_per_s2: self.limits.strike_acceleration_m_per_s2,
        };
        let mut reference = Reference::at_rest(self.approach_end_m(impulse));
        let mut periods = 0;
        while reference.position_m < impulse.cmd.expected_contact_m && periods < MAX_RUN_UP_PERIODS {
            reference.advance(goal, self.period_s);
            periods += 1;
        }
        periods
    }

    /// On the fly: the slide holds outside the part's swept circle while the table turns at
    /// the strike's speed; the run-up starts in the period from which it meets the part
    /// when the table is at the strike's angle (modulo a revolution), to within half a
    /// period. Periods count from the period after this one, when the run-up's reference
    /// first moves, and the slide follows it a period later.
    fn step_awaiting_angle(
        &mut self,
        impulse: RunningImpulse,
        run_up_periods: u32,
        m: &Measured,
        out: &mut AxisOutput,
    ) {
        self.hold_slide();
        let omega = impulse.cmd.table_velocity_rad_per_s;
        let revolution_s = TAU / omega.abs();
        let ahead_rad = ((impulse.table_target_rad - m.table_rad) * omega.signum()).rem_euclid(TAU);
        let lead_s = (run_up_periods + 1) as f64 * self.period_s;
        let slack_s = (ahead_rad / omega.abs() - lead_s + 0.5 * self.period_s).rem_euclid(revolution_s);
        if TableAxis::at_speed(omega, m) && slack_s < self.period_s {
            self.enter(Phase::Strike { impulse, detector: ContactDetector::default() });
        } else if self.periods_in_state as f64 * self.period_s > AWAIT_REVOLUTIONS * revolution_s + 1.0 {
            // The table does not come to speed (or its encoder stopped): no timed strike.
            out.report = self.fail_and_retract(Reason::AlignTimeout);
        } else {
            self.phase = Phase::AwaitingAngle { impulse, run_up_periods };
        }
    }

    fn step_strike(
        &mut self,
        impulse: RunningImpulse,
        mut detector: ContactDetector,
        m: &Measured,
        out: &mut AxisOutput,
    ) {
        let v_strike = impulse.cmd.strike_velocity_m_per_s;
        // Where the drive's hold took the slide through a gap (see the gap check below).
        let held = self.controller.reference();
        let at_speed = self.controller.toward(Goal::Velocity {
            target_m_per_s: v_strike,
            acceleration_m_per_s2: self.limits.strike_acceleration_m_per_s2,
        });
        let near_part = m.slide_m >= impulse.cmd.expected_contact_m - self.limits.strike_margin_m;
        let period = self.strike_period(at_speed, near_part, m);
        // Samples missed near the part: the detector starts afresh, so a contact in the gap
        // is judged by where the drive's hold would have taken the slide.
        let lag_m = held.position_m - m.slide_m;
        let gap = m.periods_since_last;
        if !period.contiguous
            && near_part
            && contact_in_gap(lag_m, held.velocity_m_per_s, gap, &self.detector)
        {
            return self.brake_on_contact_in_a_gap(impulse, held.velocity_m_per_s, m);
        }
        if !period.contiguous && !near_part && self.detector_blind_at_contact(&impulse, m) {
            let mut impulse = impulse;
            impulse.reruns += 1;
            self.brake_from_the_slide(m);
            self.enter(Phase::Rerun { impulse, settled: 0 });
            return;
        }
        if detector.alarm_just_raised() {
            // Coasted on for the period after the alarm: the contact is over now.
            detector.follow(period, &self.detector);
            return self.brake_on_contact(impulse, detector, m);
        }
        if detector.observe(period, &self.detector) {
            // Braking while the part is still being struck would take some of its impulse
            // (the plan assumed momentum and restitution alone).
            if !detector.hold_for_the_contact(&self.detector) {
                return self.brake_on_contact(impulse, detector, m);
            }
            // The rest of the contact: the slide coasts on at the velocity it has (friction
            // feed-forward alone; the strike reference would push it after the part).
            let coast =
                Goal::Velocity { target_m_per_s: m.slide_velocity_m_per_s, acceleration_m_per_s2: 0.0 };
            self.follow_the_slide_toward(coast, m);
            self.phase = Phase::Strike { impulse, detector };
            return;
        }
        // Nothing there: brake before the next period would carry the tip past the search
        // window, so the slide stops within its braking distance of the window's end.
        let search_end_m = impulse.cmd.expected_contact_m + self.limits.contact_search_m;
        if m.slide_m + m.slide_velocity_m_per_s.max(0.0) * self.period_s > search_end_m {
            out.report = self.fail_and_brake(Reason::NoContact, m);
            return;
        }
        self.phase = Phase::Strike { impulse, detector };
    }

    /// After a gap in the run-up (the detector starts afresh): whether the cruise left before
    /// the expected contact is too short for it to be ready. Not after [`MAX_RERUNS`] run-ups
    /// broken off already (a machine that stalls that often strikes as best it can).
    fn detector_blind_at_contact(&self, impulse: &RunningImpulse, m: &Measured) -> bool {
        let v = impulse.cmd.strike_velocity_m_per_s;
        let left_m = impulse.cmd.expected_contact_m - self.limits.strike_margin_m - m.slide_m;
        let periods_left = left_m / (v * self.period_s);
        impulse.reruns < MAX_RERUNS && periods_left < ContactDetector::periods_to_arm(&self.detector) as f64
    }

    /// What the contact detector sees of the period that ended with `m`: the encoder and the
    /// force on the slide over it (what the drive applied, else what motion commanded), less
    /// the friction it believes in.
    pub(super) fn strike_period(&self, at_speed: bool, near_part: bool, m: &Measured) -> StrikePeriod {
        // What the drive applied, when it says (its own velocity loop adds to motion's force:
        // `axes.slide_servo_gain_n_s_per_m`), else what motion commanded.
        let force_n = m.drive_force_n.unwrap_or(self.last_force_n);
        let friction_n = self.controller.friction_feed_forward(m.slide_velocity_m_per_s);
        // A period the drive held is one the model knows the force of only when the drive
        // reports what it applied: the force motion commanded for it was never applied.
        let held_unknown = m.held_periods > 0 && m.drive_force_n.is_none();
        StrikePeriod {
            at_speed,
            near_part,
            contiguous: m.periods_since_last == 1 && !held_unknown,
            time_ns: m.time_ns,
            slide_m: m.slide_m,
            slide_velocity_m_per_s: m.slide_velocity_m_per_s,
            force_n,
            net_force_n: force_n - friction_n,
            shape_m: self.current_loop.last_shape_m(),
            // (A held period's command was never applied: all its force is the drive's.)
            commanded_net_force_n: if m.held_periods > 0 { force_n } else { self.last_force_n } - friction_n,
        }
    }

    /// Brake (at the alarm, or after coasting through the contact): a slow part stops within
    /// a few milliseconds and the slide must not catch it again. The first period halves the
    /// speed (the slide keeps moving forward, so the detector can go on placing the onset
    /// through it). Until it has, the report holds the detection's own sample.
    fn brake_on_contact(&mut self, mut impulse: RunningImpulse, detector: ContactDetector, m: &Measured) {
        impulse.report.part_touched = 1;
        impulse.report.velocity_before_contact_m_per_s = m.slide_velocity_m_per_s;
        impulse.report.contact_position_m = m.slide_m;
        impulse.report.contact_time_ns = m.time_ns;
        impulse.report.table_angle_at_contact_rad = m.table_rad;
        impulse.report.max_position_m = m.slide_m;
        let half_speed = Goal::Velocity {
            target_m_per_s: 0.5 * m.slide_velocity_m_per_s,
            acceleration_m_per_s2: self.limits.brake_deceleration_m_per_s2,
        };
        self.follow_the_slide_toward(half_speed, m);
        self.enter(Phase::Brake { impulse: Some(impulse), onset: Some(detector), settled: 0 });
    }

    /// The contact came while samples were missing: it was touched, at the held velocity,
    /// but where and with what velocity after is not known (NaN: the planner learns nothing
    /// from them).
    fn brake_on_contact_in_a_gap(&mut self, mut impulse: RunningImpulse, held_m_per_s: f64, m: &Measured) {
        let r = &mut impulse.report;
        r.part_touched = 1;
        r.velocity_before_contact_m_per_s = held_m_per_s;
        r.velocity_after_contact_m_per_s = f64::NAN;
        r.contact_impulse_n_s = f64::NAN;
        r.contact_position_m = f64::NAN;
        r.contact_time_ns = m.time_ns;
        r.table_angle_at_contact_rad = m.table_rad;
        r.max_position_m = m.slide_m;
        self.brake_from_the_slide(m);
        self.enter(Phase::Brake { impulse: Some(impulse), onset: None, settled: 0 });
    }

    /// Slow push: creep at the push velocity until the encoder shows the tip at the target,
    /// then stop the reference where the slide is. While pushing, the reference leads the
    /// slide by the part's friction over the position gain (≈3 µm at 40 Hz), so the target
    /// is judged by the encoder, not the reference; stopped there, the damping, the slide's
    /// and the part's friction bring both to rest within nanometres at creep speed (the
    /// creep's resolution is one period's travel: 0.1 µm at 6 mm/min).
    fn step_push(&mut self, mut impulse: RunningImpulse, m: &Measured) {
        let target_m = impulse.cmd.expected_contact_m + impulse.cmd.push_distance_m;
        impulse.report.max_position_m = impulse.report.max_position_m.max(m.slide_m);
        if m.slide_m >= target_m {
            impulse.report.contact_position_m = target_m;
            impulse.report.contact_time_ns = m.time_ns;
            impulse.report.table_angle_at_contact_rad = m.table_rad;
            self.controller.rebase_at_rest(m.slide_m);
            self.enter(Phase::Brake { impulse: Some(impulse), onset: None, settled: 0 });
            return;
        }
        let far = m.slide_m < impulse.cmd.expected_contact_m - PUSH_SLOW_ZONE_M;
        let creep = Goal::Velocity {
            target_m_per_s: if far {
                self.limits.min_strike_velocity_m_per_s
            } else {
                impulse.cmd.strike_velocity_m_per_s
            },
            acceleration_m_per_s2: self.limits.strike_acceleration_m_per_s2,
        };
        self.controller.toward(creep);
        self.phase = Phase::Push { impulse };
    }

    /// The paper's baseline: the reference runs on at the impulse's velocity to the planned
    /// position (the expected contact plus the drive distance) and stops there as hard as
    /// the slide brakes (the paper's slide stops within 17 µm from full speed), through
    /// whatever contacts come on the way: the part bounces ahead and is caught again, and
    /// leaves the tip at the stop to slide on. The detector places the first contact for
    /// the report (none when the drive's end came first: a short drive brakes before the
    /// detector has seen the contact).
    fn step_drive(&mut self, mut impulse: RunningImpulse, mut detector: ContactDetector, m: &Measured) {
        let v = impulse.cmd.strike_velocity_m_per_s;
        let target_m = impulse.cmd.expected_contact_m + impulse.cmd.push_distance_m;
        let stop_m_per_s2 = self.limits.brake_deceleration_m_per_s2;
        let reference = self.controller.reference();
        let goal = if target_m - reference.position_m
            <= stopping_distance_m(reference.velocity_m_per_s, stop_m_per_s2)
                + reference.velocity_m_per_s * self.period_s
        {
            Goal::Position { target_m, max_velocity_m_per_s: v, acceleration_m_per_s2: stop_m_per_s2 }
        } else {
            Goal::Velocity {
                target_m_per_s: v,
                acceleration_m_per_s2: self.limits.strike_acceleration_m_per_s2,
            }
        };
        let at_speed = reference.velocity_m_per_s == v;
        // (A velocity goal's `true` means at speed, not there.)
        let arrived = self.controller.toward(goal) && matches!(goal, Goal::Position { .. });
        impulse.report.max_position_m = impulse.report.max_position_m.max(m.slide_m);
        if impulse.report.part_touched == 0 {
            let near_part = m.slide_m >= impulse.cmd.expected_contact_m - self.limits.strike_margin_m;
            if detector.observe(self.strike_period(at_speed, near_part, m), &self.detector) {
                let r = &mut impulse.report;
                r.part_touched = 1;
                r.velocity_before_contact_m_per_s = m.slide_velocity_m_per_s;
                // Driven through, the slide has no free velocity after the contact to learn from.
                r.velocity_after_contact_m_per_s = f64::NAN;
                r.contact_impulse_n_s = f64::NAN;
                r.contact_position_m = m.slide_m;
                r.contact_time_ns = m.time_ns;
                r.table_angle_at_contact_rad = m.table_rad;
            }
        }
        if !arrived {
            self.phase = Phase::Drive { impulse, detector };
            return;
        }
        if impulse.report.part_touched == 0 {
            impulse.report.contact_position_m = f64::NAN;
        }
        self.enter(Phase::Brake { impulse: Some(impulse), onset: None, settled: 0 });
    }

    /// After a contact (the full brake: the part must not be hit twice) or a failed strike.
    /// Retract only once the slide itself has settled, not just its reference: a retract
    /// that starts while the stop still rings back adds the two speeds.
    fn step_brake(
        &mut self,
        mut impulse: Option<RunningImpulse>,
        mut onset: Option<ContactDetector>,
        mut settled: SettledPeriods,
        m: &Measured,
        out: &mut AxisOutput,
    ) -> f64 {
        if let (Some(detector), Some(impulse)) = (onset.as_mut(), impulse.as_mut()) {
            if detector.follow(self.strike_period(true, true, m), &self.detector) {
                if let Some(contact) = detector.contact(&self.detector) {
                    let r = &mut impulse.report;
                    r.contact_time_ns = contact.time_ns;
                    r.contact_position_m = contact.position_m;
                    r.velocity_before_contact_m_per_s = contact.velocity_before_m_per_s;
                    r.velocity_after_contact_m_per_s = contact.velocity_after_m_per_s;
                    r.contact_impulse_n_s = contact.impulse_n_s;
                    let before_s = m.time_ns.saturating_sub(contact.time_ns) as f64 * 1e-9;
                    r.table_angle_at_contact_rad = m.table_rad - m.table_rate_rad_per_s * before_s;
                }
                onset = None;
            }
        }
        let brake = self.limits.brake_deceleration_m_per_s2;
        let settled_now = self.stop_settled(brake, &mut settled, m);
        if let Some(impulse) = impulse.as_mut() {
            impulse.report.max_position_m = impulse.report.max_position_m.max(m.slide_m);
        }
        let table = match impulse.as_ref() {
            Some(impulse) => self.impulse_table_velocity(impulse, m),
            None => 0.0,
        };
        if settled_now {
            match impulse {
                // Told to park (on the fly), the impulse is over: the slide parks while the
                // part slides on, and the next impulse may come before it is there. After a
                // stopped impulse (a push) the table turns again only once it is parked.
                Some(j) if j.cmd.park_position_m != 0.0 => {
                    let table_rad_per_s = j.cmd.table_velocity_rad_per_s;
                    let park = Phase::Park { target_m: j.cmd.park_position_m, table_rad_per_s };
                    out.report = self.end_impulse(park, ImpulseOutcome::Completed, Reason::None);
                }
                _ => self.enter(Phase::Retract { impulse }),
            }
        } else {
            self.phase = Phase::Brake { impulse, onset, settled };
        }
        table
    }

    /// Enters `next` and reports the impulse the current state was executing, if any.
    pub(super) fn end_impulse(
        &mut self,
        next: Phase,
        outcome: ImpulseOutcome,
        reason: Reason,
    ) -> Option<ImpulseReport> {
        let impulse = self.phase.impulse();
        // Whatever ended the strike, the report says whether the residual shows the part.
        let touched = matches!(&self.phase, Phase::Strike { detector, .. } if detector.touched());
        self.enter(next);
        let mut impulse = impulse?;
        impulse.report.part_touched |= touched as u32;
        self.last_impulse_end_ns = self.guard.latest().map_or(0, |m| m.time_ns);
        impulse.report.completed_at_ns = self.last_impulse_end_ns;
        impulse.report.outcome = outcome.code();
        impulse.report.reason = reason.code();
        Some(impulse.report)
    }
}
