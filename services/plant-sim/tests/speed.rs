//! The plant's own speed, in simulated seconds per wall second (issue 14): the part resting,
//! and sliding after a strike. A measurement, not a check: run it on its own with
//! `cargo test --release -p plant-sim --test speed -- --ignored --nocapture`.

use std::time::Instant;

use cell_shared::config::CellConfig;
use nalgebra::Vector2;
use plant_sim::{Plant, PlantInputs};

/// Simulated seconds per wall second over `periods` periods of a hold command (torque on).
fn simulated_per_wall_s(mut plant: Plant, config: &CellConfig, periods: u32) -> f64 {
    let hold = PlantInputs::torque_on(0.0, 0.0);
    let t = Instant::now();
    for _ in 0..periods {
        plant.step_period(Some(&hold));
        std::hint::black_box(plant.sample());
    }
    periods as f64 * config.servo_period_s() / t.elapsed().as_secs_f64()
}

fn sliding(config: &CellConfig, velocity_m_per_s: Vector2<f64>, spin_rad_per_s: f64) -> Plant {
    let mut plant = Plant::new(config);
    plant.set_part_motion(velocity_m_per_s, spin_rad_per_s);
    plant
}

#[test]
#[ignore = "a measurement: run on its own, in release"]
fn simulated_seconds_per_wall_second() {
    let config = CellConfig::default();
    // The benchmark's sliding case: low friction keeps the part sliding and spinning.
    let mut slippery = config.clone();
    slippery.plant.friction_kinetic = 0.01;
    slippery.plant.friction_static = 0.01;
    let struck = sliding(&slippery, Vector2::new(0.1, 0.0), 1.0);
    let cases = [
        ("resting, default config", Plant::new(&config), &config, 20_000),
        ("sliding, friction 0.01 (benchmark)", struck, &slippery, 1_000),
        // Default friction, the part struck at 0.22 m/s (the paper's free impact) with a
        // little spin: it slides ~18 mm for ~0.16 s, then rests for the rest of the run.
        (
            "struck at 0.22 m/s, default friction, 0.15 s",
            sliding(&config, Vector2::new(0.22, 0.0), 0.5),
            &config,
            150,
        ),
    ];
    for (what, plant, c, periods) in cases {
        // The best of five: another process sharing the cores only ever slows a run down.
        let rate = (0..5).map(|_| simulated_per_wall_s(plant.clone(), c, periods)).fold(0.0, f64::max);
        println!("{what}: {rate:.1} simulated s per wall s");
    }
}
