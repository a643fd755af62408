//! What a perfectly informed planner is expected to need: the yardstick the Monte Carlo
//! and envelope tables set the strategies beside.

use cell_models::contact_travel::capped_strike_travel_m;
use cell_models::strike_model::StrikeModel;
use cell_shared::config::CellConfig;

use crate::random::Lcg;

/// How [`informed_planner_strikes`] counts, for the tables that show it.
pub const INFORMED_ESTIMATE_METHOD: &str = "Informed-planner estimate: an estimate, not a bound. The capped \
     strikes at the truth's mean reach (Coulomb, Stribeck and viscous friction and the travel during the \
     contact, head-on), the final strike, and one correction per strike while the residual, each strike off by \
     the friction and restitution scatter (drawn from the experiment's own seeded source, not the plant's), \
     exceeds the tolerance; a residual below the slowest strike's travel takes one push. A run may need fewer: \
     its own draws differ, and on the fly a strike meets the part turning toward the tip and moves it further \
     than head-on.";

/// Strikes a perfectly informed planner is expected to need for this start and scatter (see
/// [`INFORMED_ESTIMATE_METHOD`]). Not a bound: the scatter it draws is not the run's, and a
/// strike on the fly can move the part further than the head-on reach it counts with; no
/// bound is to be had from Gaussian scatter anyway (a strike on a low draw of friction goes
/// arbitrarily far). The reach is the truth's whole friction law and contact
/// ([`capped_strike_travel_m`]): eq. 7 alone says 6.45 mm for the default part where it
/// moves 6.27 mm, and counts one capped strike too few from 18.9 mm.
pub fn informed_planner_strikes(config: &CellConfig, seed: u64) -> usize {
    let p = &config.plant;
    let smallest_strike_m = cell_lab::smallest_strike_distance_m(config);
    let capped_distance = capped_strike_travel_m(&StrikeModel::plant_truth(config));
    let capped = (p.initial_offset_m / capped_distance).floor() as usize;
    let mut residual = p.initial_offset_m - capped as f64 * capped_distance;
    // A strike's travel goes with v_p²/μ: the friction's scatter, and twice the part
    // speed's (v_p ∝ 1 + ε).
    let sigma = (p.friction_scatter.powi(2)
        + (2.0 * p.restitution_scatter * p.restitution / (1.0 + p.restitution)).powi(2))
    .sqrt();
    let mut rng = Lcg::new(seed);
    let mut strikes = capped + 1;
    loop {
        residual *= sigma * rng.normal().abs();
        if residual < config.tolerance_m() || strikes > 50 {
            return strikes;
        }
        strikes += 1;
        if residual < smallest_strike_m {
            return strikes;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn without_scatter(offset_m: f64) -> CellConfig {
        let set = [
            format!("plant.initial_offset_m={offset_m}"),
            "plant.friction_scatter=0".into(),
            "plant.restitution_scatter=0".into(),
        ];
        CellConfig::from_toml_with_overrides("", &set).unwrap()
    }

    #[test]
    fn the_informed_estimate_counts_capped_strikes_at_the_truths_reach() {
        // The default part's capped strike moves it 6.27 mm: 20 mm and 18.9 mm both take
        // three capped strikes and a final one (eq. 7's 6.45 mm would count two for 18.9).
        assert_eq!(informed_planner_strikes(&without_scatter(20e-3), 1), 4);
        assert_eq!(informed_planner_strikes(&without_scatter(18.9e-3), 1), 4);
        assert_eq!(informed_planner_strikes(&without_scatter(18.7e-3), 1), 3);
    }
}
