//! The daemons as an operator drives them: up → start → status → abort → reset → start →
//! down, each step's output and exit code checked; and the run record a cycle leaves.

use cell_tests::{cycle_done, describe, json_lines, Cell};
use serde_json::Value;

fn ok(cell: &Cell, args: &[&str]) -> Vec<Value> {
    let out = cell.supervisor(args);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {}", describe(&out));
    json_lines(&out)
}

#[test]
fn operator_session_through_the_cli() {
    let cell = Cell::new("");
    let up = ok(&cell, &["up", "--detach", "--fast", "--json"]);
    assert_eq!(up[0]["event"], "up");
    assert_eq!(up[0]["daemons"].as_array().unwrap().len(), 4, "{}", up[0]);

    // A whole cycle, followed; it leaves a consistent run record.
    let lines = ok(&cell, &["start", "--json"]);
    let done = cycle_done(&lines);
    assert_eq!(done["converged"], true);
    let strikes = done["strikes"].as_u64().unwrap() as usize;
    let record = lines.iter().find(|v| v["event"] == "run_record").expect("a run record");
    let folder = cell.dir().join(record["folder"].as_str().unwrap());
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["result"]["strikes"].as_u64().unwrap() as usize, strikes);
    assert_eq!(summary["strikes"].as_array().unwrap().len(), strikes);
    assert_eq!(summary["result"]["final_offset_um"], done["final_offset_um"]);
    let csv = std::fs::read_to_string(folder.join("strikes.csv")).unwrap();
    assert_eq!(csv.lines().count(), strikes + 1, "header + one row per strike");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let after = header.iter().position(|h| *h == "offset_after_um").expect("offset_after_um column");
    let last_row: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
    let csv_final: f64 = last_row[after].parse().unwrap();
    assert!((csv_final - done["final_offset_um"].as_f64().unwrap()).abs() < 0.001);
    let svg = std::fs::read_to_string(folder.join("offset.svg")).unwrap();
    let points = svg.matches("class=\"mark ").count();
    assert_eq!(points, strikes + 1, "start + one point per impulse");
    assert!(std::fs::read_to_string(folder.join("polar.svg")).unwrap().contains("<polyline"));
    check_recording(&folder.join("recording.mcap"), strikes, &summary);
    let listed: Vec<Value> =
        ok(&cell, &["runs", "list", "--json"]).into_iter().filter(|l| l["event"] == "run").collect();
    assert_eq!(listed.len(), 1);
    assert_eq!(listed[0]["result"]["converged"], true);

    let status = ok(&cell, &["status", "--json"]);
    assert_eq!(status[0]["motion"]["state"], "standstill");
    assert_eq!(status[0]["planner"]["phase"], "idle");
    assert_eq!(status[0]["plant_sim"]["lockstep"], true);

    // Start detached, watch it for a moment, abort, reset, start again: the session's
    // commands, in order. (A lockstep cycle is over within the 1.5 s watch, so the abort
    // finds it ended; stopping a running cycle is abort_order.rs's and cycle.rs's.)
    let started = ok(&cell, &["start", "--detach", "--json"]);
    let watched = ok(&cell, &["watch", "--for-seconds", "1.5", "--json"]);
    assert!(watched.iter().any(|v| v["event"] == "state"), "{watched:?}");
    assert!(watched.iter().any(|v| v["event"] == "timing"), "{watched:?}");
    assert_eq!(started[0]["event"], "cycle_started");
    let aborted = ok(&cell, &["abort", "--json"]);
    assert_eq!(aborted[0]["event"], "abort");
    let status = ok(&cell, &["status", "--json"]);
    assert_eq!(status[0]["planner"]["phase"], "idle", "idle after the abort: {}", status[0]);
    ok(&cell, &["reset", "--json"]);
    let again = ok(&cell, &["start", "--json"]);
    assert_eq!(cycle_done(&again)["converged"], true);

    let down = ok(&cell, &["down", "--json"]);
    assert_eq!(down[0]["event"], "down");
    let status = cell.supervisor(&["status"]);
    assert_eq!(status.status.code(), Some(3), "{}", describe(&status));
    let down_again = cell.supervisor(&["down"]);
    assert_eq!(down_again.status.code(), Some(3));
}

fn status_json(cell: &Cell) -> (Option<i32>, Value) {
    let out = cell.supervisor(&["status", "--json"]);
    let v = json_lines(&out).remove(0);
    (out.status.code(), v)
}

/// Foreground `up` restarts a dead planner (bounded) and comes down cleanly on Ctrl-C.
#[test]
fn foreground_up_restarts_a_dead_planner() {
    use std::time::{Duration, Instant};
    let mut cell = Cell::new("[supervisor]\nplanner_restarts = 1\n");
    let up = cell.spawn_up(&["up", "--fast", "--json"]);
    let deadline = Instant::now() + Duration::from_secs(20);
    let first_pid = loop {
        let (code, v) = status_json(&cell);
        if code == Some(0) && v["planner"]["pid"].is_i64() && v["motion"]["state"] == "standstill" {
            break v["planner"]["pid"].as_i64().unwrap();
        }
        assert!(Instant::now() < deadline, "cell never came up: {v}");
        std::thread::sleep(Duration::from_millis(100));
    };
    // SAFETY: signalling processes of this test.
    unsafe { libc::kill(first_pid as i32, libc::SIGKILL) };
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let (_, v) = status_json(&cell);
        if let Some(pid) = v["planner"]["pid"].as_i64() {
            if pid != first_pid {
                break;
            }
        }
        assert!(Instant::now() < deadline, "planner was not restarted: {v}");
        std::thread::sleep(Duration::from_millis(100));
    }
    unsafe { libc::kill(cell.child_pid(up), libc::SIGINT) };
    let out = cell.wait_supervisor(up, Duration::from_secs(15));
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let lines = json_lines(&out);
    assert!(lines.iter().any(|v| v["event"] == "restart" && v["daemon"] == "planner"), "{lines:?}");
    assert_eq!(lines.last().unwrap()["event"], "down");
    assert_eq!(cell.supervisor(&["status"]).status.code(), Some(3));
}

/// The MCAP recording, read back with the `mcap` crate, holds the cycle's whole story: every
/// strike's report and event, the sensor stream without a gap, and a summary (statistics,
/// chunk indexes) whose per-channel counts match the messages in the file.
fn check_recording(path: &std::path::Path, strikes: usize, summary: &Value) {
    let bytes = std::fs::read(path).unwrap();
    let mut channels = std::collections::HashMap::new();
    let mut messages: Vec<(u16, Value)> = Vec::new();
    for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let message = message.expect("a readable message");
        channels.insert(message.channel.id, message.channel.topic.clone());
        messages.push((message.channel.id, serde_json::from_slice(&message.data).unwrap()));
    }
    let index = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    let stats = index.stats.expect("statistics");
    assert_eq!(stats.message_count as usize, messages.len());
    assert_eq!(stats.channel_count, 10);
    assert!(!index.chunk_indexes.is_empty(), "chunk indexes for seeking");
    for (id, count) in &stats.channel_message_counts {
        let read = messages.iter().filter(|(c, _)| c == id).count() as u64;
        assert_eq!(read, *count, "channel {id}: {read} messages read, statistics say {count}");
    }
    let on = |suffix: &str| {
        let id = *channels.iter().find(|(_, t)| t.ends_with(suffix)).unwrap().0;
        messages.iter().filter(move |(c, _)| *c == id).map(|(_, v)| v)
    };
    // Enumerations are recorded by name.
    let completed = on("/impulse-report").filter(|v| v["outcome"] == "completed").count();
    assert_eq!(completed, strikes, "completed impulse reports");
    let strike_events = on("/cycle-events").filter(|v| v["kind"] == "strike").count();
    assert_eq!(strike_events, strikes);
    let sequences: Vec<u64> = on("/sensor").map(|v| v["sequence"].as_u64().unwrap()).collect();
    assert!(sequences.len() > 1000, "{} sensor samples", sequences.len());
    assert!(sequences.windows(2).all(|w| w[1] == w[0] + 1), "a gap in the recorded sensor stream");
    assert_eq!(summary["recording"]["messages"].as_u64().unwrap() as usize, messages.len());
}

fn signal(pid: i64, sig: libc::c_int) {
    // SAFETY: signalling a process this test started.
    unsafe { libc::kill(pid as i32, sig) };
}

/// Polls `status --json` until `done` holds for it (or fails after `timeout`).
fn wait_status(
    cell: &Cell,
    timeout: std::time::Duration,
    done: impl Fn(Option<i32>, &Value) -> bool,
) -> Value {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        let (code, v) = status_json(cell);
        if done(code, &v) {
            return v;
        }
        assert!(std::time::Instant::now() < deadline, "status never got there: exit {code:?}, {v}");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

/// `status` names a live but silent daemon (SIGSTOP) as "silent since …" with exit 5, and a
/// dead one as "not running (last heard …)" with exit 3; after motion dies mid-cycle the
/// planner leaves "striking"/"measuring" on its own, naming why in its log.
#[test]
fn status_names_silent_and_dead_daemons_and_the_planner_notices_motion_gone() {
    use std::time::Duration;
    let cell = Cell::new("");
    ok(&cell, &["up", "--detach", "--fast", "--json"]);
    let (code, v) = status_json(&cell);
    assert_eq!(code, Some(0), "{v}");
    let pid = |role: &str| v[role]["pid"].as_i64().unwrap_or_else(|| panic!("{role}: {v}"));
    let (planner, motion) = (pid("planner"), pid("motion"));

    signal(planner, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(1200));
    let out = cell.supervisor(&["status"]);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let (code, v) = status_json(&cell);
    signal(planner, libc::SIGCONT);
    assert_eq!(out.status.code(), Some(5), "{}", describe(&out));
    let line = text.lines().find(|l| l.trim_start().starts_with("planner")).unwrap_or_default();
    assert!(
        line.contains(&format!("pid {planner}")) && line.contains("silent since") && line.contains("UTC"),
        "{text}"
    );
    assert_eq!(code, Some(5), "{v}");
    assert_eq!(v["daemons"]["planner"]["condition"], "silent", "{v}");
    let ago = v["daemons"]["planner"]["since"]["ago_s"].as_f64().expect("since when");
    assert!((0.9..5.0).contains(&ago), "silent for about the 1.2 s it was stopped: {ago} ({v})");
    assert_eq!(v["daemons"]["motion"]["condition"], "reporting", "{v}");
    wait_status(&cell, Duration::from_secs(5), |code, _| code == Some(0));

    let started = ok(&cell, &["start", "--detach", "--json"]);
    assert_eq!(started[0]["event"], "cycle_started");
    signal(motion, libc::SIGKILL);
    let v = wait_status(&cell, Duration::from_secs(10), |_, v| v["planner"]["phase"] == "idle");
    assert_eq!(v["daemons"]["motion"]["condition"], "not running", "{v}");
    assert!(v["daemons"]["motion"]["last_heard"]["ago_s"].as_f64().is_some(), "{v}");
    let out = cell.supervisor(&["status"]);
    assert_eq!(out.status.code(), Some(3), "a dead motion: {}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("motion     not running (last heard"),
        "{}",
        describe(&out)
    );
    let log =
        std::fs::read_to_string(cell_runtime::daemon::state_dir(&cell.prefix).join("planner.log")).unwrap();
    assert!(log.contains("motion stopped reporting its status"), "{log}");
}

/// The foreground `up` exits 0 when another shell runs `supervisor down` (daemons exiting
/// 0 on request are an orderly stop, not a failure).
#[test]
fn foreground_up_exits_0_on_down_from_another_shell() {
    use std::time::Duration;
    let mut cell = Cell::new("");
    let up = cell.spawn_up(&["up", "--fast", "--json"]);
    wait_status(&cell, Duration::from_secs(20), |code, v| {
        code == Some(0) && v["motion"]["state"] == "standstill"
    });
    ok(&cell, &["down", "--json"]);
    let out = cell.wait_supervisor(up, Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let last = json_lines(&out).pop().unwrap();
    assert_eq!(last["event"], "down", "{last}");
    assert!(last["stopped_on_request"].is_string(), "{last}");
    assert_eq!(cell.supervisor(&["status"]).status.code(), Some(3));
}
