//! Conversions every process makes the same way: encoder counts to SI, angle wrapping.

use core::f64::consts::{PI, TAU};

use crate::config::AxesSection;

/// Gravity as the paper's numbers use it.
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Reduced mass of two bodies in a collinear impact: m₁m₂/(m₁ + m₂).
pub fn reduced_mass_kg(a_kg: f64, b_kg: f64) -> f64 {
    a_kg * b_kg / (a_kg + b_kg)
}

/// Encoder scaling of the two axes.
#[derive(Debug, Clone, Copy)]
pub struct Encoders {
    pub slide_resolution_m: f64,
    pub table_rad_per_count: f64,
}

impl Encoders {
    pub fn new(axes: &AxesSection) -> Self {
        Self {
            slide_resolution_m: axes.slide_encoder_resolution_m,
            table_rad_per_count: TAU / axes.table_encoder_counts_per_rev as f64,
        }
    }
    pub fn slide_position_m(&self, counts: i64) -> f64 {
        counts as f64 * self.slide_resolution_m
    }
    pub fn slide_counts(&self, position_m: f64) -> i64 {
        (position_m / self.slide_resolution_m).round() as i64
    }
    pub fn table_angle_rad(&self, counts: i64) -> f64 {
        counts as f64 * self.table_rad_per_count
    }
    pub fn table_counts(&self, angle_rad: f64) -> i64 {
        (angle_rad / self.table_rad_per_count).round() as i64
    }
}

/// Wraps an angle into (-π, π].
pub fn wrap_pi(angle_rad: f64) -> f64 {
    let a = angle_rad.rem_euclid(TAU);
    if a > PI {
        a - TAU
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_folds_into_half_open_interval() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_pi(TAU + 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn encoder_round_trip_is_within_one_count() {
        let e = Encoders::new(&AxesSection::default());
        let x = -0.0501234567;
        assert!((e.slide_position_m(e.slide_counts(x)) - x).abs() <= 25e-9);
    }
}
