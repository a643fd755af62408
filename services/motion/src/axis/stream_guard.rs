//! The stream guard: decodes each sensor sample into SI units and refuses one that is not a
//! valid successor of the last accepted one ([`SuccessorCheck`]). It counts the refusals and
//! says when they amount to a fault; the axis then acts on nothing it refused.

use cell_shared::config::CellConfig;
use cell_shared::geometry::Encoders;
use cell_shared::messages::{Reason, SensorSample, DRIVE_FORCE_REPORTED};
use cell_shared::stream::SuccessorCheck;

/// One accepted sample, decoded.
#[derive(Debug, Clone, Copy, Default)]
pub struct Measured {
    pub time_ns: u64,
    /// Sequence distance from the previous valid sample (1 unless periods were missed).
    pub periods_since_last: u64,
    pub drive_flags: u32,
    /// The force the drive applied over the period before this sample, when it says
    /// (`DRIVE_FORCE_REPORTED`).
    pub drive_force_n: Option<f64>,
    pub slide_m: f64,
    /// Mean velocity since the previous valid sample.
    pub slide_velocity_m_per_s: f64,
    pub table_rad: f64,
    pub table_rate_rad_per_s: f64,
}

#[derive(Debug, Clone)]
pub struct StreamGuard {
    encoders: Encoders,
    period_s: f64,
    successor: SuccessorCheck,
    /// The last sample accepted (the next must be its valid successor).
    last_valid: Option<SensorSample>,
    latest: Option<Measured>,
    /// Consecutive refused samples after which the stream counts as faulty.
    fault_after_refusals: u32,
    refused: u64,
    consecutive_refused: u32,
}

impl StreamGuard {
    pub fn new(config: &CellConfig) -> Self {
        Self {
            encoders: Encoders::new(&config.axes),
            period_s: config.servo_period_s(),
            successor: SuccessorCheck::new(config),
            last_valid: None,
            latest: None,
            fault_after_refusals: config.motion.sensor_timeout_periods,
            refused: 0,
            consecutive_refused: 0,
        }
    }

    /// The sample decoded, or `Err(fault)` when it is refused: `Some(reason)` once the refusal
    /// is a fault (an encoder jump at once; any other refusal when it has persisted as long as
    /// a sensor timeout), `None` while it is not (yet).
    pub fn accept(&mut self, sample: &SensorSample) -> Result<Measured, Option<Reason>> {
        let gap = match &self.last_valid {
            Some(prev) => match self.successor.check(prev, sample) {
                Ok(gap) => Some(gap),
                Err(reason) => return Err(self.refuse(reason)),
            },
            None => None,
        };
        self.consecutive_refused = 0;
        self.last_valid = Some(*sample);
        let slide_m = self.encoders.slide_position_m(sample.slide_encoder_counts);
        let table_rad = self.encoders.table_angle_rad(sample.table_encoder_counts);
        let mut measured = Measured {
            time_ns: sample.time_ns,
            slide_m,
            table_rad,
            periods_since_last: 1,
            drive_flags: sample.drive_flags,
            drive_force_n: (sample.drive_flags & DRIVE_FORCE_REPORTED != 0
                && sample.slide_drive_force_n.is_finite())
            .then_some(sample.slide_drive_force_n),
            ..Default::default()
        };
        if let (Some(gap), Some(prev)) = (gap, self.latest) {
            measured.periods_since_last = gap;
            let dt = gap as f64 * self.period_s;
            measured.slide_velocity_m_per_s = (slide_m - prev.slide_m) / dt;
            measured.table_rate_rad_per_s = (table_rad - prev.table_rad) / dt;
        }
        self.latest = Some(measured);
        Ok(measured)
    }

    fn refuse(&mut self, reason: Reason) -> Option<Reason> {
        self.refused += 1;
        self.consecutive_refused += 1;
        if reason == Reason::EncoderFault {
            Some(reason)
        } else if self.consecutive_refused >= self.fault_after_refusals {
            Some(Reason::SensorStreamFault)
        } else {
            None
        }
    }

    /// A sample that never reached the axis (an older one behind a newer in the same wake).
    pub fn note_superseded(&mut self) {
        self.refused += 1;
    }

    /// The last accepted measurement.
    pub fn latest(&self) -> Option<Measured> {
        self.latest
    }

    /// Samples refused or superseded so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    pub fn slide_resolution_m(&self) -> f64 {
        self.encoders.slide_resolution_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sample `counts` from home (readings off the machine are refused).
    fn sample(sequence: u64, counts: i64) -> SensorSample {
        let a = CellConfig::default().axes;
        SensorSample {
            sequence,
            time_ns: sequence * 1_000_000,
            slide_encoder_counts: (a.slide_home_m / a.slide_encoder_resolution_m).round() as i64 + counts,
            ..Default::default()
        }
    }

    #[test]
    fn velocity_is_the_mean_over_the_gap() {
        let config = CellConfig::default();
        let mut guard = StreamGuard::new(&config);
        let resolution = config.axes.slide_encoder_resolution_m;
        let first = guard.accept(&sample(1, 0)).unwrap();
        assert_eq!((first.periods_since_last, first.slide_velocity_m_per_s), (1, 0.0));
        // 3 periods later, 300 counts on: 100 counts per millisecond.
        let m = guard.accept(&sample(4, 300)).unwrap();
        assert_eq!(m.periods_since_last, 3);
        assert!((m.slide_velocity_m_per_s - 100.0 * resolution / 1e-3).abs() < 1e-9);
    }

    #[test]
    fn refusals_become_a_fault_only_when_they_persist_except_an_encoder_jump() {
        let config = CellConfig::default();
        let limit = config.motion.sensor_timeout_periods;
        let mut guard = StreamGuard::new(&config);
        guard.accept(&sample(10, 0)).unwrap();
        // The same sample again and again: refused, a fault at the limit.
        for n in 1..limit {
            assert_eq!(guard.accept(&sample(10, 0)).unwrap_err(), None, "refusal {n}");
        }
        assert_eq!(guard.accept(&sample(10, 0)).unwrap_err(), Some(Reason::SensorStreamFault));
        // A valid successor clears the count; a 20 mm jump in a period is a fault at once.
        guard.accept(&sample(11, 0)).unwrap();
        let jump = (20e-3 / config.axes.slide_encoder_resolution_m) as i64;
        assert_eq!(guard.accept(&sample(12, jump)).unwrap_err(), Some(Reason::EncoderFault));
        assert_eq!(guard.refused(), limit as u64 + 1);
        // The refused reading is never the latest measurement.
        assert_eq!(guard.latest().unwrap().time_ns, 11_000_000);
    }
}
