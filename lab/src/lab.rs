use cell_shared::config::CellConfig;
use cell_shared::messages::{ControlKind, ControlRequest, CycleEnd, CycleEvent, CycleEventKind};
use planner::cycle::{Output, Planner};
use planner::strategy::StrikeModel;
use plant_sim::Plant;

use crate::ClosedLoop;

/// Periods the servo gets to reach standstill before [`Lab::run_cycle`] starts the cycle.
pub const SETTLE_PERIODS: u64 = 20;

/// The whole cell in one process: the closed loop and the planner, each period's messages
/// delivered in the order the daemons see them (sample, then motion's report, then the
/// planner's impulses and events, and the refusals those draw, until nothing is left).
pub struct Lab {
    pub servo: ClosedLoop,
    pub planner: Planner,
    /// A control request for the planner, delivered in the next period.
    control: Option<ControlRequest>,
    outputs: Vec<Output>,
    /// The batch being delivered while `outputs` collects what it draws.
    delivering: Vec<Output>,
}

impl Lab {
    pub fn new(config: &CellConfig) -> Self {
        Self {
            servo: ClosedLoop::new(config),
            planner: Planner::new(config),
            control: None,
            outputs: Vec::with_capacity(8),
            delivering: Vec::with_capacity(8),
        }
    }

    /// Hands `request` to the planner in the next period, after the plant has stepped (as
    /// a request arriving during that period would be read).
    pub fn control(&mut self, request: ControlRequest) {
        self.control = Some(request);
    }

    /// One period; `on_event` sees each cycle event (after motion has) with the plant as it
    /// is then.
    pub fn step(&mut self, mut on_event: impl FnMut(&CycleEvent, &Plant)) {
        let sample = self.servo.step();
        if let Some(request) = self.control.take() {
            self.planner.on_control(&request, &mut self.outputs);
        }
        if let Some(report) = self.servo.out.report {
            self.planner.on_report(&report, &mut self.outputs);
        }
        self.planner.on_sample(&sample, &mut self.outputs);
        while !self.outputs.is_empty() {
            std::mem::swap(&mut self.outputs, &mut self.delivering);
            for item in self.delivering.drain(..) {
                match item {
                    Output::Impulse(cmd) => {
                        if let Some(refusal) = self.servo.axis.handle_impulse(&cmd) {
                            self.planner.on_report(&refusal, &mut self.outputs);
                        }
                    }
                    Output::Event(event) => {
                        self.servo.axis.handle_cycle_event(&event);
                        on_event(&event, &self.servo.plant);
                    }
                }
            }
        }
    }

    /// Lets the servo settle, starts a cycle with `start` and steps until the cycle ends or
    /// `max_periods` have passed. `on_event` sees each event up to the cycle's end. Returns
    /// how the cycle ended, `None` if it was still running.
    pub fn run_cycle(
        &mut self,
        start: &ControlRequest,
        max_periods: u64,
        mut on_event: impl FnMut(&CycleEvent, &Plant),
    ) -> Option<CycleEnd> {
        for period in 0..max_periods {
            if period == SETTLE_PERIODS {
                self.control(*start);
            }
            let mut end = None;
            self.step(|event, plant| {
                if end.is_some() {
                    return;
                }
                on_event(event, plant);
                if matches!(event.event_kind(), Some(CycleEventKind::Done | CycleEventKind::Rejected)) {
                    end = Some(CycleEnd::from_code(event.end).unwrap_or(CycleEnd::None));
                }
            });
            if end.is_some() {
                return end;
            }
        }
        None
    }
}

/// The start request an operator's `supervisor start` makes of `config`'s planner settings.
pub fn start_request(config: &CellConfig) -> ControlRequest {
    ControlRequest {
        request_id: 1,
        kind: ControlKind::StartCycle.code(),
        strategy: config.planner.strategy.code(),
        tolerance_m: config.tolerance_m(),
        constant_velocity_m_per_s: config.planner.constant_velocity_m_per_s,
        max_strikes: config.planner.max_strikes,
        ..Default::default()
    }
}

/// The slowest strike's free slide for the simulated part's true friction and restitution
/// (the planner's strike model with perfect knowledge): below it the part is pushed.
pub fn smallest_strike_distance_m(config: &CellConfig) -> f64 {
    planner::strategy::smallest_strike_distance_m(&StrikeModel::plant_truth(config))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cycle_centres_the_part_and_is_deterministic() {
        let config = CellConfig::default();
        let run = || {
            let mut lab = Lab::new(&config);
            let mut strikes = 0;
            let end = lab.run_cycle(&start_request(&config), 200_000, |event, _| {
                strikes += (event.event_kind() == Some(CycleEventKind::Strike)) as u32;
            });
            (end, strikes, lab.servo.plant.ground_truth().offset_m())
        };
        let (end, strikes, offset_m) = run();
        assert_eq!(end, Some(CycleEnd::Converged));
        assert!(strikes > 0);
        assert!(offset_m < config.tolerance_m(), "{offset_m}");
        let (_, again, offset_again_m) = run();
        assert_eq!(strikes, again);
        assert_eq!(offset_m.to_bits(), offset_again_m.to_bits(), "bit-identical");
    }

    #[test]
    fn no_cycle_starts_before_the_servo_has_settled() {
        let config = CellConfig::default();
        let mut lab = Lab::new(&config);
        let mut events = 0;
        assert_eq!(lab.run_cycle(&start_request(&config), SETTLE_PERIODS, |_, _| events += 1), None);
        assert_eq!(events, 0);
    }

    #[test]
    fn a_request_is_delivered_once() {
        let config = CellConfig::default();
        let mut lab = Lab::new(&config);
        lab.control(start_request(&config));
        let mut accepted = 0;
        for _ in 0..3 {
            lab.step(|event, _| accepted += (event.event_kind() == Some(CycleEventKind::Accepted)) as u32);
        }
        assert_eq!(accepted, 1);
    }

    #[test]
    fn the_smallest_strike_is_a_short_slide() {
        let d = smallest_strike_distance_m(&CellConfig::default());
        assert!(d > 0.0 && d < 1e-3, "{d}");
    }
}
