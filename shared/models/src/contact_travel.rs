//! How far a strike moves the part, contact included. The energy balance slides the part
//! from the speed eq. 13 gives it as if the impact were instantaneous; the tip's contact is
//! compliant and lasts about a third of a millisecond, and the part moves meanwhile: 0.6 µm
//! beside a 3.6 µm free slide at the slowest strike (120 mm/min), which a plan leaves short
//! and an identification that leaves it out reads as friction 11 % too low.
//!
//! The contact is the clamped spring-damper of [`crate::contact_law`] (the simulator's law,
//! and a model of a real tip): in normalised time τ = ω·t it ends at τ_s with restitution ε
//! and penetration y_s left, having lasted T = τ_s/ω. Between the slide m_s and the part m_p
//! (M = m_s + m_p), the part: m_p·x_p'' = k·δ + c·δ' = −m·δ'', so
//! x_p' = (m_s/M)·(v − δ') and
//!
//! ```text
//! x_p(T) = (m_s/M)·(v/ω)·(τ_s − y_s) = v_p·(τ_s − y_s) / ((1 + ε)·ω),   v_p = (m_s/M)·(1 + ε)·v,
//! ```
//!
//! v_p being eq. 13's part speed (for ε → 1, v_p·T/2: a half sine of velocity).
//!
//! The table's friction acts through the contact too, but on the pair from outside: it takes
//! m_p·a·T of their momentum while their relative motion (the restitution) hardly changes,
//! so the part leaves, and the slide goes on, a share m_p/M of a·T slower than the impact
//! alone makes them: Δv = (m_p/M)·a(v_p)·T (67 µm/s at 120 mm/min: 0.15 µm less slide, and
//! a slide velocity ratio 3 % lower, which the identification must not read as restitution). Rest to rest the part moves x_p(T) + s(v_p − Δv), s
//! the free slide under Coulomb, Stribeck and viscous friction. Against the simulator
//! (`cell-lab`'s `contact_travel` test) that is within 0.8 % from 120 to 2000 mm/min, where
//! the free slide alone falls 11 % to 0.6 % short. Nothing follows the contact: motion brakes
//! within a few periods, before the slide, left at (m_s − ε·m_p)/M·v, could catch the part
//! again (the simulator counts one contact per strike).

use cell_shared::geometry::reduced_mass_kg;

use crate::contact_law::NormalisedContact;
use crate::strike_model::StrikeModel;

/// The contact of one model's strikes (linear in the part's speed, so computed once).
#[derive(Debug, Clone, Copy)]
pub struct StrikeContact {
    pub duration_s: f64,
    /// The part's travel during the contact over its speed after it (eq. 13's).
    travel_per_part_velocity_s: f64,
    /// m_p / M: the part's share of the momentum friction takes from the pair.
    part_mass_share: f64,
}

impl StrikeContact {
    pub fn of(model: &StrikeModel) -> Self {
        let (m_s, m_p) = (model.slide_mass_kg, model.part_mass_kg);
        let omega_rad_per_s = (model.contact_stiffness_n_per_m / reduced_mass_kg(m_s, m_p)).sqrt();
        let n = NormalisedContact::for_restitution(model.restitution);
        Self {
            duration_s: n.duration / omega_rad_per_s,
            travel_per_part_velocity_s: (n.duration - n.penetration)
                / ((1.0 + n.restitution) * omega_rad_per_s),
            part_mass_share: m_p / (m_s + m_p),
        }
    }

    /// How far the part moves while the contact lasts, for the part speed eq. 13 gives.
    pub fn travel_m(&self, part_velocity_m_per_s: f64) -> f64 {
        self.travel_per_part_velocity_s * part_velocity_m_per_s
    }

    /// What the table's friction through the contact takes from the part's speed and from
    /// the slide's alike: (m_p/M)·a·T, for the part speed eq. 13 gives.
    pub fn friction_velocity_loss_m_per_s(&self, model: &StrikeModel, part_velocity_m_per_s: f64) -> f64 {
        self.part_mass_share * model.deceleration(part_velocity_m_per_s) * self.duration_s
    }

    /// The part's speed when the contact ends: eq. 13's, less what friction took meanwhile.
    pub fn exit_velocity_m_per_s(&self, model: &StrikeModel, part_velocity_m_per_s: f64) -> f64 {
        (part_velocity_m_per_s - self.friction_velocity_loss_m_per_s(model, part_velocity_m_per_s)).max(0.0)
    }

    /// Rest to rest: the travel during the contact and the free slide after it.
    pub fn strike_travel_m(&self, model: &StrikeModel, part_velocity_m_per_s: f64) -> f64 {
        self.travel_m(part_velocity_m_per_s)
            + model.slide_distance_stribeck(self.exit_velocity_m_per_s(model, part_velocity_m_per_s))
    }
}

/// How far a strike that gives the part `part_velocity_m_per_s` (eq. 13) moves it.
pub fn strike_travel_m(model: &StrikeModel, part_velocity_m_per_s: f64) -> f64 {
    StrikeContact::of(model).strike_travel_m(model, part_velocity_m_per_s)
}

/// Inverse of [`strike_travel_m`]: the part speed (eq. 13) that moves the part `distance_m`
/// (bisection: the travel grows with the speed).
pub fn part_velocity_for_strike_travel(model: &StrikeModel, distance_m: f64) -> f64 {
    if distance_m <= 0.0 {
        return 0.0;
    }
    let contact = StrikeContact::of(model);
    let (mut lo, mut hi) = (0.0, 4.0 * model.part_velocity_for(distance_m).max(1e-6));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if contact.strike_travel_m(model, mid) < distance_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// How far one strike at the slide's velocity cap moves the part, by the model's whole
/// friction law and its contact: the most one strike does.
pub fn capped_strike_travel_m(model: &StrikeModel) -> f64 {
    strike_travel_m(model, model.part_velocity_from_slide(model.max_velocity_m_per_s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::model;
    use cell_shared::geometry::GRAVITY_M_PER_S2;

    #[test]
    fn the_default_part_travels_0_6_um_during_the_slowest_strikes_contact() {
        let m = model();
        let c = StrikeContact::of(&m);
        // ω = √(5e7 N/m / 0.6909 kg) = 8507 rad/s; ε 0.85 ends at τ 3.0389, y 0.0909.
        let omega = (5.0e7 / (5.07 * 0.8 / 5.87_f64)).sqrt();
        assert!((c.duration_s - 3.03893 / omega).abs() < 1e-9, "{}", c.duration_s);
        assert!((c.duration_s - 357.2e-6).abs() < 0.1e-6);
        // 120 mm/min: v_p = 3.1957 mm/s (eq. 13), x = v_p·(τ − y)/((1 + ε)·ω) = 0.599 µm.
        let vp = m.part_velocity_from_slide(2.0e-3);
        let expected = vp * (3.03893 - 0.09091) / (1.85 * omega);
        assert!((c.travel_m(vp) - expected).abs() < 1e-11, "{}", c.travel_m(vp));
        assert!((c.travel_m(vp) - 0.599e-6).abs() < 0.001e-6);
        // Friction meanwhile: (m_p/M)·a·T = 0.1363 × 1.375 m/s² × 357 µs = 66.9 µm/s less.
        let a = GRAVITY_M_PER_S2 * 0.14 + 0.4 / 0.8 * vp;
        let lost = vp - c.exit_velocity_m_per_s(&m, vp);
        assert!((lost - 0.8 / 5.87 * a * c.duration_s).abs() < 1e-9, "{lost}");
        assert!((lost - 66.9e-6).abs() < 0.1e-6);
        // Rest to rest 4.09 µm, where the free slide from v_p alone is 3.64 µm.
        let travel = strike_travel_m(&m, vp);
        assert!((travel - 4.089e-6).abs() < 0.002e-6, "{travel}");
        assert!((m.slide_distance_stribeck(vp) - 3.645e-6).abs() < 0.002e-6);
    }

    #[test]
    fn an_elastic_contact_moves_the_part_half_its_speed_for_the_contact() {
        let m = StrikeModel { restitution: 1.0, ..model() };
        let c = StrikeContact::of(&m);
        let vp = 0.01;
        assert!((c.travel_m(vp) - 0.5 * vp * c.duration_s).abs() < 1e-12 * vp);
    }

    #[test]
    fn a_stiffer_contact_is_shorter_by_the_square_root() {
        let soft = StrikeContact::of(&model());
        let stiff = StrikeContact::of(&StrikeModel { contact_stiffness_n_per_m: 2.0e8, ..model() });
        assert!((soft.duration_s / stiff.duration_s - 2.0).abs() < 1e-12);
        assert!((soft.travel_m(0.01) / stiff.travel_m(0.01) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_capped_strike_moves_the_default_part_6_27_mm() {
        let m = model();
        // Coulomb alone (eq. 7) says 6.455 mm; the viscous term takes 0.20 mm of it, and the
        // contact adds 25 µm less the 7 µm friction takes through it.
        let vp = m.part_velocity_from_slide(m.max_velocity_m_per_s);
        assert!((vp * vp / (2.0 * 0.14 * GRAVITY_M_PER_S2) - 6.455e-3).abs() < 0.001e-3);
        assert!((m.slide_distance_stribeck(vp) - 6.2536e-3).abs() < 0.0001e-3);
        let reach = capped_strike_travel_m(&m);
        assert!((reach - 6.2720e-3).abs() < 0.0001e-3, "{reach}");
        // So 20 mm still takes three capped strikes and a final one.
        assert_eq!((20e-3 / reach).floor(), 3.0);
    }

    #[test]
    fn the_inverse_gives_the_speed_back() {
        let m = model();
        for vp in [1e-3, 3.2e-3, 0.02, 0.13] {
            let d = strike_travel_m(&m, vp);
            assert!((part_velocity_for_strike_travel(&m, d) / vp - 1.0).abs() < 1e-9, "{vp}");
        }
        assert_eq!(part_velocity_for_strike_travel(&m, 0.0), 0.0);
    }
}
