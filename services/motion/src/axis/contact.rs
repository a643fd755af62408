//! Contact detection during a strike, for any part/slide mass ratio: the encoder against the
//! free-slide model driven by the force motion itself commanded.
//!
//! Integrating the commanded force less the believed friction over the slide mass gives the
//! model's displacement z; the measured position minus it, p = x − z, moves on a straight line
//! while nothing else pushes the slide, whatever the servo does. A contact's impulse J takes
//! J/m_slide off the slide's velocity, so from its onset p falls away from that line at the
//! velocity lost: the deficit is the integral of the velocity residual (a CUSUM with no
//! drift), growing by J/m_slide per second until it crosses a threshold set from the cruise's
//! own scatter. A part of 2 % of the slide struck at 100 mm/min loses the slide 60 µm/s:
//! 60 nm (1.2 counts) per period, crossed in one or two periods. Then the onset is placed
//! back where the broken line through the residuals has its corner, and the slide's velocity
//! before and after the contact, and the impulse, come from the same fit.

mod fit;

use cell_shared::config::CellConfig;
use fit::{Hinge, Trend};

/// Samples kept: the newest are tested against a trend through the rest.
const WINDOW: usize = 32;
const TESTED: usize = 4;
/// Samples after the alarm (the first braking periods) that still place the onset; the
/// model holds through the brake as long as the slide moves forward.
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
/// ...or if the friction's worst error over it is below this fraction of the deficit at the
/// alarm (a fast strike's brake reverses the slide under forces far above the friction).
const FRICTION_ERROR_FRACTION: f64 = 0.05;

/// What the detector needs to know of the axis, derived once from the configuration.
#[derive(Debug, Clone, Copy)]
pub struct DetectorSettings {
    /// Cruise periods before a deficit counts (the servo settles on the strike velocity).
    pub arm_after_periods: u64,
    pub slide_resolution_m: f64,
    pub period_s: f64,
    pub slide_mass_kg: f64,
    /// The bearings' believed Coulomb friction.
    pub slide_friction_n: f64,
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
    /// This sample follows the last one by exactly one period (after a gap the drive held a
    /// velocity of its own: the model knows nothing of that force).
    pub contiguous: bool,
    pub time_ns: u64,
    pub slide_m: f64,
    /// Mean velocity over the period that ended with this sample.
    pub slide_velocity_m_per_s: f64,
    /// Force commanded for that period, and that less the believed friction at that velocity.
    pub force_n: f64,
    pub net_force_n: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    /// Periods since the detector started.
    k: f64,
    /// Measured position less the model's displacement.
    compensated_m: f64,
    model_position_m: f64,
    model_velocity_m_per_s: f64,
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
    /// The newest tested deficit and its threshold (a failed strike still says if it touched).
    deficit_m: f64,
    threshold_m: f64,
    alarm: Option<Alarm>,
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
        self.threshold_m = s.threshold_m(&trend);
        self.deficit_m = trend.at(sample.k) - sample.compensated_m;
        // Only a deficit near where the part is expected counts as contact (a stall or a
        // disturbance during the run-up must not be mistaken for one).
        if !(p.near_part && self.deficit_m > self.threshold_m) {
            return false;
        }
        let mut samples = [Sample::default(); ONSET_SAMPLES];
        for (slot, x) in samples.iter_mut().zip(self.newest(1 + TESTED)) {
            *slot = *x;
        }
        self.alarm =
            Some(Alarm { trend, threshold_m: self.threshold_m, samples, count: 1 + TESTED, stop: None });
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
                let moved_m = p.slide_m - (last.compensated_m + last.model_position_m);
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

    /// The onset as placed so far lies within a period of the alarm: the compliant contact
    /// may not be over yet (a heavy part's lasts most of a millisecond).
    pub fn contact_may_last(&self, s: &DetectorSettings) -> bool {
        let Some(alarm) = self.alarm.as_ref() else { return false };
        let alarm_s = alarm.samples[TESTED].k * s.period_s;
        self.contact(s).is_some_and(|c| alarm_s - (c.time_ns - self.first_time_ns) as f64 * 1e-9 < s.period_s)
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
        // The model's state at the onset, between the samples either side of it.
        let i = samples.iter().rposition(|x| x.k <= onset).unwrap_or(0).min(alarm.count - 2);
        let (a, b) = (samples[i], samples[i + 1]);
        let f = (onset - a.k) / (b.k - a.k);
        let lerp = |u: f64, v: f64| u + (v - u) * f;
        let velocity_before_m_per_s = alarm.trend.slope_m_per_period(onset) / s.period_s
            + lerp(a.model_velocity_m_per_s, b.model_velocity_m_per_s);
        let lost_m_per_s = hinge.deficit_m_per_period / s.period_s;
        Some(Contact {
            time_ns: self.first_time_ns + (onset * s.period_s * 1e9).round() as u64,
            position_m: alarm.trend.at(onset) + lerp(a.model_position_m, b.model_position_m),
            velocity_before_m_per_s,
            velocity_after_m_per_s: velocity_before_m_per_s - lost_m_per_s,
            impulse_n_s: s.slide_mass_kg * lost_m_per_s,
        })
    }

    /// The strike so far shows an impulse: the alarm, or a deficit beyond the threshold now.
    pub fn touched(&self) -> bool {
        self.alarm.is_some() || (self.threshold_m > 0.0 && self.deficit_m > self.threshold_m)
    }

    /// Steps the free-slide model over the period that ended with `p`.
    fn advance(&mut self, p: &StrikePeriod, s: &DetectorSettings) -> Sample {
        if self.samples == 0 && self.alarm.is_none() {
            self.first_time_ns = p.time_ns;
        } else {
            let t = s.period_s;
            let acceleration = p.net_force_n / s.slide_mass_kg;
            self.model_position_m += (self.model_velocity_m_per_s + 0.5 * acceleration * t) * t;
            self.model_velocity_m_per_s += acceleration * t;
        }
        let k = (p.time_ns - self.first_time_ns) as f64 / (s.period_s * 1e9);
        Sample {
            k: k.round(),
            compensated_m: p.slide_m - self.model_position_m,
            model_position_m: self.model_position_m,
            model_velocity_m_per_s: self.model_velocity_m_per_s,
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
