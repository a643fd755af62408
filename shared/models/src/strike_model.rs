//! What the planner believes about the cell's strikes: the part's friction on the table
//! (Coulomb, Stribeck and viscous), the masses and the contact, and what follows from them
//! alone (free-slide distances, eq. 13 and 15, the impact with the drive's velocity loop).

use cell_shared::config::CellConfig;
use cell_shared::geometry::GRAVITY_M_PER_S2;

use crate::servo_impact::{ImpactSetup, ServoImpact};

/// What the planner believes about the cell.
#[derive(Debug, Clone, Copy)]
pub struct StrikeModel {
    pub friction_kinetic: f64,
    pub friction_static: f64,
    pub stribeck_velocity_m_per_s: f64,
    pub friction_viscous_n_s_per_m: f64,
    pub restitution: f64,
    pub contact_stiffness_n_per_m: f64,
    pub slide_mass_kg: f64,
    pub part_mass_kg: f64,
    /// The slide drive's velocity loop (`axes.slide_servo_gain_n_s_per_m`): a drive setting,
    /// the same in the belief and the truth; it makes the slide act heavier in the contact.
    pub slide_servo_gain_n_s_per_m: f64,
    pub max_velocity_m_per_s: f64,
    /// Slowest strike the slide delivers (motion refuses slower ones).
    pub min_velocity_m_per_s: f64,
}

/// Friction of a part on the table, and its contact with the tip.
#[derive(Debug, Clone, Copy)]
struct Surface {
    friction_kinetic: f64,
    friction_static: f64,
    stribeck_velocity_m_per_s: f64,
    friction_viscous_n_s_per_m: f64,
    restitution: f64,
    contact_stiffness_n_per_m: f64,
}

impl StrikeModel {
    /// What the planner is configured to believe (the prior `adaptive` starts from).
    pub fn prior(config: &CellConfig) -> Self {
        let p = &config.planner;
        Self::for_surface(
            config,
            Surface {
                friction_kinetic: p.friction_kinetic,
                friction_static: p.friction_static,
                stribeck_velocity_m_per_s: p.stribeck_velocity_m_per_s,
                friction_viscous_n_s_per_m: p.friction_viscous_n_s_per_m,
                restitution: p.restitution,
                contact_stiffness_n_per_m: p.contact_stiffness_n_per_m,
            },
            (config.axes.slide_mass_kg, config.part.mass_kg),
        )
    }

    /// The simulated plant's true (mean) parameters: perfect knowledge, for bounds.
    pub fn plant_truth(config: &CellConfig) -> Self {
        let p = &config.plant;
        Self::for_surface(
            config,
            Surface {
                friction_kinetic: p.friction_kinetic,
                friction_static: p.friction_static,
                stribeck_velocity_m_per_s: p.stribeck_velocity_m_per_s,
                friction_viscous_n_s_per_m: p.friction_viscous_n_s_per_m,
                restitution: p.restitution,
                contact_stiffness_n_per_m: p.contact_stiffness_n_per_m,
            },
            (config.true_slide_mass_kg(), config.true_part_mass_kg()),
        )
    }

    fn for_surface(config: &CellConfig, s: Surface, (slide_mass_kg, part_mass_kg): (f64, f64)) -> Self {
        Self {
            friction_kinetic: s.friction_kinetic,
            friction_static: s.friction_static,
            stribeck_velocity_m_per_s: s.stribeck_velocity_m_per_s,
            friction_viscous_n_s_per_m: s.friction_viscous_n_s_per_m,
            restitution: s.restitution,
            contact_stiffness_n_per_m: s.contact_stiffness_n_per_m,
            slide_mass_kg,
            part_mass_kg,
            slide_servo_gain_n_s_per_m: config.axes.slide_servo_gain_n_s_per_m,
            max_velocity_m_per_s: config.axes.slide_max_velocity_m_per_s,
            min_velocity_m_per_s: config.axes.slide_min_strike_velocity_m_per_s,
        }
    }

    /// Part speed that slides `distance_m` to rest under Coulomb friction: v0 = sqrt(2 μk g d)
    /// (paper eq. 7).
    pub fn part_velocity_for(&self, distance_m: f64) -> f64 {
        (2.0 * self.friction_kinetic * GRAVITY_M_PER_S2 * distance_m.max(0.0)).sqrt()
    }

    /// Deceleration of a sliding part at speed v: g·[μk + (μs − μk)·exp(−(v/vs)²)] + (c/m)·v.
    pub fn deceleration(&self, v: f64) -> f64 {
        let x = v / self.stribeck_velocity_m_per_s;
        GRAVITY_M_PER_S2
            * (self.friction_kinetic + (self.friction_static - self.friction_kinetic) * (-x * x).exp())
            + self.friction_viscous_n_s_per_m / self.part_mass_kg * v
    }

    /// Free-slide distance from v0 with Stribeck and viscous friction: ∫₀^v0 v dv / a(v).
    pub fn slide_distance_stribeck(&self, v0: f64) -> f64 {
        let n = 200;
        let h = v0 / n as f64;
        let f = |v: f64| v / self.deceleration(v);
        let inner: f64 = (1..n).map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
        (inner + f(0.0) + f(v0)) * h / 3.0
    }

    /// Inverse of [`Self::slide_distance_stribeck`] (bisection: the distance grows with v0).
    pub fn part_velocity_for_stribeck(&self, distance_m: f64) -> f64 {
        if distance_m <= 0.0 {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, 4.0 * self.part_velocity_for(distance_m).max(1e-6));
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.slide_distance_stribeck(mid) < distance_m {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Slide velocity that gives the part `part_velocity` off a free slide: momentum and
    /// Newton's restitution, v = (m_s + m_p) / (m_s (1 + ε)) · v0 (paper eq. 13).
    pub fn slide_velocity_eq13(&self, part_velocity_m_per_s: f64) -> f64 {
        (self.slide_mass_kg + self.part_mass_kg) / (self.slide_mass_kg * (1.0 + self.restitution))
            * part_velocity_m_per_s
    }

    /// The same for an infinitely heavy slide: v = v0 / (1 + ε) (paper eq. 15).
    pub fn slide_velocity_eq15(&self, part_velocity_m_per_s: f64) -> f64 {
        part_velocity_m_per_s / (1.0 + self.restitution)
    }

    /// How the model's strikes end: eq. 13's impact for a free slide, the contact with the
    /// drive's velocity loop for a held one ([`ServoImpact`]).
    pub fn impact(&self) -> ServoImpact {
        ServoImpact::of(&ImpactSetup {
            slide_mass_kg: self.slide_mass_kg,
            part_mass_kg: self.part_mass_kg,
            contact_stiffness_n_per_m: self.contact_stiffness_n_per_m,
            restitution: self.restitution,
            servo_gain_n_s_per_m: self.slide_servo_gain_n_s_per_m,
        })
    }

    /// Part speed a slide velocity gives (for a free slide, the inverse of eq. 13).
    pub fn part_velocity_from_slide(&self, slide_velocity_m_per_s: f64) -> f64 {
        slide_velocity_m_per_s * self.impact().part_speed_gain
    }

    /// Slide velocity that gives the part `part_velocity` (for a free slide, eq. 13).
    pub fn slide_velocity_for_part(&self, part_velocity_m_per_s: f64) -> f64 {
        part_velocity_m_per_s / self.impact().part_speed_gain
    }
}
