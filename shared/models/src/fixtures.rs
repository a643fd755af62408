//! A model with round numbers (the paper's cell, a free slide) for unit tests here and in
//! the planner (feature `fixtures`).

use crate::strike_model::StrikeModel;

/// Kinetic friction 0.14, restitution 0.85, a 5.07 kg slide and a 0.8 kg part.
pub fn model() -> StrikeModel {
    StrikeModel {
        friction_kinetic: 0.14,
        friction_static: 0.17,
        stribeck_velocity_m_per_s: 1e-3,
        friction_viscous_n_s_per_m: 0.4,
        restitution: 0.85,
        contact_stiffness_n_per_m: 5.0e7,
        slide_mass_kg: 5.07,
        part_mass_kg: 0.8,
        slide_servo_gain_n_s_per_m: 0.0,
        max_velocity_m_per_s: 5.0 / 60.0,
        min_velocity_m_per_s: 2.0e-3,
    }
}
