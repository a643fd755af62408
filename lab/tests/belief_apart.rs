//! Whole cycles on the in-process cell where the simulator's truth is not what the cell
//! believes: judged by the truth, not by what the cell reports.

use cell_lab::{start_request, Lab};
use cell_shared::config::CellConfig;
use cell_shared::messages::CycleEnd;

/// One cycle from the default start; how it ended and the part's true final offset.
fn cycle(set: &[String]) -> (Option<CycleEnd>, f64) {
    let config = CellConfig::from_toml_with_overrides("", set).expect("a valid configuration");
    let mut lab = Lab::new(&config);
    let end = lab.run_cycle(&start_request(&config), 400_000, |_, _| {});
    (end, lab.servo.plant.ground_truth().offset_m())
}

#[test]
fn a_radius_or_tip_calibration_error_does_not_bias_the_final_offset() {
    // The part 0.2 mm larger or smaller than believed, the tip 0.1 mm either way: the final
    // push closes on the probe's measurement, not on the believed contact position.
    let radius = CellConfig::default().part.radius_m;
    for (radius_error_m, tip_error_m) in
        [(0.2e-3, 0.1e-3), (-0.2e-3, -0.1e-3), (0.2e-3, -0.1e-3), (-0.2e-3, 0.1e-3)]
    {
        let set = [
            format!("plant.part_radius_m={}", radius + radius_error_m),
            format!("plant.tip_position_error_m={tip_error_m}"),
            "plant.initial_offset_m=0.004".to_string(),
        ];
        let (end, offset_m) = cycle(&set);
        assert_eq!(end, Some(CycleEnd::Converged), "{set:?}");
        assert!(offset_m < 2.5e-6, "{set:?}: truly {:.2} µm off-centre", offset_m * 1e6);
    }
}
