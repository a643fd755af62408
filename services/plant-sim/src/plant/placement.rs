//! Hands on the world from outside: the operator's, taking a part off the table and putting
//! a new one down where the tip is clear of it; and the tests' and scenarios' hooks.

use cell_shared::config::MIN_CONTACT_SUBSTEPS;
use cell_shared::geometry::reduced_mass_kg;
use cell_shared::messages::PlaceResult;
use nalgebra::Vector2;

use super::{Placement, Plant};
use crate::presliding::Deflection;

fn admits((min, max): (f64, f64), value: f64) -> bool {
    (min..=max).contains(&value)
}

impl Plant {
    /// The operator takes the part off and puts a new one down, at rest, `offset_m` from the
    /// axis along `angle_rad` in the table frame, with another mass or radius if given.
    /// Refused, with the reason, unless the values are finite and in range, the offset is
    /// within the slide's reach from home and the tip, where it is now, is clear of the part
    /// — also once the table turns it.
    pub fn place_part(&mut self, placement: &Placement) -> PlaceResult {
        let Placement { offset_m, angle_rad, .. } = *placement;
        let mass_kg = placement.mass_kg.unwrap_or(self.p.part_mass_kg);
        let radius_m = placement.radius_m.unwrap_or(self.p.part_radius_m);
        if ![offset_m, angle_rad, mass_kg, radius_m].iter().all(|v| v.is_finite()) {
            return PlaceResult::NotFinite;
        }
        let substep_s = self.p.period_s / self.p.substeps as f64;
        let (mass_range, radius_range) = self.p.part_ranges;
        if !(admits(mass_range, mass_kg) && admits(radius_range, radius_m))
            || self.contact_duration_s(mass_kg, radius_m) < MIN_CONTACT_SUBSTEPS as f64 * substep_s
        {
            return PlaceResult::BadBody;
        }
        if !(0.0..=-self.p.slide_home_m - radius_m).contains(&offset_m) {
            return PlaceResult::OutOfReach;
        }
        let world = angle_rad + self.table_angle_rad;
        let centre = Vector2::new(world.cos(), world.sin()) * offset_m;
        // Contact begins where the tip's ball overlaps the disc.
        let tip = self.tip_m();
        if self.in_contact || (centre - self.tip_centre_m()).norm() < radius_m + self.p.tip.radius_m {
            return PlaceResult::TipOverlap;
        }
        // Turning, the part covers every point up to offset + radius from the axis: the tip
        // must be outside that disc, as it is at home for any offset within reach (the
        // clearance only absorbs rounding at exactly that reach).
        const PLACE_CLEARANCE_M: f64 = 1e-9;
        if tip.x.abs() < offset_m + radius_m - PLACE_CLEARANCE_M {
            return PlaceResult::TipInPath;
        }
        self.set_part_body(mass_kg, radius_m);
        self.part_position_m = centre;
        self.part_velocity_m_per_s = Vector2::zeros();
        self.part_spin_rad_per_s = 0.0;
        self.part_stuck = true;
        self.come_to_rest();
        self.presliding = Deflection::default();
        self.held_friction.release();
        PlaceResult::Placed
    }

    /// Duration of the shortest tip/part contact with a part of this mass and radius.
    fn contact_duration_s(&self, part_mass_kg: f64, radius_m: f64) -> f64 {
        let m = reduced_mass_kg(self.p.slide_mass_kg, part_mass_kg);
        self.p.tip.contact_with(radius_m).shortest_duration_s(m, self.p.slide_max_velocity_m_per_s)
    }

    /// Test and scenario hook: places the slide (tip) at a position with a velocity.
    pub fn set_slide(&mut self, position_m: f64, velocity_m_per_s: f64) {
        self.slide_x_m = position_m;
        self.slide_v_m_per_s = velocity_m_per_s;
    }

    /// Test and scenario hook: sets the part's velocity and spin in the world frame.
    pub fn set_part_motion(&mut self, velocity_m_per_s: Vector2<f64>, spin_rad_per_s: f64) {
        self.part_velocity_m_per_s = velocity_m_per_s;
        self.part_spin_rad_per_s = spin_rad_per_s;
        self.part_stuck = false;
        self.sliding_friction_n = None;
        self.held_friction.release();
    }

    /// Test and scenario hook: sets the table's speed (the part keeps its own motion).
    pub fn set_table_rate(&mut self, rate_rad_per_s: f64) {
        self.table_rate_rad_per_s = rate_rad_per_s;
        self.held_friction.release();
    }
}
