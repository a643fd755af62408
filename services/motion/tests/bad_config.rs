//! The daemon refuses a bad configuration before touching any shared memory.

use std::process::Command;

#[test]
fn bad_value_exits_2_naming_the_key() {
    let out = Command::new(env!("CARGO_BIN_EXE_motion"))
        .args(["--set", "part.mass_kg=-1"])
        .output()
        .expect("run motion");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("part.mass_kg") && err.contains("must be"), "{err}");
}

#[test]
fn unreadable_config_file_exits_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_motion"))
        .args(["--config", "/nonexistent/cell.toml"])
        .output()
        .expect("run motion");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/cell.toml"));
}
