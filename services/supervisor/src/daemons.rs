//! Spawning, watching and stopping the cell's daemons.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cell_runtime::daemon::write_atomically;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::services::{list_cell_nodes, remove_dead_nodes, NodeEntry};

use crate::{CliError, CliResult};

/// The daemons in start order (stop order is motion and planner first, then the plant).
pub const DAEMONS: [&str; 4] = ["plant-sim", "motion", "planner", "recorder"];
/// The daemons the cell runs on: a cell without its recorder still runs (its cycles leave
/// no record, and `start` says so).
pub const CELL_DAEMONS: [&str; 3] = ["plant-sim", "motion", "planner"];

/// Where one of the cell's binaries (a daemon, `experiment`) is: `CELL_BIN_DIR`, else next
/// to this executable.
pub fn binary_path(name: &str) -> CliResult<PathBuf> {
    let dir = match std::env::var_os("CELL_BIN_DIR") {
        Some(d) => PathBuf::from(d),
        None => std::env::current_exe()?.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(CliError::new(
            exit::INTERNAL,
            format!(
                "cannot find the '{name}' binary at {} — build the whole workspace first \
                 (cargo build --release), or point CELL_BIN_DIR at the folder holding it",
                path.display()
            ),
        ))
    }
}

pub use cell_runtime::daemon::state_dir;

/// Alive nodes of this cell, by role.
pub fn alive_nodes(prefix: &str) -> Vec<NodeEntry> {
    list_cell_nodes(prefix).into_iter().filter(|n| n.alive && pid_alive(n.process_id)).collect()
}

/// Refuses to start a second cell on a prefix that already has daemons.
pub fn ensure_not_up(prefix: &str) -> CliResult<()> {
    let running: Vec<String> = alive_nodes(prefix)
        .into_iter()
        .filter(|n| DAEMONS.contains(&n.role.as_str()))
        .map(|n| format!("{} (pid {})", n.role, n.process_id))
        .collect();
    if running.is_empty() {
        Ok(())
    } else {
        Err(CliError::new(
            exit::BUSY,
            format!(
                "cell '{prefix}' is already up: {}. Use it, or run `supervisor down` first.",
                running.join(", ")
            ),
        ))
    }
}

pub fn pid_alive(pid: i32) -> bool {
    // SAFETY: signal 0 only checks for existence and permission.
    pid > 0 && unsafe { libc::kill(pid, 0) } == 0
}

pub fn signal(pid: i32, sig: libc::c_int) {
    // SAFETY: sending a signal has no memory-safety implications.
    unsafe {
        libc::kill(pid, sig);
    }
}

/// A daemon that has exited.
pub struct Exited {
    pub role: &'static str,
    pub why: String,
    /// Exit status 0: a daemon exits 0 only when asked to stop (a shutdown request, as
    /// `supervisor down` sends, or SIGTERM/SIGINT); a fault or a signal gives another status.
    pub orderly: bool,
}

/// Daemons this supervisor started.
pub struct Daemons {
    children: Vec<(&'static str, Child)>,
    pub log_dir: PathBuf,
    config_path: PathBuf,
    detach: bool,
}

impl Daemons {
    /// Writes the effective configuration and starts the three daemons with it.
    /// Detached daemons get their own session, so a terminal's Ctrl-C does not reach them.
    pub fn spawn(config: &CellConfig, detach: bool) -> CliResult<Self> {
        let dir = state_dir(&config.cell.prefix);
        std::fs::create_dir_all(&dir)
            .map_err(|e| CliError::new(exit::INTERNAL, format!("cannot create {}: {e}", dir.display())))?;
        let config_path = dir.join("config.toml");
        write_atomically(&config_path, &config.to_toml()).map_err(|e| {
            CliError::new(exit::INTERNAL, format!("cannot write {}: {e}", config_path.display()))
        })?;
        let mut daemons = Daemons { children: Vec::new(), log_dir: dir, config_path, detach };
        // A crashed run's nodes are cleaned now, before anything servos.
        let _ = remove_dead_nodes(&config.cell.prefix);
        for role in DAEMONS {
            let child = daemons.start(role)?;
            daemons.children.push((role, child));
        }
        Ok(daemons)
    }

    fn start(&self, role: &'static str) -> CliResult<Child> {
        let binary = binary_path(role)?;
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.log_dir.join(format!("{role}.log")))?;
        let mut command = Command::new(&binary);
        command
            .arg("--config")
            .arg(&self.config_path)
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log);
        if self.detach {
            // SAFETY: setsid is async-signal-safe and touches no Rust state.
            unsafe {
                command.pre_exec(|| {
                    libc::setsid();
                    Ok(())
                });
            }
        }
        command
            .spawn()
            .map_err(|e| CliError::new(exit::INTERNAL, format!("cannot start {}: {e}", binary.display())))
    }

    /// Restarts one daemon that has exited (reaping the old process).
    pub fn restart(&mut self, role: &str) -> CliResult<()> {
        let index = self.children.iter().position(|(r, _)| *r == role).expect("a known role");
        let _ = self.children[index].1.wait();
        let role = self.children[index].0;
        self.children[index].1 = self.start(role)?;
        Ok(())
    }

    /// The first daemon that has exited, with its status.
    pub fn exited(&mut self) -> Option<String> {
        self.exited_role().map(|e| e.why)
    }

    /// The first daemon that has exited: its role, a description, and whether it exited 0.
    pub fn exited_role(&mut self) -> Option<Exited> {
        for (role, child) in &mut self.children {
            if let Ok(Some(status)) = child.try_wait() {
                let log = self.log_dir.join(format!("{role}.log"));
                let why = format!("{role} exited ({status}); see {}", log.display());
                return Some(Exited { role, why, orderly: status.success() });
            }
        }
        None
    }

    /// Leaves the daemons running (after `up --detach`).
    pub fn release(mut self) {
        self.children.clear();
    }

    /// Stops the daemons: motion and planner were asked to shut down by the caller; the
    /// plant is stopped once motion has brought the slide to rest and exited.
    pub fn stop(mut self) {
        let grace = Duration::from_secs(5);
        wait_exit(&mut self.children, &["motion", "planner"], grace);
        for (role, child) in &mut self.children {
            if *role == "plant-sim" || matches!(child.try_wait(), Ok(None)) {
                signal(child.id() as i32, libc::SIGTERM);
            }
        }
        wait_exit(&mut self.children, &DAEMONS, grace);
        for (_, child) in &mut self.children {
            if matches!(child.try_wait(), Ok(None)) {
                let _ = child.kill();
            }
            let _ = child.wait(); // reap: a zombie would look alive
        }
        self.children.clear();
    }
}

impl Drop for Daemons {
    fn drop(&mut self) {
        for (_, child) in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn wait_exit(children: &mut [(&'static str, Child)], roles: &[&str], timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        let running = children
            .iter_mut()
            .filter(|(role, _)| roles.contains(role))
            .any(|(_, child)| matches!(child.try_wait(), Ok(None)));
        if !running {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Stops daemons this process did not start (for `down`): by node registry and pid.
pub fn stop_foreign(prefix: &str, timeout: Duration) -> Vec<String> {
    let wait_gone = |roles: &[&str]| {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if !alive_nodes(prefix).iter().any(|n| roles.contains(&n.role.as_str())) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    };
    wait_gone(&["motion", "planner"]);
    for n in alive_nodes(prefix) {
        if DAEMONS.contains(&n.role.as_str()) {
            signal(n.process_id, libc::SIGTERM);
        }
    }
    let mut killed = Vec::new();
    if !wait_gone(&DAEMONS) {
        for n in alive_nodes(prefix) {
            if DAEMONS.contains(&n.role.as_str()) {
                signal(n.process_id, libc::SIGKILL);
                killed.push(format!("{} (pid {})", n.role, n.process_id));
            }
        }
    }
    // Let the registry forget the dead.
    std::thread::sleep(Duration::from_millis(50));
    let _ = remove_dead_nodes(prefix);
    killed
}
