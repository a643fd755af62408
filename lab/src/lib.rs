//! The in-process lockstep cell: the same libraries the daemons run (plant-sim's [`Plant`],
//! motion's [`Axis`], the [`Planner`]), handed each period's messages directly instead of
//! over iceoryx2. Deterministic (a seed gives a bit-identical run) and hundreds of times
//! faster than the four-process cell, which is what experiments, closed-loop tests and
//! benches need.
//!
//! - [`ClosedLoop`]: plant and axis, one sample and its drive command per period;
//! - [`Lab`]: the closed loop plus the planner, with its impulses, reports and cycle events
//!   routed as the daemons would exchange them.

mod closed_loop;
mod lab;

pub use closed_loop::ClosedLoop;
pub use lab::{smallest_strike_distance_m, start_request, Lab, SETTLE_PERIODS};
pub use motion::{Axis, AxisOutput};
pub use planner::cycle::Planner;
pub use plant_sim::{Plant, PlantInputs};

/// `set` applied to the default configuration, then the simulated plant made exactly what
/// the cell believes of its friction and contact (the planner's friction law and contact
/// stiffness set to the plant's; the tip a pad, the linear contact the planner models,
/// without the friction on the part's edge it does not model; one friction law over an even
/// table, no friction map, lay, pressure centre or dwell; the part stuck rigidly, no
/// presliding bristle; an ideal drive, its loop on the
/// true velocity at every sub-step, as the cell's impact model takes it) and drawing no
/// strike-to-strike scatter: for tests of a model against the truth.
pub fn truth_as_believed(set: &[String]) -> cell_shared::config::CellConfig {
    // An ideal drive first, believed ideal, so a stiff loop `set` asks for is valid on it.
    let set: Vec<String> =
        ["plant.drive_cycle_s=0".to_string(), "axes.slide_current_bandwidth_hz=0".to_string()]
            .into_iter()
            .chain(set.iter().cloned())
            .collect();
    let mut c =
        cell_shared::config::CellConfig::from_toml_with_overrides("", &set).expect("a valid configuration");
    c.plant.friction_scatter = 0.0;
    c.plant.restitution_scatter = 0.0;
    c.planner.friction_kinetic = c.plant.friction_kinetic;
    c.planner.friction_static = c.plant.friction_static;
    c.planner.stribeck_velocity_m_per_s = c.plant.stribeck_velocity_m_per_s;
    c.planner.friction_viscous_n_s_per_m = c.plant.friction_viscous_n_s_per_m;
    c.planner.contact_stiffness_n_per_m = c.plant.contact_stiffness_n_per_m;
    c.plant.tip_radius_m = 0.0;
    c.plant.tip_friction = 0.0;
    c.plant.friction_map_variation = 0.0;
    c.plant.friction_lay_ratio = 1.0;
    c.plant.pressure_centre_share = 0.0;
    c.plant.static_friction_dwell_gain = 0.0;
    c.plant.presliding_stiffness_n_per_m = 0.0;
    c.validate().expect("still valid");
    c
}
