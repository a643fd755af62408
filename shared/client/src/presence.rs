//! Whether each daemon is there for `supervisor status`: reporting, alive but silent (since
//! when, from its heartbeat file), or not running (last heard when).

use std::time::{Duration, SystemTime};

use cell_runtime::daemon::heartbeat_path;
use serde_json::{json, Value};

use cell_runtime::daemon::state_dir;

/// A heartbeat at most this old means the daemon's loop is moving (it is touched every
/// 100 ms of progress).
const FRESH_HEARTBEAT: Duration = Duration::from_millis(500);

/// How one daemon looks from outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Presence {
    /// Alive, and its status arrived.
    Reporting,
    /// Alive and its loop moving, but no status arrived in the wait (a slow lockstep plant).
    Running { pid: i32 },
    /// Alive, but neither its status nor its loop moved: stopped (SIGSTOP) or stalled.
    Silent { pid: i32, since: Option<SystemTime> },
    /// No live process on the node registry.
    NotRunning { last_heard: Option<SystemTime> },
}

impl Presence {
    /// Judges `role` from its pid on the registry, whether a status arrived, and its heartbeat.
    pub fn of(prefix: &str, role: &str, pid: Option<i32>, reported: bool) -> Self {
        let heartbeat =
            std::fs::metadata(heartbeat_path(&state_dir(prefix), role)).and_then(|m| m.modified()).ok();
        let fresh = heartbeat.is_some_and(|t| age(t) <= FRESH_HEARTBEAT);
        match pid {
            None => Presence::NotRunning { last_heard: heartbeat },
            Some(_) if reported => Presence::Reporting,
            Some(pid) if fresh => Presence::Running { pid },
            Some(pid) => Presence::Silent { pid, since: heartbeat },
        }
    }

    /// What to print instead of the daemon's status (None when it reports).
    pub fn text(&self, waited: Duration) -> Option<String> {
        let waited = waited.as_secs_f64();
        Some(match *self {
            Presence::Reporting => return None,
            Presence::Running { pid } => format!("pid {pid:<7} running, but no status within {waited:.1} s"),
            Presence::Silent { pid, since: Some(t) } => format!(
                "pid {pid:<7} silent since {} ({:.1} s): alive, but neither its status nor its loop moves (stopped or stalled)",
                utc_clock(t),
                age(t).as_secs_f64()
            ),
            Presence::Silent { pid, since: None } => {
                format!("pid {pid:<7} silent: alive, but no status within {waited:.1} s (no heartbeat file: since when unknown)")
            }
            Presence::NotRunning { last_heard: Some(t) } => {
                format!("not running (last heard {}, {:.1} s ago)", utc_clock(t), age(t).as_secs_f64())
            }
            Presence::NotRunning { last_heard: None } => "not running".into(),
        })
    }

    pub fn json(&self) -> Value {
        let at =
            |t: Option<SystemTime>| t.map(|t| json!({"unix_s": unix_s(t), "ago_s": age(t).as_secs_f64()}));
        match *self {
            Presence::Reporting => json!({"condition": "reporting"}),
            Presence::Running { pid } => json!({"condition": "running", "pid": pid}),
            Presence::Silent { pid, since } => json!({"condition": "silent", "pid": pid, "since": at(since)}),
            Presence::NotRunning { last_heard } => {
                json!({"condition": "not running", "last_heard": at(last_heard)})
            }
        }
    }
}

fn age(t: SystemTime) -> Duration {
    SystemTime::now().duration_since(t).unwrap_or_default()
}

fn unix_s(t: SystemTime) -> f64 {
    t.duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default().as_secs_f64()
}

/// Time of day in UTC, to the tenth of a second: `14:03:12.4 UTC`.
pub fn utc_clock(t: SystemTime) -> String {
    let tenths = (unix_s(t) * 10.0) as u64 % 864_000;
    let (h, m, s) = (tenths / 36_000, tenths / 600 % 60, tenths % 600);
    format!("{h:02}:{m:02}:{:02}.{} UTC", s / 10, s % 10)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_clock_reads_the_time_of_day() {
        let t = SystemTime::UNIX_EPOCH
            + Duration::from_millis(86_400_000 * 3 + 3_600_000 * 14 + 60_000 * 3 + 12_400);
        assert_eq!(utc_clock(t), "14:03:12.4 UTC");
    }

    #[test]
    fn a_live_daemon_without_status_is_silent_or_running_by_its_heartbeat() {
        let prefix = format!("presence-test-{}", std::process::id());
        let dir = state_dir(&prefix);
        std::fs::create_dir_all(&dir).unwrap();
        let beat = heartbeat_path(&dir, "planner");
        let old = SystemTime::now() - Duration::from_secs(7);
        std::fs::File::create(&beat).unwrap().set_modified(old).unwrap();
        match Presence::of(&prefix, "planner", Some(42), false) {
            Presence::Silent { pid: 42, since: Some(t) } => assert!((age(t).as_secs_f64() - 7.0).abs() < 1.0),
            other => panic!("{other:?}"),
        }
        assert!(Presence::of(&prefix, "planner", Some(42), false)
            .text(Duration::from_millis(300))
            .unwrap()
            .contains("silent since"));
        assert_eq!(Presence::of(&prefix, "planner", Some(42), true), Presence::Reporting);
        assert!(matches!(
            Presence::of(&prefix, "planner", None, false),
            Presence::NotRunning { last_heard: Some(_) }
        ));
        std::fs::File::create(&beat).unwrap().set_modified(SystemTime::now()).unwrap();
        assert_eq!(Presence::of(&prefix, "planner", Some(42), false), Presence::Running { pid: 42 });
        assert_eq!(Presence::of(&prefix, "motion", None, false), Presence::NotRunning { last_heard: None });
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
