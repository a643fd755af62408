//! Processes of a test's cell from the outside: signals, reaping, and the cell's status as
//! `supervisor status --json` shows it.

use std::time::{Duration, Instant};

use serde_json::Value;

use crate::{json_lines, Cell};

pub fn signal(pid: i32, sig: libc::c_int) {
    // SAFETY: signalling a process of this test's cell.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0, "kill({pid}, {sig})");
}

/// Daemons orphaned by a killed supervisor become children of this process (a child
/// subreaper), so they can be reaped: a zombie looks alive to `kill(pid, 0)`.
pub fn become_subreaper() {
    // SAFETY: prctl with integer arguments only.
    assert_eq!(unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) }, 0);
}

/// Waits for each pid that is (now) a child of this process to exit, and reaps it.
pub fn reap(pids: &[i32], timeout: Duration) {
    let deadline = Instant::now() + timeout;
    for &pid in pids {
        loop {
            let mut status = 0;
            // SAFETY: waitpid on one specific pid, never on "any child" (the harness owns those).
            let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
            if r != 0 {
                break; // reaped, or not our child (its parent reaps it)
            }
            assert!(Instant::now() < deadline, "pid {pid} did not exit within {timeout:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// True while `pid` exists and is not a zombie.
pub fn running(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| s.rsplit_once(')').map(|(_, rest)| !rest.trim_start().starts_with('Z')))
        .unwrap_or(false)
}

pub fn status(cell: &Cell) -> (Option<i32>, Value) {
    let out = cell.supervisor(&["status", "--json"]);
    (out.status.code(), json_lines(&out).remove(0))
}

/// The pids of plant-sim, motion and planner once `status` shows all three up and motion at
/// standstill.
pub fn wait_all_up(cell: &Cell) -> [i32; 3] {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let (code, v) = status(cell);
        let pid = |role: &str| v[role]["pid"].as_i64().map(|p| p as i32);
        if let (Some(0), Some(plant), Some(motion), Some(planner), "standstill") = (
            code,
            pid("plant_sim"),
            pid("motion"),
            pid("planner"),
            v["motion"]["state"].as_str().unwrap_or(""),
        ) {
            return [plant, motion, planner];
        }
        assert!(Instant::now() < deadline, "cell never came up: {v}");
        std::thread::sleep(Duration::from_millis(100));
    }
}
