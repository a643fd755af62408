//! `supervisor config` needs no running cell.

use std::process::Command;

#[test]
fn config_default_prints_every_section() {
    let out = Command::new(env!("CARGO_BIN_EXE_supervisor")).args(["config", "default"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    let parsed: cell_shared::config::CellConfig = toml::from_str(&text).expect("valid TOML config");
    assert_eq!(parsed, cell_shared::config::CellConfig::default());
}

#[test]
fn config_check_names_the_bad_key() {
    let path = std::env::temp_dir().join(format!("bad-{}.toml", std::process::id()));
    std::fs::write(&path, "[planner]\ntolerance_m = -1.0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_supervisor"))
        .arg("config")
        .arg("check")
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("planner.tolerance_m"));
}
