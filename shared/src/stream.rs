//! Is a sensor sample a valid successor of the last valid one? Motion and the planner ask
//! the same question of the same stream, so the rule lives here once.

use crate::config::CellConfig;
use crate::messages::{Reason, SensorSample};

#[derive(Debug, Clone, Copy)]
pub struct SuccessorCheck {
    period_ns: u64,
    /// Slide readings outside the travel the hard stops allow are not positions.
    slide_min_counts: i64,
    slide_max_counts: i64,
    slide_max_step_counts: f64,
    table_max_step_counts: f64,
}

/// Hard stops sit a few millimetres past the soft limits; a reading further out than this is
/// no position the slide can have.
const SLIDE_READING_MARGIN_M: f64 = 5e-3;
/// A slide reading may move at most this far per period. Far beyond the axis limit (a
/// stalled servo's held force can run the slide away, and those readings are true); it
/// catches counts that jump, not fast motion.
const SLIDE_MAX_STEP_M: f64 = 10e-3;

impl SuccessorCheck {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let period_s = config.servo_period_s();
        // The table is a velocity drive that enforces its own limit even when the servo
        // stalls: twice that, plus 100 counts, is not motion but a broken reading.
        let table_step_rad = 2.0 * a.table_max_velocity_rad_per_s * period_s;
        let counts = |m: f64| (m / a.slide_encoder_resolution_m).round() as i64;
        Self {
            period_ns: (period_s * 1e9).round() as u64,
            slide_min_counts: counts(a.slide_travel_min_m - SLIDE_READING_MARGIN_M),
            slide_max_counts: counts(a.slide_travel_max_m + SLIDE_READING_MARGIN_M),
            slide_max_step_counts: SLIDE_MAX_STEP_M / a.slide_encoder_resolution_m,
            table_max_step_counts: table_step_rad / core::f64::consts::TAU
                * a.table_encoder_counts_per_rev as f64
                + 100.0,
        }
    }

    /// `Ok(periods since prev)`, or why `next` cannot follow `prev`: repeated or older
    /// (`Duplicate`), a time stamp that disagrees with its sequence (`SensorStreamFault`:
    /// from the future or the past), or a slide reading off the machine or an encoder jump no
    /// motion explains (`EncoderFault`).
    pub fn check(&self, prev: &SensorSample, next: &SensorSample) -> Result<u64, Reason> {
        if next.sequence <= prev.sequence {
            return Err(Reason::Duplicate);
        }
        let gap = next.sequence - prev.sequence;
        let expected_ns = prev.time_ns.saturating_add(gap.saturating_mul(self.period_ns));
        if next.time_ns.abs_diff(expected_ns) > self.period_ns / 2 {
            return Err(Reason::SensorStreamFault);
        }
        if !(self.slide_min_counts..=self.slide_max_counts).contains(&next.slide_encoder_counts) {
            return Err(Reason::EncoderFault);
        }
        let slide_step = next.slide_encoder_counts.abs_diff(prev.slide_encoder_counts) as f64;
        let table_step = next.table_encoder_counts.abs_diff(prev.table_encoder_counts) as f64;
        if slide_step > self.slide_max_step_counts * gap as f64
            || table_step > self.table_max_step_counts * gap as f64
        {
            return Err(Reason::EncoderFault);
        }
        Ok(gap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(sequence: u64, slide: i64) -> SensorSample {
        SensorSample {
            sequence,
            time_ns: sequence * 1_000_000,
            slide_encoder_counts: slide,
            table_encoder_counts: 1000 * sequence as i64,
            ..Default::default()
        }
    }

    #[test]
    fn each_broken_successor_is_named() {
        let c = SuccessorCheck::new(&CellConfig::default());
        let prev = at(10, -2_000_000);
        assert_eq!(c.check(&prev, &at(11, -1_998_400)), Ok(1), "full speed: 1667 counts per period");
        assert_eq!(c.check(&prev, &at(13, -1_996_000)), Ok(3), "a gap of three periods");
        assert_eq!(c.check(&prev, &prev), Err(Reason::Duplicate));
        assert_eq!(c.check(&prev, &at(9, -2_000_000)), Err(Reason::Duplicate));
        let future = SensorSample { time_ns: 1_011_000_000, ..at(11, -2_000_000) };
        assert_eq!(c.check(&prev, &future), Err(Reason::SensorStreamFault));
        let past = SensorSample { time_ns: 0, ..at(11, -2_000_000) };
        assert_eq!(c.check(&prev, &past), Err(Reason::SensorStreamFault));
        assert_eq!(c.check(&prev, &at(11, 0)), Err(Reason::EncoderFault), "encoder dropout to zero");
        // A slide running away at 2.5 m/s (a stalled servo's held force) is motion, not a fault.
        assert_eq!(c.check(&prev, &at(11, -2_000_000 + 50_000)), Ok(1));
        assert_eq!(
            c.check(&prev, &at(11, -2_000_000 + 250_000)),
            Err(Reason::EncoderFault),
            "12.5 mm in 1 ms"
        );
        let mut table_glitch = at(11, -2_000_000);
        table_glitch.table_encoder_counts = 0;
        let prev_turned = SensorSample { table_encoder_counts: 5_000_000, ..prev };
        assert_eq!(c.check(&prev_turned, &table_glitch), Err(Reason::EncoderFault));
    }
}
