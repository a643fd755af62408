//! The slide's position controller: a reference (position, velocity, acceleration) and the
//! force that makes the slide follow it — mass × the reference's acceleration, a PD loop on
//! the error, and friction feed-forward — with gains derived from the configured bandwidth.

use cell_shared::config::CellConfig;

use crate::trajectory::{Goal, Reference};

/// Damping ratio of the position loop.
const DAMPING: f64 = 0.8;

#[derive(Debug, Clone, Copy)]
pub struct PositionController {
    /// Advanced to the end of the period the next command acts over; changed only by the
    /// intent methods below, so every change says what it is for.
    reference: Reference,
    mass_kg: f64,
    kp_n_per_m: f64,
    kd_n_s_per_m: f64,
    friction_n: f64,
    viscous_n_s_per_m: f64,
    max_force_n: f64,
    /// The fastest the position loop may ask the slide to go while it catches up with its
    /// reference (see [`Self::force`]).
    max_catch_up_m_per_s: f64,
    period_s: f64,
}

impl PositionController {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let m = &config.motion;
        let omega = core::f64::consts::TAU * m.position_bandwidth_hz;
        Self {
            reference: Reference::default(),
            mass_kg: a.slide_mass_kg,
            kp_n_per_m: a.slide_mass_kg * omega * omega,
            kd_n_s_per_m: 2.0 * DAMPING * a.slide_mass_kg * omega,
            friction_n: m.slide_friction_n,
            viscous_n_s_per_m: m.slide_viscous_n_s_per_m,
            max_force_n: a.slide_max_force_n,
            // Half way from the speed limit to where motion's own monitor trips overspeed.
            max_catch_up_m_per_s: a.slide_max_velocity_m_per_s * (1.0 + 0.5 * m.overspeed_margin),
            period_s: config.servo_period_s(),
        }
    }

    /// The reference, at the end of the period the next command acts over.
    pub fn reference(&self) -> Reference {
        self.reference
    }

    /// One period toward `goal`; true once the goal is reached (see [`Reference::advance`]).
    pub fn toward(&mut self, goal: Goal) -> bool {
        self.reference.advance(goal, self.period_s)
    }

    /// Re-bases the reference on the slide at rest at `slide_m` (the loop then holds it there).
    pub fn rebase_at_rest(&mut self, slide_m: f64) {
        self.reference = Reference::at_rest(slide_m);
    }

    /// Re-bases the reference on the slide as measured, moving: a stop or a new move starts
    /// from where the slide is, not from where the reference ran ahead to.
    pub fn rebase_moving(&mut self, slide_m: f64, velocity_m_per_s: f64) {
        self.reference = Reference::moving(slide_m, velocity_m_per_s);
    }

    /// Carries the reference through `duration_s` as the drive holds its last set-point
    /// (see [`Reference::hold`]).
    pub fn hold_for(&mut self, duration_s: f64, limit_m: f64, deceleration_m_per_s2: f64) {
        self.reference.hold(duration_s, limit_m, deceleration_m_per_s2);
    }

    /// For tests that stand in for the drive between samples.
    #[cfg(test)]
    pub fn reference_mut(&mut self) -> &mut Reference {
        &mut self.reference
    }

    /// The reference's position and velocity before this period's step. The encoder shows
    /// the start of the period (and its velocity is the mean of the last one), so the loop
    /// compares like with like: compared with the end of the step, it chases a one-period
    /// lead and adds the feed-forward's velocity step a second time (a retract from rest then
    /// overshoots its speed by half).
    pub fn reference_now(&self) -> (f64, f64) {
        let r = &self.reference;
        let t = self.period_s;
        let velocity_before = r.velocity_m_per_s - r.acceleration_m_per_s2 * t;
        (r.position_m - (velocity_before + 0.5 * r.acceleration_m_per_s2 * t) * t, velocity_before)
    }

    /// The force for this period, within the motor's limit. The PD loop written as the
    /// velocity the position error asks for (the reference's, plus kp/kd of the error) and a
    /// damper toward it, so that velocity can be capped: a slide that fell behind a reference
    /// at the speed limit (a stall, a late command, the part pushing back) catches up no faster
    /// than [`Self::max_catch_up_m_per_s`], not 13 mm/s over the limit for a period's lag
    /// at 5000 mm/min (kp/kd = 157 /s). Below the cap it is the PD loop exactly.
    pub fn force(&self, slide_m: f64, slide_velocity_m_per_s: f64) -> f64 {
        let r = &self.reference;
        let (position_now, velocity_before) = self.reference_now();
        let asked_m_per_s = (velocity_before
            + self.kp_n_per_m / self.kd_n_s_per_m * (position_now - slide_m))
            .clamp(-self.max_catch_up_m_per_s, self.max_catch_up_m_per_s);
        let force = self.mass_kg * r.acceleration_m_per_s2
            + self.kd_n_s_per_m * (asked_m_per_s - slide_velocity_m_per_s)
            + self.friction_feed_forward(r.velocity_m_per_s);
        force.clamp(-self.max_force_n, self.max_force_n)
    }

    /// The slide's believed bearing friction at a velocity (Coulomb plus viscous).
    pub fn friction_feed_forward(&self, velocity_m_per_s: f64) -> f64 {
        let direction = if velocity_m_per_s > 0.0 {
            1.0
        } else if velocity_m_per_s < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.friction_n * direction + self.viscous_n_s_per_m * velocity_m_per_s
    }

    /// Where the reference comes to rest braking at `deceleration_m_per_s2`.
    pub fn stop_point_m(&self, deceleration_m_per_s2: f64) -> f64 {
        let r = &self.reference;
        r.position_m + r.velocity_m_per_s * r.velocity_m_per_s.abs() / (2.0 * deceleration_m_per_s2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller() -> (PositionController, CellConfig) {
        let config = CellConfig::default();
        (PositionController::new(&config), config)
    }

    #[test]
    fn on_the_reference_at_constant_speed_only_friction_is_asked_for() {
        let (mut c, config) = controller();
        c.reference = Reference::moving(0.01, 0.05);
        let expected = config.motion.slide_friction_n + config.motion.slide_viscous_n_s_per_m * 0.05;
        // The slide sits where the reference was at the start of the period.
        let (x, v) = c.reference_now();
        assert!((c.force(x, v) - expected).abs() < 1e-9);
    }

    #[test]
    fn a_ramp_asks_for_mass_times_acceleration_and_the_gains_for_an_error() {
        let (mut c, config) = controller();
        let period = config.servo_period_s();
        c.reference = Reference::at_rest(0.0);
        c.reference.advance(Goal::Velocity { target_m_per_s: 0.05, acceleration_m_per_s2: 10.0 }, period);
        // At rest where the reference started: m·a plus the friction of the new velocity.
        let m = config.axes.slide_mass_kg;
        let ff = config.motion.slide_friction_n + config.motion.slide_viscous_n_s_per_m * 0.01;
        assert!((c.force(0.0, 0.0) - (m * 10.0 + ff)).abs() < 1e-9);
        // 10 µm behind: kp = m ω² more per metre (40 Hz by default).
        let omega = core::f64::consts::TAU * config.motion.position_bandwidth_hz;
        let extra = c.force(-10e-6, 0.0) - c.force(0.0, 0.0);
        assert!((extra - m * omega * omega * 10e-6).abs() < 1e-9, "{extra} N");
        // Clamped to the motor.
        assert_eq!(c.force(0.0, -10.0), config.axes.slide_max_force_n);
    }

    #[test]
    fn a_slide_behind_a_reference_at_the_speed_limit_catches_up_no_faster_than_the_cap() {
        let (mut c, config) = controller();
        let v_max = config.axes.slide_max_velocity_m_per_s;
        let cap = v_max * (1.0 + 0.5 * config.motion.overspeed_margin);
        c.reference = Reference::moving(0.01, v_max);
        let (x, _) = c.reference_now();
        let ff = c.friction_feed_forward(v_max);
        // A period's travel behind (83 µm) at the limit: the PD loop would ask for
        // kp/kd·83 µm, 13 mm/s over the limit; capped, the damper pulls to the cap only.
        let lag_m = v_max * config.servo_period_s();
        let kd = c.kd_n_s_per_m;
        assert!((c.force(x - lag_m, v_max) - (ff + kd * (cap - v_max))).abs() < 1e-9);
        // At the cap it asks for no more than friction; beyond it, for braking.
        assert!((c.force(x - lag_m, cap) - ff).abs() < 1e-9);
        assert!(c.force(x - lag_m, cap + 1e-3) < ff);
        // Within the cap the loop is the PD loop: 10 µm behind at half the limit.
        c.reference = Reference::moving(0.01, 0.5 * v_max);
        let (x, v) = c.reference_now();
        let extra = c.force(x - 10e-6, v) - c.force(x, v);
        assert!((extra - c.kp_n_per_m * 10e-6).abs() < 1e-9, "{extra} N");
    }

    #[test]
    fn the_stop_point_is_v_squared_over_two_a_ahead() {
        let (mut c, _) = controller();
        c.reference = Reference::moving(0.0, -0.05);
        assert!((c.stop_point_m(10.0) + 125e-6).abs() < 1e-12);
    }
}
