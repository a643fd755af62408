//! One positioning cycle on the in-process lockstep cell ([`cell_lab::Lab`]), as the
//! experiments record it: each strike beside the part's true position.

use cell_lab::{start_request, Lab};
use cell_shared::config::CellConfig;
use cell_shared::messages::{CycleEnd, CycleEventKind, GroundTruth, ImpulseMode, Reason, Strategy};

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
    pub slide_mass_estimate_kg: f64,
    pub part_mass_estimate_kg: f64,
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
    /// Motion's reason when a strike failed (`CycleEnd::MotionFault`, `MotionErrorStop`).
    pub motion_reason: Option<Reason>,
    pub strikes: Vec<StrikeRecord>,
    /// True start position in the table frame.
    pub start_m: (f64, f64),
    pub final_true_offset_m: f64,
    pub tolerance_m: f64,
    /// The roundness the cycle reported (NaN: no whole turn measured it) and the truth's.
    pub measured_roundness_m: f64,
    pub true_roundness_m: f64,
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

/// Runs one cycle on the lab to its end (or `max_periods`), recording each strike with the
/// part's true position after it.
pub fn run_cycle(config: &CellConfig, max_periods: u64) -> CycleResult {
    let mut lab = Lab::new(config);
    let mut strikes = Vec::new();
    let start_m = table_frame(&lab.servo.plant.ground_truth());
    let (mut motion_reason, mut measured_roundness_m) = (None, f64::NAN);
    let end = lab.run_cycle(&start_request(config), max_periods, |event, plant| {
        if event.event_kind() == Some(CycleEventKind::Done) {
            measured_roundness_m = event.form.peak_to_valley_m;
            if event.motion_reason != 0 {
                motion_reason = Reason::from_code(event.motion_reason);
            }
        }
        if event.event_kind() == Some(CycleEventKind::Strike) {
            let (x, y) = table_frame(&plant.ground_truth());
            strikes.push(StrikeRecord {
                number: event.strike_number,
                pushed: ImpulseMode::from_code(event.mode) == Some(ImpulseMode::Push),
                commanded_velocity_m_per_s: event.commanded_velocity_m_per_s,
                measured_offset_before_m: event.offset_before_m,
                measured_offset_after_m: event.offset_after_m,
                true_x_m: x,
                true_y_m: y,
                friction_estimate: event.friction_estimate,
                restitution_estimate: event.restitution_estimate,
                slide_mass_estimate_kg: event.slide_mass_estimate_kg,
                part_mass_estimate_kg: event.part_mass_estimate_kg,
            });
        }
    });
    CycleResult {
        strategy: config.planner.strategy,
        end: end.unwrap_or(CycleEnd::None),
        motion_reason,
        strikes,
        start_m,
        final_true_offset_m: lab.servo.plant.ground_truth().offset_m(),
        tolerance_m: config.tolerance_m(),
        measured_roundness_m,
        true_roundness_m: lab.servo.plant.ground_truth().part_roundness_m,
    }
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
