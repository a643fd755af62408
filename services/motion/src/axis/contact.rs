//! Contact detection during a strike, for any part/slide mass ratio: the encoder against the
//! free-slide model driven by the force the drive applied (as its samples report it; else
//! the force motion commanded).
//!
//! Integrating that force less the believed friction over the slide mass gives the
//! model's displacement z; the measured position minus it, p = x − z, moves on a straight line
//! while nothing else pushes the slide, whatever the servo does. A contact's impulse J takes
//! J/m_slide off the slide's velocity, so from its onset p falls away from that line at the
//! velocity lost: the deficit is the integral of the velocity residual (a CUSUM with no
//! drift), growing by J/m_slide per second until it crosses a threshold set from the cruise's
//! own scatter. A part of 2 % of the slide struck at 100 mm/min loses the slide 60 µm/s:
//! 60 nm (1.2 counts) per period, crossed in one or two periods. Then the onset is placed
//! back where the broken line through the residuals has its corner, and the slide's velocity
//! before and after the contact, and the impulse, come from the same fit; the braking periods
//! still count while the model holds through them (the brake's force is commanded, known).
//! A heavy part's contact lasts most of a period, so an alarm right after the onset may
//! come while it is on: the slide then coasts one period before braking, if the part cannot
//! be caught meanwhile (`hold_for_the_contact`).

mod fit;

use cell_shared::config::CellConfig;
use fit::{Hinge, Trend};

/// Samples kept (the cruise before a strike at 5000 mm/min lasts 46 periods); the newest are
/// tested against a trend through the rest (the tested span is what a contact may take to
/// show: a 2 % part at 100 mm/min needs two periods).
const WINDOW: usize = 32;
const TESTED: usize = 4;
/// Samples after the alarm (a coasting period, the first braking ones) that still place the
/// onset: the model holds through them while the slide moves (see `model_holds`).
const AFTER_ALARM: usize = 3;
/// Residuals kept for the onset: the last trend sample, the tested ones and those after.
const ONSET_SAMPLES: usize = 1 + TESTED + AFTER_ALARM;
/// The deficit must exceed this many standard deviations of the cruise's scatter about its
/// trend... (quantisation alone is 1/√12 count rms, bounded by half a count; the trend's
/// extrapolation over the tested samples adds less than that)
const THRESHOLD_SIGMAS: f64 = 5.0;
/// ...and at least this many encoder counts (a cruise exactly on whole counts per period
/// shows no scatter at all).
const MIN_DEFICIT_COUNTS: f64 = 1.5;
/// A sample within a period of the onset may have seen only part of the compliant contact;
/// it is left out of the slope once the slope is this many thresholds per period (below, the
/// quantisation of two samples would cost more than the partial impulse).
const REFIT_MIN_THRESHOLDS: f64 = 10.0;
/// After the alarm a period places the onset if the slide moved one way through it, at least
/// this many counts per period at either end (near rest the bearings may hold it)...
const MIN_FOLLOW_COUNTS_PER_PERIOD: f64 = 1.0;
/// ...or if the friction's worst error over it is below this fraction of the deficit there (a
/// fast strike's brake reverses the slide under forces far above the friction).
const FRICTION_ERROR_FRACTION: f64 = 0.05;

/// What the detector needs to know of the axis, derived once from the configuration.
#[derive(Debug, Clone, Copy)]
pub struct DetectorSettings {
    /// Cruise periods before a deficit counts (the servo settles on the strike velocity, and
    /// the window fills).
    pub arm_after_periods: u64,
    pub slide_resolution_m: f64,
    pub period_s: f64,
    pub slide_mass_kg: f64,
    /// The bearings' believed Coulomb friction.
    pub slide_friction_n: f64,
    /// The worst part the beliefs allow for: the most its friction slows it, the least
    /// restitution it leaves the tip with.
    pub part_deceleration_max_m_per_s2: f64,
    pub restitution_min: f64,
}

impl DetectorSettings {
    pub fn new(config: &CellConfig, slide_resolution_m: f64) -> Self {
        let period_s = config.servo_period_s();
        Self {
            arm_after_periods: ((0.5 * config.motion.strike_settle_s / period_s) as u64).max(WINDOW as u64),
            slide_resolution_m,
            period_s,
            slide_mass_kg: config.axes.slide_mass_kg,
            slide_friction_n: config.motion.slide_friction_n,
            part_deceleration_max_m_per_s2: config.part_deceleration_bound_m_per_s2(),
            restitution_min: config.restitution_bound(),
        }
    }

    fn threshold_m(&self, trend: &Trend) -> f64 {
        (THRESHOLD_SIGMAS * trend.rms_m).max(MIN_DEFICIT_COUNTS * self.slide_resolution_m)
    }
}

/// What one period shows the detector.
#[derive(Debug, Clone, Copy)]
pub struct StrikePeriod {
    /// The reference has reached the strike velocity.
    pub at_speed: bool,
    /// The tip is within the strike margin of the expected contact, or past it.
    pub near_part: bool,
    /// This sample follows the last one by exactly one period, whose force the model knows
    /// (after a gap, or a period the drive held without reporting the force it applied, the
    /// drive held a velocity of its own: the model knows nothing of that force).
    pub contiguous: bool,
    pub time_ns: u64,
    pub slide_m: f64,
    /// Mean velocity over the period that ended with this sample.
    pub slide_velocity_m_per_s: f64,
    /// Force the drive applied over that period (else the commanded one), and that less the
    /// believed friction at that velocity.
    pub force_n: f64,
    pub net_force_n: f64,
    /// The force motion commanded for that period, less the same friction: what the model
    /// carries through part of the period to the contact's onset (the drive's own reaction to
    /// a contact within the period is in the reported force, but came after the onset).
    pub commanded_net_force_n: f64,
    /// How much further the slide went over the period for where in it the drive's current
    /// loop delivered the force, than the mean force spread evenly would take it.
    pub shape_m: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    /// Periods since the detector started.
    k: f64,
    /// Measured position less the model's displacement.
    compensated_m: f64,
    model_position_m: f64,
    model_velocity_m_per_s: f64,
    /// What the commanded force alone accelerated the model by over the period that ended
    /// with this sample, and what the drive's own loop added.
    commanded_acceleration_m_per_s2: f64,
    loop_acceleration_m_per_s2: f64,
}

/// The contact as placed back from the residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub time_ns: u64,
    pub position_m: f64,
    pub velocity_before_m_per_s: f64,
    pub velocity_after_m_per_s: f64,
    /// The impulse the contact gave the slide (its mass times the velocity it lost).
    pub impulse_n_s: f64,
}

/// The trend frozen at the alarm and the residuals about it since.
#[derive(Debug, Clone, Copy)]
struct Alarm {
    trend: Trend,
    threshold_m: f64,
    samples: [Sample; ONSET_SAMPLES],
    count: usize,
    /// The first braking period, when the model did not hold through it (the slide stopped).
    stop: Option<Stop>,
}

/// A braking period in which the slide came to rest: how far it went, under what deceleration.
#[derive(Debug, Clone, Copy)]
struct Stop {
    moved_m: f64,
    deceleration_m_per_s2: f64,
}

impl Stop {
    /// The velocity the slide began the period with (the motion's inverse: a full period of
    /// deceleration, or a stop within it).
    fn initial_velocity_m_per_s(&self, period_s: f64) -> f64 {
        let a = self.deceleration_m_per_s2;
        if self.moved_m <= 0.0 {
            0.0
        } else if self.moved_m >= 0.5 * a * period_s * period_s {
            self.moved_m / period_s + 0.5 * a * period_s
        } else {
            (2.0 * a * self.moved_m).sqrt()
        }
    }
}

/// One strike's detector (a fresh one per strike).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactDetector {
    window: [Sample; WINDOW],
    /// Samples since the detector (re)started.
    samples: usize,
    first_time_ns: u64,
    model_position_m: f64,
    model_velocity_m_per_s: f64,
    alarm: Option<Alarm>,
}

/// After a gap the slide must lag where the drive's hold would have taken it by this many
/// counts, and this fraction of the distance held, to show a contact.
const GAP_MIN_COUNTS: f64 = 3.0;
const GAP_MIN_FRACTION: f64 = 0.005;

/// Whether a contact happened during a gap in the samples (motion missed periods; the drive
/// held the velocity on its own, as motion's reference models). The detector's model knows
/// nothing of the force the drive applied then, but a contact leaves the slide behind where
/// the hold would have taken it: the drive's velocity loop takes a time constant or so to
/// make up the impulse (J/m_slide·τ of travel lost: ≈ 10 µm for the default part at the
/// velocity cap, 1.5 µm for a 2 % part; too little to see at the slowest strikes on the
/// lightest parts).
pub fn contact_in_gap(lag_m: f64, held_m_per_s: f64, gap_periods: u64, s: &DetectorSettings) -> bool {
    let held_m = held_m_per_s.abs() * gap_periods as f64 * s.period_s;
    lag_m > GAP_MIN_COUNTS * s.slide_resolution_m + GAP_MIN_FRACTION * held_m
}

impl ContactDetector {
    /// Takes one strike period; true when it shows the contact (brake now, then `follow`).
    pub fn observe(&mut self, p: StrikePeriod, s: &DetectorSettings) -> bool {
        if !p.at_speed || !p.contiguous {
            *self = Self::default();
            return false;
        }
        let sample = self.advance(&p, s);
        self.window[self.samples % WINDOW] = sample;
        self.samples += 1;
        if self.samples < WINDOW || (self.samples as u64) <= s.arm_after_periods {
            return false;
        }
        let trend = Trend::fit(self.oldest(BASELINE_SAMPLES).map(|x| (x.k, x.compensated_m)));
        let threshold_m = s.threshold_m(&trend);
        // Only a deficit near where the part is expected counts as contact (a stall or a
        // disturbance during the run-up must not be mistaken for one).
        if !(p.near_part && trend.at(sample.k) - sample.compensated_m > threshold_m) {
            return false;
        }
        let mut samples = [Sample::default(); ONSET_SAMPLES];
        for (slot, x) in samples.iter_mut().zip(self.newest(1 + TESTED)) {
            *slot = *x;
        }
        self.alarm = Some(Alarm { trend, threshold_m, samples, count: 1 + TESTED, stop: None });
        true
    }

    /// Takes a period after the alarm (braking); true once the onset is as well placed as it
    /// will be (read it with [`Self::contact`]).
    pub fn follow(&mut self, p: StrikePeriod, s: &DetectorSettings) -> bool {
        if !p.contiguous || self.alarm.is_none_or(|a| a.count == ONSET_SAMPLES) {
            return true;
        }
        let sample = self.advance(&p, s);
        let Some(alarm) = self.alarm.as_mut() else { return true };
        let deficit_m = alarm.trend.at(sample.k) - sample.compensated_m;
        if !model_holds(&p, deficit_m, s) {
            let last = alarm.samples[alarm.count - 1];
            // Moving forward, the slide is slowed by its friction less the force commanded.
            let deceleration_m_per_s2 = (s.slide_friction_n - p.force_n) / s.slide_mass_kg;
            if alarm.count == 1 + TESTED && deceleration_m_per_s2 > 0.0 {
                // Less what the current loop's lag added (the brake's force came late).
                let moved_m = p.slide_m - (last.compensated_m + last.model_position_m) - p.shape_m;
                alarm.stop = Some(Stop { moved_m, deceleration_m_per_s2 });
            }
            return true;
        }
        alarm.samples[alarm.count] = sample;
        alarm.count += 1;
        alarm.count == ONSET_SAMPLES
    }

    /// The alarm is raised and not yet followed by a period of its own.
    pub fn alarm_just_raised(&self) -> bool {
        self.alarm.is_some_and(|a| a.count == 1 + TESTED)
    }

    /// At-speed periods the detector needs, from a fresh start, before it can see a contact.
    pub fn periods_to_arm(s: &DetectorSettings) -> u64 {
        s.arm_after_periods.max(WINDOW as u64) + 1
    }

    /// Whether to coast on for one period past the alarm before braking: only when the
    /// onset as placed so far lies within a period of the alarm (the compliant contact may
    /// not be over: braking now would take some of the part's impulse), and the part, even
    /// at the most friction and least restitution the beliefs allow, stays ahead of a
    /// slide that coasts on for two periods at its velocity after the contact (a light part
    /// struck slowly would be caught again: it must be braked for at once).
    pub fn hold_for_the_contact(&self, s: &DetectorSettings) -> bool {
        let (Some(alarm), Some(c)) = (self.alarm.as_ref(), self.contact(s)) else { return false };
        let alarm_s = alarm.samples[TESTED].k * s.period_s;
        let (t, a) = (2.0 * s.period_s, s.part_deceleration_max_m_per_s2);
        let slide_m_per_s = c.velocity_after_m_per_s.max(0.0);
        let part_m_per_s = slide_m_per_s + s.restitution_min * c.velocity_before_m_per_s;
        let part_travel_m = if part_m_per_s > a * t {
            part_m_per_s * t - 0.5 * a * t * t
        } else {
            part_m_per_s * part_m_per_s / (2.0 * a)
        };
        let coast_m = slide_m_per_s * t;
        // The onset is placed to a fraction of a period: a contact placed just over a period
        // before the alarm may have begun just under it, and still be on.
        let may_last = alarm_s - (c.time_ns - self.first_time_ns) as f64 * 1e-9 < 1.5 * s.period_s;
        may_last && coast_m < part_travel_m
    }

    /// The contact placed back from the residuals after the alarm.
    pub fn contact(&self, s: &DetectorSettings) -> Option<Contact> {
        let alarm = self.alarm.as_ref()?;
        let samples = &alarm.samples[..alarm.count];
        let mut residuals = [(0.0, 0.0); ONSET_SAMPLES];
        for (r, x) in residuals.iter_mut().zip(samples) {
            *r = (x.k, x.compensated_m - alarm.trend.at(x.k));
        }
        let (first_k, alarm_k) = (samples[0].k, samples[TESTED].k);
        let residuals = &residuals[..alarm.count];
        let mut hinge = Hinge::fit(residuals, first_k, alarm_k, 0.01 * alarm.threshold_m)?;
        if hinge.deficit_m_per_period > REFIT_MIN_THRESHOLDS * alarm.threshold_m {
            hinge = hinge.refit_after_contact(residuals, first_k, alarm_k).unwrap_or(hinge);
        }
        let after_onset = residuals.iter().filter(|(k, _)| *k > hinge.onset_k).count();
        if let (1, Some(stop)) = (after_onset, alarm.stop) {
            // One sample past the corner leaves its slope open; the stop that followed
            // gives the velocity after the contact, and with it the slope.
            let at_alarm = samples[TESTED];
            let velocity_m_per_s =
                alarm.trend.slope_m_per_period(alarm_k) / s.period_s + at_alarm.model_velocity_m_per_s;
            let lost_m_per_period =
                (velocity_m_per_s - stop.initial_velocity_m_per_s(s.period_s)) * s.period_s;
            let deficit_m = alarm.trend.at(alarm_k) - at_alarm.compensated_m;
            if lost_m_per_period > deficit_m {
                hinge = Hinge {
                    onset_k: alarm_k - deficit_m / lost_m_per_period,
                    deficit_m_per_period: lost_m_per_period,
                };
            }
        }
        let onset = hinge.onset_k;
        // The model's state at the onset, carried on from the last sample before it under
        // the force of the contact's period as it was before the contact: what motion
        // commanded for it, and what the drive's loop added in the period before. The
        // period ends with the loop's reaction to the contact in the model already (a stiff
        // loop gives back most of the contact's impulse within it), which an interpolation
        // would take for the slide's state before the contact.
        let i = samples.iter().rposition(|x| x.k <= onset).unwrap_or(0).min(alarm.count - 2);
        let (a, b) = (samples[i], samples[i + 1]);
        let into_s = (onset - a.k) * s.period_s;
        let acceleration = b.commanded_acceleration_m_per_s2 + a.loop_acceleration_m_per_s2;
        let velocity_before_m_per_s = alarm.trend.slope_m_per_period(onset) / s.period_s
            + a.model_velocity_m_per_s
            + acceleration * into_s;
        let lost_m_per_s = hinge.deficit_m_per_period / s.period_s;
        let model_position_m =
            a.model_position_m + (a.model_velocity_m_per_s + 0.5 * acceleration * into_s) * into_s;
        Some(Contact {
            time_ns: self.first_time_ns + (onset * s.period_s * 1e9).round() as u64,
            position_m: alarm.trend.at(onset) + model_position_m,
            velocity_before_m_per_s,
            velocity_after_m_per_s: velocity_before_m_per_s - lost_m_per_s,
            impulse_n_s: s.slide_mass_kg * lost_m_per_s,
        })
    }

    /// The strike has touched the part (whatever ends it now: the alarm is raised before
    /// a strike is failed for finding nothing, and the strike may coast a period past it).
    pub fn touched(&self) -> bool {
        self.alarm.is_some()
    }

    /// Steps the free-slide model over the period that ended with `p`.
    fn advance(&mut self, p: &StrikePeriod, s: &DetectorSettings) -> Sample {
        if self.samples == 0 && self.alarm.is_none() {
            self.first_time_ns = p.time_ns;
        } else {
            let t = s.period_s;
            let acceleration = p.net_force_n / s.slide_mass_kg;
            self.model_position_m += (self.model_velocity_m_per_s + 0.5 * acceleration * t) * t + p.shape_m;
            self.model_velocity_m_per_s += acceleration * t;
        }
        let k = (p.time_ns - self.first_time_ns) as f64 / (s.period_s * 1e9);
        Sample {
            k: k.round(),
            compensated_m: p.slide_m - self.model_position_m,
            model_position_m: self.model_position_m,
            model_velocity_m_per_s: self.model_velocity_m_per_s,
            commanded_acceleration_m_per_s2: p.commanded_net_force_n / s.slide_mass_kg,
            loop_acceleration_m_per_s2: (p.net_force_n - p.commanded_net_force_n) / s.slide_mass_kg,
        }
    }

    /// The `n` oldest samples in the window, oldest first.
    fn oldest(&self, n: usize) -> impl Iterator<Item = &Sample> + Clone {
        (self.samples - WINDOW..self.samples - WINDOW + n).map(|i| &self.window[i % WINDOW])
    }

    /// The `n` newest samples in the window, oldest first.
    fn newest(&self, n: usize) -> impl Iterator<Item = &Sample> + Clone {
        (self.samples - n..self.samples).map(|i| &self.window[i % WINDOW])
    }
}

/// The free-slide model knows the bearings' friction only while the slide moves one way: a
/// period in which it may have come to rest (and stuck) or reversed is used only if the
/// friction's worst error over it is small beside the deficit the contact left.
fn model_holds(p: &StrikePeriod, deficit_m: f64, s: &DetectorSettings) -> bool {
    let v = p.slide_velocity_m_per_s;
    let half_change = 0.5 * p.net_force_n / s.slide_mass_kg * s.period_s;
    let margin = MIN_FOLLOW_COUNTS_PER_PERIOD * s.slide_resolution_m / s.period_s;
    let one_way = [v - half_change, v + half_change].iter().all(|end| end * v.signum() > margin);
    let friction_error_m = s.slide_friction_n * s.period_s * s.period_s / s.slide_mass_kg;
    one_way || friction_error_m < FRICTION_ERROR_FRACTION * deficit_m
}

/// The trend's samples: the window but the tested ones.
const BASELINE_SAMPLES: usize = WINDOW - TESTED;

#[cfg(test)]
mod tests {
    use super::*;

    const SETTINGS: DetectorSettings = DetectorSettings {
        arm_after_periods: 20,
        slide_resolution_m: 50e-9,
        period_s: 1e-3,
        slide_mass_kg: 5.07,
        slide_friction_n: 2.0,
        // The default beliefs' bounds (μk 0.14 and ε 0.85, 30 % each, three of them).
        part_deceleration_max_m_per_s2: 0.14 * 1.9 * 9.81,
        restitution_min: 0.085,
    };

    #[test]
    fn a_contact_in_a_gap_is_the_slide_lagging_the_drives_hold() {
        // Two periods held at 83.3 mm/s: 166.7 µm; the floor is 3 counts + 0.5 % of that,
        // 0.98 µm. The default part at the cap leaves ≈ 10 µm behind, a 2 % part ≈ 1.5 µm.
        let v = 5.0 / 60.0;
        assert!(contact_in_gap(10e-6, v, 2, &SETTINGS));
        assert!(contact_in_gap(1.5e-6, v, 2, &SETTINGS));
        assert!(!contact_in_gap(0.9e-6, v, 2, &SETTINGS));
        // A long gap holds further, so it takes more lag: 10 periods, 4.3 µm.
        assert!(!contact_in_gap(4.0e-6, v, 10, &SETTINGS));
        assert!(!contact_in_gap(-20e-6, v, 2, &SETTINGS), "ahead of the hold is no contact");
    }

    /// A slide cruising at `v` from an arbitrary start, read by the 50 nm encoder each
    /// period, that loses `lost` m/s at `onset_k` periods (an instant impulse); the servo
    /// commands exactly the friction (no net force), so the model stays put.
    struct Cruise {
        v: f64,
        lost: f64,
        onset_k: f64,
        /// A constant force the model does not know of, as an acceleration.
        unknown_m_per_s2: f64,
        near_part: bool,
    }

    impl Cruise {
        fn at(v: f64) -> Self {
            Self { v, lost: 0.0, onset_k: f64::INFINITY, unknown_m_per_s2: 0.0, near_part: true }
        }

        fn position_m(&self, k: usize) -> f64 {
            let t = k as f64 * SETTINGS.period_s;
            let after_s = (t - self.onset_k * SETTINGS.period_s).max(0.0);
            let x = -0.0213457 + self.v * t + 0.5 * self.unknown_m_per_s2 * t * t - self.lost * after_s;
            (x / SETTINGS.slide_resolution_m).round() * SETTINGS.slide_resolution_m
        }

        fn period(&self, k: usize) -> StrikePeriod {
            let velocity = if k == 0 { self.v } else { (self.position_m(k) - self.position_m(k - 1)) / 1e-3 };
            StrikePeriod {
                at_speed: true,
                near_part: self.near_part,
                contiguous: true,
                time_ns: 5_000_000_000 + k as u64 * 1_000_000,
                slide_m: self.position_m(k),
                slide_velocity_m_per_s: velocity,
                force_n: 2.0,
                net_force_n: 0.0,
                commanded_net_force_n: 0.0,
                shape_m: 0.0,
            }
        }

        /// Observes up to `periods`; the period of the alarm, if any.
        fn alarm(&self, d: &mut ContactDetector, periods: usize) -> Option<usize> {
            (0..periods).find(|&k| d.observe(self.period(k), &SETTINGS))
        }

        /// The alarm's period and the contact placed after following the brake (here: the
        /// same motion) until the detector is done.
        fn contact(&self) -> (usize, Contact) {
            let mut d = ContactDetector::default();
            let alarm = self.alarm(&mut d, 2_000).expect("an alarm");
            let mut k = alarm + 1;
            while !d.follow(self.period(k), &SETTINGS) {
                k += 1;
            }
            (alarm, d.contact(&SETTINGS).expect("a contact"))
        }
    }

    fn onset_error_periods(c: &Contact, onset_k: f64) -> f64 {
        (c.time_ns as f64 - 5e9) / 1e6 - onset_k
    }

    #[test]
    fn quantisation_alone_raises_no_alarm() {
        for v in [1.0 / 600.0, 0.01, 5.0 / 60.0] {
            let mut d = ContactDetector::default();
            assert_eq!(Cruise::at(v).alarm(&mut d, 3_000), None, "{v} m/s");
            assert!(!d.touched());
        }
    }

    #[test]
    fn a_constant_force_the_model_does_not_know_raises_no_alarm() {
        // 1 N of friction more than believed, uncorrected for 0.4 s: the trend's quadratic.
        let cruise = Cruise { unknown_m_per_s2: -1.0 / 5.07, ..Cruise::at(0.05) };
        assert_eq!(cruise.alarm(&mut ContactDetector::default(), 400), None);
    }

    #[test]
    fn a_two_percent_part_at_100_mm_per_min_is_placed_back_within_half_a_period() {
        // Δv = v m_p (1 + ε) / (m_s + m_p) = 60.5 µm/s: 60 nm per period against a threshold
        // of 1.5 counts (75 nm), crossed 1.25 periods after the onset, plus quantisation.
        let v = 1.0 / 600.0;
        let lost = v * 0.02 * 1.85 / 1.02;
        let cruise = Cruise { lost, onset_k: 60.3, ..Cruise::at(v) };
        let (alarm, c) = cruise.contact();
        assert!((61..=63).contains(&alarm), "alarm at {alarm}");
        assert!(onset_error_periods(&c, 60.3).abs() < 0.5, "{c:?}");
        assert!((c.velocity_before_m_per_s - v).abs() < 0.005 * v, "{c:?}");
        assert!((c.velocity_after_m_per_s - (v - lost)).abs() < 20e-6, "{c:?}");
        let impulse = SETTINGS.slide_mass_kg * (c.velocity_before_m_per_s - c.velocity_after_m_per_s);
        assert!((c.impulse_n_s - impulse).abs() < 1e-12);
    }

    #[test]
    fn a_part_as_heavy_as_the_slide_at_5000_mm_per_min_is_placed_back_exactly() {
        // Δv = v (1 + ε) / 2: the first sample after the onset is far past the threshold.
        let v = 5.0 / 60.0;
        let lost = v * 1.85 / 2.0;
        let cruise = Cruise { lost, onset_k: 60.3, ..Cruise::at(v) };
        let (alarm, c) = cruise.contact();
        assert_eq!(alarm, 61);
        assert!(onset_error_periods(&c, 60.3).abs() < 0.01, "{c:?}");
        assert!((c.velocity_before_m_per_s - v).abs() < 1e-4 * v, "{c:?}");
        assert!((c.velocity_after_m_per_s - (v - lost)).abs() < 1e-4 * v, "{c:?}");
    }

    #[test]
    fn no_alarm_before_arming_or_away_from_the_part() {
        // The window fills after 32 samples (more than the 20 settle periods).
        let v = 0.01;
        let early = Cruise { lost: 0.5 * v, onset_k: 20.5, ..Cruise::at(v) };
        let mut d = ContactDetector::default();
        assert_eq!(early.alarm(&mut d, 32), None);
        // Away from the part (a disturbance in the run-up): no alarm, and not the part.
        let away = Cruise { lost: 0.5 * v, onset_k: 40.5, near_part: false, ..Cruise::at(v) };
        let mut d = ContactDetector::default();
        assert_eq!(away.alarm(&mut d, 100), None);
        assert!(!d.touched());
        // Near it, the same step is the contact.
        let mut d = ContactDetector::default();
        assert_eq!(Cruise { near_part: true, ..away }.alarm(&mut d, 100), Some(41));
        assert!(d.touched());
    }

    #[test]
    fn leaving_the_strike_velocity_starts_over() {
        let v = 0.01;
        let cruise = Cruise { lost: 0.5 * v, onset_k: 45.5, ..Cruise::at(v) };
        let mut d = ContactDetector::default();
        assert_eq!(cruise.alarm(&mut d, 40), None);
        d.observe(StrikePeriod { at_speed: false, ..cruise.period(40) }, &SETTINGS);
        // The step at 45.5 comes before the window has filled again.
        assert!((41..60).all(|k| !d.observe(cruise.period(k), &SETTINGS)));
    }

    #[test]
    fn a_heavy_slow_contact_brakes_at_once_and_a_fast_one_coasts_through_it() {
        // Onset 0.3 periods before the alarm: the contact may still be on. At 5000 mm/min the
        // part (ε ≥ 0.085, μk ≤ 0.27) keeps ahead of a slide coasting two more periods; a 2 %
        // part at 120 mm/min does not (it stops within 1.5 µm, the slide covers 4).
        let fast = Cruise { lost: 5.0 / 60.0 * 0.3 * 1.85 / 1.3, onset_k: 60.7, ..Cruise::at(5.0 / 60.0) };
        let mut d = ContactDetector::default();
        assert_eq!(fast.alarm(&mut d, 100), Some(61));
        assert!(d.hold_for_the_contact(&SETTINGS));
        let slow = Cruise { lost: 0.002 * 0.02 * 1.85 / 1.02, onset_k: 60.7, ..Cruise::at(0.002) };
        let mut d = ContactDetector::default();
        assert!(slow.alarm(&mut d, 100).is_some());
        assert!(!d.hold_for_the_contact(&SETTINGS));
    }

    #[test]
    fn a_stop_within_the_period_gives_back_the_velocity_it_began_with() {
        // 0.125 mm/s stopped at 0.25 m/s² goes 31.25 nm; 10 mm/s at 1 m/s² runs the period.
        let stop = Stop { moved_m: 31.25e-9, deceleration_m_per_s2: 0.25 };
        assert!((stop.initial_velocity_m_per_s(1e-3) - 0.125e-3).abs() < 1e-12);
        let run = Stop { moved_m: 10e-6 - 0.5e-6, deceleration_m_per_s2: 1.0 };
        assert!((run.initial_velocity_m_per_s(1e-3) - 0.01).abs() < 1e-12);
        assert_eq!(Stop { moved_m: -1e-9, ..stop }.initial_velocity_m_per_s(1e-3), 0.0);
    }
}
