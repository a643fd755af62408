//! Online reference generator for the slide: moves a reference (position, velocity,
//! acceleration) toward a target position or a target velocity within velocity and
//! acceleration limits, one servo period at a time.

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reference {
    pub position_m: f64,
    pub velocity_m_per_s: f64,
    pub acceleration_m_per_s2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Goal {
    /// Come to rest at a position.
    Position { target_m: f64, max_velocity_m_per_s: f64, acceleration_m_per_s2: f64 },
    /// Reach and hold a velocity.
    Velocity { target_m_per_s: f64, acceleration_m_per_s2: f64 },
}

impl Reference {
    pub fn at_rest(position_m: f64) -> Self {
        Self::moving(position_m, 0.0)
    }

    /// At a position and velocity, not accelerating (a reference taken from a measurement).
    pub fn moving(position_m: f64, velocity_m_per_s: f64) -> Self {
        Self { position_m, velocity_m_per_s, acceleration_m_per_s2: 0.0 }
    }

    /// Advances one period toward the goal. Returns true once the goal is reached
    /// (at rest on the target, or at the target velocity).
    pub fn advance(&mut self, goal: Goal, period_s: f64) -> bool {
        let v = self.velocity_m_per_s;
        let (desired_v, accel) = match goal {
            Goal::Velocity { target_m_per_s, acceleration_m_per_s2 } => {
                (target_m_per_s, acceleration_m_per_s2)
            }
            Goal::Position { target_m, max_velocity_m_per_s, acceleration_m_per_s2 } => {
                let error = target_m - self.position_m;
                let step = acceleration_m_per_s2 * period_s;
                if error.abs() <= 0.5 * step * period_s && v.abs() <= step {
                    self.position_m = target_m;
                    self.velocity_m_per_s = 0.0;
                    self.acceleration_m_per_s2 = 0.0;
                    return true;
                }
                // Fastest speed from which the remaining distance still allows a stop,
                // one period of look-ahead included.
                let braking =
                    (2.0 * acceleration_m_per_s2 * (error.abs() - v.abs() * period_s).max(0.0)).sqrt();
                (error.signum() * braking.min(max_velocity_m_per_s), acceleration_m_per_s2)
            }
        };
        let max_dv = accel * period_s;
        let dv = (desired_v - v).clamp(-max_dv, max_dv);
        let new_v = v + dv;
        self.position_m += 0.5 * (v + new_v) * period_s;
        self.velocity_m_per_s = new_v;
        self.acceleration_m_per_s2 = dv / period_s;
        matches!(goal, Goal::Velocity { target_m_per_s, .. } if new_v == target_m_per_s)
    }

    /// What the drive does with this reference's velocity through `duration_s` of missed
    /// commands (`DriveCommand::slide_velocity_setpoint_m_per_s`): it holds the velocity, and
    /// brakes at `deceleration_m_per_s2` to stop at `limit_m` at the latest (at once when the
    /// limit is not ahead). Ends not accelerating.
    pub fn hold(&mut self, duration_s: f64, limit_m: f64, deceleration_m_per_s2: f64) {
        let v = self.velocity_m_per_s;
        self.acceleration_m_per_s2 = 0.0;
        if v == 0.0 || duration_s <= 0.0 {
            return;
        }
        let direction = v.signum();
        let room_m = ((limit_m - self.position_m) * direction).max(0.0);
        // The drive's limit on the held speed: no faster than can still stop at the limit.
        let speed = v.abs().min((2.0 * deceleration_m_per_s2 * room_m).sqrt());
        let cruise_s =
            (room_m - stopping_distance_m(speed, deceleration_m_per_s2)).max(0.0) / speed.max(1e-12);
        let (travel_m, end_speed) = if duration_s <= cruise_s {
            (speed * duration_s, speed)
        } else {
            let braking_s = (duration_s - cruise_s).min(speed / deceleration_m_per_s2);
            let end = speed - deceleration_m_per_s2 * braking_s;
            (speed * cruise_s + 0.5 * (speed + end) * braking_s, end)
        };
        self.position_m += direction * travel_m;
        self.velocity_m_per_s = direction * end_speed;
    }
}

/// Distance needed to stop from a velocity at a deceleration.
pub fn stopping_distance_m(velocity_m_per_s: f64, deceleration_m_per_s2: f64) -> f64 {
    velocity_m_per_s * velocity_m_per_s / (2.0 * deceleration_m_per_s2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_move_arrives_without_overshoot() {
        let mut r = Reference::at_rest(-0.1);
        let goal =
            Goal::Position { target_m: -0.06, max_velocity_m_per_s: 0.05, acceleration_m_per_s2: 50.0 };
        let mut max_pos = f64::MIN;
        let mut periods = 0;
        while !r.advance(goal, 1e-3) {
            max_pos = max_pos.max(r.position_m);
            periods += 1;
            assert!(periods < 5000, "never arrived");
        }
        assert_eq!(r.position_m, -0.06);
        assert!(max_pos <= -0.06 + 1e-9, "overshoot to {max_pos}");
        // 40 mm at 50 mm/s is 0.8 s plus ramps of 1 ms.
        assert!((800..=830).contains(&periods), "{periods} periods");
    }

    #[test]
    fn a_hold_cruises_then_stops_at_its_limit() {
        // 50 mm/s, limit 1 mm ahead, 10 m/s²: brakes 125 µm before it, 17.5 ms of cruise.
        let start = Reference::moving(0.0, 0.05);
        let mut r = start;
        r.hold(0.010, 1e-3, 10.0);
        assert!((r.position_m - 0.5e-3).abs() < 1e-12 && r.velocity_m_per_s == 0.05);
        let mut r = start;
        r.hold(0.0175 + 0.0025, 1e-3, 10.0);
        // Half-way through the 5 ms brake: 25 mm/s, 31.25 µm short of the limit.
        assert!((r.velocity_m_per_s - 0.025).abs() < 1e-9, "{r:?}");
        assert!((r.position_m - (1e-3 - 31.25e-6)).abs() < 1e-9, "{r:?}");
        let mut r = start;
        r.hold(1.0, 1e-3, 10.0);
        assert!((r.position_m - 1e-3).abs() < 1e-12 && r.velocity_m_per_s == 0.0, "{r:?}");
        // A limit behind: the drive stops at once. Backwards: the same, mirrored.
        let mut r = start;
        r.hold(0.01, -1e-3, 10.0);
        assert_eq!((r.position_m, r.velocity_m_per_s), (0.0, 0.0));
        let mut r = Reference::moving(0.0, -0.05);
        r.hold(1.0, -1e-3, 10.0);
        assert!((r.position_m + 1e-3).abs() < 1e-12 && r.velocity_m_per_s == 0.0, "{r:?}");
    }

    #[test]
    fn velocity_goal_ramps_at_the_acceleration() {
        let mut r = Reference::at_rest(0.0);
        let goal = Goal::Velocity { target_m_per_s: 0.08, acceleration_m_per_s2: 2.0 };
        let mut periods = 0;
        while !r.advance(goal, 1e-3) {
            periods += 1;
        }
        assert_eq!(periods, 39); // 0.08 / (2 * 1e-3) = 40 steps, the last returns true
        assert!((r.position_m - stopping_distance_m(0.08, 2.0)).abs() < 1e-4);
    }
}
