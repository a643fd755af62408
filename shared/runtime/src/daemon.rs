//! The start-up every daemon shares: command line, configuration, logging, signals and
//! exit codes. A bad configuration exits 2 before any shared memory is touched.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::{CommandFactory, FromArgMatches, Parser};

use crate::process;
use cell_shared::config::CellConfig;
use cell_shared::exit;

#[derive(Parser)]
#[command(version)]
struct DaemonArgs {
    /// Cell configuration file (TOML); see `supervisor config default`.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one key, e.g. --set cell.servo_rate_hz=2000 (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    overrides: Vec<String>,
}

/// Per-cell state folder: the effective configuration, the daemons' logs and heartbeats.
pub fn state_dir(prefix: &str) -> PathBuf {
    std::env::temp_dir().join(format!("cell-{prefix}"))
}

/// A daemon's heartbeat file in `state_dir`: its modification time is the last moment the
/// daemon's loop made progress (see [`process::spawn_watchdog_feeder`]). It outlives a
/// stopped or dead daemon, so `supervisor status` can say since when it is silent.
pub fn heartbeat_path(state_dir: &Path, role: &str) -> PathBuf {
    state_dir.join(format!("{role}.heartbeat"))
}

pub type DaemonResult = Result<(), Box<dyn std::error::Error>>;

/// Parses the command line, loads and validates the configuration, sets up logging and
/// the termination flag, then runs `body`. Never returns.
pub fn run_daemon(
    name: &'static str,
    about: &'static str,
    body: impl FnOnce(&CellConfig) -> DaemonResult,
) -> ! {
    let matches = DaemonArgs::command().name(name).about(about).get_matches();
    let args = DaemonArgs::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    process::restrict_to_owner();
    process::init_logging();
    let config = match CellConfig::load(args.config.as_deref(), &args.overrides) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{name}: {e}");
            std::process::exit(exit::USAGE);
        }
    };
    process::install_termination_handler();
    let dir = state_dir(&config.cell.prefix);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        tracing::warn!("no heartbeat file: cannot create {}: {e}", dir.display());
    }
    process::set_heartbeat_file(heartbeat_path(&dir, name));
    match body(&config) {
        Ok(()) => std::process::exit(exit::OK),
        Err(e) => {
            tracing::error!("{e}");
            std::process::exit(exit::INTERNAL);
        }
    }
}

/// Contract every daemon binary keeps (each service's tests call this on its own binary):
/// a bad value or an unreadable file exits 2 with a message naming it.
pub fn assert_refuses_bad_config(exe: &str) {
    let out = Command::new(exe).args(["--set", "part.mass_kg=-1"]).output().expect("run daemon");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(exit::USAGE), "{err}");
    assert!(err.contains("part.mass_kg") && err.contains("must be"), "{err}");

    let out = Command::new(exe).args(["--config", "/nonexistent/cell.toml"]).output().expect("run daemon");
    assert_eq!(out.status.code(), Some(exit::USAGE));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/cell.toml"));
}
