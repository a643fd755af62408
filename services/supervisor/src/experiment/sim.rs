//! One positioning cycle with the plant, motion's axis and the planner stepped together in
//! this process: the same libraries the daemons run, handed each period's messages directly.
//! Deterministic (a seed gives a bit-identical run) and hundreds of times faster than the
//! four-process cell, which is what Monte Carlo statistics need.

use cell_shared::config::CellConfig;
use cell_shared::messages::*;
use motion::{Axis, AxisOutput};
use planner::cycle::{Output, Planner};
use plant_sim::{Plant, PlantInputs};

/// One strike as the experiment records it.
#[derive(Debug, Clone, Copy)]
pub struct StrikeRecord {
    pub number: u32,
    /// A slow push rather than a strike.
    pub pushed: bool,
    pub commanded_velocity_m_per_s: f64,
    pub measured_offset_before_m: f64,
    pub measured_offset_after_m: f64,
    /// The part's true position after the strike, in the table frame.
    pub true_x_m: f64,
    pub true_y_m: f64,
    pub friction_estimate: f64,
    pub restitution_estimate: f64,
}

impl StrikeRecord {
    pub fn true_offset_m(&self) -> f64 {
        self.true_x_m.hypot(self.true_y_m)
    }
}

#[derive(Debug, Clone)]
pub struct CycleResult {
    pub strategy: Strategy,
    pub end: CycleEnd,
    pub strikes: Vec<StrikeRecord>,
    /// True start position in the table frame.
    pub start_m: (f64, f64),
    pub final_true_offset_m: f64,
    pub tolerance_m: f64,
}

impl CycleResult {
    /// Strikes until the true offset was first inside the tolerance.
    pub fn strikes_to_tolerance(&self) -> Option<usize> {
        self.strikes.iter().position(|s| s.true_offset_m() < self.tolerance_m).map(|i| i + 1)
    }
}

/// Truth in the table frame (the part rests on the table between strikes).
fn table_frame(truth: &GroundTruth) -> (f64, f64) {
    let (s, c) = (-truth.table_angle_rad).sin_cos();
    (c * truth.part_x_m - s * truth.part_y_m, s * truth.part_x_m + c * truth.part_y_m)
}

/// Runs one cycle to its end (or `max_periods`).
pub fn run_cycle(config: &CellConfig, max_periods: u64) -> CycleResult {
    let mut plant = Plant::new(config);
    let mut axis = Axis::new(config);
    let mut planner = Planner::new(config);
    let mut out = AxisOutput::default();
    let mut outputs = Vec::with_capacity(8);
    let strategy = config.planner.strategy;
    let start = table_frame(&plant.ground_truth());
    let mut result = CycleResult {
        strategy,
        end: CycleEnd::None,
        strikes: Vec::new(),
        start_m: start,
        final_true_offset_m: f64::NAN,
        tolerance_m: config.tolerance_m(),
    };
    let start_request = ControlRequest {
        request_id: 1,
        kind: ControlKind::StartCycle.code(),
        strategy: strategy.code(),
        tolerance_m: config.tolerance_m(),
        constant_velocity_m_per_s: config.planner.constant_velocity_m_per_s,
        max_strikes: config.planner.max_strikes,
        ..Default::default()
    };
    // Let the servo reach standstill before the cycle starts.
    for period in 0..max_periods {
        let sample = plant.sample();
        axis.on_sample(&sample, &mut out);
        plant.step_period(Some(&PlantInputs::from_command(&out.drive)));
        if period == 20 {
            planner.on_control(&start_request, &mut outputs);
        }
        if let Some(report) = out.report {
            planner.on_report(&report, &mut outputs);
        }
        planner.on_sample(&sample, &mut outputs);
        while !outputs.is_empty() {
            for item in std::mem::take(&mut outputs) {
                match item {
                    Output::Impulse(cmd) => {
                        if let Some(refusal) = axis.handle_impulse(&cmd) {
                            planner.on_report(&refusal, &mut outputs);
                        }
                    }
                    Output::Event(event) => {
                        axis.handle_cycle_event(&event);
                        match event.event_kind() {
                            Some(CycleEventKind::Strike) => {
                                let (x, y) = table_frame(&plant.ground_truth());
                                result.strikes.push(StrikeRecord {
                                    number: event.strike_number,
                                    pushed: ImpulseMode::from_code(event.mode) == Some(ImpulseMode::Push),
                                    commanded_velocity_m_per_s: event.commanded_velocity_m_per_s,
                                    measured_offset_before_m: event.offset_before_m,
                                    measured_offset_after_m: event.offset_after_m,
                                    true_x_m: x,
                                    true_y_m: y,
                                    friction_estimate: event.friction_estimate,
                                    restitution_estimate: event.restitution_estimate,
                                });
                            }
                            Some(CycleEventKind::Done) | Some(CycleEventKind::Rejected) => {
                                result.end = CycleEnd::from_code(event.end).unwrap_or(CycleEnd::None);
                                result.final_true_offset_m = plant.ground_truth().offset_m();
                                return result;
                            }
                            _ => {}
                        }
                    }
                }
            }
        }
    }
    result.final_true_offset_m = plant.ground_truth().offset_m();
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_process_cycle_centres_the_part_and_is_deterministic() {
        let config = CellConfig::default();
        let a = run_cycle(&config, 200_000);
        assert_eq!(a.end, CycleEnd::Converged, "{a:?}");
        assert!(a.final_true_offset_m < 2.5e-6);
        let b = run_cycle(&config, 200_000);
        assert_eq!(a.strikes.len(), b.strikes.len());
        assert_eq!(a.final_true_offset_m.to_bits(), b.final_true_offset_m.to_bits(), "bit-identical");
    }
}
