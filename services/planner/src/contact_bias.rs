//! Where the tip really meets the part, learnt from the impulses themselves.
//!
//! The planner expects contact at −(offset + radius) in the encoder's frame; the part's
//! true radius and the tip's calibration differ from what the cell believes (±0.2 mm and
//! ±0.1 mm are ordinary), and a push that stops the tip at the believed position would put
//! that error straight into the final offset. The bias b (true contact minus expected) is
//! one constant of the part and the machine, seen by every impulse:
//! - a strike's detected contact position, to within a period's travel (v·T);
//! - a push's travel as the probe measures it: a push to T that moved the part t met it at
//!   T − t, to within the probe's standard error — so the final push is closed on the probe;
//! - a push that moved nothing says only that the part is beyond T: the bias steps past it.

/// A push that moved the part less than this fraction of its distance did not reach it.
const UNTOUCHED_FRACTION: f64 = 0.1;
/// After a push that reached nothing, the bias moves past that push's end by this many
/// standard deviations.
const STEP_PAST_SIGMAS: f64 = 2.0;

use crate::identify::ScalarKalman;

/// The bias: a constant (no process noise), so one scalar Kalman filter.
#[derive(Debug, Clone, Copy)]
pub struct ContactBias(ScalarKalman);

impl ContactBias {
    /// Before any impulse: no bias, with the calibration's prior uncertainty.
    pub fn new(prior_std_m: f64) -> Self {
        Self(ScalarKalman::new(0.0, prior_std_m, 0.0))
    }

    pub fn bias_m(&self) -> f64 {
        self.0.value
    }

    pub fn std_m(&self) -> f64 {
        self.0.variance.sqrt()
    }

    fn update(&mut self, observed_m: f64, std_m: f64) {
        if observed_m.is_finite() && std_m.is_finite() {
            self.0.update(observed_m, std_m);
        }
    }

    /// A strike met the part at `contact_m`, expected (without bias) at `expected_m`, at
    /// `velocity_m_per_s`: the detection is good to a period's travel.
    pub fn observe_strike(&mut self, expected_m: f64, contact_m: f64, velocity_m_per_s: f64, period_s: f64) {
        let std_m = (velocity_m_per_s.abs() * period_s).max(0.5e-6);
        self.update(contact_m - expected_m, std_m);
    }

    /// A push to `target_m` (the bias in force then was `bias_used_m`, so it aimed to move
    /// the part `distance_m`) moved it `travel_m ± travel_std_m` by the probe.
    pub fn observe_push(&mut self, bias_used_m: f64, distance_m: f64, travel_m: f64, travel_std_m: f64) {
        if travel_m >= UNTOUCHED_FRACTION * distance_m {
            self.update(bias_used_m + distance_m - travel_m, travel_std_m);
        } else {
            // The part is further on than the push went: step past it, less sure than before.
            let k = &mut self.0;
            k.value = k.value.max(bias_used_m + distance_m) + STEP_PAST_SIGMAS * k.variance.sqrt();
            k.variance *= 4.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strikes_find_the_bias_slow_ones_weighing_most() {
        // True bias +0.25 mm (the part 0.2 mm larger, the tip 0.05 mm short).
        let mut b = ContactBias::new(0.3e-3);
        let truth = 0.25e-3;
        // A fast strike detected 40 µm late, then slow ones within a micrometre.
        b.observe_strike(-0.05, -0.05 + truth + 40e-6, 0.083, 1e-3);
        b.observe_strike(-0.04, -0.04 + truth + 1e-6, 0.003, 1e-3);
        b.observe_strike(-0.03, -0.03 + truth - 0.5e-6, 0.002, 1e-3);
        assert!((b.bias_m() - truth).abs() < 2e-6, "{}", b.bias_m());
        assert!(b.std_m() < 2e-6);
    }

    #[test]
    fn a_push_closes_the_bias_on_the_probe() {
        // Believed bias 5 µm, true 8 µm: a 20 µm push meets the part 3 µm late, moves it 17.
        let mut b = ContactBias(ScalarKalman::new(5e-6, 3e-6, 0.0));
        b.observe_push(5e-6, 20e-6, 17e-6, 0.2e-6);
        assert!((b.bias_m() - 8e-6).abs() < 0.1e-6, "{}", b.bias_m());
    }

    #[test]
    fn a_push_that_reached_nothing_steps_past_its_end() {
        let mut b = ContactBias::new(2e-6);
        b.observe_push(0.0, 5e-6, 0.1e-6, 0.2e-6);
        assert!((b.bias_m() - 9e-6).abs() < 1e-12, "5 µm and two sigmas past: {}", b.bias_m());
        assert!((b.std_m() - 4e-6).abs() < 1e-12);
    }
}
