//! The start-up every daemon shares: command line, configuration, logging, signals and
//! exit codes. A bad configuration exits 2 before any shared memory is touched.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::{CommandFactory, FromArgMatches, Parser};

use crate::process;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::services::{OpenError, PortCreateError, PortError};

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

/// Why a cell daemon stopped on an error: its node, a port it could not create, or a port
/// that failed in its loop; iceoryx2's error is kept as the source of each.
#[derive(Debug)]
pub enum DaemonError {
    Node(OpenError),
    Port(PortCreateError),
    Loop(PortError),
}

impl From<OpenError> for DaemonError {
    fn from(e: OpenError) -> Self {
        Self::Node(e)
    }
}

impl From<PortCreateError> for DaemonError {
    fn from(e: PortCreateError) -> Self {
        Self::Port(e)
    }
}

impl From<PortError> for DaemonError {
    fn from(e: PortError) -> Self {
        Self::Loop(e)
    }
}

impl core::fmt::Display for DaemonError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Node(e) => e.fmt(f),
            Self::Port(e) => e.fmt(f),
            Self::Loop(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for DaemonError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Node(e) => Some(e),
            Self::Port(e) => Some(e),
            Self::Loop(e) => Some(e),
        }
    }
}

pub type DaemonResult = Result<(), DaemonError>;

/// Parses the command line, loads and validates the configuration, sets up logging and
/// the termination flag, then runs `body`. Never returns.
pub fn run_daemon<E: core::fmt::Display>(
    name: &'static str,
    about: &'static str,
    body: impl FnOnce(&CellConfig) -> Result<(), E>,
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
