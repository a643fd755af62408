//! A cycle's start: what a start request asks for, with the configured defaults filled in
//! and checked against the ranges of the keys it stands in for.

use cell_shared::config::{key, CellConfig};
use cell_shared::messages::{ControlRequest, Strategy};

/// Start parameters, validated.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub cycle_id: u64,
    pub strategy: Strategy,
    pub tolerance_m: f64,
    pub max_strikes: u32,
    pub constant_velocity_m_per_s: f64,
}

/// What a start request may ask for: the configured defaults, and the ranges of the
/// configuration keys it stands in for, in this planner's configuration (a foreign or stale
/// supervisor may send anything).
#[derive(Debug, Clone)]
pub struct StartLimits {
    config: CellConfig,
    defaults: Settings,
}

impl StartLimits {
    pub fn new(config: &CellConfig) -> Self {
        let p = &config.planner;
        let defaults = Settings {
            cycle_id: 0,
            strategy: p.strategy,
            tolerance_m: config.tolerance_m(),
            max_strikes: p.max_strikes,
            constant_velocity_m_per_s: p.constant_velocity_m_per_s,
        };
        Self { config: config.clone(), defaults }
    }

    /// The settings `req` asks for (a zero value: the configured default), or None when they
    /// are not allowed: an unknown strategy, request id 0, or a value outside its key's range.
    pub fn settings(&self, req: &ControlRequest) -> Option<Settings> {
        let d = self.defaults;
        let or = |v: f64, default: f64| if v == 0.0 { default } else { v };
        let settings = Settings {
            cycle_id: req.request_id,
            strategy: Strategy::from_code(req.strategy)?,
            tolerance_m: or(req.tolerance_m, d.tolerance_m),
            max_strikes: if req.max_strikes == 0 { d.max_strikes } else { req.max_strikes },
            constant_velocity_m_per_s: or(req.constant_velocity_m_per_s, d.constant_velocity_m_per_s),
        };
        (req.request_id != 0 && self.admit(&settings)).then_some(settings)
    }

    fn admit(&self, s: &Settings) -> bool {
        let admits = |name, value| key(name).admits(&self.config, value);
        admits("planner.tolerance_m", s.tolerance_m)
            && self.config.axes.probe_spindle_uncertainty_m
                <= CellConfig::max_spindle_uncertainty_m(s.tolerance_m)
            && admits("planner.max_strikes", s.max_strikes as f64)
            && admits("planner.constant_velocity_m_per_s", s.constant_velocity_m_per_s)
    }
}
