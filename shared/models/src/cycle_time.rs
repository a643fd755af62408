//! A lower bound for a cycle's (plant) time, from the axis limits alone: no real cycle is
//! faster, so a measured cycle time reads against it.
//!
//! The method, for a part `d0` from the table axis:
//!
//! - **Strikes** `n`: one strike at the slide's velocity cap moves the part at most
//!   `reach` ([`capped_strike_travel_m`]: the free slide under Coulomb, Stribeck and viscous
//!   friction and the travel during the contact) with the plant's true (mean) friction,
//!   restitution and contact ([`StrikeModel::plant_truth`]).
//!   `n = floor(d0 / reach) + 1`: the capped strikes and the final one (from 20 mm with the
//!   defaults, 3 + 1 = 4); `n = 0` when `d0` is already inside the tolerance.
//! - **On the fly** (`planner.mode = "on-the-fly"`), the table turning at
//!   `ω = min(axes.table_max_velocity_rad_per_s, planner.strike_table_velocity_rad_per_s)`:
//!   - the first strike comes no sooner than the longer of the first measurement
//!     ([`MIN_MEASUREMENT_ARC_RAD`] of table turn at `motion.measure_table_velocity_rad_per_s`)
//!     and the slide's fastest move from `axes.slide_home_m` to the first contact at
//!     `−(d0 + part.radius_m)` (a trapezoid at `axes.slide_max_acceleration_m_per_s2` up to
//!     `axes.slide_max_velocity_m_per_s`, arriving at speed: a strike need not stop there);
//!   - each further strike waits for the part to come round to the slide's line again:
//!     `(n − 1) · 2π / ω`;
//!   - the last strike's result is measured over a whole turn, `2π / ω`: only a whole turn
//!     tells a part's form from its offset, so only a whole turn calls a part centred.
//! - **Stopped** (`planner.mode = "stopped"`), per strike: a full revolution of measurement
//!   at `motion.measure_table_velocity_rad_per_s` (`2π / ω_m`), the table's stop at the
//!   strike's angle at its acceleration limit (`ω_m / α_max`), and the slide's move from home
//!   to the contact (the same trapezoid; every strike's contact taken at the first one's
//!   distance, `d0`, the nearest to home an offset that shrinks allows); between strikes also
//!   the slide's way back home, rest to rest at its limits; the last strike's result is
//!   measured over a full revolution (`2π / ω_m`, the slide's return overlapping it).
//!
//! Left out, so the bound stays a bound: settling (`planner.settle_s` is a choice, not a
//! limit), the table's re-acceleration, the run-up and contact themselves, the messages'
//! delays. A part with nothing to strike (`n = 0`) takes one measurement (a whole turn at
//! `motion.measure_table_velocity_rad_per_s`).

use core::f64::consts::TAU;

use cell_shared::config::{CellConfig, PlannerMode};

use crate::contact_travel::capped_strike_travel_m;
use crate::strike_model::StrikeModel;

/// The least table arc an offset measurement takes (a quarter turn: the first harmonic of
/// the runout needs at least that much of the circle to be told from a constant).
pub const MIN_MEASUREMENT_ARC_RAD: f64 = core::f64::consts::FRAC_PI_2;

/// The fastest a cycle can be, and its parts (plant time, s; see the [module](self) for
/// the method).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CycleTimeBound {
    /// `first_strike_s + between_strikes_s + final_measurement_s`.
    pub total_s: f64,
    /// Strikes the part needs at least: the capped ones plus the final one.
    pub strikes: u32,
    /// From the cycle's acceptance to the first contact.
    pub first_strike_s: f64,
    /// From the first contact to the last.
    pub between_strikes_s: f64,
    /// After the last contact: the measurement that finds the part centred.
    pub final_measurement_s: f64,
}

/// The lower bound for a cycle of `config` on a part `start_offset_m` from the table axis
/// (see the [module](self) for the method).
pub fn lower_bound(config: &CellConfig, start_offset_m: f64) -> CycleTimeBound {
    let d0 = start_offset_m.abs();
    let strikes = strikes_needed(config, d0);
    let measure_velocity = config.motion.measure_table_velocity_rad_per_s;
    if strikes == 0 {
        let measurement_s = TAU / measure_velocity;
        return CycleTimeBound {
            total_s: measurement_s,
            final_measurement_s: measurement_s,
            ..Default::default()
        };
    }
    let a = &config.axes;
    let approach_distance_m = -(d0 + config.part.radius_m) - a.slide_home_m;
    let approach_s = move_time_s(
        approach_distance_m,
        a.slide_max_velocity_m_per_s,
        a.slide_max_acceleration_m_per_s2,
        false,
    );
    let (first_strike_s, per_further_strike_s, final_measurement_s) = match config.planner.mode {
        PlannerMode::OnTheFly => {
            let omega = a.table_max_velocity_rad_per_s.min(config.planner.strike_table_velocity_rad_per_s);
            let first = (MIN_MEASUREMENT_ARC_RAD / measure_velocity).max(approach_s);
            (first, TAU / omega, TAU / omega)
        }
        PlannerMode::Stopped => {
            let revolution_s = TAU / measure_velocity;
            let table_stop_s = measure_velocity / a.table_max_acceleration_rad_per_s2;
            let back_s = move_time_s(
                approach_distance_m,
                a.slide_max_velocity_m_per_s,
                a.slide_max_acceleration_m_per_s2,
                true,
            );
            let first = revolution_s + table_stop_s + approach_s;
            (first, back_s + first, revolution_s)
        }
    };
    let between_strikes_s = (strikes - 1) as f64 * per_further_strike_s;
    CycleTimeBound {
        total_s: first_strike_s + between_strikes_s + final_measurement_s,
        strikes,
        first_strike_s,
        between_strikes_s,
        final_measurement_s,
    }
}

/// `floor(d0 / reach) + 1`, or 0 inside the tolerance (see the module).
fn strikes_needed(config: &CellConfig, d0: f64) -> u32 {
    // A NaN offset counts as centred too: there is nothing to strike toward.
    if d0.is_nan() || d0 <= config.tolerance_m() {
        return 0;
    }
    let truth = StrikeModel::plant_truth(config);
    let reach_m = capped_strike_travel_m(&truth);
    ((d0 / reach_m).floor() as u32).saturating_add(1)
}

/// Shortest time to move `distance_m` from rest with speed `v` and acceleration `a` limits:
/// a trapezoid (a triangle when too short to reach `v`), ending at rest when `stop`, else at
/// whatever speed it reached.
fn move_time_s(distance_m: f64, v: f64, a: f64, stop: bool) -> f64 {
    let d = distance_m.max(0.0);
    // Distance of the speed-up (and, when stopping, of the slow-down too).
    let ramps = if stop { 2.0 } else { 1.0 };
    let ramp_m = ramps * v * v / (2.0 * a);
    if d >= ramp_m {
        ramps * v / a + (d - ramp_m) / v
    } else {
        ramps * (2.0 * (d / ramps) / a).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() < tol
    }

    #[test]
    fn on_the_fly_from_20_mm_with_the_defaults() {
        let config = CellConfig::default();
        let b = lower_bound(&config, 0.020);
        // Reach at the 5000 mm/min cap: the part leaves at 83.33 · 5.07 · 1.85 / 5.87
        // = 133.2 mm/s, which slides 6.455 mm under Coulomb friction, 6.254 mm with the
        // viscous term, and moves 6.272 mm with the travel during the contact: 20 mm takes 3
        // capped strikes and the final one.
        assert_eq!(b.strikes, 4);
        // First strike: the measurement, a quarter turn at π rad/s = 0.5 s, or the slide's
        // 50 mm from home (−100 mm) to the contact (−(20 + 30) mm): 83.33 mm/s reached
        // after 0.4167 ms (17.4 µm), the rest at speed: 0.4167/2 ms + 50 mm / 83.33 mm/s
        // = 0.000208 + 0.6 = 0.600208 s — the slide is the longer.
        assert!(close(b.first_strike_s, 0.600_208_3, 1e-6), "{b:?}");
        // Three more, a revolution at 2π rad/s (1 s) apart: 3 s.
        assert!(close(b.between_strikes_s, 3.0, 1e-12), "{b:?}");
        // The final measurement: a whole turn at 2π rad/s = 1 s (a quarter turn, 0.25 s,
        // cannot tell form from offset).
        assert!(close(b.final_measurement_s, 1.0, 1e-12), "{b:?}");
        // 0.600208 + 3 + 1 = 4.600208 s.
        assert!(close(b.total_s, 4.600_208_3, 1e-6), "{b:?}");
    }

    #[test]
    fn a_slower_strike_table_velocity_stretches_the_wait_between_strikes() {
        let mut config = CellConfig::default();
        config.planner.strike_table_velocity_rad_per_s = core::f64::consts::PI;
        let b = lower_bound(&config, 0.020);
        // 2 s per revolution: 3 × 2 s between, a whole turn (2 s) to measure.
        assert!(close(b.between_strikes_s, 6.0, 1e-12) && close(b.final_measurement_s, 2.0, 1e-12), "{b:?}");
        assert!(close(b.total_s, 0.600_208_3 + 8.0, 1e-6), "{b:?}");
        // And the table's own limit caps it the other way.
        config.planner.strike_table_velocity_rad_per_s = 4.0 * core::f64::consts::PI;
        config.axes.table_max_velocity_rad_per_s = core::f64::consts::PI;
        assert!(close(lower_bound(&config, 0.020).between_strikes_s, 6.0, 1e-12));
    }

    #[test]
    fn near_the_centre_the_measurement_dominates_the_first_strike() {
        let mut config = CellConfig::default();
        // The slide home 35 mm out: 5 mm − 1 mm to the contact of a part 1 mm off-centre
        // takes 0.0482 s, less than the 0.5 s measurement. One strike (1 mm < reach).
        config.axes.slide_home_m = -0.035;
        let b = lower_bound(&config, 1e-3);
        assert_eq!(b.strikes, 1);
        assert!(close(b.first_strike_s, 0.5, 1e-12) && b.between_strikes_s == 0.0, "{b:?}");
        assert!(close(b.total_s, 1.5, 1e-12), "{b:?}");
    }

    #[test]
    fn a_centred_part_takes_one_measurement() {
        let config = CellConfig::default();
        let b = lower_bound(&config, 1e-6);
        assert_eq!(b.strikes, 0);
        // A whole turn at the measuring velocity, π rad/s.
        assert!(close(b.total_s, 2.0, 1e-12) && b.total_s == b.final_measurement_s, "{b:?}");
        assert_eq!(lower_bound(&config, f64::NAN).strikes, 0);
    }

    #[test]
    fn stopped_from_20_mm_with_the_defaults() {
        let mut config = CellConfig::default();
        config.planner.mode = PlannerMode::Stopped;
        let b = lower_bound(&config, 0.020);
        assert_eq!(b.strikes, 4);
        // Per strike: a revolution at π rad/s (2 s), the table's stop from π rad/s at
        // 20 rad/s² (0.15708 s), the approach (0.600208 s): 2.757288 s to the first.
        let first = 2.0 + core::f64::consts::PI / 20.0 + 0.600_208_3;
        assert!(close(b.first_strike_s, first, 1e-6), "{b:?}");
        // Each further one adds the slide's 50 mm back home, rest to rest: 2 × 0.4167 ms of
        // ramps (34.7 µm) + 49.965 mm at 83.33 mm/s = 0.000833 + 0.599583 = 0.600417 s.
        let back = 0.600_416_7;
        assert!(close(b.between_strikes_s, 3.0 * (back + first), 1e-6), "{b:?}");
        // The last measured over a revolution: 2 s. Total 2.757288 + 3 × 3.357705 + 2
        // = 14.830403 s.
        assert!(close(b.final_measurement_s, 2.0, 1e-12), "{b:?}");
        assert!(close(b.total_s, 14.830_403, 1e-5), "{b:?}");
    }

    #[test]
    fn move_times_are_trapezoids_or_triangles() {
        // 1 m/s, 10 m/s²: 0.05 m of ramp. 1 m arriving at speed: 0.1 + 0.95 = 1.05 s;
        // stopping: 0.2 + 0.9 = 1.1 s.
        assert!(close(move_time_s(1.0, 1.0, 10.0, false), 1.05, 1e-12));
        assert!(close(move_time_s(1.0, 1.0, 10.0, true), 1.1, 1e-12));
        // 0.02 m: never at speed; sqrt(2 · 0.02 / 10) = 0.0632 s, or stopping, twice
        // 0.01 m from rest: 2 · sqrt(2 · 0.01 / 10) = 0.0894 s.
        assert!(close(move_time_s(0.02, 1.0, 10.0, false), (0.004f64).sqrt(), 1e-12));
        assert!(close(move_time_s(0.02, 1.0, 10.0, true), 2.0 * (0.002f64).sqrt(), 1e-12));
        assert_eq!(move_time_s(-1.0, 1.0, 10.0, true), 0.0);
    }
}
