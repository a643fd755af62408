//! How hard to strike: the paper's energy balance (eq. 13, eq. 15), its constant-velocity
//! baseline, and the adaptive plan that uses identified friction and restitution, the
//! Stribeck/viscous free-slide distance and the travel during the contact
//! ([`cell_models::contact_travel`]).

use cell_shared::messages::Strategy;

use cell_models::contact_travel;
use cell_models::strike_model::StrikeModel;

/// Strike velocity for a part `distance_m` from the centre, inside what the slide delivers.
pub fn strike_velocity(
    strategy: Strategy,
    model: &StrikeModel,
    distance_m: f64,
    constant_m_per_s: f64,
) -> f64 {
    required_velocity(strategy, model, distance_m, constant_m_per_s)
        .clamp(model.min_velocity_m_per_s, model.max_velocity_m_per_s)
}

/// The velocity the strategy's model asks for, before the slide's limits.
fn required_velocity(strategy: Strategy, model: &StrikeModel, distance_m: f64, constant_m_per_s: f64) -> f64 {
    match (strategy, part_velocity_for_distance(strategy, model, distance_m)) {
        (Strategy::EnergyEq15, Some(vp)) => model.slide_velocity_eq15(vp),
        (Strategy::EnergyEq13, Some(vp)) => model.slide_velocity_eq13(vp),
        (_, Some(vp)) => model.slide_velocity_for_part(vp),
        (_, None) => constant_m_per_s,
    }
}

/// The part speed the strategy's energy balance asks for to move the part `distance_m`
/// (Coulomb for the paper's equations; for `adaptive`, Stribeck and viscous friction and the
/// part's travel during the contact); None for `constant`.
pub fn part_velocity_for_distance(strategy: Strategy, model: &StrikeModel, distance_m: f64) -> Option<f64> {
    match strategy {
        Strategy::Constant | Strategy::PositionConstant => None,
        Strategy::EnergyEq13 | Strategy::EnergyEq15 => Some(model.part_velocity_for(distance_m)),
        Strategy::Adaptive => Some(contact_travel::part_velocity_for_strike_travel(model, distance_m)),
    }
}

/// The next impulse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Impulse {
    Strike {
        velocity_m_per_s: f64,
    },
    /// Push the part `distance_m` in sustained contact.
    Push {
        distance_m: f64,
    },
    /// Drive the tip at `velocity_m_per_s` through the contact to `distance_m` past it,
    /// where the part's centre would be on the axis (the paper's baseline).
    Drive {
        velocity_m_per_s: f64,
        distance_m: f64,
    },
}

/// What to do about a part `distance_m` from the centre. `adaptive` falls back to a slow
/// push when even the slowest strike would send the part further than the residual (the
/// paper's methods keep striking at the slowest velocity and overshoot). The paper's
/// baseline drives the tip to where the part would be centred, at its constant velocity.
pub fn plan_impulse(
    strategy: Strategy,
    model: &StrikeModel,
    distance_m: f64,
    constant_m_per_s: f64,
) -> Impulse {
    if strategy == Strategy::PositionConstant {
        let velocity_m_per_s = constant_m_per_s.clamp(model.min_velocity_m_per_s, model.max_velocity_m_per_s);
        return Impulse::Drive { velocity_m_per_s, distance_m };
    }
    let required = required_velocity(strategy, model, distance_m, constant_m_per_s);
    if strategy == Strategy::Adaptive && required < model.min_velocity_m_per_s {
        return Impulse::Push { distance_m };
    }
    Impulse::Strike { velocity_m_per_s: strike_velocity(strategy, model, distance_m, constant_m_per_s) }
}

/// Smallest residual `adaptive` still strikes (the slowest strike's travel); below it the
/// part is pushed.
pub fn smallest_strike_distance_m(model: &StrikeModel) -> f64 {
    contact_travel::strike_travel_m(model, model.part_velocity_from_slide(model.min_velocity_m_per_s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_models::fixtures::model;
    use cell_shared::geometry::GRAVITY_M_PER_S2;

    const MM_PER_MIN: f64 = 60_000.0;

    #[test]
    fn eq7_free_slide() {
        // 3.641 mm of free slide needs 0.1 m/s at μk 0.14.
        assert!((model().part_velocity_for(3.641e-3) - 0.1).abs() < 1e-4);
    }

    #[test]
    fn eq15_and_eq13_for_one_millimetre() {
        // d = 1 mm, μk 0.14, ε 0.85, 0.8 kg on 5.07 kg: 1699.8 / 1968.0 mm/min.
        let m = model();
        let v15 = strike_velocity(Strategy::EnergyEq15, &m, 1e-3, 0.0) * MM_PER_MIN;
        let v13 = strike_velocity(Strategy::EnergyEq13, &m, 1e-3, 0.0) * MM_PER_MIN;
        assert!((v15 - 1699.8).abs() < 0.1, "eq15 {v15}");
        assert!((v13 - 1968.0).abs() < 0.1, "eq13 {v13}");
    }

    #[test]
    fn twenty_millimetres_ask_for_the_cap() {
        let m = model();
        assert_eq!(strike_velocity(Strategy::EnergyEq13, &m, 0.020, 0.0), 5.0 / 60.0);
    }

    #[test]
    fn eq13_reproduces_the_paper_impact() {
        // The paper's impact: slide 139 mm/s gives the part 222 mm/s.
        let v = model().slide_velocity_eq13(0.222);
        assert!((v - 0.139).abs() < 0.002, "{v}");
    }

    #[test]
    fn stribeck_and_viscous_friction_ask_for_more_speed() {
        let m = model();
        // 2.5 µm (v0 ≈ 2.6 mm/s) ends in the Stribeck region: 1.4 % more speed than Coulomb
        // says, i.e. 2.9 % more distance that eq. 7 would leave short.
        let short = m.part_velocity_for_stribeck(2.5e-6) / m.part_velocity_for(2.5e-6);
        assert!((1.01..1.02).contains(&short), "{short}");
        // At 5 mm (v0 ≈ 120 mm/s) the Stribeck term is gone but the viscous one (c/m·v ≈ 4 %
        // of μg at the start) asks for about as much again.
        let long = m.part_velocity_for_stribeck(5e-3) / m.part_velocity_for(5e-3);
        assert!((1.005..1.03).contains(&long), "{long}");
        // And the inverse is consistent.
        let v0 = m.part_velocity_for_stribeck(1e-4);
        assert!((m.slide_distance_stribeck(v0) - 1e-4).abs() < 1e-10);
    }

    #[test]
    fn adaptive_pushes_what_the_slowest_strike_would_overshoot() {
        let m = model();
        // 120 mm/min gives the part 3.20 mm/s (eq. 13), which slides 3.72 µm under Coulomb
        // friction (eq. 7), 3.64 µm with the viscous and Stribeck terms, and moves it 4.09 µm
        // with its travel during the contact: residuals below that are pushed.
        let v0 = m.part_velocity_from_slide(2.0e-3);
        assert!((v0 - 3.196e-3).abs() < 1e-6, "{v0}");
        let smallest = smallest_strike_distance_m(&m);
        let coulomb = v0 * v0 / (2.0 * m.friction_kinetic * GRAVITY_M_PER_S2);
        assert!((coulomb - 3.72e-6).abs() < 0.01e-6, "{coulomb}");
        assert!((smallest - 4.089e-6).abs() < 0.002e-6, "{smallest}");
        assert_eq!(plan_impulse(Strategy::Adaptive, &m, 2.9e-6, 0.0), Impulse::Push { distance_m: 2.9e-6 });
        let Impulse::Strike { velocity_m_per_s } = plan_impulse(Strategy::Adaptive, &m, 10e-6, 0.0) else {
            panic!("10 µm is struck")
        };
        assert!(velocity_m_per_s > 2.0e-3);
        // The paper's methods strike at the slowest velocity instead.
        assert_eq!(
            plan_impulse(Strategy::EnergyEq13, &m, 1e-6, 0.0),
            Impulse::Strike { velocity_m_per_s: 2.0e-3 }
        );
    }

    #[test]
    fn position_constant_drives_to_the_centre_at_its_velocity() {
        let m = model();
        assert_eq!(
            plan_impulse(Strategy::PositionConstant, &m, 70e-6, 500.0 / MM_PER_MIN),
            Impulse::Drive { velocity_m_per_s: 500.0 / MM_PER_MIN, distance_m: 70e-6 }
        );
        // Within what the slide delivers.
        assert_eq!(
            plan_impulse(Strategy::PositionConstant, &m, 1e-3, 1.0),
            Impulse::Drive { velocity_m_per_s: m.max_velocity_m_per_s, distance_m: 1e-3 }
        );
    }

    #[test]
    fn constant_ignores_distance() {
        assert_eq!(strike_velocity(Strategy::Constant, &model(), 1e-6, 0.02), 0.02);
    }
}
