//! The supervisor's command line: exit codes and messages for bad input and wrong states.

use cell_tests::{describe, json_lines, Cell};

#[test]
fn config_default_is_complete_and_valid() {
    let cell = Cell::new("");
    let out = cell.supervisor(&["config", "default"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    for section in ["[cell]", "[axes]", "[part]", "[plant]", "[motion]", "[planner]"] {
        assert!(text.contains(section), "{section} missing");
    }
    let path = std::env::temp_dir().join(format!("default-{}.toml", cell.prefix));
    std::fs::write(&path, &text).unwrap();
    let check = cell.supervisor(&["config", "check", path.to_str().unwrap()]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(check.status.code(), Some(0), "{}", describe(&check));
}

#[test]
fn bad_values_exit_2_naming_the_key() {
    let cell = Cell::new("");
    for (set, key) in [
        ("part.mass_kg=-1", "part.mass_kg"),
        ("planner.constant_velocity_m_per_s=1.0", "planner.constant_velocity_m_per_s"),
        ("planner.no_such_key=1", "no_such_key"),
        ("plant.friction_static=0.01", "plant.friction_static"),
    ] {
        let out = cell.supervisor(&["run", "--fast", "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}: {}", describe(&out));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{set}: {err}");
    }
    let out = cell.supervisor(&["run", "--velocity-mm-per-min", "9000"]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let out = cell.supervisor(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn commands_need_a_running_cell() {
    let cell = Cell::new("");
    for args in [&["start"][..], &["abort"], &["down"]] {
        let out = cell.supervisor(args);
        assert_eq!(out.status.code(), Some(3), "{args:?}: {}", describe(&out));
        assert!(String::from_utf8_lossy(&out.stderr).contains("not running"));
    }
}

#[test]
fn second_up_and_second_start_are_refused_as_busy() {
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let again = cell.supervisor(&["up", "--detach"]);
    assert_eq!(again.status.code(), Some(4), "{}", describe(&again));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already up"));
    let first = cell.supervisor(&["start", "--detach", "--json"]);
    assert_eq!(first.status.code(), Some(0), "{}", describe(&first));
    assert_eq!(json_lines(&first)[0]["event"], "cycle_started");
    let second = cell.supervisor(&["start", "--detach", "--json"]);
    assert_eq!(second.status.code(), Some(4), "{}", describe(&second));
    assert!(String::from_utf8_lossy(&second.stderr).contains("already running"));
    let status = cell.supervisor(&["status", "--json"]);
    let v = &json_lines(&status)[0];
    assert_ne!(v["planner"]["phase"], "idle", "{v}");
    let abort = cell.supervisor(&["abort"]);
    assert_eq!(abort.status.code(), Some(0), "{}", describe(&abort));
}
