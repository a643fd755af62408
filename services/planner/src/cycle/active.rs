//! A running cycle: its phase, its strikes so far and the plant time spent in each phase.

use cell_shared::config::PlannerMode;
use cell_shared::messages::{CycleEvent, CycleEventKind, CyclePhaseTimes, MeasuredForm};

use crate::contact_bias::ContactBias;
use crate::estimate::{OffsetEstimate, RunoutFit};
use crate::form::FormHarmonics;
use crate::impulse_plan::ImpulseInFlight;
use crate::start::Settings;

// The fit is kept inline (≈1 KiB): one stage per planner, and moving it is not hot.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub(super) enum Stage {
    /// Waiting for the part to come to rest before measuring.
    Settling { until_ns: u64 },
    /// Collecting probe runout: a revolution (stopped), or on the fly from a quarter turn
    /// on until the estimate is precise enough (at most a revolution; always one when the
    /// part may be centred, the only measurement that tells its form from its offset).
    /// `restarts`: windows opened again because the part still moved.
    Measuring { fit: RunoutFit, start_rad: f64, deadline_ns: u64, restarts: u32 },
    /// Waiting for motion's report on the strike.
    Striking { sent_ns: u64 },
}

#[derive(Debug, Clone)]
pub(super) struct Active {
    pub(super) settings: Settings,
    pub(super) stage: Stage,
    pub(super) strikes: u32,
    /// Consecutive strikes that moved the part less than a tenth of what was planned.
    pub(super) strikes_without_effect: u32,
    pub(super) estimate: Option<OffsetEstimate>,
    /// The strike in flight, published once the next measurement is in.
    pub(super) strike: Option<ImpulseInFlight>,
    /// Where the tip meets this part, against the believed radius and calibration.
    pub(super) contact_bias: ContactBias,
    pub(super) accepted_ns: u64,
    /// The latest sample's time: each period is charged to the phase it was spent in.
    pub(super) last_sample_ns: u64,
    pub(super) times: CyclePhaseTimes,
    /// The table's speed now (the measuring speed until the first strike on the fly).
    pub(super) table_rad_per_s: f64,
    /// The form the cycle's last whole turn measured (not measured: NaN roundness).
    pub(super) form: MeasuredForm,
    /// A whole turn's form beyond the roundness tolerance, waiting for a second turn to
    /// confirm it.
    pub(super) unconfirmed_form: Option<FormHarmonics>,
}

impl Active {
    /// Charges the plant time since the last sample to the planner's own phase (motion's
    /// impulse times come with its report).
    pub(super) fn charge(&mut self, time_ns: u64) {
        let dt_s = time_ns.saturating_sub(self.last_sample_ns) as f64 * 1e-9;
        self.last_sample_ns = self.last_sample_ns.max(time_ns);
        match self.stage {
            Stage::Settling { .. } => self.times.settling_s += dt_s,
            Stage::Measuring { .. } => self.times.measuring_s += dt_s,
            Stage::Striking { .. } => {}
        }
    }

    pub(super) fn cycle_time_s(&self) -> f64 {
        self.last_sample_ns.saturating_sub(self.accepted_ns) as f64 * 1e-9
    }

    /// An event of this cycle with its settings, mode and times filled in.
    pub(super) fn event(&self, kind: CycleEventKind, mode: PlannerMode, time_ns: u64) -> CycleEvent {
        let s = &self.settings;
        CycleEvent {
            cycle_id: s.cycle_id,
            kind: kind.code(),
            strike_number: self.strikes,
            strategy: s.strategy.code(),
            planner_mode: mode.code(),
            max_strikes: s.max_strikes,
            tolerance_m: s.tolerance_m,
            plant_time_ns: time_ns,
            cycle_time_s: self.cycle_time_s(),
            phase_times: self.times,
            ..Default::default()
        }
    }
}
