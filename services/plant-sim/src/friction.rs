//! Part/table friction integrated over the contact patch.
//!
//! The part is a disc of radius R pressed on the table with uniform pressure. A patch point
//! at ρ from the part's centre slips at `s + w × ρ` (s: translational slip of the centre
//! relative to the table surface, w: spin relative to the table). Each point carries an
//! equal share of the weight and resists with
//! `μ(|slip|) = μk + (μs − μk)·exp(−(|slip|/vs)²)` (Coulomb + Stribeck) plus a viscous share.
//! Summing over the patch gives the force and the torque together, so a part that slides
//! and spins at once slows both down coupled, as a real disc does (paper eqs. 1–2).
//!
//! The surface under it and the part's base (a friction map, a lay, a pressure centre off
//! the part's centre: [`crate::surface`]) shape each point's share and direction.
//!
//! The patch is sampled on a polar grid of equal-area cells (cell centres at the area
//! centroid radius of each ring), which reproduces the pure-spin torque 2/3·μWR to 0.1 %.

use nalgebra::Vector2;

use crate::surface::LocalFriction;

#[derive(Debug, Clone, Copy)]
pub struct FrictionLaw {
    pub mu_kinetic: f64,
    pub mu_static: f64,
    pub stribeck_velocity_m_per_s: f64,
    /// Total viscous coefficient of the patch.
    pub viscous_n_s_per_m: f64,
}

impl FrictionLaw {
    /// Friction coefficient at a local slip speed.
    pub fn mu(&self, slip_speed_m_per_s: f64) -> f64 {
        let x = slip_speed_m_per_s / self.stribeck_velocity_m_per_s;
        self.mu_kinetic + (self.mu_static - self.mu_kinetic) * (-x * x).exp()
    }

    /// Scaled copy (strike-to-strike scatter multiplies both coefficients).
    pub fn scaled(&self, factor: f64) -> Self {
        Self { mu_kinetic: self.mu_kinetic * factor, mu_static: self.mu_static * factor, ..*self }
    }
}

/// Sample points of the contact patch, relative to the part's centre.
#[derive(Debug, Clone)]
pub struct Patch {
    points: Vec<Vector2<f64>>,
    radius_m: f64,
}

impl Patch {
    pub fn new(radius_m: f64, rings: usize, sectors: usize) -> Self {
        let mut points = Vec::with_capacity(rings * sectors);
        // Ring k spans equal area: radii R·sqrt(k/K) .. R·sqrt((k+1)/K); its centroid sits at
        // 2/3 (r₁³ − r₀³)/(r₁² − r₀²).
        for k in 0..rings {
            let r0 = radius_m * (k as f64 / rings as f64).sqrt();
            let r1 = radius_m * ((k + 1) as f64 / rings as f64).sqrt();
            let r = 2.0 / 3.0 * (r1.powi(3) - r0.powi(3)) / (r1 * r1 - r0 * r0);
            // Stagger alternate rings so no radial line is over-represented.
            let offset = if k % 2 == 0 { 0.0 } else { 0.5 };
            for j in 0..sectors {
                let a = core::f64::consts::TAU * (j as f64 + offset) / sectors as f64;
                points.push(Vector2::new(r * a.cos(), r * a.sin()));
            }
        }
        Self { points, radius_m }
    }

    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// Friction force and torque (about the centre) on a part of weight `weight_n` slipping
    /// at `slip` with relative spin `spin_rad_per_s`, on the surface `local` describes.
    pub fn force_and_torque(
        &self,
        law: &FrictionLaw,
        weight_n: f64,
        slip: Vector2<f64>,
        spin_rad_per_s: f64,
        local_friction: &LocalFriction,
    ) -> (Vector2<f64>, f64) {
        let share = weight_n / self.points.len() as f64;
        let viscous_share = law.viscous_n_s_per_m / self.points.len() as f64;
        let mut force = Vector2::zeros();
        let mut torque = 0.0;
        for rho in &self.points {
            let local = slip + Vector2::new(-rho.y, rho.x) * spin_rad_per_s;
            let speed = local.norm();
            if speed == 0.0 {
                continue;
            }
            let weight_here = share * (1.0 + local_friction.pressure_per_m.dot(rho));
            let f = local_friction.unit_force(*rho, local) * (law.mu(speed) * weight_here)
                - local * viscous_share;
            force += f;
            torque += rho.x * f.y - rho.y * f.x;
        }
        (force, torque)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> FrictionLaw {
        FrictionLaw {
            mu_kinetic: 0.14,
            mu_static: 0.17,
            stribeck_velocity_m_per_s: 1e-3,
            viscous_n_s_per_m: 0.0,
        }
    }

    #[test]
    fn pure_slide_is_coulomb() {
        let patch = Patch::new(0.03, 8, 16);
        let (f, t) =
            patch.force_and_torque(&law(), 10.0, Vector2::new(0.1, 0.0), 0.0, &LocalFriction::UNIFORM);
        assert!((f.x + 1.4).abs() < 1e-9 && f.y.abs() < 1e-9 && t.abs() < 1e-9, "{f:?} {t}");
    }

    #[test]
    fn pure_spin_torque_is_two_thirds_mu_w_r() {
        let patch = Patch::new(0.03, 8, 16);
        let (f, t) = patch.force_and_torque(&law(), 10.0, Vector2::zeros(), 10.0, &LocalFriction::UNIFORM);
        let expected = -2.0 / 3.0 * 0.14 * 10.0 * 0.03;
        assert!(f.norm() < 1e-9);
        assert!((t - expected).abs() / expected.abs() < 1e-3, "{t} vs {expected}");
    }

    #[test]
    fn spin_reduces_the_sliding_force() {
        // Contensou effect: spinning fast, the friction against sliding nearly vanishes.
        let patch = Patch::new(0.03, 8, 16);
        let (slow, _) =
            patch.force_and_torque(&law(), 10.0, Vector2::new(0.1, 0.0), 0.0, &LocalFriction::UNIFORM);
        let (fast, _) =
            patch.force_and_torque(&law(), 10.0, Vector2::new(0.1, 0.0), 100.0, &LocalFriction::UNIFORM);
        assert!(fast.norm() < 0.25 * slow.norm(), "{} vs {}", fast.norm(), slow.norm());
    }

    #[test]
    fn stribeck_raises_friction_toward_static_at_low_speed() {
        assert!((law().mu(0.0) - 0.17).abs() < 1e-12);
        assert!((law().mu(0.05) - 0.14).abs() < 1e-12);
    }
}
