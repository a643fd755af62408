//! How hard to strike: the paper's energy balance, or its constant-velocity baseline.

use cell_shared::messages::Strategy;

pub const GRAVITY_M_PER_S2: f64 = 9.80665;

/// What the planner believes about the cell.
#[derive(Debug, Clone, Copy)]
pub struct StrikeModel {
    pub friction_kinetic: f64,
    pub restitution: f64,
    pub slide_mass_kg: f64,
    pub part_mass_kg: f64,
    pub max_velocity_m_per_s: f64,
}

impl StrikeModel {
    /// Part speed needed to slide `distance_m` to rest: v0 = sqrt(2 μk g d) (paper eq. 7).
    pub fn part_velocity_for(&self, distance_m: f64) -> f64 {
        (2.0 * self.friction_kinetic * GRAVITY_M_PER_S2 * distance_m.max(0.0)).sqrt()
    }

    /// Slide velocity that gives the part `part_velocity`: momentum and Newton's
    /// restitution, v = (m_s + m_p) / (m_s (1 + ε)) · v0 (paper eq. 13).
    pub fn slide_velocity_for_part_velocity(&self, part_velocity_m_per_s: f64) -> f64 {
        (self.slide_mass_kg + self.part_mass_kg) / (self.slide_mass_kg * (1.0 + self.restitution))
            * part_velocity_m_per_s
    }

    /// Distance one strike at the velocity cap moves the part.
    pub fn capped_strike_distance_m(&self) -> f64 {
        let v0 = self.max_velocity_m_per_s * self.slide_mass_kg * (1.0 + self.restitution)
            / (self.slide_mass_kg + self.part_mass_kg);
        v0 * v0 / (2.0 * self.friction_kinetic * GRAVITY_M_PER_S2)
    }
}

/// Strike velocity for a part `distance_m` from the centre.
pub fn strike_velocity(
    strategy: Strategy,
    model: &StrikeModel,
    distance_m: f64,
    constant_m_per_s: f64,
) -> f64 {
    let v = match strategy {
        Strategy::Constant => constant_m_per_s,
        Strategy::EnergyEq13 => model.slide_velocity_for_part_velocity(model.part_velocity_for(distance_m)),
    };
    v.min(model.max_velocity_m_per_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> StrikeModel {
        StrikeModel {
            friction_kinetic: 0.14,
            restitution: 0.85,
            slide_mass_kg: 5.07,
            part_mass_kg: 0.8,
            max_velocity_m_per_s: 5.0 / 60.0,
        }
    }

    #[test]
    fn eq7_free_slide() {
        // 3.641 mm of free slide needs 0.1 m/s at μk 0.14.
        assert!((model().part_velocity_for(3.641e-3) - 0.1).abs() < 1e-4);
    }

    #[test]
    fn eq13_reproduces_the_paper_impact() {
        // The paper's impact: slide 139 mm/s gives the part 222 mm/s.
        let v = model().slide_velocity_for_part_velocity(0.222);
        assert!((v - 0.139).abs() < 0.002, "{v}");
    }

    #[test]
    fn capped_at_5000_mm_per_min() {
        let v = strike_velocity(Strategy::EnergyEq13, &model(), 0.020, 0.0);
        assert_eq!(v, 5.0 / 60.0);
        // One capped strike moves the part ≈ 6.45 mm, so 20 mm needs three and a final one.
        let d = model().capped_strike_distance_m();
        assert!((d - 6.45e-3).abs() < 0.05e-3, "{d}");
        assert_eq!((0.020 / d).floor(), 3.0);
    }

    #[test]
    fn constant_ignores_distance() {
        assert_eq!(strike_velocity(Strategy::Constant, &model(), 1e-6, 0.02), 0.02);
    }
}
