//! The servo period's messages: the plant's sample, motion's drive command and the lockstep
//! acknowledgements.

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

/// One servo period's measurement, published by the plant (or a hardware bridge).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.SensorSample.v5")]
#[repr(C)]
pub struct SensorSample {
    /// Increments by one per servo period; never repeats within a plant's life.
    pub sequence: u64,
    /// Plant time at the moment of sampling.
    pub time_ns: u64,
    /// CLOCK_MONOTONIC when the sample was published (for latency accounting on this host).
    pub published_ns: u64,
    /// Slide tip position in encoder counts (see `axes.slide_encoder_resolution_m`).
    pub slide_encoder_counts: i64,
    /// Accumulated table angle in encoder counts (see `axes.table_encoder_counts_per_rev`).
    pub table_encoder_counts: i64,
    /// Radial probe runout reading of the part's edge, as the gauge shows it: a multiple of
    /// `axes.probe_resolution_m`, held at `axes.probe_range_min_m` / `_max_m` (a reading at a
    /// limit is the end stop, not a measurement: `cell_shared::probe`).
    pub probe_runout_m: f64,
    /// The force the slide drive applied, mean over the period before this sample (its
    /// own current measurement, with `DRIVE_FORCE_REPORTED`): motion's force and the
    /// drive's own velocity loop together.
    pub slide_drive_force_n: f64,
    /// Lockstep: the id of the last control request the plant has let through by this
    /// sample (0: none yet). Motion and the planner act on a request at the sample that lets
    /// it through, so it takes effect at the same simulated instant every time.
    pub last_released_request_id: u64,
    /// `DRIVE_ENABLED` (torque on), `DRIVE_FAULT` (the drive stopped the slide on its own),
    /// `DRIVE_FORCE_REPORTED` (`slide_drive_force_n` holds the applied force).
    pub drive_flags: u32,
    /// Lockstep: how many control requests the plant has let through (a wrapping count).
    pub released_requests: u32,
    /// The drive's status counter: the periods it has held a velocity set-point of its own
    /// instead of applying a fresh command (one missed, or `DRIVE_HOLD`), through the period
    /// before this sample (a wrapping count). Two samples' difference is how many of the
    /// periods between them the drive held, which their sequences alone do not show: a late
    /// command leaves the next sample one period on all the same.
    pub drive_held_periods: u32,
    pub _reserved: u32,
}

/// Motion's answer to one sensor sample: slide force and table velocity set-points.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.DriveCommand.v4")]
#[repr(C)]
pub struct DriveCommand {
    /// The `SensorSample::sequence` this command answers.
    pub answers_sequence: u64,
    pub slide_force_n: f64,
    /// The velocity motion's reference has this period: the drive holds it (with its own
    /// velocity loop) through a missing command instead of holding the force.
    pub slide_velocity_setpoint_m_per_s: f64,
    /// How far that hold may carry the slide: the drive brakes to stop at this position at
    /// the latest (a safely limited position: the approach's end, the strike's search limit,
    /// the stop's end), so a stalled motion never carries the slide into the part.
    pub slide_hold_limit_m: f64,
    /// ...braking at this deceleration (motion models the hold the same way, so after a gap
    /// its reference is where the drive took the slide).
    pub slide_hold_deceleration_m_per_s2: f64,
    pub table_velocity_rad_per_s: f64,
    /// `DRIVE_ENABLED` (torque on), `DRIVE_QUICK_STOP` (stop on your own), `DRIVE_HOLD` (hold
    /// the last set-point), or 0 (torque off).
    pub flags: u32,
    /// `MOTION_AT_REST`: nothing moves the axes (a lockstep plant may hold its clock).
    pub motion_flags: u32,
}

/// `DriveCommand::motion_flags`: motion stands still with no impulse in progress.
pub const MOTION_AT_REST: u32 = 1;

coded_enum!(
    /// Who sends a [`LockstepAck`].
    LockstepRole {
        Motion = 1 => "motion",
        Planner = 2 => "planner",
    }
);

/// `LockstepAck::answers_sequence` of the greeting a participant sends once its ports
/// exist: the plant waits for it before its first sample (none is lost to a late subscriber).
pub const LOCKSTEP_HELLO: u64 = u64::MAX;

/// A lockstep participant to the plant: "done with this sample" (the planner, after it has
/// published what the sample made it decide), or [`LOCKSTEP_HELLO`]. The plant steps on
/// only when every participant present has answered (motion answers with its drive
/// command).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.LockstepAck.v1")]
#[repr(C)]
pub struct LockstepAck {
    pub answers_sequence: u64,
    /// [`LockstepRole`] code.
    pub role: u32,
    /// `PLANNER_IDLE`: no cycle in progress.
    pub flags: u32,
    /// The sender's process id: a greeting from a new process (a restarted participant)
    /// cannot answer the sample already out, which it never received.
    pub process_id: u64,
}

/// `LockstepAck::flags`: the planner has no cycle in progress.
pub const PLANNER_IDLE: u32 = 1;
