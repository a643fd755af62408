//! The operator's control requests.

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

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
