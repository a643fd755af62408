//! Every impulse command is checked against the axis limits before it can move anything.

use cell_shared::config::CellConfig;
use cell_shared::messages::{ImpulseCommand, ImpulseMode, Reason};

use crate::trajectory::stopping_distance_m;

/// A push creeps at its own (slowest) velocity over this last distance before the expected
/// contact: the residual is measured to a fraction of a micrometre, so the part is not
/// met earlier, and the creep stays short.
pub const PUSH_SLOW_ZONE_M: f64 = 50e-6;

/// The limits an impulse must respect, derived once from the configuration.
#[derive(Debug, Clone, Copy)]
pub struct ImpulseLimits {
    pub max_velocity_m_per_s: f64,
    /// Slowest strike; a push creeps no faster than this.
    pub min_strike_velocity_m_per_s: f64,
    pub max_push_distance_m: f64,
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
    pub table_max_velocity_rad_per_s: f64,
    /// On the fly, the slide waits and parks at least this far outside the swept circle.
    pub park_clearance_m: f64,
}

impl ImpulseLimits {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let m = &config.motion;
        Self {
            max_velocity_m_per_s: a.slide_max_velocity_m_per_s,
            min_strike_velocity_m_per_s: a.slide_min_strike_velocity_m_per_s,
            max_push_distance_m: m.max_push_distance_m,
            travel_min_m: a.slide_travel_min_m,
            travel_max_m: a.slide_travel_max_m,
            brake_deceleration_m_per_s2: 0.9 * a.slide_max_acceleration_m_per_s2,
            strike_acceleration_m_per_s2: m.strike_acceleration_m_per_s2,
            strike_settle_s: m.strike_settle_s,
            strike_margin_m: m.strike_margin_m,
            contact_search_m: m.contact_search_m,
            detection_delay_periods: 2,
            period_s: config.servo_period_s(),
            table_max_velocity_rad_per_s: a.table_max_velocity_rad_per_s,
            park_clearance_m: m.park_clearance_m,
        }
    }

    /// Distance before the expected contact at which the strike begins: ramp up, settle at
    /// the strike velocity, plus a margin for the offset estimate's error.
    pub fn strike_run_up_m(&self, velocity_m_per_s: f64) -> f64 {
        stopping_distance_m(velocity_m_per_s, self.strike_acceleration_m_per_s2)
            + velocity_m_per_s * self.strike_settle_s
            + self.strike_margin_m
    }

    /// Where an on-the-fly strike waits for the part's angle: its run-up's start, and never
    /// closer to the part's swept circle than the park clearance.
    pub fn awaiting_position_m(&self, expected_contact_m: f64, velocity_m_per_s: f64) -> f64 {
        expected_contact_m - self.strike_run_up_m(velocity_m_per_s).max(self.park_clearance_m)
    }

    /// Distance before the expected contact at which a push starts creeping: the approach
    /// margin, crossed at the slowest strike velocity until [`PUSH_SLOW_ZONE_M`] before the
    /// part, then at the push's own creep velocity.
    pub fn push_run_up_m(&self) -> f64 {
        stopping_distance_m(self.min_strike_velocity_m_per_s, self.strike_acceleration_m_per_s2)
            + self.strike_margin_m.max(PUSH_SLOW_ZONE_M)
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
    let Some(mode) = cmd.impulse_mode() else {
        return Err(Reason::UnknownCode);
    };
    let (omega, park) = (cmd.table_velocity_rad_per_s, cmd.park_position_m);
    if !(v.is_finite()
        && contact.is_finite()
        && cmd.table_angle_rad.is_finite()
        && omega.is_finite()
        && park.is_finite())
    {
        return Err(Reason::NotFinite);
    }
    if omega.abs() > limits.table_max_velocity_rad_per_s * (1.0 + 1e-9) {
        return Err(Reason::TableVelocityAboveLimit);
    }
    // 0: back home. Else outside the swept circle by the clearance, inside the travel.
    if park != 0.0 && !(park >= limits.travel_min_m && park <= contact - limits.park_clearance_m) {
        return Err(Reason::ParkInsideSweep);
    }
    if v <= 0.0 {
        return Err(Reason::VelocityNotPositive);
    }
    let within = |limit: f64| v <= limit * (1.0 + 1e-9);
    let (start, end) = match mode {
        ImpulseMode::Strike => {
            check_strike_velocity(v, limits)?;
            let start = if omega != 0.0 {
                limits.awaiting_position_m(contact, v)
            } else {
                contact - limits.strike_run_up_m(v)
            };
            (start, contact + limits.overtravel_m(v))
        }
        ImpulseMode::Drive => {
            check_strike_velocity(v, limits)?;
            let d = cmd.push_distance_m;
            if !d.is_finite() {
                return Err(Reason::NotFinite);
            }
            // Driven through the part with the table still, to the planned position; the
            // stop at its end is at the brake's deceleration.
            if !(d > 0.0 && omega == 0.0) {
                return Err(Reason::DriveOutOfRange);
            }
            (
                contact - limits.strike_run_up_m(v),
                contact + d + stopping_distance_m(v, limits.brake_deceleration_m_per_s2),
            )
        }
        ImpulseMode::Push => {
            let d = cmd.push_distance_m;
            if !d.is_finite() {
                return Err(Reason::NotFinite);
            }
            // A push drags the tip across a turning part: the table stops for it.
            if !(within(limits.min_strike_velocity_m_per_s)
                && d > 0.0
                && d <= limits.max_push_distance_m
                && omega == 0.0)
            {
                return Err(Reason::PushOutOfRange);
            }
            // The push stops where it was told to: no contact search, no braking distance
            // worth the name at creep speed.
            (
                contact - limits.push_run_up_m(),
                contact + d + stopping_distance_m(v, limits.brake_deceleration_m_per_s2),
            )
        }
    };
    if start < limits.travel_min_m || end > limits.travel_max_m {
        return Err(Reason::ContactOutOfTravel);
    }
    Ok(())
}

/// A strike's (or drive's) velocity: within the slide's limit, and no slower than the
/// slowest strike it delivers. A relative 1e-9 allowance: 5000 mm/min written as
/// 5000 / 60000 must not be refused for a rounding error in the last bit.
fn check_strike_velocity(v: f64, limits: &ImpulseLimits) -> Result<(), Reason> {
    if v > limits.max_velocity_m_per_s * (1.0 + 1e-9) {
        return Err(Reason::VelocityAboveLimit);
    }
    if v < limits.min_strike_velocity_m_per_s * (1.0 - 1e-9) {
        return Err(Reason::VelocityBelowMinimum);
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

    fn push(v: f64, contact: f64, distance: f64) -> ImpulseCommand {
        ImpulseCommand { mode: ImpulseMode::Push.code(), push_distance_m: distance, ..cmd(v, contact) }
    }

    #[test]
    fn strikes_below_the_slowest_deliverable_are_refused() {
        let l = limits();
        // 120 mm/min is the slowest strike; 119 mm/min is refused, and so is an unknown mode.
        assert_eq!(check_impulse(&cmd(120.0 / 60_000.0, -0.05), &l), Ok(()));
        assert_eq!(check_impulse(&cmd(119.0 / 60_000.0, -0.05), &l), Err(Reason::VelocityBelowMinimum));
        assert_eq!(
            check_impulse(&ImpulseCommand { mode: 7, ..cmd(0.05, -0.05) }, &l),
            Err(Reason::UnknownCode)
        );
    }

    #[test]
    fn a_drive_needs_a_still_table_a_distance_and_the_travel_to_stop_in() {
        let l = limits();
        let drive = |v: f64, distance: f64, omega: f64| ImpulseCommand {
            mode: ImpulseMode::Drive.code(),
            push_distance_m: distance,
            table_velocity_rad_per_s: omega,
            ..cmd(v, -0.05)
        };
        assert_eq!(check_impulse(&drive(500.0 / 60_000.0, 70e-6, 0.0), &l), Ok(()));
        // Some millimetres at 2000 mm/min: the part is driven most of the way to the axis.
        assert_eq!(check_impulse(&drive(2000.0 / 60_000.0, 5e-3, 0.0), &l), Ok(()));
        assert_eq!(check_impulse(&drive(500.0 / 60_000.0, 0.0, 0.0), &l), Err(Reason::DriveOutOfRange));
        assert_eq!(check_impulse(&drive(500.0 / 60_000.0, 70e-6, 1.0), &l), Err(Reason::DriveOutOfRange));
        assert_eq!(check_impulse(&drive(500.0 / 60_000.0, f64::NAN, 0.0), &l), Err(Reason::NotFinite));
        assert_eq!(check_impulse(&drive(0.1, 70e-6, 0.0), &l), Err(Reason::VelocityAboveLimit));
        assert_eq!(check_impulse(&drive(1e-3, 70e-6, 0.0), &l), Err(Reason::VelocityBelowMinimum));
        // Its end (and the stop after it) must lie inside the travel.
        assert_eq!(check_impulse(&drive(500.0 / 60_000.0, 0.05, 0.0), &l), Err(Reason::ContactOutOfTravel));
    }

    #[test]
    fn pushes_are_slow_and_short() {
        let l = limits();
        assert_eq!(check_impulse(&push(0.5e-3, -0.05, 3e-6), &l), Ok(()));
        // Faster than the slowest strike, longer than 50 um, or not forward: refused.
        assert_eq!(check_impulse(&push(3e-3, -0.05, 3e-6), &l), Err(Reason::PushOutOfRange));
        assert_eq!(check_impulse(&push(0.5e-3, -0.05, 51e-6), &l), Err(Reason::PushOutOfRange));
        assert_eq!(check_impulse(&push(0.5e-3, -0.05, 0.0), &l), Err(Reason::PushOutOfRange));
        assert_eq!(check_impulse(&push(0.5e-3, -0.05, f64::NAN), &l), Err(Reason::NotFinite));
        // A push drags the tip across a turning part: only with the table still.
        let turning = ImpulseCommand { table_velocity_rad_per_s: 1.0, ..push(0.5e-3, -0.05, 3e-6) };
        assert_eq!(check_impulse(&turning, &l), Err(Reason::PushOutOfRange));
        // A push that would carry the tip past the soft limit.
        assert_eq!(
            check_impulse(&push(0.5e-3, l.travel_max_m - 1e-6, 2e-6), &l),
            Err(Reason::ContactOutOfTravel)
        );
    }

    #[test]
    fn a_strike_on_the_fly_is_inside_the_tables_limit_and_parks_outside_the_part() {
        let l = limits();
        let fly = |omega: f64, park: f64| ImpulseCommand {
            table_velocity_rad_per_s: omega,
            park_position_m: park,
            ..cmd(0.05, -0.05)
        };
        assert_eq!(check_impulse(&fly(6.0, -0.052), &l), Ok(()));
        assert_eq!(check_impulse(&fly(-6.0, 0.0), &l), Ok(()));
        let over = l.table_max_velocity_rad_per_s * 1.01;
        assert_eq!(check_impulse(&fly(over, -0.052), &l), Err(Reason::TableVelocityAboveLimit));
        assert_eq!(check_impulse(&fly(f64::NAN, -0.052), &l), Err(Reason::NotFinite));
        assert_eq!(check_impulse(&fly(6.0, f64::INFINITY), &l), Err(Reason::NotFinite));
        // Closer to the part than the clearance (1 mm), or beyond the travel: refused.
        assert_eq!(check_impulse(&fly(6.0, -0.0505), &l), Err(Reason::ParkInsideSweep));
        assert_eq!(check_impulse(&fly(6.0, -0.2), &l), Err(Reason::ParkInsideSweep));
        // A strike waits no closer than the clearance, however slow its run-up.
        assert!(
            (l.awaiting_position_m(-0.05, 2e-3) - (-0.05 - l.strike_run_up_m(2e-3).max(1e-3))).abs() < 1e-12
        );
        assert!(l.awaiting_position_m(-0.05, 2e-3) <= -0.051);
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
