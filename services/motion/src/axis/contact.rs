//! Contact detection during a strike, from the encoder alone: once the slide has cruised at
//! the strike velocity long enough to settle, a velocity drop well below the recent mean,
//! near where the part is expected, is the contact. And the slide's velocity right after
//! the contact, read back from the first braking period.

/// Samples averaged for the velocity before contact (and needed before detection arms).
const VELOCITY_WINDOW: usize = 8;
/// Contact is declared when the measured velocity falls this fraction below the cruise mean.
const CONTACT_DROP_FRACTION: f64 = 0.12;
/// ...and at least this many encoder counts per period below it (quantisation noise).
const CONTACT_DROP_MIN_COUNTS: f64 = 3.0;

/// What the detector needs to know of the axis, derived once from the configuration.
#[derive(Debug, Clone, Copy)]
pub struct DetectorSettings {
    /// Cruise periods before a drop counts (the servo settles on the strike velocity).
    pub arm_after_periods: u64,
    pub slide_resolution_m: f64,
    pub period_s: f64,
}

impl DetectorSettings {
    pub fn new(strike_settle_s: f64, slide_resolution_m: f64, period_s: f64) -> Self {
        Self {
            arm_after_periods: ((0.5 * strike_settle_s / period_s) as u64).max(VELOCITY_WINDOW as u64),
            slide_resolution_m,
            period_s,
        }
    }
}

/// One strike's detector (a fresh one per strike).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactDetector {
    velocities: [f64; VELOCITY_WINDOW],
    count: usize,
    cruise_periods: u64,
}

/// What one strike period shows the detector.
#[derive(Debug, Clone, Copy)]
pub struct StrikePeriod {
    /// The reference has reached the strike velocity.
    pub at_speed: bool,
    /// The tip is within the strike margin of the expected contact, or past it.
    pub near_part: bool,
    pub slide_velocity_m_per_s: f64,
    pub strike_velocity_m_per_s: f64,
}

impl ContactDetector {
    /// Returns the velocity before the contact when this period is the contact.
    pub fn observe(&mut self, p: StrikePeriod, settings: &DetectorSettings) -> Option<f64> {
        if !p.at_speed {
            self.cruise_periods = 0;
            return None;
        }
        self.cruise_periods += 1;
        if self.cruise_periods <= settings.arm_after_periods {
            return None;
        }
        // Only a drop near where the part is expected counts as contact (a stall or a
        // disturbance during the run-up must not be mistaken for one).
        if p.near_part && self.count >= VELOCITY_WINDOW {
            let mean = self.velocities.iter().sum::<f64>() / VELOCITY_WINDOW as f64;
            let threshold = (CONTACT_DROP_FRACTION * p.strike_velocity_m_per_s)
                .max(CONTACT_DROP_MIN_COUNTS * settings.slide_resolution_m / settings.period_s);
            if p.slide_velocity_m_per_s < mean - threshold {
                // The newest window entry may already hold the start of the contact.
                let newest = self.velocities[(self.count - 1) % VELOCITY_WINDOW];
                return Some((mean * VELOCITY_WINDOW as f64 - newest) / (VELOCITY_WINDOW - 1) as f64);
            }
        }
        self.velocities[self.count % VELOCITY_WINDOW] = p.slide_velocity_m_per_s;
        self.count += 1;
        None
    }
}

/// The slide's velocity at the end of a contact, from the first braking period after it.
/// Under a constant force F the slide moves x₁ = x₀ + v₀T + ½(F − friction)/m·T², so the
/// velocity at the start of the period is the period's mean velocity minus half the change.
/// The servo's own impulse during the contact is removed, leaving what the contact did.
#[derive(Debug, Clone, Copy)]
pub struct AfterContact {
    /// Force beyond friction the servo applied in the period that saw the contact, × T.
    pub servo_impulse_n_s: f64,
}

impl AfterContact {
    pub fn velocity_m_per_s(
        &self,
        mean_velocity_m_per_s: f64,
        net_force_n: f64,
        mass_kg: f64,
        period_s: f64,
    ) -> f64 {
        let acceleration = net_force_n / mass_kg;
        let at_contact_end = mean_velocity_m_per_s - 0.5 * acceleration * period_s;
        at_contact_end - self.servo_impulse_n_s / mass_kg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETTINGS: DetectorSettings =
        DetectorSettings { arm_after_periods: 10, slide_resolution_m: 0.1e-6, period_s: 1e-3 };

    fn period(v: f64, near_part: bool) -> StrikePeriod {
        StrikePeriod { at_speed: true, near_part, slide_velocity_m_per_s: v, strike_velocity_m_per_s: 0.01 }
    }

    /// Cruises at 10 mm/s for `periods`, then shows `drop`: was it a contact, from ~10 mm/s?
    fn cruise_then(periods: usize, drop: StrikePeriod) -> bool {
        let mut d = ContactDetector::default();
        for _ in 0..periods {
            assert_eq!(d.observe(period(0.01, true), &SETTINGS), None);
        }
        let before = d.observe(drop, &SETTINGS);
        assert!(before.is_none_or(|v| (v - 0.01).abs() < 1e-12), "{before:?}");
        before.is_some()
    }

    #[test]
    fn a_drop_near_the_part_after_arming_is_the_contact() {
        // 12 % of 10 mm/s is 1.2 mm/s: 8.7 mm/s is a contact, 8.9 mm/s is not.
        assert!(cruise_then(30, period(0.0087, true)));
        assert!(!cruise_then(30, period(0.0089, true)));
    }

    #[test]
    fn no_contact_before_arming_or_away_from_the_part() {
        // Armed after 10 cruise periods, and the window needs 8 samples after that.
        assert!(!cruise_then(10, period(0.0, true)));
        assert!(!cruise_then(17, period(0.0, true)));
        assert!(cruise_then(18, period(0.0, true)));
        assert!(!cruise_then(30, period(0.0, false)));
    }

    #[test]
    fn leaving_the_strike_velocity_disarms() {
        let mut d = ContactDetector::default();
        for _ in 0..30 {
            d.observe(period(0.01, true), &SETTINGS);
        }
        d.observe(StrikePeriod { at_speed: false, ..period(0.01, true) }, &SETTINGS);
        assert_eq!(d.observe(period(0.0, true), &SETTINGS), None, "re-arming first");
    }

    #[test]
    fn the_velocity_before_leaves_out_the_newest_sample() {
        let mut d = ContactDetector::default();
        for _ in 0..17 {
            d.observe(period(0.01, true), &SETTINGS);
        }
        // The contact begins in the last window sample (9.6 mm/s): not part of "before".
        d.observe(period(0.0096, true), &SETTINGS);
        let before = d.observe(period(0.005, true), &SETTINGS).expect("a contact");
        assert!((before - 0.01).abs() < 1e-12, "{before}");
    }

    #[test]
    fn after_contact_velocity_inverts_one_period_of_constant_force() {
        // From 4 mm/s under −50 N net on 5 kg for 1 ms: mean velocity 4 − 5 mm/s.
        let (v0, force, mass, t) = (0.004, -50.0, 5.0, 1e-3);
        let mean = v0 + 0.5 * force / mass * t;
        let after = AfterContact { servo_impulse_n_s: 0.0 };
        assert!((after.velocity_m_per_s(mean, force, mass, t) - v0).abs() < 1e-15);
        // A servo impulse of 0.01 N·s during the contact is 2 mm/s not owed to the contact.
        let after = AfterContact { servo_impulse_n_s: 0.01 };
        assert!((after.velocity_m_per_s(mean, force, mass, t) - (v0 - 0.002)).abs() < 1e-15);
    }
}
