//! Processes of a test's cell from the outside: signals, reaping, and the cell's status as
//! `supervisor status --json` shows it.

use std::time::{Duration, Instant};

use serde_json::Value;

use cell_shared::messages::Reason;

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

/// What this VM's own stalls leave in the cell's counters: drive commands the plant got
/// late or not at all, plant-sim's own stalls, and periods motion missed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StallCounters {
    pub late_commands: u64,
    pub plant_stalls: u64,
    pub motion_missed_periods: u64,
}

impl StallCounters {
    pub fn read(cell: &Cell) -> Self {
        Self::from_status(&status(cell).1)
    }

    fn from_status(v: &Value) -> Self {
        let count = |role: &str, key: &str| v[role][key].as_u64().unwrap_or(0);
        StallCounters {
            late_commands: count("plant_sim", "late_commands"),
            plant_stalls: count("plant_sim", "stalls"),
            motion_missed_periods: count("motion", "missed_periods"),
        }
    }

    /// How the counters rose since `before` (None: they did not).
    fn rose_since(&self, before: &StallCounters) -> Option<String> {
        let (late, stalls, missed) = (
            self.late_commands.saturating_sub(before.late_commands),
            self.plant_stalls.saturating_sub(before.plant_stalls),
            self.motion_missed_periods.saturating_sub(before.motion_missed_periods),
        );
        (late + stalls + missed > 0).then(|| {
            format!("{late} late drive commands, {stalls} plant-sim stalls, {missed} periods motion missed")
        })
    }
}

/// Whether motion is in error-stop, and if so whether this VM's own stalls latched it.
/// `Ok(None)`: not in error-stop. `Ok(Some(why))`: a fault a stall causes (samples
/// stopped, the drive's watchdog, or the slide off its reference after the drive held
/// through late commands), with the stall counters risen since `before`. `Err(why)`: an
/// error-stop no stall explains.
pub fn error_stop_by_a_stall(cell: &Cell, before: &StallCounters) -> Result<Option<String>, String> {
    let (_, v) = status(cell);
    if v["motion"]["state"].as_str() != Some("error-stop") {
        return Ok(None);
    }
    let fault = v["motion"]["last_fault"].as_str().unwrap_or("?").to_string();
    let by_stall = [Reason::SensorTimeout, Reason::DriveFault, Reason::FollowingError]
        .iter()
        .any(|r| r.describe() == fault);
    match (by_stall, StallCounters::from_status(&v).rose_since(before)) {
        (true, Some(stalls)) => Ok(Some(format!("{fault} ({stalls})"))),
        (_, stalls) => {
            Err(format!("motion latched error-stop: {fault} ({})", stalls.as_deref().unwrap_or("no stall")))
        }
    }
}
