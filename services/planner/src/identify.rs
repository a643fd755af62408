//! Online identification of the part/table friction and the tip/part restitution from
//! every strike, for the `adaptive` strategy.
//!
//! Each strike gives two observations:
//! - restitution, from the slide's velocity drop: momentum gives the part's speed
//!   v_p = (m_s/m_p)(v_before − v_after), and Newton's law ε = (v_p − v_after)/v_before;
//! - friction, from the travel: the part left at v_p = v_before·m_s(1+ε̂)/(m_s+m_p) and
//!   slid the measured distance s; the estimate is the factor on the prior friction curve
//!   (Coulomb + Stribeck + viscous) that makes that curve slide exactly s (for pure Coulomb
//!   friction, μ = v_p²/(2 g s)).
//!
//! Each parameter is a scalar Kalman filter with a random-walk process noise (the
//! "forgetting": the table surface changes from strike to strike) and a measurement noise
//! from the sensor resolution: encoder quantisation on the velocities, the fit's standard
//! error on the travel. A short strike therefore teaches little about μ, a slow one little
//! about ε, and neither can derail the estimate.

use crate::strategy::StrikeModel;

/// One scalar parameter's estimate.
#[derive(Debug, Clone, Copy)]
pub struct ScalarKalman {
    pub value: f64,
    pub variance: f64,
    process_variance: f64,
}

impl ScalarKalman {
    pub fn new(value: f64, std_dev: f64, process_std_dev: f64) -> Self {
        Self { value, variance: std_dev * std_dev, process_variance: process_std_dev * process_std_dev }
    }

    pub fn update(&mut self, observation: f64, observation_std_dev: f64) {
        self.variance += self.process_variance;
        let gain = self.variance / (self.variance + observation_std_dev * observation_std_dev);
        self.value += gain * (observation - self.value);
        self.variance *= 1.0 - gain;
    }
}

/// What a strike did, as measured.
#[derive(Debug, Clone, Copy)]
pub struct StrikeObservation {
    pub velocity_before_m_per_s: f64,
    pub velocity_after_m_per_s: f64,
    /// Distance the part moved along the strike direction.
    pub travel_m: f64,
    /// Uncertainty of that travel (from the two fits).
    pub travel_std_m: f64,
}

#[derive(Debug, Clone)]
pub struct Identifier {
    /// Multiplier on the prior friction curve.
    pub friction_scale: ScalarKalman,
    pub restitution: ScalarKalman,
    velocity_resolution_m_per_s: f64,
}

impl Identifier {
    /// Starts from the configured model; `velocity_resolution_m_per_s` is one encoder count
    /// per servo period.
    pub fn new(prior: &StrikeModel, velocity_resolution_m_per_s: f64) -> Self {
        Self {
            // Prior: ±30 % on friction, ±10 % on restitution; drift 1 % per strike.
            friction_scale: ScalarKalman::new(1.0, 0.3, 0.01),
            restitution: ScalarKalman::new(
                prior.restitution,
                0.1 * prior.restitution,
                0.01 * prior.restitution,
            ),
            velocity_resolution_m_per_s,
        }
    }

    /// The prior model with the identified parameters in.
    pub fn model(&self, prior: &StrikeModel) -> StrikeModel {
        let k = self.friction_scale.value.clamp(0.2, 5.0);
        StrikeModel {
            friction_kinetic: prior.friction_kinetic * k,
            friction_static: prior.friction_static * k,
            restitution: self.restitution.value.clamp(0.05, 0.99),
            ..*prior
        }
    }

    pub fn observe(&mut self, prior: &StrikeModel, o: &StrikeObservation) {
        let (vb, va) = (o.velocity_before_m_per_s, o.velocity_after_m_per_s);
        if !(vb.is_finite() && va.is_finite() && vb > 0.0) {
            return;
        }
        let (ms, mp) = (prior.slide_mass_kg, prior.part_mass_kg);
        // Velocity error: a count per period, or 1 % of the reading (the after-contact
        // velocity is recovered through the servo's own force), whichever is larger.
        let sigma_va = self.velocity_resolution_m_per_s.max(0.01 * va.abs());
        let eps_obs = ((ms / mp) * (vb - va) - va) / vb;
        let eps_std = (ms / mp + 1.0) * sigma_va / vb;
        if eps_obs.is_finite() && (0.0..1.2).contains(&eps_obs) {
            self.restitution.update(eps_obs, eps_std.max(0.005));
        }
        if o.travel_m > 0.0 {
            let current = self.model(prior);
            let vp = current.part_velocity_from_slide(vb);
            // Scale of the prior friction curve that slides the part exactly the measured
            // distance (distance ∝ 1/scale for Coulomb friction; near enough with the rest).
            let scale_obs =
                self.friction_scale.value.clamp(0.2, 5.0) * current.slide_distance_stribeck(vp) / o.travel_m;
            // Relative error: the travel's, and twice the part speed's (through ε̂).
            let relative = ((o.travel_std_m / o.travel_m).powi(2)
                + (2.0 * eps_std / (1.0 + current.restitution)).powi(2))
            .sqrt();
            if scale_obs.is_finite() {
                self.friction_scale.update(scale_obs, (scale_obs * relative).max(0.005));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strategy::tests::model;

    #[test]
    fn recovers_restitution_and_slide_mass_from_the_paper_impact() {
        // 139 µm/ms before, 104 after, part 222: ε = (222 − 104)/139 = 0.849 and the slide's
        // effective mass from momentum m_s = m_p · 222 / (139 − 104) = 5.07 kg.
        let (vb, va, vp): (f64, f64, f64) = (0.139, 0.104, 0.222);
        let eps = (vp - va) / vb;
        let slide_mass = 0.8 * vp / (vb - va);
        assert!((eps - 0.849).abs() < 0.001, "{eps}");
        assert!((slide_mass - 5.07).abs() < 0.01, "{slide_mass}");
        // The identifier's ε observation from the same two slide velocities agrees.
        let mut prior = model();
        prior.slide_mass_kg = slide_mass;
        let mut id = Identifier::new(&prior, 5e-5);
        for _ in 0..20 {
            id.observe(
                &prior,
                &StrikeObservation {
                    velocity_before_m_per_s: vb,
                    velocity_after_m_per_s: va,
                    travel_m: 0.0,
                    travel_std_m: 1.0,
                },
            );
        }
        assert!((id.restitution.value - 0.849).abs() < 0.005, "{}", id.restitution.value);
    }

    #[test]
    fn learns_a_friction_30_percent_off_in_a_few_strikes() {
        let prior = model();
        let mut truth = prior;
        truth.friction_kinetic *= 1.3;
        truth.friction_static *= 1.3;
        let mut id = Identifier::new(&prior, 5e-5);
        for &vb in &[0.0833, 0.0833, 0.03] {
            let vp = truth.part_velocity_from_slide(vb);
            let va = vb * (prior.slide_mass_kg - prior.restitution * prior.part_mass_kg)
                / (prior.slide_mass_kg + prior.part_mass_kg);
            let travel = truth.slide_distance_stribeck(vp);
            id.observe(
                &prior,
                &StrikeObservation {
                    velocity_before_m_per_s: vb,
                    velocity_after_m_per_s: va,
                    travel_m: travel,
                    travel_std_m: 1e-8,
                },
            );
        }
        assert!((id.friction_scale.value - 1.3).abs() < 0.03, "{}", id.friction_scale.value);
    }
}
