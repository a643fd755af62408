//! How far the cell's beliefs about the part may be off, and the bounds that follow: the
//! identification's priors, and the worst part motion allows for while a strike is on.

use super::CellConfig;
use crate::geometry::GRAVITY_M_PER_S2;

/// Standard deviations of a belief's uncertainty a worst-case bound allows for.
pub const BOUND_SIGMAS: f64 = 3.0;

/// One standard deviation of each belief, relative (the contact stiffness's of its log).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeliefUncertainty {
    pub friction: f64,
    pub restitution: f64,
    pub part_mass: f64,
    pub contact_stiffness_log: f64,
}

impl BeliefUncertainty {
    pub fn of(config: &CellConfig) -> Self {
        let p = &config.planner;
        Self {
            friction: p.friction_uncertainty,
            restitution: p.restitution_uncertainty,
            part_mass: p.part_mass_uncertainty,
            contact_stiffness_log: p.contact_stiffness_uncertainty,
        }
    }
}

impl CellConfig {
    /// The most the part's own friction may slow it as it slides: the believed kinetic
    /// friction, [`BOUND_SIGMAS`] of its uncertainty higher, times g.
    pub fn part_deceleration_bound_m_per_s2(&self) -> f64 {
        let p = &self.planner;
        p.friction_kinetic * (1.0 + BOUND_SIGMAS * p.friction_uncertainty) * GRAVITY_M_PER_S2
    }

    /// The least restitution a strike may have: the belief, [`BOUND_SIGMAS`] of its
    /// uncertainty lower (never below 0: a part that keeps no speed of its own).
    pub fn restitution_bound(&self) -> f64 {
        let p = &self.planner;
        (p.restitution * (1.0 - BOUND_SIGMAS * p.restitution_uncertainty)).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bounds_are_three_standard_deviations_past_the_belief() {
        let mut c = CellConfig::default();
        // μk 0.14 with 30 %: 0.14 · 1.9 · 9.81 = 2.609 m/s²; ε 0.85 · (1 − 0.9) = 0.085.
        assert!((c.part_deceleration_bound_m_per_s2() - 2.609).abs() < 1e-3);
        assert!((c.restitution_bound() - 0.085).abs() < 1e-12);
        // A belief held certain is its own bound; a wide one keeps ε at 0.
        c.planner.friction_uncertainty = 0.0;
        c.planner.restitution_uncertainty = 0.5;
        assert!((c.part_deceleration_bound_m_per_s2() - 0.14 * GRAVITY_M_PER_S2).abs() < 1e-12);
        assert_eq!(c.restitution_bound(), 0.0);
        assert_eq!(BeliefUncertainty::of(&c).restitution, 0.5);
    }
}
