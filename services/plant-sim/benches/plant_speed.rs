//! Simulated seconds per wall second of the plant alone (no IPC), for the two regimes a
//! cycle spends its time in: the part resting on the turning table (measuring) and the part
//! sliding after a strike (patch-integrated friction every sub-step).
//!
//! Run: `cargo bench -p plant-sim --bench plant_speed`

use std::time::Instant;

use cell_shared::config::CellConfig;
use nalgebra::Vector2;
use plant_sim::{Plant, PlantInputs};

fn measure(name: &str, config: &CellConfig, periods: usize, setup: impl Fn(&mut Plant)) {
    let turn = PlantInputs { slide_force_n: 0.0, table_velocity_rad_per_s: 0.0, enabled: true };
    let mut plant = Plant::new(config);
    setup(&mut plant);
    let start = Instant::now();
    for _ in 0..periods {
        plant.step_period(Some(&turn));
        std::hint::black_box(plant.sample());
    }
    let wall = start.elapsed().as_secs_f64();
    let simulated = periods as f64 * config.servo_period_s();
    println!(
        "{name:<34} {simulated:>6.2} s simulated in {wall:>7.4} s wall: {:>8.1} simulated s per wall s ({:.2} us per period)",
        simulated / wall,
        wall / periods as f64 * 1e6
    );
}

fn main() {
    let config = CellConfig::default();
    println!(
        "plant-sim alone, {} sub-steps per {} ms period",
        config.plant.substeps,
        config.servo_period_s() * 1e3
    );
    measure("part resting on the table", &config, 20_000, |_| {});
    // Low friction keeps the part sliding for the whole measurement (0.1 m/s stops in ~1 s).
    let mut sliding = config.clone();
    sliding.plant.friction_kinetic = 0.01;
    sliding.plant.friction_static = 0.01;
    measure("part sliding and spinning", &sliding, 900, |p| p.set_part_motion(Vector2::new(0.1, 0.0), 1.0));
}
