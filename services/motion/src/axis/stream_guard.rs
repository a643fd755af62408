//! The stream guard: decodes each sensor sample into SI units and refuses one that is not a
//! valid successor of the last accepted one ([`SuccessorCheck`]), or whose drive status
//! counts more held periods than have passed. It counts the refusals and says when they
//! amount to a fault; the axis then acts on nothing it refused.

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
    /// Of those periods, how many the drive held a set-point of its own instead of applying
    /// a fresh command (motion's came late, or was `DRIVE_HOLD`): at most `periods_since_last`.
    pub held_periods: u64,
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

impl Measured {
    /// One period since the last sample, over which the drive applied motion's command: what
    /// motion assumed of the period is what happened.
    pub fn contiguous(&self) -> bool {
        self.periods_since_last == 1 && self.held_periods == 0
    }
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
    /// is a fault (an encoder jump or a corrupt drive status at once; any other refusal when
    /// it has persisted as long as a sensor timeout), `None` while it is not (yet).
    pub fn accept(&mut self, sample: &SensorSample) -> Result<Measured, Option<Reason>> {
        let gap = match &self.last_valid {
            Some(prev) => {
                match self.successor.check(prev, sample).and_then(|gap| held_periods(prev, sample, gap)) {
                    Ok(gap_and_held) => Some(gap_and_held),
                    Err(reason) => return Err(self.refuse(reason)),
                }
            }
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
        if let (Some((gap, held)), Some(prev)) = (gap, self.latest) {
            measured.periods_since_last = gap;
            measured.held_periods = held;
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
        if matches!(reason, Reason::EncoderFault | Reason::DriveStatusFault) {
            // Either leaves no measurement to act on: the slide's position, or what the
            // drive did with motion's commands.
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

/// The gap and how many of its periods the drive held, from the drive's wrapping status
/// counter. A drive cannot hold more periods than have passed: such a count is a corrupt
/// status, and no hold it reports can be followed.
fn held_periods(prev: &SensorSample, next: &SensorSample, gap: u64) -> Result<(u64, u64), Reason> {
    let held = u64::from(next.drive_held_periods.wrapping_sub(prev.drive_held_periods));
    if held <= gap {
        Ok((gap, held))
    } else {
        Err(Reason::DriveStatusFault)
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
    fn the_drives_held_periods_are_counted_over_the_gap_and_never_more_than_it() {
        let mut guard = StreamGuard::new(&CellConfig::default());
        let held =
            |sequence: u64, count: u32| SensorSample { drive_held_periods: count, ..sample(sequence, 0) };
        // The counter wraps: what counts is its difference since the last accepted sample.
        let first = guard.accept(&held(1, u32::MAX)).unwrap();
        assert!(first.contiguous());
        let late = guard.accept(&held(2, 0)).unwrap();
        assert_eq!((late.periods_since_last, late.held_periods), (1, 1));
        assert!(!late.contiguous(), "one period on, but the drive held it");
        let gap = guard.accept(&held(5, 2)).unwrap();
        assert_eq!((gap.periods_since_last, gap.held_periods), (3, 2));
        // Four held in three periods: no drive counts that. Refused at once, named.
        assert_eq!(guard.accept(&held(8, 6)).unwrap_err(), Some(Reason::DriveStatusFault));
        assert_eq!(guard.latest().unwrap().time_ns, 5_000_000);
        // A count that went back wraps to billions: the same.
        assert_eq!(guard.accept(&held(9, 1)).unwrap_err(), Some(Reason::DriveStatusFault));
        assert_eq!(guard.accept(&held(10, 2)).unwrap().held_periods, 0);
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
