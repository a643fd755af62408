//! Placing a new part: refused, with the reason, unless it is within the slide's reach and
//! clear of the tip where the tip is now — also once the table turns the part past it.

use cell_shared::config::CellConfig;
use cell_shared::messages::PlaceResult;
use plant_sim::Plant;

fn plant_with_tip_at(x_m: f64) -> (Plant, f64) {
    let config = CellConfig::default();
    let mut plant = Plant::new(&config);
    plant.set_slide(x_m, 0.0);
    (plant, config.max_part_offset_m())
}

fn placed_offset(plant: &Plant) -> f64 {
    plant.ground_truth().offset_m()
}

#[test]
fn tip_at_home_takes_any_offset_within_reach() {
    let (mut plant, max) = plant_with_tip_at(CellConfig::default().axes.slide_home_m);
    for (offset, angle) in [(0.0, 0.0), (0.012, 1.0), (max, std::f64::consts::PI), (max, 0.3)] {
        assert_eq!(plant.place_part(offset, angle, max), PlaceResult::Placed, "{offset} at {angle}");
        assert!((placed_offset(&plant) - offset).abs() < 1e-12);
    }
    assert_eq!(plant.place_part(max + 1e-4, 0.0, max), PlaceResult::OutOfReach);
    assert_eq!(plant.place_part(-1e-3, 0.0, max), PlaceResult::OutOfReach);
    assert_eq!(plant.place_part(f64::NAN, 0.0, max), PlaceResult::NotFinite);
    assert_eq!(plant.place_part(0.01, f64::INFINITY, max), PlaceResult::NotFinite);
}

#[test]
fn tip_standing_forward_refuses_an_overlapping_part_or_one_in_its_path() {
    let radius = CellConfig::default().part.radius_m;
    let tip = -0.045; // forward of home, as an error-stop may leave it
    let (mut plant, max) = plant_with_tip_at(tip);
    let before = placed_offset(&plant);
    let table = plant.ground_truth().table_angle_rad;
    let toward_tip = std::f64::consts::PI - table; // table-frame angle pointing at -x
    let away = -table;
    // The centre 1 mm from the tip: overlapping it now.
    assert_eq!(plant.place_part(0.044, toward_tip, max), PlaceResult::TipOverlap);
    // Clear of the tip now (on the far side), but turning it sweeps up to 0.02 + R > 0.045.
    assert_eq!(plant.place_part(0.02, away, max), PlaceResult::TipInPath);
    assert_eq!(placed_offset(&plant), before, "a refused part leaves the old one where it was");
    // Small enough to turn clear of the tip: accepted, in any direction.
    let clear = -tip - radius - 1e-4;
    assert_eq!(plant.place_part(clear, toward_tip, max), PlaceResult::Placed);
    assert!((placed_offset(&plant) - clear).abs() < 1e-12);
}
