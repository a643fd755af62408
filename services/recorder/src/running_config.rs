//! The configuration a cycle really ran with: each daemon states what it runs
//! (`cell_runtime::daemon::running_config_path`), each section is taken from the daemon
//! that acts on it, and the start request's own values (strategy, tolerance, constant
//! velocity, strike limit) are laid over the planner's. A daemon that has not stated it (or
//! whose statement is from another process) is named, and the recorder's own section used.

use cell_runtime::daemon::{running_config_path, state_dir};
use cell_shared::config::CellConfig;
use cell_shared::messages::{ControlRequest, Strategy};
use serde_json::{json, Map, Value};

use cell_client::client::CellStatus;

/// The configuration `role` (pid `pid`, if known) says it runs.
fn stated(prefix: &str, role: &str, pid: Option<u32>) -> Result<(u32, CellConfig), String> {
    let path = running_config_path(&state_dir(prefix), role);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("not stated ({}: {e})", path.display()))?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| format!("unreadable ({}: {e})", path.display()))?;
    let stated_pid = v["process_id"].as_u64().unwrap_or(0) as u32;
    if pid.is_some_and(|p| p != stated_pid) {
        return Err(format!("stated by pid {stated_pid}, but pid {} runs now", pid.unwrap_or(0)));
    }
    let config = serde_json::from_value(v["config"].clone()).map_err(|e| format!("unreadable: {e}"))?;
    Ok((stated_pid, config))
}

/// The configuration cycle `start` runs with, and where each part of it came from.
pub fn of_cycle(own: &CellConfig, cell: &CellStatus, start: &ControlRequest) -> (CellConfig, Value) {
    let prefix = &own.cell.prefix;
    let mut config = own.clone();
    let mut sources = Map::new();
    let mut take =
        |role: &str, pid: Option<u32>, apply: &mut dyn FnMut(CellConfig)| match stated(prefix, role, pid) {
            Ok((pid, theirs)) => {
                apply(theirs);
                sources.insert(role.into(), json!({"process_id": pid}));
            }
            Err(why) => {
                sources.insert(role.into(), json!({"error": why}));
            }
        };
    take("motion", cell.motion.map(|m| m.process_id), &mut |m| {
        config.cell = m.cell;
        config.axes = m.axes;
        config.motion = m.motion;
    });
    take("planner", cell.planner.map(|p| p.process_id), &mut |p| {
        config.part = p.part;
        config.planner = p.planner;
    });
    take("plant-sim", cell.plant.map(|p| p.process_id), &mut |p| config.plant = p.plant);
    // What the start request carries is what the planner runs this cycle with.
    if let Some(strategy) = Strategy::from_code(start.strategy) {
        config.planner.strategy = strategy;
    }
    if start.tolerance_m > 0.0 {
        config.planner.tolerance_m = start.tolerance_m;
        config.planner.tolerance_um = None;
    }
    if start.constant_velocity_m_per_s > 0.0 {
        config.planner.constant_velocity_m_per_s = start.constant_velocity_m_per_s;
    }
    if start.max_strikes > 0 {
        config.planner.max_strikes = start.max_strikes;
    }
    (config, Value::Object(sources))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::config::ClockMode;

    #[test]
    fn each_section_comes_from_the_daemon_that_runs_it_and_the_request_wins_for_its_keys() {
        let mut own = CellConfig::default();
        own.cell.prefix = format!("running-config-test-{}", std::process::id());
        let dir = state_dir(&own.cell.prefix);
        std::fs::create_dir_all(&dir).unwrap();
        let mut motion = own.clone();
        motion.cell.clock = ClockMode::Lockstep;
        motion.motion.approach_velocity_m_per_s = 0.02;
        let write = |role: &str, pid: u32, c: &CellConfig| {
            let v = json!({"process_id": pid, "config": c});
            std::fs::write(running_config_path(&dir, role), v.to_string()).unwrap();
        };
        write("motion", 11, &motion);
        let mut plant = own.clone();
        plant.plant.friction_kinetic = 0.5;
        write("plant-sim", 12, &plant);
        let cell = CellStatus {
            motion: Some(cell_shared::messages::MotionStatus { process_id: 11, ..Default::default() }),
            plant: Some(cell_shared::messages::PlantStatus { process_id: 99, ..Default::default() }),
            ..Default::default()
        };
        let start =
            ControlRequest { max_strikes: 7, strategy: Strategy::EnergyEq15.code(), ..Default::default() };
        let (config, sources) = of_cycle(&own, &cell, &start);
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(config.cell.clock, ClockMode::Lockstep, "motion's clock, not the recorder's");
        assert_eq!(config.motion.approach_velocity_m_per_s, 0.02);
        assert_eq!(config.plant.friction_kinetic, own.plant.friction_kinetic, "another process stated 0.5");
        assert_eq!((config.planner.max_strikes, config.planner.strategy), (7, Strategy::EnergyEq15));
        assert_eq!(sources["motion"]["process_id"], 11);
        assert!(sources["plant-sim"]["error"].as_str().unwrap().contains("pid 99 runs now"), "{sources}");
        assert!(sources["planner"]["error"].as_str().unwrap().contains("not stated"), "{sources}");
    }
}
