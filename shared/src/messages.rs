//! Message payloads exchanged over iceoryx2. SI units everywhere; the unit is in each
//! field's name. Enumerations travel as `u32` codes (a foreign process may write any bit
//! pattern, so every receiver decodes with `from_code` and refuses unknown values).

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

/// Declares a `u32`-coded enumeration with a human description per variant.
macro_rules! coded_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:literal => $text:literal,)+ }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name { $($(#[$vmeta])* $variant = $code,)+ }

        impl $name {
            pub const ALL: &'static [$name] = &[$($name::$variant,)+];
            /// [`Self::describe`] of each of [`Self::ALL`].
            pub const DESCRIPTIONS: &'static [&'static str] = &[$($text,)+];
            pub fn code(self) -> u32 { self as u32 }
            pub fn from_code(code: u32) -> Option<Self> {
                match code { $($code => Some($name::$variant),)+ _ => None }
            }
            /// What the value means, for operators.
            pub fn describe(self) -> &'static str {
                match self { $($name::$variant => $text,)+ }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.describe())
            }
        }
    };
}

coded_enum!(
    /// State of the slide axis state machine in `motion` (PLCopen-like).
    AxisState {
        Disabled = 0 => "disabled",
        Standstill = 1 => "standstill",
        Aligning = 2 => "aligning",
        Approach = 3 => "approach",
        Strike = 4 => "strike",
        Brake = 5 => "brake",
        Retract = 6 => "retract",
        Stopping = 7 => "stopping",
        ErrorStop = 8 => "error-stop",
        /// Creeping the part along in sustained contact (the slow-push fallback).
        Push = 9 => "push",
        /// On the fly: the slide waits outside the part's swept circle, the table turning,
        /// for the moment a run-up meets the part at the strike's angle.
        AwaitingAngle = 10 => "awaiting angle",
        /// Driving through the contact at a constant velocity to a planned position (the
        /// paper's baseline).
        Drive = 11 => "drive",
    }
);

coded_enum!(
    /// Why motion refused a command or faulted. Sent back to whoever asked.
    Reason {
        None = 0 => "no fault",
        NotFinite = 1 => "a value is NaN or infinite",
        VelocityNotPositive = 2 => "strike velocity must be above zero",
        VelocityAboveLimit = 3 => "strike velocity is above the slide's velocity limit",
        ContactOutOfTravel = 4 => "expected contact position is outside the slide's usable travel",
        NoActiveCycle = 5 => "no cycle is active (start one first)",
        WrongCycle = 6 => "command belongs to another cycle",
        Busy = 7 => "the axis is busy with another impulse",
        NoContact = 8 => "the tip met no part within the search distance",
        Aborted = 9 => "aborted by request",
        SensorTimeout = 10 => "sensor samples stopped",
        SoftLimit = 11 => "slide reached a soft travel limit",
        InErrorStop = 12 => "axis is in error-stop (reset it first)",
        Duplicate = 13 => "command was already received",
        UnknownCode = 14 => "message carries an unknown code",
        AlignTimeout = 15 => "table did not reach the commanded angle in time",
        DriveDisabled = 16 => "the drive took torque off while motion held the axis",
        Stale = 17 => "the command was planned from a measurement too old to trust",
        VelocityBelowMinimum = 18 => "strike velocity is below the slowest strike the slide delivers (push instead)",
        PushOutOfRange = 19 => "push velocity or distance is outside what motion allows for a push",
        EncoderFault = 20 => "an encoder reading jumped further than the axis can move (encoder or cable fault)",
        SensorStreamFault = 21 => "sensor samples keep arriving out of sequence or with time stamps inconsistent with their sequence",
        Overspeed = 22 => "the slide moved faster than its velocity limit allows (overspeed)",
        FollowingError = 23 => "the slide is further from its reference than the following-error bound",
        DriveFault = 24 => "the drive stopped the slide on its own: its command watchdog fired (motion stalled)",
        TableVelocityAboveLimit = 25 => "the strike's table velocity is above the table's velocity limit",
        ParkInsideSweep = 26 => "the park position is not outside the part's swept circle by the park clearance, or is outside the slide's travel",
        DriveOutOfRange = 27 => "drive distance is not above zero, or the table is turning (a drive needs the table still)",
        DriveStatusFault = 28 => "the drive reported holding more periods than have passed since the last sample (its status is corrupt)",
    }
);

coded_enum!(
    /// Outcome of one impulse command.
    ImpulseOutcome {
        Completed = 0 => "completed",
        Refused = 1 => "refused",
        Failed = 2 => "failed",
    }
);

coded_enum!(
    /// How an impulse moves the part.
    ImpulseMode {
        /// Strike at a velocity and let the part slide free (the paper's method).
        Strike = 0 => "strike",
        /// Creep into the part and push it a distance in sustained contact: for residuals
        /// below what the slowest strike would move.
        Push = 1 => "push",
        /// Drive at a constant velocity through the contact to a planned position, then
        /// stop; the part slides on (the paper's "position planning actuation at constant
        /// velocity", its baseline).
        Drive = 2 => "drive",
    }
);

coded_enum!(
    /// Requests the supervisor sends on the control service.
    ControlKind {
        StartCycle = 1 => "start cycle",
        Abort = 2 => "abort",
        Reset = 3 => "reset",
        Shutdown = 4 => "shutdown",
        /// Simulator only: the operator places a new part (`part_offset_m`, `part_angle_rad`).
        PlacePart = 5 => "place a part",
    }
);

coded_enum!(
    /// How the planner chooses each strike's velocity.
    Strategy {
        /// Every strike at one fixed velocity, braking on contact.
        Constant = 0 => "constant",
        /// Energy balance including the slide/part mass ratio (paper eq. 13).
        EnergyEq13 = 1 => "energy-eq13",
        /// Energy balance for an infinitely heavy slide (paper eq. 15).
        EnergyEq15 = 2 => "energy-eq15",
        /// Energy balance with friction and restitution identified from every strike, and
        /// Stribeck/viscous friction in the free-slide distance.
        Adaptive = 3 => "adaptive",
        /// The paper's baseline: drive at one fixed velocity to where the part would be
        /// centred, through the contact, and stop there (stopped table).
        PositionConstant = 4 => "position-constant",
    }
);

impl Strategy {
    /// A strategy's name in TOML and on the command line is its description (`energy-eq13`).
    pub const NAMES: &'static [&'static str] = Strategy::DESCRIPTIONS;
}

impl core::str::FromStr for Strategy {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        Strategy::ALL.iter().copied().find(|s| s.describe() == text).ok_or_else(|| {
            let names: Vec<String> = Strategy::ALL.iter().map(|s| format!("`{s}`")).collect();
            format!("unknown variant `{text}`, expected one of {}", names.join(", "))
        })
    }
}

impl Serialize for Strategy {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.describe())
    }
}

impl<'de> serde::Deserialize<'de> for Strategy {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

coded_enum!(
    /// Where the planner is in a cycle.
    PlannerPhase {
        Idle = 0 => "idle",
        Measuring = 1 => "measuring",
        Striking = 2 => "striking",
    }
);

coded_enum!(
    /// Kinds of events on the cycle-event stream.
    CycleEventKind {
        Accepted = 0 => "accepted",
        Rejected = 1 => "rejected",
        Measured = 2 => "measured",
        Strike = 3 => "strike",
        Done = 4 => "done",
    }
);

coded_enum!(
    /// Why a cycle ended.
    CycleEnd {
        None = 0 => "still running",
        Converged = 1 => "offset inside tolerance",
        StrikeLimit = 2 => "strike limit reached",
        Aborted = 3 => "aborted",
        MotionFault = 4 => "motion refused or failed a strike",
        BadMeasurement = 5 => "offset measurement failed",
        Busy = 6 => "a cycle is already running",
        InvalidRequest = 7 => "start request has a value outside the allowed range",
        Timeout = 8 => "motion did not report the strike in time",
        PartStuck = 9 => "the part does not move when struck",
        PartLost = 10 => "the part left the measurable range",
        ProbeFrozen = 11 => "the probe reading froze (sensor fault): no offset can be measured",
        MotionErrorStop = 12 => "motion is latched in error-stop: run `supervisor reset` first",
        MotionSilent = 13 => "motion stopped reporting its status (dead or stalled)",
        ProbeOutOfRange = 14 => "the part's runout exceeds the probe's range (axes.probe_range_min_m to axes.probe_range_max_m) on too much of the revolution: the offset is beyond what the probe can measure",
    }
);

coded_enum!(
    /// What plant-sim did with a place-part request (`PlantStatus::last_place_result`).
    PlaceResult {
        Placed = 0 => "placed",
        NotFinite = 1 => "the offset or angle is NaN or infinite",
        OutOfReach = 2 => "the offset is negative or beyond the slide's reach from home",
        TipOverlap = 3 => "the part would overlap the slide's tip where the tip is now (retract the slide first: `supervisor reset` after an error-stop)",
        TipInPath = 4 => "the turning table would carry the part into the slide's tip where the tip is now (retract the slide first: `supervisor reset` after an error-stop)",
        BadBody = 5 => "the part's mass or radius is outside what the simulator models (plant.part_mass_kg and plant.part_radius_m's ranges, and a contact its sub-steps resolve)",
    }
);

/// `DriveCommand::flags` and `SensorSample::drive_flags` bit: slide drive enabled (torque on).
pub const DRIVE_ENABLED: u32 = 1;
/// `DriveCommand::flags` bit: the drive brakes the slide to rest on its own encoder, then
/// takes torque off (motion has no valid feedback to do it itself).
pub const DRIVE_QUICK_STOP: u32 = 2;
/// `DriveCommand::flags` bit: motion has no valid sample to answer (a refused one): the drive
/// holds the last velocity set-point, as through a missed command (motion is alive: its
/// watchdog does not count it; motion's own stream-fault limit bounds the hold).
pub const DRIVE_HOLD: u32 = 8;
/// `SensorSample::drive_flags` bit: the drive's command watchdog fired and it stopped the
/// slide on its own; latched until motion commands torque off at rest.
pub const DRIVE_FAULT: u32 = 4;
/// Sensor sample: `slide_drive_force_n` is the force the drive applied over the period.
pub const DRIVE_FORCE_REPORTED: u32 = 16;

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

/// Where a cycle's plant time went so far. The five add up to the cycle's time but for the
/// messages' own delays (a few periods).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize)]
#[repr(C)]
pub struct CyclePhaseTimes {
    /// Collecting probe runout for an offset estimate.
    pub measuring_s: f64,
    /// Waiting for a struck part to come to rest before measuring.
    pub settling_s: f64,
    /// Stopped: the table turning to the strike's angle; on the fly: waiting for the part to
    /// come round to it.
    pub awaiting_angle_s: f64,
    /// The slide's move to the run-up's start.
    pub approach_s: f64,
    /// Run-up, contact, braking and the retract.
    pub striking_s: f64,
}

impl CyclePhaseTimes {
    pub fn total_s(&self) -> f64 {
        self.measuring_s + self.settling_s + self.awaiting_angle_s + self.approach_s + self.striking_s
    }

    /// Adds what motion measured of one impulse.
    pub fn add_impulse(&mut self, t: &ImpulseTimes) {
        self.awaiting_angle_s += t.aligning_s;
        self.approach_s += t.approach_s;
        self.striking_s += t.strike_s + t.retract_s;
    }
}

/// A request from a supervisor CLI. Broadcast to motion and planner.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.ControlRequest.v3")]
#[repr(C)]
pub struct ControlRequest {
    /// Unique per request; also the cycle id of a start request.
    pub request_id: u64,
    /// [`ControlKind`] code.
    pub kind: u32,
    /// [`Strategy`] code (start only).
    pub strategy: u32,
    pub tolerance_m: f64,
    pub constant_velocity_m_per_s: f64,
    pub max_strikes: u32,
    pub _reserved: u32,
    /// Place-part only: offset from the table axis and its direction in the table frame.
    pub part_offset_m: f64,
    pub part_angle_rad: f64,
    /// Place-part only: the new part's mass and radius (0: the same as the part it replaces).
    pub part_mass_kg: f64,
    pub part_radius_m: f64,
}

/// Motion's periodic status.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.MotionStatus.v5")]
#[repr(C)]
pub struct MotionStatus {
    pub process_id: u32,
    /// [`AxisState`] code.
    pub state: u32,
    /// [`Reason`] of the last fault or refusal.
    pub last_reason: u32,
    /// 1 when the servo thread runs with real-time scheduling (SCHED_FIFO).
    pub realtime: u32,
    /// `RT_*` bits of the real-time set-up steps that failed.
    pub realtime_missing: u32,
    /// [`Reason`] of the outcome of the last control request (0 when accepted).
    pub last_request_result: u32,
    pub active_cycle_id: u64,
    pub last_handled_request_id: u64,
    /// `request_id` of the newest abort (or shutdown) handled (0: none yet): motion follows
    /// no cycle asked for before it (`cell_shared::request_order`).
    pub aborts_through_request_id: u64,
    pub periods: u64,
    pub missed_periods: u64,
    pub overruns: u64,
    /// Sensor samples refused (repeated, out of order, inconsistent time, encoder jump):
    /// answered with the previous command, never acted on.
    pub rejected_samples: u64,
    pub slide_position_m: f64,
    pub slide_velocity_m_per_s: f64,
    pub table_angle_rad: f64,
    pub table_velocity_rad_per_s: f64,
    /// 1 when both axes are at rest by motion's measurement: in a state that moves
    /// nothing, the slide still, the table stopped where it is meant to stop (error-stop,
    /// torque off, standstill after an abort) or turning at its idle speed (error-stop is
    /// not rest until they have stopped).
    pub axes_settled: u32,
    /// 1 when the turning part cannot come round into the tip: the table still, or the
    /// slide behind the line outside the part's swept circle (the state says whether the
    /// slide itself goes to the part).
    pub out_of_the_parts_way: u32,
    pub last_sample_time_ns: u64,
    /// Wake-up lateness (sample published → motion awake) percentiles.
    pub wake_p50_ns: u64,
    pub wake_p99_ns: u64,
    pub wake_p999_ns: u64,
    pub wake_max_ns: u64,
    /// Sample published → drive command sent.
    pub latency_p50_ns: u64,
    pub latency_p99_ns: u64,
    pub latency_p999_ns: u64,
    pub latency_max_ns: u64,
    /// Messages of this kind its publisher has sent, this one included (1 for the first;
    /// from 1 again after a restart): a reader's gap in it is messages it lost.
    pub published: u64,
}

impl MotionStatus {
    /// Nothing brings the tip and the part together any more (what `supervisor abort`
    /// waits for): the slide stands still, goes home or is disabled, and the turning part
    /// cannot come round into it; or an error-stop has brought the axes to rest (a slide
    /// still braking in an error-stop may yet reach the part).
    pub fn moves_toward_nothing(&self) -> bool {
        match AxisState::from_code(self.state) {
            Some(AxisState::Standstill | AxisState::Retract | AxisState::Disabled) => {
                self.out_of_the_parts_way != 0
            }
            Some(AxisState::ErrorStop) => self.axes_settled != 0,
            _ => false,
        }
    }
}

/// `MotionStatus::realtime_missing`: SCHED_FIFO could not be set.
pub const RT_NO_FIFO: u32 = 1;
/// `MotionStatus::realtime_missing`: memory could not be locked.
pub const RT_NO_MEMLOCK: u32 = 2;
/// `MotionStatus::realtime_missing`: CPU pinning was asked for and failed.
pub const RT_NO_PIN: u32 = 4;

/// Planner's periodic status.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.PlannerStatus.v3")]
#[repr(C)]
pub struct PlannerStatus {
    pub process_id: u32,
    /// [`PlannerPhase`] code.
    pub phase: u32,
    pub cycle_id: u64,
    pub strikes: u32,
    /// [`Strategy`] of the current or last cycle.
    pub strategy: u32,
    pub last_offset_m: f64,
    /// `planner.mode` code (`PlannerMode::code`).
    pub mode: u32,
    pub _reserved: u32,
    /// Plant time since the current (or last) cycle was accepted.
    pub cycle_time_s: f64,
    /// Where it went.
    pub phase_times: CyclePhaseTimes,
    /// `request_id` of the newest abort (or shutdown) handled (0: none yet): no cycle
    /// asked for before it runs from then on. Published at once after handling it.
    pub aborts_through_request_id: u64,
    /// The cycle that abort stopped (0: none was running).
    pub aborted_cycle_id: u64,
    /// Messages of this kind its publisher has sent, this one included (1 for the first;
    /// from 1 again after a restart): a reader's gap in it is messages it lost.
    pub published: u64,
}

/// Plant simulator's periodic status.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.PlantStatus.v5")]
#[repr(C)]
pub struct PlantStatus {
    pub process_id: u32,
    /// 1 lockstep, 0 realtime.
    pub lockstep: u32,
    /// `TRUTH_*` bits of the current simulated state (watchdog, hard stop, slipping part).
    pub flags: u32,
    pub _reserved: u32,
    pub time_ns: u64,
    pub periods: u64,
    /// Periods that ended without a drive command for the sample before.
    pub late_commands: u64,
    pub strikes: u64,
    /// Times the plant itself stalled (woke a period or more late) and the periods those
    /// stalls covered: simulated on the drive's own fault reaction, never replayed.
    pub stalls: u64,
    pub stalled_periods: u64,
    /// `request_id` of the last place-part request handled (0: none yet); published at
    /// once after handling it, so the asking CLI learns the answer without waiting.
    pub last_place_request_id: u64,
    /// [`PlaceResult`] code of that request.
    pub last_place_result: u32,
    pub _reserved_place: u32,
    /// Messages of this kind its publisher has sent, this one included (1 for the first;
    /// from 1 again after a restart): a reader's gap in it is messages it lost.
    pub published: u64,
}

coded_enum!(
    /// How the recorder's last cycle record went (`RecorderStatus::last_record_result`).
    RecordResult {
        None = 0 => "no record yet",
        Written = 1 => "written",
        /// The cycle ended without its end being seen (the planner lost it, or the recorder
        /// was stopped while recording): written as the record of a lost cycle.
        Lost = 2 => "written as a lost cycle",
        /// It could not be written (full disk, no permission): see the recorder's log.
        Failed = 3 => "could not be written",
        /// Written, but its recording was dropped (the disk filled while recording, or the
        /// file could not be made): its summary.json says why.
        WrittenWithoutRecording = 4 => "written without its recording (the disk filled, or the file could not be made)",
    }
);

/// The recorder's periodic status (and one at once after each record it writes).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.RecorderStatus.v2")]
#[repr(C)]
pub struct RecorderStatus {
    pub process_id: u32,
    /// 1 while a cycle is being recorded.
    pub recording: u32,
    /// The cycle being recorded (0: none).
    pub recording_cycle_id: u64,
    /// The cycle of the last record written (0: none yet).
    pub last_record_cycle_id: u64,
    /// [`RecordResult`] code of it.
    pub last_record_result: u32,
    /// Cycle records in `supervisor.runs_dir` after the retention rule ran.
    pub records_kept: u32,
    pub records_bytes: u64,
    /// Records the retention rule removed since the recorder started.
    pub records_removed: u64,
    /// Messages of this kind its publisher has sent, this one included (1 for the first;
    /// from 1 again after a restart): a reader's gap in it is messages it lost.
    pub published: u64,
}

/// Simulation-only truth: what a test or the supervisor may compare against. Never used
/// by motion or the planner.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.GroundTruth.v5")]
#[repr(C)]
pub struct GroundTruth {
    pub time_ns: u64,
    pub sequence: u64,
    /// Part centre in the world frame (origin on the table axis, +x along the slide's push).
    pub part_x_m: f64,
    pub part_y_m: f64,
    pub part_speed_m_per_s: f64,
    /// Part orientation and spin in the world frame.
    pub part_angle_rad: f64,
    pub part_spin_rad_per_s: f64,
    pub slide_position_m: f64,
    pub slide_velocity_m_per_s: f64,
    pub table_angle_rad: f64,
    pub table_velocity_rad_per_s: f64,
    pub contact_force_n: f64,
    /// Number of tip/part contacts so far.
    pub contacts: u64,
    /// Duration and peak force of the last completed contact.
    pub last_contact_duration_s: f64,
    pub last_contact_peak_force_n: f64,
    /// Slide velocity when the last contact began and when it ended.
    pub last_contact_slide_velocity_before_m_per_s: f64,
    pub last_contact_slide_velocity_after_m_per_s: f64,
    /// Friction multiplier and restitution drawn for the current strike (scatter).
    pub friction_scale: f64,
    pub restitution: f64,
    /// Fastest the slide has moved since the plant started (every sub-step counts).
    pub peak_slide_speed_m_per_s: f64,
    /// Fastest the slide has moved since the previous published sample (every sub-step,
    /// through a real-time stall's gap too): a reader's window maximum from these is exact.
    pub recent_peak_slide_speed_m_per_s: f64,
    /// Times the slide has run into a travel hard stop.
    pub hard_stop_hits: u64,
    /// `TRUTH_*` bits.
    pub flags: u32,
    pub _reserved: u32,
}

/// `GroundTruth::flags`: the drive's command watchdog fired (quick stop, then torque off).
pub const TRUTH_WATCHDOG_TRIPPED: u32 = 1;
/// `GroundTruth::flags`: the slide is against a travel hard stop.
pub const TRUTH_HARD_STOP: u32 = 2;
/// `GroundTruth::flags`: the part slips on the table with no tip contact (placed too far out
/// for the table speed, or the table accelerates too hard).
pub const TRUTH_PART_SLIPPING_UNPUSHED: u32 = 4;
/// `GroundTruth::flags`: the part's edge has left the probe's reach / the table.
pub const TRUTH_PART_LOST: u32 = 8;

impl GroundTruth {
    pub fn offset_m(&self) -> f64 {
        self.part_x_m.hypot(self.part_y_m)
    }
}

/// The cycle's story, as the planner tells it: one event per step.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.CycleEvent.v7")]
#[repr(C)]
pub struct CycleEvent {
    pub cycle_id: u64,
    /// [`CycleEventKind`] code.
    pub kind: u32,
    pub strike_number: u32,
    /// [`Strategy`] code.
    pub strategy: u32,
    /// [`CycleEnd`] code (for `Done` and `Rejected`).
    pub end: u32,
    /// [`Reason`] code motion gave, if any.
    pub motion_reason: u32,
    pub max_strikes: u32,
    /// [`ImpulseMode`] code of the strike (for `Strike`).
    pub mode: u32,
    /// `planner.mode` code (`PlannerMode::code`).
    pub planner_mode: u32,
    /// Offset measured before this strike (or the measurement itself for `Measured`).
    pub offset_before_m: f64,
    pub offset_phase_rad: f64,
    /// Offset measured after this strike.
    pub offset_after_m: f64,
    pub commanded_velocity_m_per_s: f64,
    pub velocity_before_contact_m_per_s: f64,
    pub velocity_after_contact_m_per_s: f64,
    pub tolerance_m: f64,
    pub plant_time_ns: u64,
    /// The planner's friction coefficient (μk) and restitution after this strike.
    pub friction_estimate: f64,
    pub restitution_estimate: f64,
    /// Strike: the slide's effective mass in the contact as the identifier now believes it
    /// (the part's momentum over the velocity the slide lost): the slide's own mass for a
    /// free slide, heavier as its drive's loop holds it (`axes.slide_servo_gain_n_s_per_m`).
    pub slide_mass_estimate_kg: f64,
    /// Strike: the part's mass as the identifier now believes it (from the mass ratio).
    pub part_mass_estimate_kg: f64,
    /// The table's velocity at the strike (for `Strike`; 0: stopped).
    pub table_velocity_rad_per_s: f64,
    /// Plant time since the cycle was accepted, and where it went (for `Done`, and so far
    /// for the others).
    pub cycle_time_s: f64,
    pub phase_times: CyclePhaseTimes,
    /// Messages of this kind its publisher has sent, this one included (1 for the first;
    /// from 1 again after a restart): a reader's gap in it is messages it lost.
    pub published: u64,
}

impl CycleEvent {
    pub fn event_kind(&self) -> Option<CycleEventKind> {
        CycleEventKind::from_code(self.kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The README names payload types by their pinned type names: each it names is current.
    #[test]
    fn the_readme_names_the_current_payload_types() {
        use iceoryx2::prelude::ZeroCopySend;
        // SAFETY: `type_name` returns the pinned name the derive was given; nothing else.
        let current: [&str; 12] = unsafe {
            [
                SensorSample::type_name(),
                DriveCommand::type_name(),
                LockstepAck::type_name(),
                ImpulseCommand::type_name(),
                ImpulseReport::type_name(),
                ControlRequest::type_name(),
                MotionStatus::type_name(),
                PlannerStatus::type_name(),
                PlantStatus::type_name(),
                GroundTruth::type_name(),
                CycleEvent::type_name(),
                RecorderStatus::type_name(),
            ]
        };
        let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
        let named: Vec<&str> = readme
            .match_indices("cell.")
            .filter_map(|(at, _)| {
                let rest = &readme[at..];
                let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '.')).unwrap_or(rest.len());
                let name = rest[..end].trim_end_matches('.');
                let versioned = name.rsplit('.').next().is_some_and(|v| v.starts_with('v') && v.len() > 1);
                (name.matches('.').count() == 2 && versioned).then_some(name)
            })
            .collect();
        assert!(!named.is_empty(), "the README names no payload type");
        for name in named {
            assert!(current.contains(&name), "the README names {name}, which is not a current payload type");
        }
    }

    #[test]
    fn strategy_names_parse_back_and_unknown_names_are_refused() {
        for &s in Strategy::ALL {
            assert_eq!(s.to_string().parse::<Strategy>(), Ok(s));
        }
        let err = "energy".parse::<Strategy>().unwrap_err();
        assert!(err.contains("`energy`") && err.contains("`energy-eq15`"), "{err}");
    }
}
