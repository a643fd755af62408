//! How far a strike on the fly turns the part off its aim, learnt from the strikes.
//!
//! On the turning table the part's edge slides across the tip while the tip pushes it, so
//! the tip's friction pushes the part sideways too, and it leaves turned from the strike's
//! direction (by up to atan of the tip's friction: 8.5° at 0.15). The cell knows no tip
//! friction; it sees the turn in where each strike lands. The landing, measured, against the
//! landing the aim predicted, both seen from where the part started: the angle between them
//! is the turn the aim did not count (rotating the part's departure turns its whole slide
//! about its start, to first order, as friction and Coriolis are the same in every
//! direction). One constant of the tip and the part, seen by every strike with a weight of
//! its travel over the measurement's error: a short strike teaches little.
//!
//! The aim then plans the slide from the departure it will have, and the strike is turned
//! the other way by as much.

use nalgebra::Vector2;

use crate::identify::ScalarKalman;

/// Before any strike: no turn, within ± this (one standard deviation; a tip friction of
/// 0.3 turns a strike by 0.29 rad).
const PRIOR_STD_RAD: f64 = 0.2;
/// How much the turn may change from one strike to the next (it depends on how long the
/// edge keeps sliding, which differs with the strike's speed and the part's offset).
const PROCESS_STD_RAD: f64 = 0.01;
/// However well measured, a strike's turn differs from the next one's by about this much
/// (the edge slides through a short strike's contact, not through a long one's; the
/// friction under the part differs from place to place): the floor of an observation's error.
const TURN_SCATTER_RAD: f64 = 0.05;
/// A strike that moved the part less than this many measurement errors tells nothing of
/// its direction.
const MIN_TRAVEL_SIGMAS: f64 = 5.0;
/// No turn larger than this is believed (a landing this far off its direction is another
/// fault: a slip, a missed contact).
const MAX_TURN_RAD: f64 = 0.6;

/// The turn of the part's departure from the strike's direction (table frame,
/// counter-clockwise positive).
#[derive(Debug, Clone, Copy)]
pub struct StrikeDeflection(ScalarKalman);

impl Default for StrikeDeflection {
    fn default() -> Self {
        Self(ScalarKalman::new(0.0, PRIOR_STD_RAD, PROCESS_STD_RAD))
    }
}

impl StrikeDeflection {
    /// The turn believed now.
    pub fn rad(&self) -> f64 {
        self.0.value.clamp(-MAX_TURN_RAD, MAX_TURN_RAD)
    }

    /// A strike from `start_m` the aim predicted to land at `predicted_m`, planned with a
    /// turn of `planned_rad`, measured at `landed_m` to within `std_m` (table frame).
    pub fn observe(
        &mut self,
        planned_rad: f64,
        (start_m, predicted_m): (Vector2<f64>, Vector2<f64>),
        landed_m: Vector2<f64>,
        std_m: f64,
    ) {
        let (planned, moved) = (predicted_m - start_m, landed_m - start_m);
        let travel_m = moved.norm().min(planned.norm());
        // Written so that a NaN, which compares false, teaches nothing.
        let long_enough = travel_m > MIN_TRAVEL_SIGMAS * std_m;
        if !long_enough {
            return;
        }
        let missed_rad = planned.perp(&moved).atan2(planned.dot(&moved));
        if missed_rad.abs() > MAX_TURN_RAD {
            return;
        }
        // The turn the plan counted, plus what it missed by.
        let observed = planned_rad + missed_rad;
        self.0.update(observed, (std_m / travel_m).hypot(TURN_SCATTER_RAD));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn turned(v: Vector2<f64>, rad: f64) -> Vector2<f64> {
        let (s, c) = rad.sin_cos();
        Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
    }

    #[test]
    fn learns_the_turn_of_strikes_that_land_beside_their_aim() {
        // A tip that turns every strike by 0.15 rad: the plan predicts the landing with the
        // turn believed; the part lands turned by what it misses. Within 0.01 rad in 5.
        let truth = 0.15;
        let mut d = StrikeDeflection::default();
        let start = Vector2::new(0.02, 0.005);
        for k in 0..5 {
            let aimed = -start * 0.9_f64.powi(k);
            let predicted = start + aimed;
            let landed = start + turned(aimed, truth - d.rad());
            d.observe(d.rad(), (start, predicted), landed, 0.3e-6);
        }
        assert!((d.rad() - truth).abs() < 0.01, "{}", d.rad());
    }

    #[test]
    fn a_short_strike_teaches_nothing_of_direction() {
        let mut d = StrikeDeflection::default();
        let start = Vector2::new(1e-6, 0.0);
        d.observe(0.0, (start, Vector2::zeros()), Vector2::new(1e-6, 1e-6), 0.3e-6);
        assert_eq!(d.rad(), 0.0);
    }

    #[test]
    fn a_landing_far_off_its_direction_is_not_a_turn() {
        let mut d = StrikeDeflection::default();
        let start = Vector2::new(0.01, 0.0);
        d.observe(0.0, (start, Vector2::zeros()), Vector2::new(0.01, 0.01), 0.3e-6);
        assert_eq!(d.rad(), 0.0);
    }
}
