//! Each daemon's periodic status.

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

use super::codes::AxisState;
use super::cycle::CyclePhaseTimes;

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
