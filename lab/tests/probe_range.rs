//! Whole cycles on the in-process cell with a probe of narrow range: a part whose runout
//! leaves the range on much of the revolution is measured from the rest and centred; one
//! too far out for the probe ends the cycle naming that, never with a NaN offset or a
//! generic measurement failure.

use cell_lab::{start_request, Lab};
use cell_shared::config::CellConfig;
use cell_shared::messages::{CycleEnd, CycleEventKind, PlaceResult};
use cell_shared::probe::Probe;
use plant_sim::Placement;

/// A ±2 mm probe (the default reads ±30 mm), the part `offset_m` off-centre.
fn narrow_probe(offset_m: f64) -> CellConfig {
    let set = ["axes.probe_range_min_m=-0.002", "axes.probe_range_max_m=0.002"];
    let mut overrides: Vec<String> = set.map(String::from).to_vec();
    overrides.push(format!("plant.initial_offset_m={offset_m}"));
    CellConfig::from_toml_with_overrides("", &overrides).unwrap()
}

/// Runs a cycle; returns its end and every measured offset.
fn cycle(lab: &mut Lab, config: &CellConfig) -> (Option<CycleEnd>, Vec<f64>) {
    let mut measured = Vec::new();
    let end = lab.run_cycle(&start_request(config), 200_000, |event, _| {
        if event.event_kind() == Some(CycleEventKind::Measured) {
            measured.push(event.offset_before_m);
        }
    });
    (end, measured)
}

#[test]
fn a_part_half_beyond_the_probes_range_is_measured_from_the_rest_and_centred() {
    // 4 mm off-centre: two thirds of the first revolution read an end stop.
    let config = narrow_probe(0.004);
    let probe = Probe::new(&config.axes);
    assert!(probe.in_range_fraction(0.004, config.part.radius_m) < 0.34);
    let mut lab = Lab::new(&config);
    let (end, measured) = cycle(&mut lab, &config);
    assert_eq!(end, Some(CycleEnd::Converged), "measured {measured:?}");
    // The part rests until the first strike: the first measurement is of the true start.
    let first = measured[0];
    assert!((first - 0.004).abs() < 1e-3 * 0.004 + 1e-6, "first measurement {first}");
    assert!(measured.iter().all(|m| m.is_finite()), "{measured:?}");
    let truth = lab.servo.plant.ground_truth().offset_m();
    assert!(truth < config.tolerance_m(), "true offset {truth}");
}

#[test]
fn a_part_put_down_beyond_the_probes_range_ends_the_cycle_naming_it() {
    let config = narrow_probe(0.004);
    let mut lab = Lab::new(&config);
    // The configuration would refuse a 20 mm start; an operator may still put a part there.
    let placed = lab.servo.plant.place_part(&Placement {
        offset_m: 0.020,
        angle_rad: 1.0,
        mass_kg: None,
        radius_m: None,
    });
    assert_eq!(placed, PlaceResult::Placed);
    let (end, measured) = cycle(&mut lab, &config);
    assert_eq!(end, Some(CycleEnd::ProbeOutOfRange), "measured {measured:?}");
    assert!(measured.is_empty(), "nothing was measured, so nothing was struck: {measured:?}");
    assert_eq!(lab.servo.plant.contacts(), 0);
    let advice = Probe::new(&config.axes).beyond_range_advice(config.part.radius_m);
    // A 1 mm ball rides on a 31 mm circle: its runout dips less across the line.
    assert!(advice.contains("[-2.000, +2.000] mm") && advice.contains("within 5.00"), "{advice}");
}
