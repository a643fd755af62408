//! An impulse: the planner's command and motion's report of it.

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

use super::codes::{ImpulseMode, ImpulseOutcome, Reason};

/// One tap, as the planner asks for it.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.ImpulseCommand.v4")]
#[repr(C)]
pub struct ImpulseCommand {
    pub cycle_id: u64,
    /// Plant time of the measurement the strike was planned from; motion refuses a command
    /// whose measurement is too old to describe the part's position.
    pub measured_at_ns: u64,
    /// 1-based strike number within the cycle (pushes count too); motion refuses a repeat.
    pub strike_number: u32,
    /// [`ImpulseMode`] code.
    pub mode: u32,
    /// Table angle (accumulated, as the encoder counts it) at which the part's offset
    /// points along the slide axis.
    pub table_angle_rad: f64,
    /// Slide position at which the tip is expected to touch the part.
    pub expected_contact_m: f64,
    /// Slide velocity to hold at contact (for a push: the creep velocity).
    pub strike_velocity_m_per_s: f64,
    /// Push and drive: how far past `expected_contact_m` the tip carries the part.
    pub push_distance_m: f64,
    /// The table's velocity at contact. 0: the stopped mode (the table turns to the angle
    /// and stops there; the slide starts from home and goes back home). Otherwise the strike
    /// is on the fly: the table turns at this velocity and motion times the run-up so that
    /// the contact comes at `table_angle_rad` (modulo a revolution).
    pub table_velocity_rad_per_s: f64,
    /// On the fly: where the slide waits after the strike (outside the swept circle the part
    /// may have after it, by `motion.park_clearance_m` at least). Ignored when stopped.
    pub park_position_m: f64,
}

impl ImpulseCommand {
    pub fn impulse_mode(&self) -> Option<ImpulseMode> {
        ImpulseMode::from_code(self.mode)
    }
}

/// What motion did with an [`ImpulseCommand`].
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.ImpulseReport.v4")]
#[repr(C)]
pub struct ImpulseReport {
    pub cycle_id: u64,
    pub strike_number: u32,
    /// [`ImpulseOutcome`] code.
    pub outcome: u32,
    /// [`Reason`] code (0 when completed).
    pub reason: u32,
    /// 1 when the tip touched the part (a contact detected, or a failed strike whose encoder
    /// still shows the impulse), else 0.
    pub part_touched: u32,
    pub commanded_velocity_m_per_s: f64,
    /// Slide velocity at the contact's onset (the free slide's, just before it).
    pub velocity_before_contact_m_per_s: f64,
    /// Slide velocity once the contact's impulse is over (before braking).
    pub velocity_after_contact_m_per_s: f64,
    /// Slide position at the contact's onset (placed back from its detection).
    pub contact_position_m: f64,
    /// Furthest slide position reached after contact (braking overshoot included).
    pub max_position_m: f64,
    /// Plant time of the contact's onset (placed back from its detection).
    pub contact_time_ns: u64,
    /// Plant time the impulse ended (slide back home, or refused/failed): the part may have
    /// moved until then, so measurements must start after it.
    pub completed_at_ns: u64,
    /// Impulse the contact gave the slide, as motion measured it (0 when not measured).
    pub contact_impulse_n_s: f64,
    /// Table angle (accumulated) at the contact's onset: where the strike really pointed.
    pub table_angle_at_contact_rad: f64,
    /// Plant time the impulse spent in each of motion's states.
    pub times: ImpulseTimes,
}

impl ImpulseReport {
    /// The strike motion gave up at the end of its search window, having felt no contact.
    /// It may still have met the part: a contact while motion missed samples (a stall of the
    /// machine) shows only as the slide lagging the drive's hold
    /// (`motion::axis::contact::contact_in_gap`), too little at a slow strike, and made up by
    /// the drive's velocity loop in a gap longer than ~20 periods at any speed
    /// (`lab/tests/stall_at_contact.rs`); the measurement after it tells.
    pub fn felt_no_contact(&self) -> bool {
        ImpulseOutcome::from_code(self.outcome) == Some(ImpulseOutcome::Failed)
            && Reason::from_code(self.reason) == Some(Reason::NoContact)
    }
}

/// Where one impulse's time went, in motion's states.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[repr(C)]
pub struct ImpulseTimes {
    /// Stopped: turning the table to the strike's angle. On the fly: waiting for the part's
    /// angle with the slide outside its swept circle.
    pub aligning_s: f64,
    /// Moving the slide to the run-up's start.
    pub approach_s: f64,
    /// Run-up, contact (or push) and braking.
    pub strike_s: f64,
    /// Back to home or to the park position.
    pub retract_s: f64,
}
