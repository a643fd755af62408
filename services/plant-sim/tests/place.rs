//! Placing a new part: refused, with the reason, unless it is within the slide's reach and
//! clear of the tip where the tip is now — also once the table turns the part past it.

use cell_shared::config::CellConfig;
use cell_shared::messages::PlaceResult;
use plant_sim::{Placement, Plant, PlantInputs};

fn plant_with_tip_at(x_m: f64) -> (Plant, f64) {
    let config = CellConfig::default();
    let mut plant = Plant::new(&config);
    plant.set_slide(x_m, 0.0);
    (plant, config.max_part_offset_m())
}

fn at(offset_m: f64, angle_rad: f64) -> Placement {
    Placement { offset_m, angle_rad, ..Placement::default() }
}

fn placed_offset(plant: &Plant) -> f64 {
    plant.ground_truth().offset_m()
}

#[test]
fn tip_at_home_takes_any_offset_within_reach() {
    let (mut plant, max) = plant_with_tip_at(CellConfig::default().axes.slide_home_m);
    for (offset, angle) in [(0.0, 0.0), (0.012, 1.0), (max, std::f64::consts::PI), (max, 0.3)] {
        assert_eq!(plant.place_part(&at(offset, angle)), PlaceResult::Placed, "{offset} at {angle}");
        assert!((placed_offset(&plant) - offset).abs() < 1e-12);
    }
    assert_eq!(plant.place_part(&at(max + 1e-4, 0.0)), PlaceResult::OutOfReach);
    assert_eq!(plant.place_part(&at(-1e-3, 0.0)), PlaceResult::OutOfReach);
    assert_eq!(plant.place_part(&at(f64::NAN, 0.0)), PlaceResult::NotFinite);
    assert_eq!(plant.place_part(&at(0.01, f64::INFINITY)), PlaceResult::NotFinite);
}

#[test]
fn tip_standing_forward_refuses_an_overlapping_part_or_one_in_its_path() {
    let radius = CellConfig::default().part.radius_m;
    let tip = -0.045; // forward of home, as an error-stop may leave it
    let (mut plant, _) = plant_with_tip_at(tip);
    let before = placed_offset(&plant);
    let table = plant.ground_truth().table_angle_rad;
    let toward_tip = std::f64::consts::PI - table; // table-frame angle pointing at -x
    let away = -table;
    // The centre 1 mm from the tip: overlapping it now.
    assert_eq!(plant.place_part(&at(0.044, toward_tip)), PlaceResult::TipOverlap);
    // Clear of the tip now (on the far side), but turning it sweeps up to 0.02 + R > 0.045.
    assert_eq!(plant.place_part(&at(0.02, away)), PlaceResult::TipInPath);
    assert_eq!(placed_offset(&plant), before, "a refused part leaves the old one where it was");
    // Small enough to turn clear of the tip: accepted, in any direction.
    let clear = -tip - radius - 1e-4;
    assert_eq!(plant.place_part(&at(clear, toward_tip)), PlaceResult::Placed);
    assert!((placed_offset(&plant) - clear).abs() < 1e-12);
}

/// Drives the slide from home at `speed` until the first contact ends; the slide's velocity
/// before and after it (ground truth).
fn strike(plant: &mut Plant, speed_m_per_s: f64) -> (f64, f64) {
    let mut periods = 0;
    loop {
        let t = plant.ground_truth();
        if t.contacts > 0 && t.contact_force_n == 0.0 {
            return (
                t.last_contact_slide_velocity_before_m_per_s,
                t.last_contact_slide_velocity_after_m_per_s,
            );
        }
        plant.set_slide(t.slide_position_m, speed_m_per_s);
        plant.step_period(Some(&PlantInputs::torque_on(0.0, 0.0)));
        periods += 1;
        assert!(periods < 100_000, "no contact");
    }
}

#[test]
fn a_part_of_another_mass_and_radius_is_what_the_slide_meets() {
    // Belief and truth apart: the cell believes the default 0.8 kg, 30 mm part; the operator
    // puts down a 0.2 kg part of 20 mm radius on the slide's line (table frame angle π at
    // table angle 0), 10 mm from the axis: its near edge is at x = −30 mm. A pad's linear
    // contact, whose restitution is the same at every speed.
    let mut config = CellConfig::default();
    config.plant.tip_radius_m = 0.0;
    let mut plant = Plant::new(&config);
    let table = plant.ground_truth().table_angle_rad;
    let light = Placement {
        offset_m: 0.010,
        angle_rad: std::f64::consts::PI - table,
        mass_kg: Some(0.2),
        radius_m: Some(0.020),
    };
    assert_eq!(plant.place_part(&light), PlaceResult::Placed);
    plant.set_slide(-0.0305, 0.0);
    let (before, after) = strike(&mut plant, 0.01);
    assert!(plant.ground_truth().slide_position_m > -0.0301, "met at the true edge, −30 mm");
    // A free impact of 5.07 kg on 0.2 kg at ε = 0.85: v_after = v (m_s − ε m_p)/(m_s + m_p).
    let (ms, mp, e) = (5.07, 0.2, 0.85);
    let expected = before * (ms - e * mp) / (ms + mp);
    assert!((after - expected).abs() < 0.02 * before, "after {after} vs {expected} (before {before})");
}

#[test]
fn a_placed_body_is_checked_against_its_ranges_and_the_reach() {
    let config = CellConfig::default();
    let mut plant = Plant::new(&config);
    let with = |mass_kg, radius_m| Placement { offset_m: 0.01, angle_rad: 0.0, mass_kg, radius_m };
    assert_eq!(plant.place_part(&with(Some(-1.0), None)), PlaceResult::BadBody);
    assert_eq!(plant.place_part(&with(Some(60.0), None)), PlaceResult::BadBody);
    assert_eq!(plant.place_part(&with(None, Some(0.6))), PlaceResult::BadBody);
    assert_eq!(plant.place_part(&with(Some(f64::NAN), None)), PlaceResult::NotFinite);
    // A 1 g part's contact is too short for 200 sub-steps per period.
    assert_eq!(plant.place_part(&with(Some(1e-3), None)), PlaceResult::BadBody);
    // Home is 100 mm out: a 95 mm part may sit at most 5 mm off-centre.
    let big = |offset_m| Placement { offset_m, angle_rad: 0.0, mass_kg: None, radius_m: Some(0.095) };
    assert_eq!(plant.place_part(&big(0.006)), PlaceResult::OutOfReach);
    assert_eq!(plant.place_part(&big(0.004)), PlaceResult::Placed);
}

#[test]
fn the_tip_calibration_error_moves_where_the_part_is_met() {
    // The tip truly sits 0.1 mm further in than the encoder says: contact at encoder −30.1 mm
    // for a part whose near edge is at −30 mm.
    let config = CellConfig::from_toml_with_overrides(
        "",
        &["plant.tip_position_error_m=1e-4".into(), "plant.initial_offset_m=0.0".into()],
    )
    .unwrap();
    let mut plant = Plant::new(&config);
    plant.set_slide(-0.0305, 0.0);
    strike(&mut plant, 0.01);
    let x = plant.ground_truth().slide_position_m;
    assert!((-0.0302..-0.0300).contains(&x), "contact ended at encoder {x}");
}
