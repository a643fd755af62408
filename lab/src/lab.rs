use cell_models::strike_model::StrikeModel;
use cell_shared::config::CellConfig;
use cell_shared::messages::{
    ControlKind, ControlRequest, CycleEnd, CycleEvent, CycleEventKind, ImpulseReport,
};
use cell_shared::period_order::{self, MotionInput, PlannerInput};
use planner::cycle::{Output, Planner};
use plant_sim::Plant;

use crate::ClosedLoop;

/// Periods the servo gets to reach standstill before [`Lab::run_cycle`] starts the cycle:
/// where a lockstep plant holds its clock for the first request.
pub use cell_shared::services::SETTLE_PERIODS;

/// The whole cell in one process: the closed loop and the planner, each period's messages
/// delivered in the order the lockstep daemons take them ([`period_order`]).
#[derive(Clone)]
pub struct Lab {
    pub servo: ClosedLoop,
    pub planner: Planner,
    /// A control request, let through with the next period's sample.
    control: Option<ControlRequest>,
    /// What the planner decided last period, for motion to read this period.
    decided: Vec<Output>,
    /// What the planner decides this period.
    deciding: Vec<Output>,
    /// Motion's reports this period (refusals, then the sample's), for the planner.
    reports: Vec<ImpulseReport>,
}

impl Lab {
    pub fn new(config: &CellConfig) -> Self {
        Self {
            servo: ClosedLoop::new(config),
            planner: Planner::new(config),
            control: None,
            decided: Vec::with_capacity(8),
            deciding: Vec::with_capacity(8),
            reports: Vec::with_capacity(4),
        }
    }

    /// Lets `request` through with the next period's sample.
    pub fn control(&mut self, request: ControlRequest) {
        self.control = Some(request);
    }

    /// One period; `on_event` sees each cycle event as motion reads it, with the plant as
    /// it is then.
    pub fn step(&mut self, mut on_event: impl FnMut(&CycleEvent, &Plant)) {
        let request = self.control.take();
        let mut sample = None;
        for input in period_order::MOTION {
            let axis = &mut self.servo.axis;
            match input {
                MotionInput::ReleasedRequest => {
                    self.reports.extend(request.as_ref().and_then(|r| axis.handle_control(r)));
                }
                MotionInput::CycleEvents => {
                    for item in &self.decided {
                        if let Output::Event(event) = item {
                            axis.handle_cycle_event(event);
                            on_event(event, &self.servo.plant);
                        }
                    }
                }
                MotionInput::Impulses => {
                    for item in self.decided.drain(..) {
                        if let Output::Impulse(cmd) = item {
                            self.reports.extend(axis.handle_impulse(&cmd));
                        }
                    }
                }
                MotionInput::Sample => {
                    let s = self.servo.step();
                    self.reports.extend(self.servo.out.report);
                    sample = Some(s);
                }
            }
        }
        let sample = sample.expect("motion's order ends with the sample");
        for input in period_order::PLANNER {
            let out = &mut self.deciding;
            match input {
                PlannerInput::MotionStatus => {
                    if self.servo.axis.status_due(sample.sequence) {
                        self.planner.on_motion_status(&self.servo.axis.status(false), out);
                    }
                }
                PlannerInput::ReleasedRequests => {
                    if let Some(request) = &request {
                        self.planner.on_control(request, out);
                    }
                }
                PlannerInput::Reports => {
                    for report in self.reports.drain(..) {
                        self.planner.on_report(&report, out);
                    }
                }
                PlannerInput::Samples => self.planner.on_sample(&sample, out),
            }
        }
        std::mem::swap(&mut self.decided, &mut self.deciding);
    }

    /// One period motion is stalled through: it reads and answers nothing (the drive holds
    /// on its own); the planner reads the sample as ever, and what it decides waits for
    /// motion with what it decided before.
    pub fn step_motion_stalled(&mut self) {
        let sample = self.servo.miss();
        self.planner.on_sample(&sample, &mut self.deciding);
        self.decided.append(&mut self.deciding);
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
