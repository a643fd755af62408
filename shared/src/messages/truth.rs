//! The simulator's ground truth: what really happened, for tests and records.

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

/// Simulation-only truth: what a test or the supervisor may compare against. Never used
/// by motion or the planner.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.GroundTruth.v6")]
#[repr(C)]
pub struct GroundTruth {
    pub time_ns: u64,
    pub sequence: u64,
    /// Part centre in the world frame (origin on the table axis, +x along the slide's push):
    /// the centre of its edge's least-squares circle (ISO 12181's reference), which a
    /// centred part has on the axis.
    pub part_x_m: f64,
    pub part_y_m: f64,
    /// The part's roundness: peak-to-valley of its edge about that circle.
    pub part_roundness_m: f64,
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
