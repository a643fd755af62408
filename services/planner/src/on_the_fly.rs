//! A strike on the turning table, planned: the aim for the curved path ([`crate::aim`])
//! realised through the strike's contact ([`StrikeGeometry`]): where the table brings the
//! part's centre to the slide's line, and the slide velocity that gives the part its speed
//! while it moves along the contact normal.

use cell_shared::messages::Strategy;
use nalgebra::Vector2;

use crate::aim::{aim, uncompensated, Aim};
use crate::strategy::part_velocity_for_distance;
use crate::strike_geometry::StrikeGeometry;
use cell_models::strike_model::StrikeModel;

/// What a strike on the fly needs from the cell's belief.
#[derive(Debug, Clone, Copy)]
pub struct FlyingStrikeRequest<'a> {
    pub strategy: Strategy,
    pub model: &'a StrikeModel,
    /// The part's centre in the table frame.
    pub part_m: Vector2<f64>,
    pub part_radius_m: f64,
    pub table_rad_per_s: f64,
    /// The `constant` strategy's slide velocity.
    pub constant_velocity_m_per_s: f64,
    /// How far the part leaves turned from the strike's direction (see
    /// [`crate::deflection`]): the aim plans the slide it will take, the strike is turned
    /// back by as much.
    pub deflection_rad: f64,
}

/// The planned strike.
#[derive(Debug, Clone, Copy)]
pub struct FlyingStrike {
    pub slide_velocity_m_per_s: f64,
    pub geometry: StrikeGeometry,
    pub aim: Aim,
}

impl FlyingStrike {
    /// Aimed for the curved path (`compensated`), or straight at the axis as on a still
    /// table (for comparison).
    pub fn plan(r: &FlyingStrikeRequest, compensated: bool) -> Self {
        let (d, omega) = (r.part_m.norm(), r.table_rad_per_s);
        let velocity_for = |distance_m: f64, offset_rad: f64| {
            let g = StrikeGeometry::for_direction(d, r.part_radius_m, omega, offset_rad);
            let (v, limited) = slide_velocity(r, distance_m, &g);
            (g.part_velocity_m_per_s(r.strategy, r.model, v), limited)
        };
        let aim = if compensated {
            aim(r.model, omega, r.part_m, velocity_for)
        } else {
            uncompensated(r.model, omega, r.part_m, velocity_for)
        };
        let geometry = StrikeGeometry::for_direction(
            d,
            r.part_radius_m,
            omega,
            aim.direction_offset_rad - r.deflection_rad,
        );
        Self {
            slide_velocity_m_per_s: slide_velocity(r, aim.requested_distance_m, &geometry).0,
            geometry,
            aim,
        }
    }

    /// The predicted slide's path length over its chord (1 when straight): a curved slide
    /// lands short of its length, which is what friction sees.
    pub fn path_over_chord(&self, model: &StrikeModel, part_m: Vector2<f64>) -> f64 {
        let chord_m = (self.aim.landing_m - part_m).norm();
        let path_m = model.slide_distance_stribeck(self.aim.part_velocity_m_per_s);
        if chord_m > 0.0 {
            (path_m / chord_m).clamp(1.0, 2.0)
        } else {
            1.0
        }
    }
}

/// The slide velocity for a distance struck through `g`, within the slide's limits, and
/// whether the limits (or a constant strategy) decided it rather than the distance.
fn slide_velocity(r: &FlyingStrikeRequest, distance_m: f64, g: &StrikeGeometry) -> (f64, bool) {
    match part_velocity_for_distance(r.strategy, r.model, distance_m) {
        None => (r.constant_velocity_m_per_s, true),
        Some(vp) => {
            let v = g.slide_velocity_m_per_s(r.strategy, r.model, vp);
            let limited = v.clamp(r.model.min_velocity_m_per_s, r.model.max_velocity_m_per_s);
            (limited, limited != v)
        }
    }
}
