//! Process plumbing shared by the daemons: logging set-up and a termination flag that
//! SIGTERM/SIGINT raise, checked by each main loop without blocking.

use std::sync::atomic::{AtomicBool, Ordering};

static TERMINATE: AtomicBool = AtomicBool::new(false);

extern "C" fn on_termination_signal(_: libc::c_int) {
    TERMINATE.store(true, Ordering::Relaxed);
}

/// Installs SIGTERM and SIGINT handlers that only set a flag.
pub fn install_termination_handler() {
    let handler = on_termination_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGINT, handler);
    }
}

pub fn termination_requested() -> bool {
    TERMINATE.load(Ordering::Relaxed)
}

/// Asks the own main loop to finish (as if SIGTERM arrived).
pub fn request_termination() {
    TERMINATE.store(true, Ordering::Relaxed);
}

/// `tracing` to stderr, filtered by `RUST_LOG` (default `info`). Plain lines, no colour,
/// when stderr is not a terminal (journald, pipes).
/// Files this process creates — iceoryx2's shared memory and its node/service entries
/// included — are owner-only (umask 077): another user on the machine cannot open the cell's
/// services, read its samples or inject commands. (Set here, not left to the caller's
/// shell; the systemd units say `UMask=0077` too.)
pub fn restrict_to_owner() {
    // SAFETY: umask only sets the process's file-creation mask.
    unsafe { libc::umask(0o077) };
}

pub fn init_logging() {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
    // iceoryx2 logs through its own logger; keep it to errors (it warns, for instance, that
    // no iceoryx2 config file exists, which is the normal case here).
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
}

/// Monotonic clock in nanoseconds.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until an absolute CLOCK_MONOTONIC time (retrying on signals).
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; absolute sleep on the monotonic clock.
        let rc = unsafe {
            libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, core::ptr::null_mut())
        };
        if rc != libc::EINTR {
            return;
        }
        if termination_requested() {
            return;
        }
    }
}

/// Sends a state line to systemd (`READY=1`, `WATCHDOG=1`, `STATUS=...`) when the process
/// runs under a unit with `NOTIFY_SOCKET`; does nothing otherwise. Never call it from the
/// servo loop (it is a syscall).
pub fn notify_systemd(state: &str) {
    use std::os::unix::net::UnixDatagram;
    let Some(path) = std::env::var_os("NOTIFY_SOCKET") else { return };
    let Ok(socket) = UnixDatagram::unbound() else { return };
    let bytes = path.as_encoded_bytes();
    let result = if let Some(name) = bytes.strip_prefix(b"@") {
        use std::os::linux::net::SocketAddrExt;
        std::os::unix::net::SocketAddr::from_abstract_name(name)
            .and_then(|addr| socket.send_to_addr(state.as_bytes(), &addr))
    } else {
        socket.send_to(state.as_bytes(), std::path::Path::new(&path))
    };
    if let Err(e) = result {
        tracing::warn!("sd_notify '{state}' failed: {e}");
    }
}

/// The systemd watchdog interval, when the unit asks for one (`WatchdogSec=`).
pub fn systemd_watchdog_interval() -> Option<std::time::Duration> {
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.parse().ok()?;
    // The watchdog is meant for this process only if WATCHDOG_PID is unset or ours.
    if let Ok(pid) = std::env::var("WATCHDOG_PID") {
        if pid.parse::<u32>().ok()? != std::process::id() {
            return None;
        }
    }
    Some(std::time::Duration::from_micros(usec))
}

static HEARTBEAT: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();

/// How often the feeder looks at `progress` (and touches the heartbeat when it moved).
const HEARTBEAT_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);

/// Sets this process's heartbeat file (created now) for [`spawn_watchdog_feeder`].
pub fn set_heartbeat_file(path: std::path::PathBuf) {
    touch(&path);
    let _ = HEARTBEAT.set(path);
}

/// Sets a file's modification time to now, creating it if needed. A failure (no state
/// folder in some sandbox) only costs `status` knowing since when the daemon is silent.
fn touch(path: &std::path::Path) {
    let touched = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .and_then(|f| f.set_modified(std::time::SystemTime::now()));
    if let Err(e) = touched {
        tracing::debug!("heartbeat {}: {e}", path.display());
    }
}

/// From a thread of its own, while `progress` keeps changing: feeds the systemd watchdog
/// (a hung loop stops the feeding and systemd restarts or flags the unit) and touches the
/// heartbeat file (a stopped or stalled loop leaves its time of last progress there).
pub fn spawn_watchdog_feeder(progress: std::sync::Arc<std::sync::atomic::AtomicU64>) {
    let watchdog = systemd_watchdog_interval();
    let heartbeat = HEARTBEAT.get().cloned();
    if watchdog.is_none() && heartbeat.is_none() {
        return;
    }
    let tick = watchdog.map_or(HEARTBEAT_INTERVAL, |i| (i / 3).min(HEARTBEAT_INTERVAL));
    std::thread::Builder::new()
        .name("sd-watchdog".into())
        .spawn(move || {
            let mut last = progress.load(Ordering::Relaxed);
            while !termination_requested() {
                std::thread::sleep(tick);
                let now = progress.load(Ordering::Relaxed);
                if now != last {
                    if watchdog.is_some() {
                        notify_systemd("WATCHDOG=1");
                    }
                    if let Some(path) = &heartbeat {
                        touch(path);
                    }
                    last = now;
                }
            }
        })
        .expect("spawn the watchdog feeder");
}
