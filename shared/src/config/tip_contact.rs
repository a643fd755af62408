//! The simulated tip's contact as the plant's keys give it: what the plant integrates and
//! what the configuration check needs to know of it (how short a contact can be). The cell
//! believes its own contact model (`planner.contact_stiffness_n_per_m`), never this.

use super::CellConfig;
use crate::geometry::reduced_mass_kg;

/// `2·(5/4)^{2/5}·∫₀¹ (1 − x^{5/2})^{−1/2} dx` (the integral is Γ(2/5)·Γ(1/2)/(5/2·Γ(9/10))
/// = 1.471 62): an undamped Hertzian contact `F = k·δ^{3/2}` between a reduced mass m at
/// speed v lasts this times (m/k)^{2/5}·v^{−1/5}.
pub const HERTZ_DURATION_FACTOR: f64 = 2.0 * 1.093_362_5 * 1.471_62;

/// The tip's contact with the part's edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrueTipContact {
    /// A compliant pad: `k·δ`.
    Pad { stiffness_n_per_m: f64 },
    /// A ball: Hertz, `k·δ^{3/2}`.
    Ball { stiffness_n_per_m1_5: f64 },
}

/// The stiffness of a ball of `tip_radius_m` on the side of an upright cylinder of
/// `part_radius_m` (Hertz, k = 4/3·E*·√Rₑ): the relative radii are the ball's against the
/// cylinder's in the plane and the ball's alone along the axis, Rₑ their geometric mean
/// (Johnson, Contact Mechanics §4.2; the contact is nearly circular, so no ellipticity
/// correction). `modulus_pa` is the pair's E* = 1/((1 − ν₁²)/E₁ + (1 − ν₂²)/E₂).
pub fn hertz_stiffness_n_per_m1_5(modulus_pa: f64, tip_radius_m: f64, part_radius_m: f64) -> f64 {
    let in_plane_m = tip_radius_m * part_radius_m / (tip_radius_m + part_radius_m);
    4.0 / 3.0 * modulus_pa * (in_plane_m * tip_radius_m).sqrt().sqrt()
}

/// The simulated tip as the plant's keys give it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueTip {
    /// The ball's radius (0: a compliant pad).
    pub radius_m: f64,
    pub modulus_pa: f64,
    pub pad_stiffness_n_per_m: f64,
}

impl TrueTip {
    /// The tip's contact with a part of `part_radius_m`.
    pub fn contact_with(&self, part_radius_m: f64) -> TrueTipContact {
        if self.radius_m > 0.0 {
            TrueTipContact::Ball {
                stiffness_n_per_m1_5: hertz_stiffness_n_per_m1_5(
                    self.modulus_pa,
                    self.radius_m,
                    part_radius_m,
                ),
            }
        } else {
            TrueTipContact::Pad { stiffness_n_per_m: self.pad_stiffness_n_per_m }
        }
    }
}

impl TrueTipContact {
    /// How long the contact lasts between a reduced mass of `reduced_mass_kg` at
    /// `max_speed_m_per_s` (undamped; the damping lengthens it): a pad's half period at any
    /// speed, a ball's shortest at the fastest impact.
    pub fn shortest_duration_s(&self, reduced_mass_kg: f64, max_speed_m_per_s: f64) -> f64 {
        let m = reduced_mass_kg;
        match *self {
            TrueTipContact::Pad { stiffness_n_per_m } => {
                core::f64::consts::PI * (m / stiffness_n_per_m).sqrt()
            }
            TrueTipContact::Ball { stiffness_n_per_m1_5 } => {
                HERTZ_DURATION_FACTOR * (m / stiffness_n_per_m1_5).powf(0.4) * max_speed_m_per_s.powf(-0.2)
            }
        }
    }
}

impl CellConfig {
    /// The simulated tip.
    pub fn true_tip(&self) -> TrueTip {
        TrueTip {
            radius_m: self.plant.tip_radius_m,
            modulus_pa: self.plant.contact_modulus_pa,
            pad_stiffness_n_per_m: self.plant.contact_stiffness_n_per_m,
        }
    }

    /// How long the simulated contact lasts at the fastest strike (see
    /// [`TrueTipContact::shortest_duration_s`]).
    pub fn true_shortest_contact_s(&self) -> f64 {
        let m = reduced_mass_kg(self.true_slide_mass_kg(), self.true_part_mass_kg());
        self.true_tip()
            .contact_with(self.true_part_radius_m())
            .shortest_duration_s(m, self.axes.slide_max_velocity_m_per_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_stiffness_of_a_ball_on_a_cylinder() {
        // Rₑ = √(R'·r), R' = r·R/(r + R): 2 mm on 30 mm gives R' = 1.875 mm, Rₑ = 1.936 mm.
        let k = hertz_stiffness_n_per_m1_5(115e9, 2e-3, 0.03);
        let expected = 4.0 / 3.0 * 115e9 * (1.875e-3f64 * 2e-3).sqrt().sqrt();
        assert!((k - expected).abs() < 1e-6 * expected && (k - 6.747e9).abs() < 1e7, "{k}");
    }

    #[test]
    fn the_default_ball_contact_lasts_a_few_hundred_microseconds() {
        // 0.69 kg reduced mass, k = 6.75e9 N/m^1.5, 83 mm/s: 3.218·(m/k)^0.4·v^−0.2.
        let c = CellConfig::default();
        let t = c.true_shortest_contact_s();
        assert!((2e-4..6e-4).contains(&t), "{t}");
    }
}
