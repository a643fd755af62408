//! Every impulse command is checked against the axis limits before it can move anything.

use cell_shared::config::CellConfig;
use cell_shared::messages::{ImpulseCommand, Reason};

use crate::trajectory::stopping_distance_m;

/// The limits an impulse must respect, derived once from the configuration.
#[derive(Debug, Clone, Copy)]
pub struct ImpulseLimits {
    pub max_velocity_m_per_s: f64,
    pub travel_min_m: f64,
    pub travel_max_m: f64,
    pub brake_deceleration_m_per_s2: f64,
    pub strike_acceleration_m_per_s2: f64,
    pub strike_settle_s: f64,
    pub strike_margin_m: f64,
    pub contact_search_m: f64,
    /// Periods between the contact and the start of braking, at worst (detection delay).
    pub detection_delay_periods: u32,
    pub period_s: f64,
}

impl ImpulseLimits {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let m = &config.motion;
        Self {
            max_velocity_m_per_s: a.slide_max_velocity_m_per_s,
            travel_min_m: a.slide_travel_min_m,
            travel_max_m: a.slide_travel_max_m,
            brake_deceleration_m_per_s2: 0.9 * a.slide_max_acceleration_m_per_s2,
            strike_acceleration_m_per_s2: m.strike_acceleration_m_per_s2,
            strike_settle_s: m.strike_settle_s,
            strike_margin_m: m.strike_margin_m,
            contact_search_m: m.contact_search_m,
            detection_delay_periods: 2,
            period_s: config.servo_period_s(),
        }
    }

    /// Distance before the expected contact at which the strike begins: ramp up, settle at
    /// the strike velocity, plus a margin for the offset estimate's error.
    pub fn strike_run_up_m(&self, velocity_m_per_s: f64) -> f64 {
        stopping_distance_m(velocity_m_per_s, self.strike_acceleration_m_per_s2)
            + velocity_m_per_s * self.strike_settle_s
            + self.strike_margin_m
    }

    /// Furthest the tip may travel past the expected contact: the search distance, the
    /// detection delay and the braking distance.
    pub fn overtravel_m(&self, velocity_m_per_s: f64) -> f64 {
        self.contact_search_m
            + velocity_m_per_s * self.period_s * (self.detection_delay_periods + 1) as f64
            + stopping_distance_m(velocity_m_per_s, self.brake_deceleration_m_per_s2)
    }
}

/// Checks the command's own values (not the cycle/state bookkeeping, which the axis does).
pub fn check_impulse(cmd: &ImpulseCommand, limits: &ImpulseLimits) -> Result<(), Reason> {
    let v = cmd.strike_velocity_m_per_s;
    let contact = cmd.expected_contact_m;
    if !(v.is_finite() && contact.is_finite() && cmd.table_angle_rad.is_finite()) {
        return Err(Reason::NotFinite);
    }
    if v <= 0.0 {
        return Err(Reason::VelocityNotPositive);
    }
    // A relative 1e-9 allowance: 5000 mm/min written as 5000 / 60000 must not be refused
    // for a rounding error in the last bit.
    if v > limits.max_velocity_m_per_s * (1.0 + 1e-9) {
        return Err(Reason::VelocityAboveLimit);
    }
    let start = contact - limits.strike_run_up_m(v);
    let end = contact + limits.overtravel_m(v);
    if start < limits.travel_min_m || end > limits.travel_max_m {
        return Err(Reason::ContactOutOfTravel);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> ImpulseLimits {
        ImpulseLimits::new(&CellConfig::default())
    }

    fn cmd(v: f64, contact: f64) -> ImpulseCommand {
        ImpulseCommand {
            cycle_id: 1,
            strike_number: 1,
            table_angle_rad: 0.0,
            expected_contact_m: contact,
            strike_velocity_m_per_s: v,
            ..Default::default()
        }
    }

    #[test]
    fn a_normal_strike_passes() {
        assert_eq!(check_impulse(&cmd(0.05, -0.05), &limits()), Ok(()));
    }

    #[test]
    fn each_bad_value_is_refused_with_its_reason() {
        let l = limits();
        assert_eq!(check_impulse(&cmd(f64::NAN, -0.05), &l), Err(Reason::NotFinite));
        assert_eq!(check_impulse(&cmd(0.05, f64::INFINITY), &l), Err(Reason::NotFinite));
        assert_eq!(check_impulse(&cmd(0.0, -0.05), &l), Err(Reason::VelocityNotPositive));
        assert_eq!(check_impulse(&cmd(-0.01, -0.05), &l), Err(Reason::VelocityNotPositive));
        // 5000 mm/min is the limit; 5001 mm/min is refused.
        assert_eq!(check_impulse(&cmd(5001.0 / 60_000.0, -0.05), &l), Err(Reason::VelocityAboveLimit));
        assert_eq!(check_impulse(&cmd(0.05, -0.029), &l), Err(Reason::ContactOutOfTravel));
        assert_eq!(check_impulse(&cmd(0.05, -0.119), &l), Err(Reason::ContactOutOfTravel));
    }

    #[test]
    fn overtravel_stays_inside_travel_for_the_fastest_accepted_strike() {
        let l = limits();
        let v = l.max_velocity_m_per_s;
        // The last contact position accepted at full speed still stops inside the soft limit.
        let contact = l.travel_max_m - l.overtravel_m(v);
        assert_eq!(check_impulse(&cmd(v, contact), &l), Ok(()));
        assert!(contact + l.overtravel_m(v) <= l.travel_max_m + 1e-12);
    }
}
