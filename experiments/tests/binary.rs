//! The `experiment` binary on its own, as `supervisor experiment` runs it: its help, and a
//! refused value with exit 2 and no run folder. (An integration test of this crate also
//! makes `cargo test` build the binary, which the supervisor's tests hand over to.)

use std::process::Command;

use cell_shared::exit;

fn experiment(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_experiment")).args(args).output().expect("run experiment")
}

#[test]
fn help_lists_the_experiments_and_exits_0() {
    let out = experiment(&["--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(exit::OK), "{text}");
    for which in ["paper", "montecarlo", "envelope"] {
        assert!(text.contains(which), "--help must list {which}: {text}");
    }
}

#[test]
fn a_refused_value_exits_2_naming_it_and_writes_nothing() {
    let out_dir = std::env::temp_dir().join(format!("experiment-refused-{}", std::process::id()));
    let out_arg = out_dir.to_str().unwrap();
    let out = experiment(&["montecarlo", "--runs", "2", "--friction-bias", "7", "--out", out_arg]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(exit::USAGE), "{err}");
    assert!(err.contains("--friction-bias") && err.contains('7') && err.contains("[-0.9, 5]"), "{err}");
    assert!(!out_dir.exists(), "a refused experiment wrote {}", out_dir.display());
}
