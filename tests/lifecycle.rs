//! The daemons as an operator drives them: up → start → status → abort → reset → start →
//! down, each step's output and exit code checked; and the run record a cycle leaves.

use cell_tests::{cycle_done, describe, json_lines, Cell};
use serde_json::Value;

fn ok(cell: &Cell, args: &[&str]) -> Vec<Value> {
    let out = cell.supervisor(args);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {}", describe(&out));
    json_lines(&out)
}

#[test]
fn operator_session_through_the_cli() {
    let cell = Cell::new("");
    let up = ok(&cell, &["up", "--detach", "--fast", "--json"]);
    assert_eq!(up[0]["event"], "up");
    assert_eq!(up[0]["daemons"].as_array().unwrap().len(), 3, "{}", up[0]);

    // A whole cycle, followed; it leaves a consistent run record.
    let lines = ok(&cell, &["start", "--json"]);
    let done = cycle_done(&lines);
    assert_eq!(done["converged"], true);
    let strikes = done["strikes"].as_u64().unwrap() as usize;
    let record = lines.iter().find(|v| v["event"] == "run_record").expect("a run record");
    let folder = cell.dir().join(record["folder"].as_str().unwrap());
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["result"]["strikes"].as_u64().unwrap() as usize, strikes);
    assert_eq!(summary["strikes"].as_array().unwrap().len(), strikes);
    assert_eq!(summary["result"]["final_offset_um"], done["final_offset_um"]);
    let csv = std::fs::read_to_string(folder.join("strikes.csv")).unwrap();
    assert_eq!(csv.lines().count(), strikes + 1, "header + one row per strike");
    let last_row: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
    let csv_final: f64 = last_row[2].parse().unwrap();
    assert!((csv_final - done["final_offset_um"].as_f64().unwrap()).abs() < 0.001);
    let svg = std::fs::read_to_string(folder.join("offset.svg")).unwrap();
    assert_eq!(svg.matches("<circle").count(), strikes + 1, "start + one point per strike");
    assert!(std::fs::read_to_string(folder.join("polar.svg")).unwrap().contains("<polyline"));
    let listed = ok(&cell, &["runs", "list", "--json"]);
    assert_eq!(listed.len(), 1);
    assert_eq!(listed[0]["result"]["converged"], true);

    let status = ok(&cell, &["status", "--json"]);
    assert_eq!(status[0]["motion"]["state"], "standstill");
    assert_eq!(status[0]["planner"]["phase"], "idle");
    assert_eq!(status[0]["plant_sim"]["lockstep"], true);

    // Start detached, abort, reset, start again.
    let started = ok(&cell, &["start", "--detach", "--json"]);
    assert_eq!(started[0]["event"], "cycle_started");
    let aborted = ok(&cell, &["abort", "--json"]);
    assert_eq!(aborted[0]["event"], "abort");
    let status = ok(&cell, &["status", "--json"]);
    assert_eq!(status[0]["planner"]["phase"], "idle", "the abort ended the cycle: {}", status[0]);
    ok(&cell, &["reset", "--json"]);
    let again = ok(&cell, &["start", "--json"]);
    assert_eq!(cycle_done(&again)["converged"], true);

    let down = ok(&cell, &["down", "--json"]);
    assert_eq!(down[0]["event"], "down");
    let status = cell.supervisor(&["status"]);
    assert_eq!(status.status.code(), Some(3), "{}", describe(&status));
    let down_again = cell.supervisor(&["down"]);
    assert_eq!(down_again.status.code(), Some(3));
}
