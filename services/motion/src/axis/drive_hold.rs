//! What the drive holds through the periods it gets no fresh command for (motion late, samples
//! lost or refused), as motion models it: the velocity set-point and hold limit of the last
//! command the drive applied, which the drive's held-period count in each sample tells apart
//! from the last command motion sent.

use super::controller::PositionController;
use super::stream_guard::Measured;

/// The part of a drive command the drive holds through a missing one.
#[derive(Debug, Clone, Copy)]
pub struct HoldSetPoint {
    pub velocity_m_per_s: f64,
    /// `DriveCommand::slide_hold_limit_m`.
    pub limit_m: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct DriveHold {
    /// Of the last command sent.
    sent: HoldSetPoint,
    /// Of the last command the drive is known to have applied: what it holds now.
    applied: HoldSetPoint,
}

impl DriveHold {
    /// Nothing sent yet: a hold stays at `at_m`.
    pub fn new(at_m: f64) -> Self {
        let still = HoldSetPoint { velocity_m_per_s: 0.0, limit_m: at_m };
        Self { sent: still, applied: still }
    }

    pub fn sent(&mut self, set_point: HoldSetPoint) {
        self.sent = set_point;
    }

    /// Takes the sample `m`, and when the drive held through periods since the last one
    /// (and `servoing`: motion had it servoing with torque on), puts the controller's reference
    /// where the hold took the slide, so the loop neither pulls the slide back nor calls the
    /// hold a following error. Either the last command sent acted over its period and the
    /// drive held its set-point through the rest of a gap; or, every period held (it came
    /// late), it never acted: the drive held the set-point before it, from where the reference
    /// was at the start of the period that command was for.
    pub fn follow(
        &mut self,
        controller: &mut PositionController,
        m: &Measured,
        period_s: f64,
        deceleration_m_per_s2: f64,
        servoing: bool,
    ) {
        let last_acted = m.held_periods < m.periods_since_last;
        if last_acted {
            self.applied = self.sent;
        }
        let (from_m, periods) = if last_acted {
            (controller.reference().position_m, m.periods_since_last - 1)
        } else {
            (controller.reference_now().0, m.periods_since_last)
        };
        if periods == 0 || !servoing {
            return;
        }
        let held = self.applied;
        controller.rebase_moving(from_m, held.velocity_m_per_s);
        controller.hold_for(periods as f64 * period_s, held.limit_m, deceleration_m_per_s2);
    }
}
