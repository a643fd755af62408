//! Online identification of the part/table friction and the tip/part restitution from
//! every strike, for the `adaptive` strategy.
//!
//! Each strike gives two observations:
//! - the impact, from the slide's velocity ratio: momentum and Newton's restitution give
//!   v_after/v_before = (1 − ε·ρ)/(1 + ρ), ρ = m_p/m_s the part's mass over the slide's,
//!   once what the table's friction took from the slide through the contact is added back
//!   to v_after ([`cell_models::contact_travel`]; 3 % of the ratio at the slowest strike). Motion
//!   integrates out the force the drive applied, so the ratio is 1 − ρ·G whatever the
//!   drive's loop did, G the part's speed gain: for a slide its drive holds, G is that of
//!   the contact with the loop ([`cell_models::servo_impact`]), and ρ stays the part's own mass
//!   ratio where the free law would read a lighter slide (3.8 kg for 5.07 at the paper's
//!   gain). One ratio cannot tell ρ from ε (only that line through them), so the two are
//!   estimated together (an extended Kalman filter over (ρ, ε) from their priors): a heavy
//!   part's strikes pin the line steeply, a light part's (ρ → 0) hardly tell ε at all. The
//!   slide's effective mass in the contact follows from them and the loop;
//! - friction, from the travel: the part was given v_p = v_before·(1+ε̂)/(1+ρ̂), moved
//!   x_c while the contact lasted and left it a little slower, at v_e, for friction took
//!   from it meanwhile ([`cell_models::contact_travel`]), and slid the rest of the measured
//!   distance, s − x_c; the estimate is the factor on the prior friction curve (Coulomb +
//!   Stribeck + viscous) that makes that curve slide exactly s − x_c from v_e (for pure
//!   Coulomb friction, μ = v_e²/(2 g (s − x_c))). Left in, x_c would read as friction 13 %
//!   too low at the slowest strike. Whatever the impact estimate leaves wrong in v_p, this
//!   factor takes up (the slide depends on v_p²/μ), so the plan's velocity-to-travel map is
//!   right after one strike even where ρ and ε are not separately known.
//!
//! Each estimate has a random-walk process noise (the "forgetting": the table surface
//! changes from strike to strike) and a measurement noise from the sensor resolution:
//! encoder quantisation on the velocities, the fit's standard error on the travel. A short
//! strike therefore teaches little about μ, a slow one little about the impact, and neither
//! can derail the estimate.

use nalgebra::{Matrix2, Vector2};

use cell_models::contact_travel::StrikeContact;
use cell_models::strike_model::StrikeModel;
use cell_shared::config::BeliefUncertainty;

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

/// The impact's two parameters, estimated together: (ρ = m_p/m_s, ε).
#[derive(Debug, Clone, Copy)]
pub struct ImpactEstimate {
    pub value: Vector2<f64>,
    pub covariance: Matrix2<f64>,
    process: Matrix2<f64>,
}

impl ImpactEstimate {
    pub fn mass_ratio(&self) -> f64 {
        self.value.x.clamp(1e-4, 10.0)
    }

    pub fn restitution(&self) -> f64 {
        self.value.y.clamp(0.05, 0.99)
    }

    /// One velocity ratio v_after/v_before, of standard deviation `std`: 1 − ρ·G, G the
    /// part's speed gain ([`predicted_ratio`]).
    fn update(&mut self, prior: &StrikeModel, ratio: f64, std: f64) {
        self.covariance += self.process;
        let (rho, eps) = (self.mass_ratio(), self.restitution());
        let predicted = predicted_ratio(prior, rho, eps);
        // Central differences: the held slide's impact is integrated, not closed.
        let (d_rho, d_eps) = (RATIO_STEP * rho, RATIO_STEP);
        let h = Vector2::new(
            (predicted_ratio(prior, rho + d_rho, eps) - predicted_ratio(prior, rho - d_rho, eps))
                / (2.0 * d_rho),
            (predicted_ratio(prior, rho, eps + d_eps) - predicted_ratio(prior, rho, eps - d_eps))
                / (2.0 * d_eps),
        );
        let innovation_variance = (h.transpose() * self.covariance * h)[0] + std * std;
        let gain = self.covariance * h / innovation_variance;
        self.value += gain * (ratio - predicted);
        self.covariance -= gain * h.transpose() * self.covariance;
    }
}

/// Relative step of the ratio's derivatives (far above the integration's error, far below
/// the estimates' spread).
const RATIO_STEP: f64 = 1e-4;

/// The slide's velocity ratio over a contact with a part of mass ratio ρ and restitution ε,
/// as motion measures it (the force the drive applied integrated out, so what the slide
/// lost is the contact's impulse over its own mass): 1 − ρ·G. For a free slide, with eq.
/// 13's G = (1 + ε)/(1 + ρ), that is (1 − ερ)/(1 + ρ).
pub fn predicted_ratio(prior: &StrikeModel, rho: f64, eps: f64) -> f64 {
    let model = StrikeModel { part_mass_kg: rho * prior.slide_mass_kg, restitution: eps, ..*prior };
    1.0 - rho * model.impact().part_speed_gain
}

#[derive(Debug, Clone)]
pub struct Identifier {
    /// Multiplier on the prior friction curve.
    pub friction_scale: ScalarKalman,
    pub impact: ImpactEstimate,
    velocity_resolution_m_per_s: f64,
    /// The contact stiffness's uncertainty (of its log): the part's travel through the
    /// contact is uncertain by half of it (the contact lasts ∝ 1/√k).
    contact_stiffness_log_std: f64,
}

impl Identifier {
    /// Starts from the configured model, as uncertain as configured;
    /// `velocity_resolution_m_per_s` is one encoder count per servo period.
    pub fn new(
        prior: &StrikeModel,
        uncertainty: &BeliefUncertainty,
        velocity_resolution_m_per_s: f64,
    ) -> Self {
        let rho = prior.part_mass_kg / prior.slide_mass_kg;
        let eps = prior.restitution;
        let (rho_std, eps_std) = (uncertainty.part_mass * rho, uncertainty.restitution * eps);
        Self {
            // Drift 1 % per strike.
            friction_scale: ScalarKalman::new(1.0, uncertainty.friction, 0.01),
            impact: ImpactEstimate {
                value: Vector2::new(rho, eps),
                covariance: Matrix2::new(rho_std * rho_std, 0.0, 0.0, eps_std * eps_std),
                process: Matrix2::new((0.01 * rho).powi(2), 0.0, 0.0, (0.01 * eps).powi(2)),
            },
            velocity_resolution_m_per_s,
            contact_stiffness_log_std: uncertainty.contact_stiffness_log,
        }
    }

    /// The prior model with the identified parameters in.
    pub fn model(&self, prior: &StrikeModel) -> StrikeModel {
        let k = self.friction_scale.value.clamp(0.2, 5.0);
        StrikeModel {
            friction_kinetic: prior.friction_kinetic * k,
            friction_static: prior.friction_static * k,
            restitution: self.impact.restitution(),
            part_mass_kg: self.impact.mass_ratio() * prior.slide_mass_kg,
            ..*prior
        }
    }

    pub fn observe(&mut self, prior: &StrikeModel, o: &StrikeObservation) {
        let (vb, va) = (o.velocity_before_m_per_s, o.velocity_after_m_per_s);
        if !(vb.is_finite() && va.is_finite() && vb > 0.0) {
            return;
        }
        // Velocity error: a count per period, or 1 % of the reading (the after-contact
        // velocity is recovered through the servo's own force), whichever is larger.
        let sigma_va = self.velocity_resolution_m_per_s.max(0.01 * va.abs());
        let ratio_std = (sigma_va / vb).max(0.002);
        // The table's friction through the contact slowed the slide too; the impact law is
        // the pair's alone (3 % of the ratio at the slowest strike).
        let believed = self.model(prior);
        let friction_loss_m_per_s = StrikeContact::of(&believed)
            .friction_velocity_loss_m_per_s(&believed, believed.part_velocity_from_slide(vb));
        let ratio = (va + friction_loss_m_per_s) / vb;
        if ratio.is_finite() && (-1.0..=1.0).contains(&ratio) {
            self.impact.update(prior, ratio, ratio_std);
        }
        // This strike's part-speed error (v_p = (v_before − v_after)/ρ: the ratio's noise
        // over 1 − ratio). Not the impact estimate's own uncertainty: whatever it has wrong
        // the friction scale takes up consistently, strike after strike.
        let k_relative_std = ratio_std / (1.0 - ratio).max(1e-3);
        let current = self.model(prior);
        let vp = current.part_velocity_from_slide(vb);
        let contact = StrikeContact::of(&current);
        // What friction alone did: the travel after the contact, from the speed it left.
        let contact_m = contact.travel_m(vp);
        let slide_m = o.travel_m - contact_m;
        if slide_m > 0.0 {
            // Scale of the prior friction curve that slides the part exactly that far
            // (distance ∝ 1/scale for Coulomb friction; near enough with the rest).
            let predicted_m = current.slide_distance_stribeck(contact.exit_velocity_m_per_s(&current, vp));
            let scale_obs = self.friction_scale.value.clamp(0.2, 5.0) * predicted_m / slide_m;
            // Relative error: the travel's, and twice the part speed's (the travel goes with
            // its square).
            let travel_std_m = o.travel_std_m.hypot(0.5 * self.contact_stiffness_log_std * contact_m);
            let relative = ((travel_std_m / slide_m).powi(2) + (2.0 * k_relative_std).powi(2)).sqrt();
            if scale_obs.is_finite() {
                self.friction_scale.update(scale_obs, (scale_obs * relative).max(0.005));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_models::contact_travel::strike_travel_m;
    use cell_models::fixtures::model;

    /// The default configuration's uncertainties.
    fn uncertainty() -> BeliefUncertainty {
        BeliefUncertainty::of(&cell_shared::config::CellConfig::default())
    }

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
        let mut id = Identifier::new(&prior, &uncertainty(), 5e-5);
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
        let eps = id.impact.restitution();
        assert!((eps - 0.849).abs() < 0.005, "{eps}");
    }

    #[test]
    fn learns_a_friction_30_percent_off_in_a_few_strikes() {
        let prior = model();
        let mut truth = prior;
        truth.friction_kinetic *= 1.3;
        truth.friction_static *= 1.3;
        let mut id = Identifier::new(&prior, &uncertainty(), 5e-5);
        for &vb in &[0.0833, 0.0833, 0.03] {
            let vp = truth.part_velocity_from_slide(vb);
            let va = vb * (prior.slide_mass_kg - prior.restitution * prior.part_mass_kg)
                / (prior.slide_mass_kg + prior.part_mass_kg);
            let travel = strike_travel_m(&truth, vp);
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

    /// What a strike of `truth` at `vb` shows: the slide's velocity after, and the travel.
    /// (The table's friction through the contact slows the slide as well as the part.)
    fn observed(truth: &StrikeModel, vb: f64) -> StrikeObservation {
        let rho = truth.part_mass_kg / truth.slide_mass_kg;
        let vp = truth.part_velocity_from_slide(vb);
        let friction_loss = StrikeContact::of(truth).friction_velocity_loss_m_per_s(truth, vp);
        StrikeObservation {
            velocity_before_m_per_s: vb,
            velocity_after_m_per_s: vb * predicted_ratio(truth, rho, truth.restitution) - friction_loss,
            travel_m: strike_travel_m(truth, vp),
            travel_std_m: 1e-7,
        }
    }

    #[test]
    fn the_slowest_strikes_travel_during_the_contact_is_not_read_as_friction() {
        // The prior is the truth. At 120 mm/min the part moves 4.09 µm, of which its free
        // slide from eq. 13's speed accounts for 3.64: taken as all slide, that would say
        // friction 0.891 of the truth.
        let truth = model();
        let o = observed(&truth, 2.0e-3);
        let vp = truth.part_velocity_from_slide(2.0e-3);
        assert!((truth.slide_distance_stribeck(vp) / o.travel_m - 0.891).abs() < 0.001);
        let mut id = Identifier::new(&truth, &uncertainty(), 5e-5);
        for _ in 0..20 {
            id.observe(&truth, &o);
        }
        assert!((id.friction_scale.value - 1.0).abs() < 1e-3, "{}", id.friction_scale.value);
    }

    #[test]
    fn an_uncertain_contact_stiffness_weighs_the_slowest_strikes_less() {
        // At 120 mm/min the contact's 0.45 µm is 11 % of the travel: with the stiffness
        // uncertain by a factor e (half that on the contact's travel, 0.22 µm beside the fit's
        // 0.1 µm) the strike's friction observation weighs less, the posterior stays wider
        // (0.176 against 0.167: the slow strike's velocity ratio is the larger error).
        let truth = model();
        let o = observed(&truth, 2.0e-3);
        let posterior_std = |contact_stiffness_log: f64| {
            let mut id =
                Identifier::new(&truth, &BeliefUncertainty { contact_stiffness_log, ..uncertainty() }, 5e-5);
            id.observe(&truth, &o);
            id.friction_scale.variance.sqrt()
        };
        let (known, uncertain) = (posterior_std(0.0), posterior_std(1.0));
        assert!(uncertain > 1.04 * known, "{known} {uncertain}");
    }

    #[test]
    fn a_part_heavier_and_less_elastic_than_believed_is_planned_right_after_a_few_strikes() {
        // Truth: the part 30 % heavier, ε 40 % lower, friction 50 % higher than the prior.
        let prior = model();
        let truth = StrikeModel {
            part_mass_kg: prior.part_mass_kg * 1.3,
            restitution: prior.restitution * 0.6,
            friction_kinetic: prior.friction_kinetic * 1.5,
            friction_static: prior.friction_static * 1.5,
            ..prior
        };
        let mut id = Identifier::new(&prior, &uncertainty(), 5e-5);
        for vb in [0.0833, 0.05, 0.02] {
            id.observe(&prior, &observed(&truth, vb));
        }
        let learnt = id.model(&prior);
        // The velocity ratio the estimate predicts is the one the strikes showed (here a
        // heavier, less elastic part slows the slide almost as the prior would: the ratio
        // alone cannot tell them apart)...
        let (rho, eps) = (id.impact.mass_ratio(), id.impact.restitution());
        let true_rho = truth.part_mass_kg / truth.slide_mass_kg;
        let ratio = |r: f64, e: f64| (1.0 - e * r) / (1.0 + r);
        assert!((ratio(rho, eps) - ratio(true_rho, truth.restitution)).abs() < 0.005, "ρ {rho}, ε {eps}");
        // ...and what the plan needs, the travel a strike gives, is right within 5 % in the
        // range the strikes covered, 8 % below it (where the Stribeck rise is extrapolated).
        for (vb, within) in [(0.05, 0.05), (0.01, 0.05), (0.004, 0.08)] {
            let planned = learnt.slide_distance_stribeck(learnt.part_velocity_from_slide(vb));
            let real = truth.slide_distance_stribeck(truth.part_velocity_from_slide(vb));
            assert!((planned / real - 1.0).abs() < within, "at {vb} m/s: planned {planned}, real {real}");
        }
    }
}
