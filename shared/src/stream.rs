//! Is a sensor sample a valid successor of the last valid one? Motion and the planner ask
//! the same question of the same stream, so the rule lives here once.

use crate::config::CellConfig;
use crate::messages::{Reason, SensorSample};

#[derive(Debug, Clone, Copy)]
pub struct SuccessorCheck {
    period_ns: u64,
    slide_max_step_counts: f64,
    table_max_step_counts: f64,
}

impl SuccessorCheck {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let period_s = config.servo_period_s();
        // Twice the fastest the axis can go, plus 100 counts: anything further in one period
        // is not motion but a broken reading.
        let slide_step_m = 2.0 * a.slide_max_velocity_m_per_s * period_s;
        let table_step_rad = 2.0 * a.table_max_velocity_rad_per_s * period_s;
        Self {
            period_ns: (period_s * 1e9).round() as u64,
            slide_max_step_counts: slide_step_m / a.slide_encoder_resolution_m + 100.0,
            table_max_step_counts: table_step_rad / core::f64::consts::TAU * a.table_encoder_counts_per_rev as f64
                + 100.0,
        }
    }

    /// `Ok(periods since prev)`, or why `next` cannot follow `prev`: repeated or older
    /// (`Duplicate`), a time stamp that disagrees with its sequence (`SensorStreamFault`:
    /// from the future or the past), or an encoder jump no motion explains (`EncoderFault`).
    pub fn check(&self, prev: &SensorSample, next: &SensorSample) -> Result<u64, Reason> {
        if next.sequence <= prev.sequence {
            return Err(Reason::Duplicate);
        }
        let gap = next.sequence - prev.sequence;
        let expected_ns = prev.time_ns.saturating_add(gap.saturating_mul(self.period_ns));
        if next.time_ns.abs_diff(expected_ns) > self.period_ns / 2 {
            return Err(Reason::SensorStreamFault);
        }
        let slide_step = next.slide_encoder_counts.abs_diff(prev.slide_encoder_counts) as f64;
        let table_step = next.table_encoder_counts.abs_diff(prev.table_encoder_counts) as f64;
        if slide_step > self.slide_max_step_counts * gap as f64 || table_step > self.table_max_step_counts * gap as f64 {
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
    }
}
