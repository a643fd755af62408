//! The cell's geometry, checked before anything moves: can the slide reach the part, and
//! can the probe measure it where it starts? Both for what the cell believes (`[part]`,
//! `[axes]`) and for the simulator's truth (`plant.part_radius_m`,
//! `plant.tip_position_error_m`, `plant.initial_offset_m`). A part the slide cannot reach
//! would otherwise be found out only at the first strike, and one the probe cannot read
//! only after a revolution.

use super::{CellConfig, ConfigError};
use crate::probe::{Probe, CHECK_MARGIN_FRACTION, MIN_IN_RANGE_FRACTION};

/// Periods between a contact and the start of braking, at worst (motion's detection delay
/// plus the period of the contact itself, as motion's `ImpulseLimits::overtravel_m` counts).
const DETECTION_PERIODS: f64 = 3.0;
/// Motion brakes after contact at this share of the acceleration limit.
const BRAKE_SHARE_OF_MAX_ACCELERATION: f64 = 0.9;

impl CellConfig {
    /// How far past a centred part's edge the tip must be able to go for the cycle's last
    /// impulse: the slowest strike searches `motion.contact_search_m` past the expected
    /// contact, then detects the contact and brakes (motion refuses a strike whose search
    /// and braking would end beyond the travel limit); a push goes at most
    /// `motion.max_push_distance_m` past it.
    pub fn final_impulse_overtravel_m(&self) -> f64 {
        let v = self.axes.slide_min_strike_velocity_m_per_s;
        let brake = BRAKE_SHARE_OF_MAX_ACCELERATION * self.axes.slide_max_acceleration_m_per_s2;
        let strike = self.motion.contact_search_m
            + v * DETECTION_PERIODS * self.servo_period_s()
            + v * v / (2.0 * brake);
        strike.max(self.motion.max_push_distance_m)
    }
}

pub(super) fn check_geometry(c: &CellConfig) -> Result<(), ConfigError> {
    check_belief_reach(c)?;
    check_true_contact(c)?;
    check_start_measurable(c)
}

fn refuse(key: &'static str, value: f64, allowed: String) -> Result<(), ConfigError> {
    Err(ConfigError::OutOfRange { key, value: value.to_string(), allowed })
}

/// A centred part's edge, at x = −part.radius_m, must lie far enough inside the tip's
/// travel for the last strike's search and braking.
fn check_belief_reach(c: &CellConfig) -> Result<(), ConfigError> {
    let (radius, travel_max) = (c.part.radius_m, c.axes.slide_travel_max_m);
    let margin = c.final_impulse_overtravel_m();
    if -radius + margin <= travel_max {
        return Ok(());
    }
    refuse(
        "part.radius_m",
        radius,
        format!(
            "reachable: the tip's travel ends at x = {:.3} mm (axes.slide_travel_max_m) and the last strike at a \
             centred part goes {:.3} mm past its edge (motion.contact_search_m, detection and braking), so \
             part.radius_m >= {:.6} m, or axes.slide_travel_max_m >= {:.6} m",
            travel_max * 1e3,
            margin * 1e3,
            -travel_max + margin,
            -radius + margin
        ),
    )
}

/// The simulated part's edge, seen through the tip's calibration error, must come where
/// the cell expects contact: no later than its contact search allows, no earlier than its
/// strike margin covers (an earlier contact comes before the strike is up to speed).
fn check_true_contact(c: &CellConfig) -> Result<(), ConfigError> {
    let (believed, truth) = (c.part.radius_m, c.true_part_radius_m());
    let error = c.plant.tip_position_error_m;
    // How much sooner than expected (in slide travel) the true tip meets the true part.
    let early = truth + error - believed;
    let (late_limit, early_limit) = (c.motion.contact_search_m, c.motion.strike_margin_m);
    if (-late_limit..=early_limit).contains(&early) {
        return Ok(());
    }
    let (key, value) = match c.plant.part_radius_m {
        Some(r) => ("plant.part_radius_m", r),
        None => ("plant.tip_position_error_m", error),
    };
    refuse(
        key,
        value,
        format!(
            "such that the true part meets the tip between motion.contact_search_m = {:.3} mm after and \
             motion.strike_margin_m = {:.3} mm before the contact the cell expects from part.radius_m = {believed} m; \
             plant.part_radius_m + plant.tip_position_error_m = {:.6} m must be in [{:.6}, {:.6}] m",
            late_limit * 1e3,
            early_limit * 1e3,
            truth + error,
            believed - late_limit,
            believed + early_limit
        ),
    )
}

/// The start offset must leave enough of a revolution inside the probe's range.
fn check_start_measurable(c: &CellConfig) -> Result<(), ConfigError> {
    let probe = Probe::new(&c.axes);
    let (offset, radius) = (c.plant.initial_offset_m, c.true_part_radius_m());
    if probe.measures(offset, radius) {
        return Ok(());
    }
    refuse(
        "plant.initial_offset_m",
        offset,
        format!(
            "measurable: a part {:.3} mm off-centre reads inside the probe's range {} (axes.probe_range_min_m, \
             axes.probe_range_max_m) on {:.1} % of a revolution, at least {:.0} % is needed, so \
             plant.initial_offset_m <= {:.6} m, or a wider probe range",
            offset * 1e3,
            probe.range_text(),
            100.0 * probe.in_range_fraction(offset, radius),
            100.0 * (MIN_IN_RANGE_FRACTION + CHECK_MARGIN_FRACTION),
            probe.max_measurable_offset_m(radius)
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refusal(set: &[&str]) -> String {
        let overrides: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        CellConfig::from_toml_with_overrides("", &overrides).unwrap_err().to_string()
    }

    #[test]
    fn a_part_the_tip_cannot_reach_is_refused_naming_what_would_fit() {
        let text = refusal(&["part.radius_m=0.010"]);
        for needed in ["'part.radius_m' = 0.01", "x = -28.500 mm", "axes.slide_travel_max_m", "1.006 mm"] {
            assert!(text.contains(needed), "{needed}: {text}");
        }
        // Exactly what it names fits.
        let c = CellConfig::default();
        let fits = -c.axes.slide_travel_max_m + c.final_impulse_overtravel_m();
        assert!(CellConfig::from_toml_with_overrides("", &[format!("part.radius_m={}", fits + 1e-9)]).is_ok());
        assert!(
            CellConfig::from_toml_with_overrides("", &[format!("part.radius_m={}", fits - 1e-6)]).is_err()
        );
    }

    #[test]
    fn a_true_part_the_cell_would_miss_or_meet_too_early_is_refused() {
        let text = refusal(&["plant.part_radius_m=0.0285"]);
        assert!(text.contains("plant.part_radius_m") && text.contains("[0.029000, 0.030500] m"), "{text}");
        let text = refusal(&["plant.tip_position_error_m=0.001"]);
        assert!(text.contains("plant.tip_position_error_m") && text.contains("0.031000"), "{text}");
        // The envelope the cell promises: radius ±0.2 mm, tip calibration ±0.1 mm.
        for (r, e) in [(0.0302, 1e-4), (0.0298, -1e-4)] {
            let set = [format!("plant.part_radius_m={r}"), format!("plant.tip_position_error_m={e}")];
            assert!(CellConfig::from_toml_with_overrides("", &set).is_ok(), "{r} {e}");
        }
    }

    #[test]
    fn a_start_offset_beyond_the_probes_range_is_refused_naming_the_range() {
        let narrow = ["axes.probe_range_min_m=-0.002", "axes.probe_range_max_m=0.002"];
        let text = refusal(&[narrow[0], narrow[1], "plant.initial_offset_m=0.02"]);
        for needed in
            ["plant.initial_offset_m", "[-2.000, +2.000] mm", "26 %", "plant.initial_offset_m <= 0.00"]
        {
            assert!(text.contains(needed), "{needed}: {text}");
        }
        // A partly saturated start is fine: 4 mm reads in range on a third of a revolution.
        let set: Vec<String> =
            [narrow[0], narrow[1], "plant.initial_offset_m=0.004"].map(String::from).to_vec();
        assert!(CellConfig::from_toml_with_overrides("", &set).is_ok());
    }
}
