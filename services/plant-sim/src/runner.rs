//! One period of the plant-sim daemon, free of IPC: the sample to publish (through the
//! stream-fault injector), the drive command that answered it or its absence, the periods a
//! real-time stall skipped, place-part requests, and the status to publish. `main.rs` moves
//! the messages and does the waiting.

use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::messages::{
    ControlKind, ControlRequest, GroundTruth, PlaceResult, PlantStatus, SensorSample, TRUTH_HARD_STOP,
    TRUTH_PART_LOST, TRUTH_PART_SLIPPING_UNPUSHED, TRUTH_WATCHDOG_TRIPPED,
};
use cell_shared::services::STATUS_EVERY_PERIODS;

use crate::stream_fault::StreamFaultInjector;
use crate::{Placement, Plant, PlantInputs};

/// A slide slower than this counts as still.
const STILL_M_PER_S: f64 = 1e-7;

/// The real-time clock's ticks: absolute deadlines one period apart.
pub struct Pacer {
    period_ns: u64,
    next_tick_ns: u64,
}

impl Pacer {
    pub fn new(period_ns: u64, now_ns: u64) -> Self {
        Self { period_ns, next_tick_ns: now_ns }
    }

    /// The deadline that ends the current period.
    pub fn next_tick_ns(&mut self) -> u64 {
        self.next_tick_ns += self.period_ns;
        self.next_tick_ns
    }

    /// Whole periods `now_ns` is past the last deadline: the periods this process overslept.
    /// The ticks move on past them, so they are not made up for later.
    pub fn overslept(&mut self, now_ns: u64) -> u64 {
        let behind = now_ns.saturating_sub(self.next_tick_ns) / self.period_ns;
        self.next_tick_ns += behind * self.period_ns;
        behind
    }
}

/// Stalls of this process in real time (it woke a whole period or more late).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Stalls {
    pub episodes: u64,
    pub periods: u64,
}

impl Stalls {
    fn count(&mut self, periods: u64) {
        self.episodes += 1;
        self.periods += periods;
        if periods >= 10 {
            tracing::warn!(
                periods,
                "plant-sim stalled: the drive ran its own fault reaction through the gap"
            );
        }
    }
}

pub struct Runner {
    plant: Plant,
    faults: StreamFaultInjector,
    published: [SensorSample; 2],
    process_id: u32,
    lockstep: bool,
    watchdog_periods: u32,
    /// Sequence of the sample this period answers to.
    sequence: u64,
    late_commands: u64,
    stalls: Stalls,
    /// The last place-part request handled and its result, reported in status.
    place: (u64, PlaceResult),
    status_asked: bool,
    /// `TRUTH_*` bits as last logged.
    flags: u32,
}

impl Runner {
    pub fn new(config: &CellConfig, process_id: u32) -> Self {
        let plant = Plant::new(config);
        let flags = plant.ground_truth().flags;
        Self {
            plant,
            faults: StreamFaultInjector::new(config),
            published: [SensorSample::default(); 2],
            process_id,
            lockstep: config.cell.clock == ClockMode::Lockstep,
            watchdog_periods: config.plant.watchdog_periods,
            sequence: 0,
            late_commands: 0,
            stalls: Stalls::default(),
            place: (0, PlaceResult::Placed),
            status_asked: false,
            flags,
        }
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    pub fn late_commands(&self) -> u64 {
        self.late_commands
    }

    pub fn stalls(&self) -> Stalls {
        self.stalls
    }

    /// A control request: only place-part concerns the simulator.
    pub fn on_control(&mut self, request: &ControlRequest) {
        if ControlKind::from_code(request.kind) == Some(ControlKind::PlacePart) {
            self.place = (request.request_id, self.place_part(request));
            self.status_asked = true; // the asking CLI waits for this answer
        }
    }

    /// Puts a new part down if the plant allows it (see [`Plant::place_part`]); logs the outcome.
    fn place_part(&mut self, request: &ControlRequest) -> PlaceResult {
        // 0 keeps the mass or radius of the part on the table; any other value is checked.
        let given = |v: f64| (v != 0.0).then_some(v);
        let placement = Placement {
            offset_m: request.part_offset_m,
            angle_rad: request.part_angle_rad,
            mass_kg: given(request.part_mass_kg),
            radius_m: given(request.part_radius_m),
        };
        let result = self.plant.place_part(&placement);
        let (offset_m, angle_rad) = (placement.offset_m, placement.angle_rad);
        let (mass_kg, radius_m) = (request.part_mass_kg, request.part_radius_m);
        if result == PlaceResult::Placed {
            tracing::info!(offset_mm = offset_m * 1e3, angle_rad, mass_kg, radius_m, "a new part was placed");
        } else {
            tracing::warn!(offset_m, angle_rad, mass_kg, radius_m, "place-part refused: {result}");
        }
        result
    }

    /// Whether nothing moves but the table: the slide still, the part resting on the table
    /// (a lockstep plant holds its clock only then, so a held cell shows a world at rest).
    pub fn world_still(&self) -> bool {
        self.plant.part_stuck() && self.plant.ground_truth().slide_velocity_m_per_s.abs() < STILL_M_PER_S
    }

    /// The sequence of the sample the next period publishes.
    pub fn next_sequence(&self) -> u64 {
        self.plant.ground_truth().sequence
    }

    /// Starts a period: the plant's sample, carrying the count of control requests let
    /// through so far and the last one's id (lockstep), and stamped by `clock` once taken, as the sensor chain
    /// delivers it (one or two samples); the first is the one whose answer is awaited.
    pub fn begin_period(&mut self, released: (u32, u64), clock: impl FnOnce() -> u64) -> &[SensorSample] {
        let mut sample = self.plant.sample();
        (sample.released_requests, sample.last_released_request_id) = released;
        sample.published_ns = clock();
        self.sequence = sample.sequence;
        let count = self.faults.apply(sample, &mut self.published);
        &self.published[..count]
    }

    /// The sequence a drive command must answer to count in this period.
    pub fn awaited_sequence(&self) -> u64 {
        self.sequence
    }

    /// The simulation's truth for this period (resets the peak speed since the last one).
    pub fn publish_ground_truth(&mut self) -> GroundTruth {
        self.plant.publish_ground_truth()
    }

    /// Steps the plant on the drive command that answered this period's sample (`None`: it
    /// came too late or not at all).
    pub fn apply_answer(&mut self, answer: Option<&PlantInputs>) {
        if answer.is_none() {
            self.late_commands += 1;
        }
        self.plant.step_period(answer);
    }

    /// Runs the `overslept` periods a stall of this process skipped. A real plant does not
    /// pause: those periods happened all the same, with no command reaching the drive
    /// (nobody had a sample to answer), so the drive's own fault reaction runs through them;
    /// they are never replayed later on stale commands.
    pub fn run_through_stall(&mut self, overslept: u64) {
        if overslept == 0 {
            return;
        }
        for _ in 0..overslept {
            self.plant.step_period(None);
        }
        self.stalls.count(overslept);
    }

    /// Ends the period: logs what changed in the simulated world; returns the status to
    /// publish, if one is due.
    pub fn end_period(&mut self) -> Option<PlantStatus> {
        let now = self.plant.ground_truth().flags;
        if now != self.flags {
            report_flag_changes(self.flags, now, self.watchdog_periods);
            self.flags = now;
        }
        let due =
            std::mem::take(&mut self.status_asked) || self.sequence.is_multiple_of(STATUS_EVERY_PERIODS);
        due.then(|| self.status())
    }

    /// The status as of now.
    pub fn status(&self) -> PlantStatus {
        PlantStatus {
            process_id: self.process_id,
            lockstep: self.lockstep as u32,
            flags: self.flags,
            _reserved: 0,
            time_ns: self.plant.time_ns(),
            periods: self.sequence,
            late_commands: self.late_commands,
            strikes: self.plant.contacts(),
            stalls: self.stalls.episodes,
            stalled_periods: self.stalls.periods,
            last_place_request_id: self.place.0,
            last_place_result: self.place.1.code(),
            _reserved_place: 0,
            published: 0, // the publisher numbers it
        }
    }
}

/// Logs what changed in the simulated world's condition (never in a hot path: only on change).
fn report_flag_changes(before: u32, now: u32, watchdog_periods: u32) {
    let rose = |bit: u32| now & bit != 0 && before & bit == 0;
    let fell = |bit: u32| now & bit == 0 && before & bit != 0;
    if rose(TRUTH_WATCHDOG_TRIPPED) {
        tracing::warn!(
            periods = watchdog_periods,
            "drive watchdog: no drive command, quick stop then torque off"
        );
    }
    if fell(TRUTH_WATCHDOG_TRIPPED) {
        tracing::info!("drive watchdog: fault acknowledged by motion (torque off at rest)");
    }
    if rose(TRUTH_HARD_STOP) {
        tracing::error!("slide hit a travel hard stop");
    }
    if rose(TRUTH_PART_SLIPPING_UNPUSHED) {
        tracing::warn!("part slips on the table without being pushed (too far out for the table speed?)");
    }
    if rose(TRUTH_PART_LOST) {
        tracing::error!("part is beyond the probe's reach");
    }
}

#[cfg(test)]
mod tests;
