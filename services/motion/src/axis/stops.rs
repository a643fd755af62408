//! The axis's stops: a brake to rest, the controlled stop of an abort or a fault (SS1:
//! then torque off), and the failures that end an impulse with one. Each stop starts from
//! where the slide really is, never from where the reference ran ahead to.

use cell_shared::messages::{ImpulseOutcome, ImpulseReport, Reason, DRIVE_ENABLED, DRIVE_FAULT};

use super::phase::{Phase, SettledPeriods};
use super::stream_guard::Measured;
use super::Axis;
use crate::trajectory::Goal;

/// Periods the slide must stay settled after a stop (brake, abort, error-stop) before the
/// next step (retract, torque off).
pub(super) const BRAKE_HOLD_PERIODS: u32 = 10;
/// Settled enough to retract after a brake or an abort.
const SETTLED_M_PER_S: f64 = 1e-3;
/// A controlled stop (abort, fault) takes at least this many periods.
const STOP_PERIODS: f64 = 4.0;
/// Error-stop's controlled stop is complete (torque goes off) once the slide has stayed below
/// this speed for `BRAKE_HOLD_PERIODS`...
const SS1_AT_REST_M_PER_S: f64 = 1e-4;
/// ...or, whatever the slide does, this long after the stop began (then torque off anyway).
const SS1_MAX_S: f64 = 0.5;
impl Axis {
    /// One period of a stop to rest; true once the slide has settled (see `count_settled`).
    pub(super) fn stop_settled(
        &mut self,
        deceleration_m_per_s2: f64,
        settled: &mut SettledPeriods,
        m: &Measured,
    ) -> bool {
        let goal = Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: deceleration_m_per_s2 };
        let stopped = self.controller.toward(goal);
        self.count_settled(stopped, settled, m, SETTLED_M_PER_S)
    }

    /// Error-stop (SS1): a controlled stop from where the slide really is, at the configured
    /// deceleration, then torque off until a reset. Torque goes off at once when the drive
    /// has stopped the slide itself (its watchdog fired) or took torque off; and after
    /// `SS1_MAX_S` whatever happens.
    pub(super) fn step_error_stop(
        &mut self,
        mut deceleration_m_per_s2: f64,
        mut settled: SettledPeriods,
        torque_off: bool,
        m: &Measured,
    ) {
        let drive_stopped = m.drive_flags & DRIVE_FAULT != 0 || m.drive_flags & DRIVE_ENABLED == 0;
        if torque_off || drive_stopped {
            self.controller.rebase_at_rest(m.slide_m);
            self.phase = Phase::ErrorStop { deceleration_m_per_s2, settled, torque_off: true };
            return;
        }
        // After a gap (samples stopped or were refused) or a hold (commands came late) the
        // stop planned at the latch is stale: plan it again from this sample.
        if !m.contiguous() {
            deceleration_m_per_s2 = self.plan_stop_from(Some(m));
        }
        let goal = Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: deceleration_m_per_s2 };
        let stopped = self.controller.toward(goal);
        let torque_off = self.count_settled(stopped, &mut settled, m, SS1_AT_REST_M_PER_S);
        self.phase = Phase::ErrorStop { deceleration_m_per_s2, settled, torque_off };
    }

    /// Counts periods with the reference stopped and the slide slower than `speed`; true
    /// after `BRAKE_HOLD_PERIODS` of them in a row (or, whatever the slide does, after
    /// `SS1_MAX_S` in the state).
    pub(super) fn count_settled(
        &self,
        reference_stopped: bool,
        settled: &mut SettledPeriods,
        m: &Measured,
        speed_m_per_s: f64,
    ) -> bool {
        let now = reference_stopped && m.slide_velocity_m_per_s.abs() < speed_m_per_s;
        *settled = if now { *settled + 1 } else { 0 };
        *settled >= BRAKE_HOLD_PERIODS || self.periods_in_state as f64 * self.period_s > SS1_MAX_S
    }

    /// A controlled stop (abort or fault) from the measured state: spread over at least
    /// `STOP_PERIODS` periods (a one-period stop makes the position loop overshoot into
    /// reverse), never harder than the configured error-stop deceleration. Returns the
    /// deceleration. The reference is put at the sample, the start of its period: a caller
    /// past this period's step, or between samples, carries it on over the period.
    pub(super) fn plan_stop_from(&mut self, m: Option<&Measured>) -> f64 {
        let Some(m) = m else { return self.error_stop_deceleration_m_per_s2 };
        self.controller.rebase_moving(m.slide_m, m.slide_velocity_m_per_s);
        (m.slide_velocity_m_per_s.abs() / (STOP_PERIODS * self.period_s))
            .clamp(1e-3, self.error_stop_deceleration_m_per_s2)
    }

    pub(super) fn enter(&mut self, phase: Phase) {
        self.phase = phase;
        self.periods_in_state = 0;
    }

    pub(super) fn fault(&mut self, reason: Reason, m: Option<&Measured>) -> Option<ImpulseReport> {
        self.last_reason = reason;
        let deceleration_m_per_s2 = self.plan_stop_from(m);
        let stop = Phase::ErrorStop { deceleration_m_per_s2, settled: 0, torque_off: false };
        self.end_impulse(stop, ImpulseOutcome::Failed, reason)
    }

    /// A fault found once this period's step is done: error-stop as [`Self::fault`], braking
    /// over this period too (else the reference, put at the sample, lags the slide by a
    /// period through the whole stop).
    pub(super) fn fault_after_the_step(&mut self, reason: Reason, m: &Measured) -> Option<ImpulseReport> {
        let report = self.fault(reason, Some(m));
        if let Phase::ErrorStop { deceleration_m_per_s2, .. } = self.phase {
            let stop = Goal::Velocity { target_m_per_s: 0.0, acceleration_m_per_s2: deceleration_m_per_s2 };
            self.controller.toward(stop);
        }
        report
    }

    /// The stop for a request, which comes between samples: planned from the last sample and
    /// carried on over the period that sample's command acts over, since the next step starts
    /// from that period's end (else the reference lags the slide by a period through the stop).
    pub(super) fn plan_stop_between_samples(&mut self) -> f64 {
        let latest = self.guard.latest();
        let deceleration_m_per_s2 = self.plan_stop_from(latest.as_ref());
        if let Some(m) = latest {
            let coast =
                Goal::Velocity { target_m_per_s: m.slide_velocity_m_per_s, acceleration_m_per_s2: 0.0 };
            self.controller.toward(coast);
        }
        deceleration_m_per_s2
    }

    /// Fails the strike and brakes from this very period.
    pub(super) fn fail_and_brake(&mut self, reason: Reason, m: &Measured) -> Option<ImpulseReport> {
        self.last_reason = reason;
        self.brake_from_the_slide(m);
        self.end_impulse(
            Phase::Brake { impulse: None, onset: None, settled: 0 },
            ImpulseOutcome::Failed,
            reason,
        )
    }

    /// Re-bases the reference on the slide's measured motion and brakes it over this period.
    pub(super) fn brake_from_the_slide(&mut self, m: &Measured) {
        let stop = Goal::Velocity {
            target_m_per_s: 0.0,
            acceleration_m_per_s2: self.limits.brake_deceleration_m_per_s2,
        };
        self.follow_the_slide_toward(stop, m);
    }

    /// Re-bases the reference on the slide's measured motion and advances it over this period
    /// toward `goal`, from within a period's step. The measurement is the period's start and
    /// the reference its end: a reference merely put at the measurement lags the slide by a
    /// period, and acts on the goal only from the next.
    pub(super) fn follow_the_slide_toward(&mut self, goal: Goal, m: &Measured) {
        self.controller.rebase_moving(m.slide_m, m.slide_velocity_m_per_s);
        self.controller.toward(goal);
    }

    pub(super) fn fail_and_retract(&mut self, reason: Reason) -> Option<ImpulseReport> {
        self.last_reason = reason;
        self.end_impulse(Phase::Retract { impulse: None }, ImpulseOutcome::Failed, reason)
    }
}
