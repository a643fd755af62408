//! The axis's state, each carrying what it works on: the impulse being executed travels
//! with the states that execute it, so no state has to unwrap an `Option`.

use cell_shared::messages::{AxisState, ImpulseCommand, ImpulseReport};

use super::contact::ContactDetector;

/// The impulse being executed and what was measured of it.
#[derive(Debug, Clone, Copy)]
pub struct RunningImpulse {
    pub cmd: ImpulseCommand,
    pub table_target_rad: f64,
    pub report: ImpulseReport,
    /// Run-ups broken off so far (see `Phase::Rerun`).
    pub reruns: u8,
}

impl RunningImpulse {
    /// Struck with the table turning (see `ImpulseCommand::table_velocity_rad_per_s`).
    pub fn on_the_fly(&self) -> bool {
        self.cmd.table_velocity_rad_per_s != 0.0
    }
}

/// Periods in a row the slide has been settled after a stop.
pub type SettledPeriods = u32;

#[derive(Debug, Clone, Copy)]
pub enum Phase {
    Disabled,
    Standstill,
    Aligning {
        impulse: RunningImpulse,
        aligned_periods: u32,
    },
    Approach {
        impulse: RunningImpulse,
    },
    /// On the fly: holding at the run-up's start, the table turning, until a run-up of
    /// `run_up_periods` would meet the part at the strike's angle.
    AwaitingAngle {
        impulse: RunningImpulse,
        run_up_periods: u32,
    },
    Strike {
        impulse: RunningImpulse,
        detector: ContactDetector,
    },
    Push {
        impulse: RunningImpulse,
    },
    /// Driving at the impulse's velocity to its planned position, through any contacts;
    /// `detector` places the first one for the report.
    Drive {
        impulse: RunningImpulse,
        detector: ContactDetector,
    },
    /// Samples stopped in the run-up too close to the part for the contact detector, which
    /// starts afresh after a gap, to be ready again: brake to rest, then approach the
    /// run-up's start again and strike anew (on the fly, a revolution later).
    Rerun {
        impulse: RunningImpulse,
        settled: SettledPeriods,
    },
    /// After a contact (the impulse goes on to the retract; the first braking periods still place
    /// the contact's onset: `onset` until they have) or after a failed strike (already
    /// reported).
    Brake {
        impulse: Option<RunningImpulse>,
        onset: Option<ContactDetector>,
        settled: SettledPeriods,
    },
    /// An abort's controlled stop.
    Stopping {
        deceleration_m_per_s2: f64,
        settled: SettledPeriods,
    },
    Retract {
        impulse: Option<RunningImpulse>,
    },
    /// After an impulse told to park: the slide moves to its park outside the part's swept
    /// circle, the table turning at the strike's speed (still after a push); the next
    /// impulse may start from here.
    Park {
        target_m: f64,
        table_rad_per_s: f64,
    },
    /// SS1: a controlled stop, then torque off until a reset.
    ErrorStop {
        deceleration_m_per_s2: f64,
        settled: SettledPeriods,
        torque_off: bool,
    },
}

impl Phase {
    /// The state as it travels on the wire.
    pub fn state(&self) -> AxisState {
        match self {
            Phase::Disabled => AxisState::Disabled,
            Phase::Standstill => AxisState::Standstill,
            Phase::Aligning { .. } => AxisState::Aligning,
            Phase::Approach { .. } => AxisState::Approach,
            Phase::AwaitingAngle { .. } => AxisState::AwaitingAngle,
            Phase::Strike { .. } => AxisState::Strike,
            Phase::Push { .. } => AxisState::Push,
            Phase::Drive { .. } => AxisState::Drive,
            Phase::Brake { .. } | Phase::Rerun { .. } => AxisState::Brake,
            Phase::Stopping { .. } => AxisState::Stopping,
            Phase::Retract { .. } | Phase::Park { .. } => AxisState::Retract,
            Phase::ErrorStop { .. } => AxisState::ErrorStop,
        }
    }

    /// The impulse in progress, if any (a state change then reports or carries it on).
    pub fn impulse(&self) -> Option<RunningImpulse> {
        match self {
            Phase::Aligning { impulse, .. }
            | Phase::Approach { impulse }
            | Phase::AwaitingAngle { impulse, .. }
            | Phase::Rerun { impulse, .. }
            | Phase::Strike { impulse, .. }
            | Phase::Drive { impulse, .. }
            | Phase::Push { impulse } => Some(*impulse),
            Phase::Brake { impulse, .. } | Phase::Retract { impulse } => *impulse,
            _ => None,
        }
    }

    /// Charges one period to the impulse in progress, under its state's heading.
    pub fn charge_period(&mut self, period_s: f64) {
        let (impulse, slot) = match self {
            Phase::Aligning { impulse, .. } | Phase::AwaitingAngle { impulse, .. } => (impulse, 0),
            Phase::Approach { impulse } => (impulse, 1),
            Phase::Strike { impulse, .. }
            | Phase::Drive { impulse, .. }
            | Phase::Push { impulse }
            | Phase::Rerun { impulse, .. } => (impulse, 2),
            Phase::Brake { impulse: Some(impulse), .. } => (impulse, 2),
            Phase::Retract { impulse: Some(impulse) } => (impulse, 3),
            _ => return,
        };
        let t = &mut impulse.report.times;
        *[&mut t.aligning_s, &mut t.approach_s, &mut t.strike_s, &mut t.retract_s][slot] += period_s;
    }

    /// Torque is off: disabled, or error-stop's stop is over.
    pub fn torque_off(&self) -> bool {
        matches!(self, Phase::Disabled | Phase::ErrorStop { torque_off: true, .. })
    }

    /// The slide follows a reference (the following error means something).
    pub fn servoing(&self) -> bool {
        !matches!(self, Phase::Disabled | Phase::ErrorStop { .. })
    }
}
