//! The codes that travel as `u32`: states, outcomes, reasons, strategies and the drive's
//! status flags.

use serde::Serialize;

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
        FormOutOfTolerance = 15 => "the part is out of round by more than part.roundness_tolerance_m",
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
