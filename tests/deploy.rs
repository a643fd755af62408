//! The systemd units in deploy/ pass `systemd-analyze verify` (with ExecStart pointed at the
//! binaries this build produced, since verify checks that they exist).

use std::process::Command;

#[test]
fn systemd_units_verify() {
    let Ok(probe) = Command::new("systemd-analyze").arg("--version").output() else {
        panic!("systemd-analyze is not installed; it is part of systemd (Debian: systemd)");
    };
    assert!(probe.status.success());
    let deploy = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy");
    let dir = std::env::temp_dir().join(format!("cell-units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bins = cell_tests::bin_dir();
    let mut units = Vec::new();
    for entry in std::fs::read_dir(&deploy).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if !(name.ends_with(".service") || name.ends_with(".target")) {
            continue;
        }
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("/usr/local/bin/", &format!("{}/", bins.display()));
        std::fs::write(dir.join(&name), text).unwrap();
        units.push(dir.join(&name));
    }
    assert_eq!(units.len(), 5, "four services and a target");
    let out = Command::new("systemd-analyze").arg("verify").args(&units).output().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // verify also reports the unknown `cell` user; everything else is a real finding.
    let findings: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.contains("User=") && !l.contains("Group="))
        .collect();
    assert!(out.status.success() || findings.is_empty(), "systemd-analyze verify:\n{stderr}");
    assert!(findings.is_empty(), "systemd-analyze verify:\n{stderr}");
}

/// Under systemd, motion says READY=1 and feeds the watchdog — only while its servo loop
/// advances: freeze the plant (no samples) and the feeding stops; thaw it and it resumes.
#[test]
fn motion_feeds_the_systemd_watchdog_only_while_the_loop_advances() {
    use std::os::unix::net::UnixDatagram;
    use std::time::{Duration, Instant};

    let mut cell = cell_tests::Cell::new("");
    let socket_path = cell.dir().join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    let plant = cell.spawn_daemon("plant-sim");
    cell.spawn_daemon_with_env(
        "motion",
        &[("NOTIFY_SOCKET", socket_path.to_str().unwrap()), ("WATCHDOG_USEC", "300000")],
    );
    let wait_for = |wanted: &str, within: Duration| {
        let deadline = Instant::now() + within;
        let mut buf = [0u8; 256];
        while Instant::now() < deadline {
            if let Ok(n) = socket.recv(&mut buf) {
                if String::from_utf8_lossy(&buf[..n]).contains(wanted) {
                    return true;
                }
            }
        }
        false
    };
    assert!(wait_for("READY=1", Duration::from_secs(5)), "no READY=1");
    assert!(wait_for("WATCHDOG=1", Duration::from_secs(1)), "no watchdog feeding while running");
    // SAFETY: signals to our own child.
    unsafe { libc::kill(plant as i32, libc::SIGSTOP) };
    wait_for("never", Duration::from_millis(300)); // drain what was sent before the freeze
    assert!(!wait_for("WATCHDOG=1", Duration::from_millis(700)), "fed while the loop was stalled");
    unsafe { libc::kill(plant as i32, libc::SIGCONT) };
    assert!(wait_for("WATCHDOG=1", Duration::from_secs(1)), "feeding did not resume");
}
