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

/// Where a daemon states the configuration it runs, as JSON `{"process_id", "config"}`:
/// a run record is built from what the daemons say they run, not from what a CLI asked.
pub fn running_config_path(state_dir: &Path, role: &str) -> PathBuf {
    state_dir.join(format!("{role}.running.json"))
}

/// Writes `contents` to `path` through a temporary file and a rename: a reader sees the
/// old file or the new one, never a torn one, and a failed write (full disk) leaves none.
pub fn write_atomically(path: &Path, contents: &str) -> std::io::Result<()> {
    use std::io::Write as _;
    let tmp = path.with_extension("tmp");
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(contents.as_bytes())?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path)
}

/// States the configuration this process runs (see [`running_config_path`]).
fn report_running_config(dir: &Path, role: &str, config: &CellConfig) {
    let report = serde_json::json!({"process_id": std::process::id(), "config": config});
    let path = running_config_path(dir, role);
    if let Err(e) = write_atomically(&path, &report.to_string()) {
        tracing::warn!("cannot state the running configuration in {}: {e}", path.display());
    }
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
    report_running_config(&dir, name, &config);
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
