//! The rotary table's set-points: the measuring speed, and bringing the table to an angle
//! and holding it there within its velocity and acceleration limits.

use cell_shared::config::CellConfig;

use super::stream_guard::Measured;

/// Proportional gain of the table's angle hold (1/s).
const TABLE_ANGLE_GAIN_PER_S: f64 = 20.0;

#[derive(Debug, Clone, Copy)]
pub struct TableAxis {
    /// The angle held while the slide strikes or pushes.
    pub hold_rad: f64,
    pub measure_rad_per_s: f64,
    /// What the table does while the slide stands still: the measuring speed; during an
    /// on-the-fly cycle the strikes' speed (the planner measures at it); after an abort 0
    /// (until the next cycle).
    pub standstill_rad_per_s: f64,
    max_rad_per_s: f64,
    max_accel_rad_per_s2: f64,
    align_tolerance_rad: f64,
    period_s: f64,
}

impl TableAxis {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        Self {
            hold_rad: 0.0,
            measure_rad_per_s: config.motion.measure_table_velocity_rad_per_s,
            standstill_rad_per_s: config.motion.measure_table_velocity_rad_per_s,
            max_rad_per_s: a.table_max_velocity_rad_per_s,
            max_accel_rad_per_s2: a.table_max_acceleration_rad_per_s2,
            align_tolerance_rad: config.motion.align_tolerance_rad,
            period_s: config.servo_period_s(),
        }
    }

    /// Velocity set-point that brings the table to an angle and holds it there: no faster
    /// than it can still stop in the remaining angle, and a proportional hold close in.
    pub fn velocity_to(&self, target_rad: f64, m: &Measured) -> f64 {
        let error = target_rad - m.table_rad;
        let braking = (self.max_accel_rad_per_s2 * error.abs()).sqrt();
        error.signum() * braking.min(TABLE_ANGLE_GAIN_PER_S * error.abs()).min(self.max_rad_per_s)
    }

    /// At the angle and nearly still.
    pub fn aligned(&self, target_rad: f64, m: &Measured) -> bool {
        (target_rad - m.table_rad).abs() < self.align_tolerance_rad
            && m.table_rate_rad_per_s.abs() < 10.0 * self.align_tolerance_rad / self.period_s
    }

    /// At `velocity_rad_per_s` (within 2 %): an on-the-fly strike may be timed.
    pub fn at_speed(velocity_rad_per_s: f64, m: &Measured) -> bool {
        (m.table_rate_rad_per_s - velocity_rad_per_s).abs() <= 0.02 * velocity_rad_per_s.abs()
    }

    /// A set-point within the table's velocity limit.
    pub fn limited(&self, velocity_rad_per_s: f64) -> f64 {
        velocity_rad_per_s.clamp(-self.max_rad_per_s, self.max_rad_per_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approaching_an_angle_the_table_can_always_stop() {
        let config = CellConfig::default();
        let table = TableAxis::new(&config);
        let accel = config.axes.table_max_acceleration_rad_per_s2;
        let at = |rad: f64| Measured { table_rad: rad, ..Default::default() };
        // Far away: the velocity limit; 0.1 rad away: sqrt(a·0.1), half the braking margin.
        assert_eq!(table.velocity_to(100.0, &at(0.0)), config.axes.table_max_velocity_rad_per_s);
        assert!((table.velocity_to(0.1, &at(0.0)) - (accel * 0.1).sqrt()).abs() < 1e-12);
        // Close in: proportional, and the other way round.
        assert!((table.velocity_to(-1e-4, &at(0.0)) + TABLE_ANGLE_GAIN_PER_S * 1e-4).abs() < 1e-12);
        assert!(table.aligned(0.0, &at(0.5 * config.motion.align_tolerance_rad)));
        assert!(!table.aligned(0.0, &at(2.0 * config.motion.align_tolerance_rad)));
    }
}
