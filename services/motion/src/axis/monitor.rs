//! The checks of every period, as a drive's safety monitoring makes them: travel, the drive's
//! own state, speed, and the following error. Each trip names its cause.

use cell_shared::config::CellConfig;
use cell_shared::messages::{Reason, DRIVE_ENABLED, DRIVE_FAULT};

use super::stream_guard::Measured;

/// Periods of enabling commands after which a disabled drive at standstill is a fault (the
/// first samples still show the drive as it was before motion enabled it).
const DRIVE_ENABLE_SETTLE_PERIODS: u32 = 3;

#[derive(Debug, Clone, Copy)]
pub struct Monitor {
    travel_min_m: f64,
    travel_max_m: f64,
    overspeed_limit_m_per_s: f64,
    following_error_limit_m: f64,
}

/// What motion asks of the drive, as the monitor needs it.
#[derive(Debug, Clone, Copy)]
pub struct Commanded {
    /// Motion drives the axis (any state but disabled).
    pub axis_enabled: bool,
    /// Consecutive periods motion has commanded torque on.
    pub enabled_periods: u32,
}

impl Monitor {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let m = &config.motion;
        Self {
            travel_min_m: a.slide_travel_min_m,
            travel_max_m: a.slide_travel_max_m,
            overspeed_limit_m_per_s: a.slide_max_velocity_m_per_s * (1.0 + m.overspeed_margin),
            following_error_limit_m: a.slide_max_velocity_m_per_s * m.following_error_time_s,
        }
    }

    /// Travel, the drive's state and speed, for one accepted sample.
    pub fn check(&self, m: &Measured, commanded: Commanded) -> Option<Reason> {
        if m.slide_m > self.travel_max_m || m.slide_m < self.travel_min_m {
            return Some(Reason::SoftLimit);
        }
        if commanded.axis_enabled && m.drive_flags & DRIVE_FAULT != 0 {
            return Some(Reason::DriveFault);
        }
        // Torque taken off while motion holds it on — moving, or standing still after
        // commanding it for a while: the axis was not under control.
        let holding = commanded.axis_enabled && commanded.enabled_periods >= DRIVE_ENABLE_SETTLE_PERIODS;
        if holding && m.drive_flags & DRIVE_ENABLED == 0 {
            return Some(Reason::DriveDisabled);
        }
        if m.slide_velocity_m_per_s.abs() > self.overspeed_limit_m_per_s {
            return Some(Reason::Overspeed);
        }
        None
    }

    /// The slide is further from where its reference is now than the bound allows.
    pub fn following_error(&self, reference_now_m: f64, slide_m: f64) -> bool {
        (reference_now_m - slide_m).abs() > self.following_error_limit_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ON: Commanded = Commanded { axis_enabled: true, enabled_periods: 100 };

    fn at(slide_m: f64, v: f64, drive_flags: u32) -> Measured {
        Measured { slide_m, slide_velocity_m_per_s: v, drive_flags, ..Default::default() }
    }

    #[test]
    fn each_trip_names_its_cause() {
        let config = CellConfig::default();
        let monitor = Monitor::new(&config);
        let a = &config.axes;
        let home = a.slide_home_m;
        assert_eq!(monitor.check(&at(home, 0.0, DRIVE_ENABLED), ON), None);
        assert_eq!(
            monitor.check(&at(a.slide_travel_max_m + 1e-6, 0.0, DRIVE_ENABLED), ON),
            Some(Reason::SoftLimit)
        );
        assert_eq!(monitor.check(&at(home, 0.0, DRIVE_ENABLED | DRIVE_FAULT), ON), Some(Reason::DriveFault));
        assert_eq!(monitor.check(&at(home, 0.0, 0), ON), Some(Reason::DriveDisabled));
        let limit = a.slide_max_velocity_m_per_s * (1.0 + config.motion.overspeed_margin);
        assert_eq!(monitor.check(&at(home, 0.99 * limit, DRIVE_ENABLED), ON), None);
        assert_eq!(monitor.check(&at(home, -1.01 * limit, DRIVE_ENABLED), ON), Some(Reason::Overspeed));
    }

    #[test]
    fn a_drive_just_enabled_or_a_disabled_axis_is_not_a_fault() {
        let monitor = Monitor::new(&CellConfig::default());
        let home = CellConfig::default().axes.slide_home_m;
        let just_enabled = Commanded { axis_enabled: true, enabled_periods: 2 };
        assert_eq!(monitor.check(&at(home, 0.0, 0), just_enabled), None);
        let disabled = Commanded { axis_enabled: false, enabled_periods: 0 };
        assert_eq!(monitor.check(&at(home, 0.0, DRIVE_FAULT), disabled), None);
    }

    #[test]
    fn the_following_error_bound_is_the_velocity_limit_times_the_time() {
        let config = CellConfig::default();
        let monitor = Monitor::new(&config);
        let bound = config.axes.slide_max_velocity_m_per_s * config.motion.following_error_time_s;
        assert!(!monitor.following_error(0.0, 0.99 * bound));
        assert!(monitor.following_error(0.0, -1.01 * bound));
    }
}
